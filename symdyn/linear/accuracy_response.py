"""Nonlinear against linear responses after a perturbation, for every direction of a point.

The response comparison of :func:`~symdyn.linear.accuracy.linearization_accuracy` integrates
the nonlinear model (DOP853, rtol 1e-12) from the perturbed point and from the operating point
itself, and propagates the affine model exactly with matrix exponentials at 21 times.
:class:`Responses` computes what the directions share once: the unperturbed nonlinear
response, and the exponentials of one augmented matrix that holds every direction's offset
(``[[A, B, f0], [0, 0, 0], [0, 0, 0]]``), all 21 in one batched :func:`scipy.linalg.expm` call
(on a loaded machine each call of scipy's LAPACK can wait tens of milliseconds for its
threads: the scalar algorithm's 1,008 calls took 6 of the 8 s of the bicycle's report there).
The nonlinear right-hand side is the model's NumPy code (:class:`~symdyn.numeric.numpy.NumpyRHS`),
with :meth:`Model.evaluate <symdyn.model.model.Model.evaluate>`'s rules: the first evaluation of
each integration is :meth:`Model.evaluate` itself (its warnings and errors at the start), and a
point that the fast path refuses or finds not finite is handed to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SingularityError
from ..model.model import Model
from ..model.params import BoundParams
from ..numeric.numpy import NumpyRHS
from .linearize import Linearization

__all__ = ["Responses", "TIMES"]

#: Number of times at which the responses are compared, evenly over the horizon.
TIMES = 21


@dataclass
class Responses:
    """The response comparisons at one operating point, sharing what does not depend on the
    direction.

    Parameters
    ----------
    model : Model
    lin : Linearization
    rhs : NumpyRHS
        The model's code at ``params``.
    params : BoundParams
    horizon : float
        Duration (s) of the comparison.
    """

    model: Model
    lin: Linearization
    rhs: NumpyRHS
    params: BoundParams
    horizon: float
    _nominal: Any = field(default=None, repr=False)
    _exponentials: np.ndarray | None = field(default=None, repr=False)

    @property
    def times(self) -> np.ndarray:
        """The times (s) at which the responses are compared, shape (TIMES,)."""
        return np.linspace(0.0, self.horizon, TIMES)

    def error(self, index: int, kind: str, eps: float) -> tuple[float, float]:
        """Max-norm gap between nonlinear and linear responses, and the linear deviation's size.

        Each response is taken relative to its own unperturbed response from the operating
        point, so that away from an equilibrium the curvature of the nominal trajectory itself
        (which the affine model does not follow beyond first order) is not counted as a
        linearisation error; at an equilibrium both nominal responses stay at the point and
        this is the plain gap.
        """
        lin = self.lin
        n = len(lin.x0)
        dx0 = np.zeros(n)
        du = np.zeros(len(lin.u0))
        (dx0 if kind == "state" else du)[index] = eps
        sol = self._solve(lin.x0 + dx0, lin.u0 + du)
        nominal = self.nominal()
        if not (sol.success and nominal.success):
            return math.inf, 1.0
        linear = self._affine(dx0, du)
        linear_nominal = self._affine(np.zeros(n), np.zeros(len(lin.u0)))
        gap = float(np.max(np.abs((sol.y - nominal.y) - (linear - linear_nominal))))
        deviation = float(np.max(np.abs(linear - linear[:, :1] + dx0[:, None]), initial=0.0))
        return gap, deviation

    def nominal(self) -> Any:
        """The nonlinear response from the operating point (computed once)."""
        if self._nominal is None:
            self._nominal = self._solve(self.lin.x0, self.lin.u0)
        return self._nominal

    def _solve(self, x0: np.ndarray, u: np.ndarray) -> Any:
        from scipy.integrate import solve_ivp

        model, params, t0 = self.model, self.params, self.lin.t0
        # the first call's warnings and errors, as before
        model.evaluate(x0, u, params, t=t0)
        fast = self.rhs

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            try:
                out = fast(t0, x, u)
            except SingularityError:
                # its check decides, and words it
                return model.evaluate(x, u, params, t=t0)
            if not np.isfinite(out).all():
                # raises NonFiniteError
                return model.evaluate(x, u, params, t=t0)
            return out

        return solve_ivp(rhs, (0.0, self.horizon), x0, method="DOP853", t_eval=self.times,
                         rtol=1e-12, atol=1e-14)  # fmt: skip

    def _affine(self, dx0: np.ndarray, du: np.ndarray) -> np.ndarray:
        """``x0 + dx(t)`` at the times, for ``dx' = A dx + f0 + B du``, ``dx(0) = dx0``.

        One exponential serves every direction and size: with ``z = [dx; du; 1]``,
        ``z' = [[A, B, f0], [0, 0, 0], [0, 0, 0]] z`` holds ``du`` and ``1`` constant, so
        ``e^{Mt} z0`` is the affine response with offset ``f0 + B du`` (the original
        ``[[A, c], [0, 0]]`` with ``c = f0 + B du``, to rounding).
        """
        lin = self.lin
        n, m = len(lin.x0), len(lin.u0)
        if self._exponentials is None:
            from scipy.linalg import expm  # one batched call: scipy.linalg is slow per call

            M = np.zeros((n + m + 1, n + m + 1))
            M[:n, :n] = lin.A
            M[:n, n : n + m] = lin.B
            M[:n, n + m] = lin.f0
            self._exponentials = expm(M[None] * self.times[:, None, None])
        z0 = np.concatenate([dx0, du, [1.0]])
        return np.asarray(lin.x0)[:, None] + (self._exponentials @ z0)[:, :n].T
