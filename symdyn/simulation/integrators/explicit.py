"""Explicit Runge-Kutta methods: a :class:`ButcherTableau` and one generic stepping loop."""

from __future__ import annotations

from fractions import Fraction
from typing import Any, final

import numpy as np
import sympy as sp

from ...errors import ShapeError, TableauError
from .stability import ray_limit
from .stepper import JAC, RHS, AbstractStepper
from .tableau import ButcherTableau, explicit_step

__all__ = ["ExplicitRungeKutta", "EULER", "HEUN", "RK4"]

_F = Fraction

#: Forward Euler: ``x_{k+1} = x_k + dt f(t_k, x_k)``. 1st order, 1 stage.
EULER = ButcherTableau("euler", a=[[0]], b=[1], c=[0], order=1)

#: Heun's method, the lecture's 2nd order Runge-Kutta: ``w1 = f(t_k, x_k)``,
#: ``w2 = f(t_k + dt, x_k + dt w1)``, ``x_{k+1} = x_k + dt/2 (w1 + w2)``. 2 stages.
HEUN = ButcherTableau("rk2", a=[[0, 0], [1, 0]], b=[_F(1, 2), _F(1, 2)], c=[0, 1], order=2)

#: The classical 4th order Runge-Kutta method (the lecture's): ``w1`` at ``t_k``, ``w2`` and
#: ``w3`` at ``t_k + dt/2`` from ``w1`` and ``w2``, ``w4`` at ``t_k + dt`` from ``w3``;
#: ``x_{k+1} = x_k + dt/6 (w1 + 2 w2 + 2 w3 + w4)``. 4 stages.
RK4 = ButcherTableau(
    "rk4",
    a=[[0, 0, 0, 0], [_F(1, 2), 0, 0, 0], [0, _F(1, 2), 0, 0], [0, 0, 1, 0]],
    b=[_F(1, 6), _F(1, 3), _F(1, 3), _F(1, 6)],
    c=[0, _F(1, 2), _F(1, 2), 1],
    order=4,
)


@final
class ExplicitRungeKutta(AbstractStepper):
    """An explicit Runge-Kutta method given by its tableau.

    Stage ``i`` calls ``rhs(t + c_i dt, x + dt sum_j a_ij k_j)``; a step costs ``s`` rhs
    calls (the stage loop is :func:`~symdyn.simulation.integrators.tableau.explicit_step`, which the
    generated code shares). ``stability_limit`` is computed once, from the stability polynomial
    ``R(z) = 1 + z b^T (I - z A)^-1 1``, as the first root of ``|R(-h)| = 1``.

    Parameters
    ----------
    tableau : ButcherTableau

    Examples
    --------
    >>> import numpy as np
    >>> rk4 = ExplicitRungeKutta(RK4)
    >>> x, n = rk4.step(lambda t, x: -x, 0.0, np.array([1.0]), 0.1)
    >>> n, round(float(x[0]), 7)  # 1 - h + h^2/2 - h^3/6 + h^4/24 at h = 0.1
    (4, 0.9048375)
    >>> round(rk4.stability_limit, 6)
    2.785294
    """

    def __init__(self, tableau: ButcherTableau) -> None:
        if not isinstance(tableau, ButcherTableau):
            raise TableauError(f"ExplicitRungeKutta needs a ButcherTableau, got {tableau!r}")
        self.tableau = tableau
        self.name = tableau.name
        self.order = tableau.order
        self.implicit = False
        self._gammas = tuple(float(g) for g in tableau.stability_coefficients)
        degree = len(self._gammas) - 1
        # a polynomial stability region meets the negative real axis within [-2 s^2, 0]
        self.stability_limit = ray_limit(self.stability_polynomial, -1.0, 2.0 * degree**2 + 1.0)

    def step(
        self, rhs: RHS, t: float, x: np.ndarray, dt: float, jac: JAC | None = None
    ) -> tuple[np.ndarray, int]:
        """One step; ``jac`` is ignored. Returns ``(x_next, s)``."""
        x = np.asarray(x, dtype=float)

        def checked(t_i: float, x_i: np.ndarray) -> np.ndarray:
            k_i = np.asarray(rhs(t_i, x_i), dtype=float)
            if k_i.shape != x.shape:
                raise ShapeError(
                    f"rhs(t, x) returned shape {k_i.shape} for x of shape {x.shape}; "
                    "it must return dx/dt of the same shape"
                )
            return k_i

        return explicit_step(self.tableau, checked, t, x, dt), self.tableau.stages

    def stability_polynomial(self, z: Any) -> Any:
        """``R(z) = sum_k gamma_k z^k``: exact for a sympy ``z``, floats otherwise.

        Examples
        --------
        >>> import sympy as sp
        >>> ExplicitRungeKutta(HEUN).stability_polynomial(sp.Symbol("z"))
        z**2/2 + z + 1
        """
        if isinstance(z, sp.Basic):
            gammas = self.tableau.stability_coefficients
            return sp.Add(*(g * z**k for k, g in enumerate(gammas)))
        result = self._gammas[-1]
        for g in reversed(self._gammas[:-1]):  # Horner
            result = result * z + g
        return result
