"""The unscented Kalman filter on a model's own f and declared measurements.

:class:`UnscentedKalmanFilter` replaces the EKF's linearisations of the mean by the unscented
transform: ``2 n + 1`` sigma points ``x``, ``x +- sqrt((n + lambda) P)`` (the columns of the
Cholesky factor), ``lambda = alpha^2 (n + kappa) - n``, with the scaled weights
``Wm0 = lambda / (n + lambda)``, ``Wc0 = Wm0 + 1 - alpha^2 + beta``,
``Wi = 1 / (2 (n + lambda))``:

- **predict**: each sigma point is propagated over ``dt`` by the model's integrator; their
  weighted mean and covariance, plus the process noise ``Qd`` (Van Loan's, at the exact
  Jacobian of the mean: the noise's covariance over the step, as in the EKF), are the
  prediction;
- **update**: sigma points drawn from the prediction are read through the measurements'
  ``h``; ``S = sum Wc (Z - z^)(Z - z^)^T + R``, ``Pxz = sum Wc (X - x-)(Z - z^)^T``,
  ``K = Pxz S^-1`` (a Cholesky solve), ``x+ = x- + K (z - z^)``, ``P+ = P- - K S K^T``.

The defaults ``alpha = 1, beta = 2, kappa = 0`` keep every weight but the centre's
non-negative. On a linear model the unscented transform is exact, and the filter is the
linear Kalman filter to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ModelError, NonFiniteError
from ..model.vectors import VectorLike
from .kalman import Estimate, Innovation, cholesky, cholesky_solve
from .model_filter import ModelFilter

__all__ = ["UnscentedKalmanFilter"]


@dataclass(frozen=True, eq=False)
class UnscentedKalmanFilter(ModelFilter):
    """A continuous-discrete unscented Kalman filter of a model.

    The parameters are those of :class:`~symdyn.estimation.model_filter.ModelFilter`, and:

    Parameters
    ----------
    alpha, beta, kappa : float
        The spread of the sigma points (``0 < alpha <= 1``), the prior's kurtosis term (2 for
        a Gaussian) and the secondary scaling (``n + kappa > 0``).

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import Estimate, load_model
    >>> ukf = UnscentedKalmanFilter(load_model("double_integrator"), 0.1, [[0.5]],
    ...                             noise_inputs=["u"])
    >>> prior = ukf.predict(Estimate(np.zeros(2), np.eye(2)), [0.0])
    >>> post, _ = ukf.update(prior, [0.3], [0.0])

    Linear: the linear filter's ``x+[0] = 0.3 P-[0, 0] / (P-[0, 0] + R)`` (see
    :class:`~symdyn.estimation.ekf.ExtendedKalmanFilter`):

    >>> round(float(post.x[0]), 6)
    0.29997
    """

    alpha: float = 1.0
    beta: float = 2.0
    kappa: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        n = self.model.n_states
        if not 0 < self.alpha <= 1:
            raise ModelError(f"alpha must lie in (0, 1], got {self.alpha}")
        if not n + self.kappa > 0:
            raise ModelError(f"kappa must make n + kappa positive (n = {n}), got {self.kappa}")

    def _weights(self) -> tuple[np.ndarray, np.ndarray, float]:
        n = self.model.n_states
        lam = self.alpha**2 * (n + self.kappa) - n
        wm = np.full(2 * n + 1, 1.0 / (2 * (n + lam)))
        wc = wm.copy()
        wm[0] = lam / (n + lam)
        wc[0] = wm[0] + 1 - self.alpha**2 + self.beta
        return wm, wc, n + lam

    def sigma_points(self, est: Estimate) -> np.ndarray:
        """The ``2 n + 1`` sigma points of ``est``, one per row."""
        _, _, scale = self._weights()
        L = cholesky(scale * est.P, "the covariance P (of the sigma points)")
        return np.vstack([est.x, est.x + L.T, est.x - L.T])

    def predict(self, est: Estimate, u: VectorLike | None = None, t: float = 0.0) -> Estimate:
        """The prediction over one ``dt`` from ``t``: the sigma points through the integrator,
        ``u`` held, plus the process noise ``Qd``."""
        uv = self._input(u)
        wm, wc, _ = self._weights()
        points = np.array([self._propagate(p, uv, t) for p in self.sigma_points(est)])
        x = wm @ points
        d = points - x
        _, Qd = self._transition(est.x, uv, t)
        P = (d.T * wc) @ d + Qd
        if not (np.isfinite(x).all() and np.isfinite(P).all()):
            raise NonFiniteError(f"the prediction from t = {t} is not finite (x = {x})")
        return Estimate(x, (P + P.T) / 2)

    def update(
        self, est: Estimate, z: ArrayLike, u: VectorLike | None = None, t: float = 0.0,
        *, step: int | None = None,
    ) -> tuple[Estimate, Innovation]:  # fmt: skip
        """The update of ``est`` by the readings ``z`` at ``t``, through the sigma points."""
        uv = self._input(u)
        zv = self._readings(z, step)
        wm, wc, _ = self._weights()
        points = self.sigma_points(est)
        Z = np.array([self.sensors.evaluate(t, p, uv, self._p)[0] for p in points])
        z_hat = wm @ Z
        dz, dx = Z - z_hat, points - est.x
        S = (dz.T * wc) @ dz + np.asarray(self.R)
        S = (S + S.T) / 2
        at = "" if step is None else f" at step {step}"
        L = cholesky(S, f"the innovation covariance S{at}")
        Pxz = (dx.T * wc) @ dz
        K = cholesky_solve(L, Pxz.T).T  # Pxz S^-1
        residual = zv - z_hat
        P = est.P - K @ S @ K.T
        nis = float(residual @ cholesky_solve(L, residual))
        return Estimate(est.x + K @ residual, (P + P.T) / 2), Innovation(residual, S, K, nis)
