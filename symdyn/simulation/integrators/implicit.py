"""Backward Euler: ``x_{k+1} = x_k + dt f(t_{k+1}, x_{k+1})``, solved by Newton's method."""

from __future__ import annotations

from typing import Any, NamedTuple, final

import numpy as np

from ...checks import count, positive_real
from ...errors import MissingJacobianError, NewtonError, ParameterError, ShapeError
from .stepper import JAC, RHS, AbstractStepper

__all__ = ["BackwardEuler", "NewtonStep"]


class NewtonStep(NamedTuple):
    """One implicit step: the new state and what it cost."""

    x: np.ndarray
    #: rhs calls (the explicit Euler predictor plus one per Newton iteration)
    n_rhs: int
    #: Jacobian calls (one per Newton iteration)
    n_jac: int
    #: Newton iterations (the most any batch row needed)
    iterations: int


@final
class BackwardEuler(AbstractStepper):
    """Backward (implicit) Euler. 1st order, A-stable (and L-stable).

    Each step solves ``G(y) = y - x_k - dt f(t_{k+1}, y) = 0`` by Newton's method with the
    exact Jacobian ``jac`` (the model's ``d f/dx``): ``(I - dt J(y)) dy = -G(y)``, starting
    from the explicit Euler predictor ``y = x_k + dt f(t_k, x_k)``. A batch ``(N, n)`` solves
    the ``N`` systems as one stack; a row stops iterating once its step is small,
    ``max|dy| <= tol (1 + max|y|)``, so that a batch gives bit for bit the rows' own results.

    Parameters
    ----------
    tol : float
        Relative tolerance of the Newton step.
    max_iter : int
        Newton iterations allowed per step.

    Examples
    --------
    >>> import numpy as np
    >>> be = BackwardEuler()
    >>> x, n = be.step(lambda t, x: -1000 * x, 0.0, np.array([1.0]), 0.01,
    ...                jac=lambda t, x: np.array([[-1000.0]]))
    >>> float(x[0]), n  # 1 / (1 + 10)
    (0.09090909090909091, 3)
    """

    def __init__(self, tol: float = 1e-12, max_iter: int = 50) -> None:
        self.tol = positive_real(tol, "tol", error=ParameterError)
        self.max_iter = count(max_iter, "max_iter", error=ParameterError)
        self.name = "backward-euler"
        self.order = 1
        self.implicit = True
        self.stability_limit = None

    def step(
        self, rhs: RHS, t: float, x: np.ndarray, dt: float, jac: JAC | None = None
    ) -> tuple[np.ndarray, int]:
        """One step. Returns ``(x_next, n_rhs)``; :meth:`solve` also counts Jacobian calls."""
        stats = self.solve(rhs, t, x, dt, jac)
        return stats.x, stats.n_rhs

    def solve(
        self, rhs: RHS, t: float, x: np.ndarray, dt: float, jac: JAC | None = None
    ) -> NewtonStep:
        """One step, with its cost: ``NewtonStep(x, n_rhs, n_jac, iterations)``.

        Raises
        ------
        MissingJacobianError
            ``jac`` is None.
        NewtonError
            No convergence in ``max_iter`` iterations, a singular ``I - dt J``, or a
            non-finite iterate.
        """
        if jac is None:
            raise MissingJacobianError(
                "backward-euler needs the model's Jacobian d rhs/dx for its Newton iteration: "
                "pass jac(t, x) -> shape (n, n) or (N, n, n), or use an explicit method "
                "(euler, rk2, rk4)"
            )
        x = np.asarray(x, dtype=float)
        if x.ndim not in (1, 2):
            raise ShapeError(f"x must have shape (n,) or (N, n), got {x.shape}")
        single = x.ndim == 1
        X = x.reshape(1, -1) if single else x
        N, n = X.shape
        t1 = t + dt

        def call(label: str, time: float, Y: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
            arg = Y[0] if single else Y  # the caller's own shape
            value = np.asarray((rhs if label == "rhs" else jac)(time, arg), dtype=float)
            if value.shape != (shape[1:] if single else shape):
                raise ShapeError(
                    f"{label}(t, x) returned shape {value.shape} for x of shape {arg.shape}"
                )
            return value.reshape(shape)

        Y = X + dt * call("rhs", t, X, (N, n))  # explicit Euler predictor
        n_rhs, n_jac = 1, 0
        active = np.arange(N)
        residual = np.full(N, np.inf)
        eye = np.eye(n)
        for iteration in range(1, self.max_iter + 1):
            Ya = Y[active]
            k = len(active)
            F = call("rhs", t1, Ya, (k, n))
            J = call("jac", t1, Ya, (k, n, n))
            n_rhs += 1
            n_jac += 1
            G = Ya - X[active] - dt * F
            residual[active] = np.max(np.abs(G), axis=1)
            M = eye - dt * J
            try:
                dY = np.linalg.solve(M, -G[..., None])[..., 0]
            except np.linalg.LinAlgError:
                rows = [int(r) for r, m in zip(active, M) if _singular(m)]
                raise self._error(
                    "the Newton matrix I - dt J is singular", t, dt, rows, residual, single
                ) from None
            Ya = Ya + dY
            finite = np.isfinite(Ya).all(axis=1)
            if not finite.all():
                rows = [int(r) for r in active[~finite]]
                raise self._error("the Newton iterate became non-finite", t, dt, rows,
                                  residual, single)  # fmt: skip
            Y[active] = Ya
            scale = 1.0 + np.max(np.abs(Ya), axis=1)
            converged = np.max(np.abs(dY), axis=1) <= self.tol * scale
            active = active[~converged]
            if len(active) == 0:
                return NewtonStep(Y[0] if single else Y, n_rhs, n_jac, iteration)
        raise self._error(
            f"Newton's method did not converge in {self.max_iter} iterations",
            t, dt, [int(r) for r in active], residual, single,
        )  # fmt: skip

    def _error(
        self, what: str, t: float, dt: float, rows: list[int], residual: np.ndarray, single: bool
    ) -> NewtonError:
        where = "" if single else f" (batch rows {_rows(rows)})"
        reached = float(np.max(residual[rows])) if rows else float(np.max(residual))
        return NewtonError(
            f"backward-euler step from t = {t:.6g} to t = {t + dt:.6g}{where}: {what}; "
            f"residual max|x - x_k - dt f(t, x)| = {reached:.3g} at the last iterate. "
            f"Try a smaller dt (now {dt:.6g}); the implicit equation may have no solution "
            "near the predictor"
        )

    def stability_polynomial(self, z: Any) -> Any:
        """``R(z) = 1 / (1 - z)``."""
        return 1 / (1 - z)


def _singular(m: np.ndarray) -> bool:
    try:
        np.linalg.solve(m, np.zeros(len(m)))
    except np.linalg.LinAlgError:
        return True
    return False


def _rows(rows: list[int]) -> str:
    shown = ", ".join(str(r) for r in rows[:10])
    return shown + (f", ... ({len(rows)} rows)" if len(rows) > 10 else "")
