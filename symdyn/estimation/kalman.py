"""The discrete linear Kalman filter, in Joseph form, with its innovations and their NIS.

For ``x_{k+1} = F x_k + B u_k + w_k`` (``w_k ~ N(0, Q)``) measured by
``z_k = H x_k + v_k`` (``v_k ~ N(0, R)``), a :class:`KalmanFilter` holds ``F, H, Q, R``
(and ``B``), checked once, and steps an :class:`Estimate` (mean ``x``, covariance ``P``):

- :meth:`~KalmanFilter.predict`: ``x- = F x + B u``, ``P- = F P F^T + Q``;
- :meth:`~KalmanFilter.update`: the innovation ``r = z - H x-``, its covariance
  ``S = H P- H^T + R``, the gain ``K = P- H^T S^-1`` (a Cholesky solve, never an inverse),
  ``x+ = x- + K r`` and the Joseph form ``P+ = (I - K H) P- (I - K H)^T + K R K^T``, which
  stays symmetric and positive semidefinite under rounding where ``(I - K H) P-`` does not;
  the :class:`Innovation` carries ``r``, ``S``, ``K`` and the normalised innovation squared
  ``NIS = r^T S^-1 r``, chi-square with ``m`` degrees of freedom when the filter is consistent;
- :meth:`~KalmanFilter.run`: a whole measurement sequence, as a :class:`FilterRun` of arrays;
- :meth:`~KalmanFilter.steady_state`: the gain and covariances the recursion converges to,
  from the discrete algebraic Riccati equation (SciPy).

``Q`` is the covariance of the process noise over one step: for continuous white noise of
power spectral density ``Qc`` entering through ``G``, ``Qd`` by Van Loan's method.

A covariance that is not symmetric positive (semi)definite, an innovation covariance that is
not positive definite, a non-finite measurement, input or estimate are errors naming what
and at which step: never a silently wrong estimate.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ModelError, NonFiniteError, ShapeError
from ..linear.matrix_checks import covariance, numeric_array

__all__ = [
    "Estimate", "FilterRun", "Innovation", "KalmanFilter", "SteadyState", "cholesky",
    "cholesky_solve", "joseph_update", "steady_state_of",
]  # fmt: skip

_HINT = "give numbers"


def _matrix(value: ArrayLike, shape: tuple[int, int], name: str) -> np.ndarray:
    M = numeric_array(value, name, _HINT)
    if M.ndim != 2 or M.shape != shape or np.iscomplexobj(M):
        raise ShapeError(f"{name} must be a real matrix of shape {shape}, got {M.shape}")
    return M


def _vector(value: ArrayLike, size: int, name: str) -> np.ndarray:
    v = numeric_array(value, name, _HINT)
    if v.ndim == 0 and size == 1:
        v = v.reshape(1)
    if v.shape != (size,) or np.iscomplexobj(v):
        raise ShapeError(f"{name} must be a real vector of length {size}, got shape {v.shape}")
    return v


def cholesky(S: np.ndarray, what: str) -> np.ndarray:
    """The lower Cholesky factor of ``S``; a ModelError naming ``what`` (and its smallest
    eigenvalue) when ``S`` is not positive definite."""
    try:
        return np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        smallest = float(np.linalg.eigvalsh((S + S.T) / 2).min())
        raise ModelError(
            f"{what} is not positive definite (smallest eigenvalue {smallest:.3g}): R must be "
            "positive definite and P finite"
        ) from None


def cholesky_solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``S^-1 b`` from the Cholesky factor ``L`` of ``S`` (two triangular solves)."""
    import scipy.linalg as sl

    return np.asarray(sl.cho_solve((L, True), b))


@dataclass(frozen=True)
class Estimate:
    """A Gaussian estimate: mean ``x`` (n,) and covariance ``P`` (n, n)."""

    x: np.ndarray
    P: np.ndarray


@dataclass(frozen=True)
class Innovation:
    """One update's innovation: ``residual = z - H x-``, its covariance ``S``, the gain ``K``
    and ``nis = residual^T S^-1 residual``."""

    residual: np.ndarray
    S: np.ndarray
    K: np.ndarray
    nis: float


@dataclass(frozen=True)
class SteadyState:
    """The limit of the recursion: gain ``K``, predicted (``P_prior``) and updated
    (``P_post``) covariances, and the eigenvalues of ``F (I - K H)``, inside the unit circle."""

    K: np.ndarray
    P_prior: np.ndarray
    P_post: np.ndarray
    poles: np.ndarray


@dataclass(frozen=True)
class FilterRun:
    """A filter run over N measurements: row k is step k's prediction and update.

    Attributes
    ----------
    x_prior, x_post : ndarray, shape (N, n)
    P_prior, P_post : ndarray, shape (N, n, n)
    residual : ndarray, shape (N, m)
    S : ndarray, shape (N, m, m)
    K : ndarray, shape (N, n, m)
    nis : ndarray, shape (N,)
    """

    x_prior: np.ndarray
    P_prior: np.ndarray
    x_post: np.ndarray
    P_post: np.ndarray
    residual: np.ndarray
    S: np.ndarray
    K: np.ndarray
    nis: np.ndarray

    @classmethod
    def from_steps(cls, steps: Sequence[tuple[Estimate, Estimate, Innovation]]) -> FilterRun:
        """The run of the steps' (prediction, update, innovation), in order."""
        priors, posts, innos = zip(*steps) if steps else ((), (), ())
        return cls(
            x_prior=np.array([e.x for e in priors]), P_prior=np.array([e.P for e in priors]),
            x_post=np.array([e.x for e in posts]), P_post=np.array([e.P for e in posts]),
            residual=np.array([i.residual for i in innos]), S=np.array([i.S for i in innos]),
            K=np.array([i.K for i in innos]), nis=np.array([i.nis for i in innos]),
        )  # fmt: skip

    def nees(self, x_true: ArrayLike) -> np.ndarray:
        """The normalised estimation error squared of the updated estimates,
        ``(x - x+)^T P+^-1 (x - x+)`` per step, for the true states ``x_true`` (N, n)."""
        truth = np.asarray(x_true, dtype=float)
        if truth.shape != self.x_post.shape:
            raise ShapeError(f"x_true must have shape {self.x_post.shape}, got {truth.shape}")
        error = truth - self.x_post
        out = np.empty(len(error))
        for k, (e, P) in enumerate(zip(error, self.P_post)):
            out[k] = float(e @ cholesky_solve(cholesky(P, f"P+ at step {k}"), e))
        return out


def joseph_update(
    est: Estimate, residual: np.ndarray, H: np.ndarray, R: np.ndarray, at: str = ""
) -> tuple[Estimate, Innovation]:
    """The measurement update of ``est`` by the innovation ``residual`` (``z - h(x-)``), in
    Joseph form: ``S = H P H^T + R``, ``K = P H^T S^-1`` (Cholesky), ``x+ = x + K r``,
    ``P+ = (I - K H) P (I - K H)^T + K R K^T``; ``at`` names the step in messages."""
    S = H @ est.P @ H.T + R
    S = (S + S.T) / 2
    L = cholesky(S, f"the innovation covariance S{at}")
    K = cholesky_solve(L, H @ est.P).T  # P H^T S^-1, with P and S symmetric
    I_KH = np.eye(len(est.x)) - K @ H
    P = I_KH @ est.P @ I_KH.T + K @ R @ K.T
    nis = float(residual @ cholesky_solve(L, residual))
    return Estimate(est.x + K @ residual, (P + P.T) / 2), Innovation(residual, S, K, nis)


@dataclass(frozen=True)
class KalmanFilter:
    """A discrete linear Kalman filter ``x_{k+1} = F x_k + B u_k + w_k``, ``z_k = H x_k + v_k``.

    Parameters
    ----------
    F : array_like, shape (n, n)
        State transition (``Ad`` of a discretisation).
    H : array_like, shape (m, n)
        Measurement matrix.
    Q : array_like, shape (n, n)
        Process-noise covariance per step, symmetric positive semidefinite.
    R : array_like, shape (m, m)
        Measurement-noise covariance, symmetric positive definite.
    B : array_like, shape (n, p), optional
        Input matrix (``Bd``); without it :meth:`predict` takes no input.
    state_names, measurement_names : sequence of str, optional
        For the messages.

    Examples
    --------
    A double integrator sampled at 0.1 s, its position measured:

    >>> import numpy as np
    >>> dt, q = 0.1, 0.5
    >>> F = np.array([[1.0, dt], [0.0, 1.0]])
    >>> Q = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    >>> kf = KalmanFilter(F, [[1.0, 0.0]], Q, [[0.01]])
    >>> prior = kf.predict(Estimate(np.zeros(2), np.eye(2)))
    >>> post, innovation = kf.update(prior, [0.3])

    By hand: ``P-[0, 0] = 1 + dt^2 + q dt^3 / 3 = 1.0101667``, ``S = P-[0, 0] + 0.01``, so
    ``x+[0] = 0.3 P-[0, 0] / S`` and ``NIS = 0.3^2 / S``:

    >>> round(float(post.x[0]), 6), round(innovation.nis, 6)
    (0.297059, 0.088221)
    """

    F: np.ndarray
    H: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    B: np.ndarray | None = None
    state_names: tuple[str, ...] = field(default=())
    measurement_names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        F = numeric_array(self.F, "F", _HINT)
        if F.ndim != 2 or F.shape[0] != F.shape[1] or F.shape[0] == 0:
            raise ShapeError(f"F must be a square matrix, got shape {F.shape}")
        n = F.shape[0]
        H = numeric_array(self.H, "H", _HINT)
        if H.ndim != 2 or H.shape[1] != n or H.shape[0] == 0:
            raise ShapeError(f"H must have shape (m, {n}) with m >= 1, got {H.shape}")
        m = H.shape[0]
        object.__setattr__(self, "F", _matrix(F, (n, n), "F"))
        object.__setattr__(self, "H", _matrix(H, (m, n), "H"))
        object.__setattr__(self, "Q", covariance(self.Q, n, "Q", definite=False))
        object.__setattr__(self, "R", covariance(self.R, m, "R", definite=True))
        if self.B is not None:
            B = numeric_array(self.B, "B", _HINT)
            if B.ndim != 2 or B.shape[0] != n:
                raise ShapeError(f"B must have shape ({n}, p), got {B.shape}")
            object.__setattr__(self, "B", _matrix(B, B.shape, "B"))
        for attr, size in (("state_names", n), ("measurement_names", m)):
            names = tuple(getattr(self, attr))
            if names and len(names) != size:
                raise ShapeError(f"{attr} must name {size} entries, got {len(names)}")
            object.__setattr__(self, attr, names)

    @property
    def n(self) -> int:
        """The number of states."""
        return int(self.F.shape[0])

    @property
    def m(self) -> int:
        """The number of measurements."""
        return int(self.H.shape[0])

    def estimate(self, x: ArrayLike, P: ArrayLike) -> Estimate:
        """A checked :class:`Estimate`: ``x`` (n,) finite, ``P`` symmetric PSD (n, n)."""
        return Estimate(_vector(x, self.n, "x"), covariance(P, self.n, "P", definite=False))

    def predict(self, est: Estimate, u: ArrayLike | None = None) -> Estimate:
        """The prediction ``x- = F x + B u``, ``P- = F P F^T + Q``."""
        x = self.F @ est.x
        if self.B is not None:
            if u is None:
                raise ShapeError("this filter has an input matrix B: give u")
            x = x + self.B @ _vector(u, self.B.shape[1], "u")
        elif u is not None:
            raise ShapeError("this filter has no input matrix B: give B to use an input u")
        P = self.F @ est.P @ self.F.T + self.Q
        return Estimate(x, (P + P.T) / 2)  # symmetric up to rounding: made exact

    def update(
        self, est: Estimate, z: ArrayLike, *, step: int | None = None
    ) -> tuple[Estimate, Innovation]:
        """The measurement update of ``est`` by ``z`` (m,), in Joseph form.

        Raises
        ------
        NonFiniteError
            ``z`` holds NaN or infinity (naming the step, when given).
        ModelError
            The innovation covariance is not positive definite.
        """
        at = "" if step is None else f" at step {step}"
        try:
            zv = _vector(z, self.m, "z")
        except NonFiniteError:
            raise NonFiniteError(f"measurement z{at} holds NaN or infinity: {z!r}") from None
        return joseph_update(est, zv - self.H @ est.x, self.H, self.R, at)

    def run(
        self, x0: ArrayLike, P0: ArrayLike, z: ArrayLike, u: ArrayLike | None = None
    ) -> FilterRun:
        """Filter the measurements ``z`` (N, m): step k predicts from the previous update
        (step 0 from ``x0, P0``, the estimate before the first measurement's step) and updates
        with ``z[k]``, using the input ``u[k]`` (N, p) where the filter has ``B``."""
        est = self.estimate(x0, P0)
        zs = np.asarray(z, dtype=float)
        if zs.ndim != 2 or zs.shape[1] != self.m:
            raise ShapeError(f"z must have shape (N, {self.m}), got {zs.shape}")
        us: Sequence[ArrayLike | None] = [None] * len(zs)
        if u is not None:
            ua = np.asarray(u, dtype=float)
            if ua.ndim != 2 or ua.shape[0] != len(zs):
                raise ShapeError(f"u must have shape ({len(zs)}, p), got {ua.shape}")
            us = list(ua)
        steps = []
        for k in range(len(zs)):
            prior = self.predict(est, us[k])
            est, inno = self.update(prior, zs[k], step=k)
            if not (np.isfinite(est.x).all() and np.isfinite(est.P).all()):
                raise NonFiniteError(f"the estimate at step {k} is not finite (x = {est.x})")
            steps.append((prior, est, inno))
        return FilterRun.from_steps(steps)

    def steady_state(self) -> SteadyState:
        """The steady-state gain and covariances: the stabilizing solution of the discrete
        algebraic Riccati equation ``P = F P F^T - F P H^T (H P H^T + R)^-1 H P F^T + Q``,
        through :func:`symdyn.dlqe` (python-control, after its checks).

        Raises
        ------
        ModelError
            No stabilizing solution: ``(F, H)`` not detectable (the modes no measurement
            sees are named), or a mode on the unit circle that ``Q`` does not excite.
        """
        from ..interop.control.estimator import dlqe

        _, P, _ = dlqe(self.F, np.eye(self.n), self.H, self.Q, self.R)
        return steady_state_of(self.F, self.H, self.R, P)


def steady_state_of(F: np.ndarray, H: np.ndarray, R: np.ndarray, P: np.ndarray) -> SteadyState:
    """The :class:`SteadyState` whose predicted covariance is ``P`` (a Riccati solution): the
    gain ``K = P H^T (H P H^T + R)^-1``, ``P+`` in Joseph form, the poles of ``F (I - K H)``."""
    P = (P + P.T) / 2
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    I_KH = np.eye(len(F)) - K @ H
    P_post = I_KH @ P @ I_KH.T + K @ R @ K.T
    return SteadyState(K, P, (P_post + P_post.T) / 2, np.linalg.eigvals(F @ I_KH))
