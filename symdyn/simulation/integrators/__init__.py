"""Fixed-step integrators, written in the project, for a plain ``rhs(t, x) -> dx/dt``.

The methods live in one registry, :data:`METHODS`, found by name with :func:`get_stepper`:

- ``"euler"``: forward Euler, 1st order, 1 rhs call per step;
- ``"rk2"`` (alias ``"heun"``): the lecture's 2nd order Runge-Kutta (Heun), 2 calls;
- ``"rk4"``: the classical 4th order Runge-Kutta, 4 calls, at ``t``, ``t + dt/2`` (twice)
  and ``t + dt``;
- ``"backward-euler"``: implicit, 1st order, A-stable; Newton's method with the exact
  Jacobian ``jac``.

An explicit Runge-Kutta method is data: a :class:`ButcherTableau` (exact, checked on
construction) wrapped in :class:`ExplicitRungeKutta`. To add one, write its tableau in
``explicit.py`` and register ``ExplicitRungeKutta(TABLEAU)`` here; any other method
subclasses :class:`AbstractStepper` (see ``stepper.py`` for the rules).
:func:`integrate_fixed` runs a stepper over a grid; :func:`stiffness_hint` says when a step
is outside a method's stability region.

Examples
--------
>>> import numpy as np
>>> rk4 = get_stepper("rk4")
>>> t, X, n_evals = integrate_fixed(rk4, lambda t, x: -x + np.sin(3 * t), 0.0, [1.0], 0.01, 100)
>>> X.shape, n_evals
((101, 1), 400)
"""

from __future__ import annotations

from ...errors import DivergenceError as DivergenceError
from ...errors import MissingJacobianError as MissingJacobianError
from ...errors import NewtonError as NewtonError
from ...errors import TableauError as TableauError
from ...errors import UnknownMethodError
from ...suggest import with_hint
from .explicit import EULER as EULER
from .explicit import HEUN as HEUN
from .explicit import RK4 as RK4
from .explicit import ExplicitRungeKutta as ExplicitRungeKutta
from .implicit import BackwardEuler as BackwardEuler
from .implicit import NewtonStep as NewtonStep
from .integrate import integrate_fixed as integrate_fixed
from .stability import ray_limit as ray_limit
from .stability import stiffness_hint as stiffness_hint
from .stepper import JAC as JAC
from .stepper import RHS as RHS
from .stepper import AbstractStepper as AbstractStepper
from .tableau import ButcherTableau as ButcherTableau
from .tableau import explicit_step as explicit_step

__all__ = [
    "METHODS", "get_stepper", "integrate_fixed", "stiffness_hint", "ray_limit",
    "AbstractStepper", "ExplicitRungeKutta", "BackwardEuler", "NewtonStep", "ButcherTableau",
    "explicit_step",
    "EULER", "HEUN", "RK4", "RHS", "JAC",
    "DivergenceError", "MissingJacobianError", "NewtonError", "TableauError",
]  # fmt: skip

_RK2 = ExplicitRungeKutta(HEUN)

#: Every fixed-step method by name; ``"heun"`` is the same stepper as ``"rk2"``.
METHODS: dict[str, AbstractStepper] = {
    "euler": ExplicitRungeKutta(EULER),
    "rk2": _RK2,
    "heun": _RK2,
    "rk4": ExplicitRungeKutta(RK4),
    "backward-euler": BackwardEuler(),
}


def get_stepper(name: str) -> AbstractStepper:
    """The registered stepper called ``name``.

    Raises
    ------
    UnknownMethodError
        ``name`` is not in :data:`METHODS`; the message lists the valid names.

    Examples
    --------
    >>> get_stepper("rk4").order
    4
    """
    try:
        return METHODS[name]
    except (KeyError, TypeError):  # TypeError: an unhashable name
        message = f"unknown integration method {name!r}; valid methods are: {', '.join(METHODS)}"
        hint = with_hint(message, name, METHODS) if isinstance(name, str) else message
        raise UnknownMethodError(hint) from None
