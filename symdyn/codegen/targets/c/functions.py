"""The CasADi Functions of the ``c`` target, built from one model with ``p`` as an input.

Every function is named ``<model>_<what>`` (the C symbol it becomes) and its inputs keep the
order of ``f(t, x, u, p)``:

- ``<model>_f(t, x, u, p) -> xdot``;
- ``<model>_jac(t, x, u, p) -> (A, B)``, CasADi's Jacobians of the translated ``f``;
- ``<model>_rk4_step(t, x, u, p, dt) -> x_next``: the classical RK4 step, ``u`` held over the
  step, stages at ``t``, ``t + dt/2`` (twice) and ``t + dt``, built from the tableau
  :data:`symdyn.simulation.integrators.RK4` by :func:`symdyn.simulation.integrators.explicit_step`
  (the stage loop
  of the interpreted steppers);
- ``<model>_trajectory(x0, U, p, dt) -> X``: :data:`N_STEPS` RK4 steps from ``t = 0``
  (``mapaccum`` of the step; ``U[:, k]`` held over step ``k``, ``X[:, k]`` the state at
  ``t = (k + 1) dt``);
- ``<model>_zoh(p, dt) -> (Ad, Bd[, offset])`` at the first operating point (:mod:`.zoh`):
  the exact closed form where the structure of the linearisation admits one, a series
  everywhere else.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from symdyn.errors import UntranslatableError
from symdyn.model.model import Model
from symdyn.numeric.casadi import casadi_symbols, to_casadi
from symdyn.simulation.integrators import RK4, explicit_step

from .zoh import SymbolicZoh, symbolic_zoh, zoh_function

__all__ = ["N_STEPS", "CFunctions", "build_functions"]

#: Steps of ``<model>_trajectory``: fixed at generation (the size of ``U`` and ``X``).
N_STEPS = 1000


@dataclass(frozen=True)
class CFunctions:
    """The generated functions of one model, in generation order.

    ``zoh`` is what the ``_zoh`` function was built from; None when it is left out (the model
    declares no operating point, or its ZOH has no CasADi form), and ``zoh_missing`` then says
    why.
    """

    functions: tuple[Any, ...]
    n_steps: int
    zoh: SymbolicZoh | None
    zoh_missing: str


def build_functions(model: Model, *, n_steps: int = N_STEPS) -> CFunctions:
    """The ``c`` target's CasADi Functions of ``model`` (parameters as the input ``p``)."""
    import casadi as ca

    name = model.name
    s = casadi_symbols(model)
    xdot = to_casadi(sp.Matrix(model.f), s.table)
    txup, txup_names = [s.t, s.x, s.u, s.p], ["t", "x", "u", "p"]
    f = ca.Function(f"{name}_f", txup, [xdot], txup_names, ["xdot"])
    # dense, like every output: C callers get plain column-major arrays, not CCS nonzeros
    A, B = ca.densify(ca.jacobian(xdot, s.x)), ca.densify(ca.jacobian(xdot, s.u))
    jac = ca.Function(f"{name}_jac", txup, [A, B], txup_names, ["A", "B"])

    dt = ca.SX.sym("dt")

    def stage(t_i: Any, x_i: Any) -> Any:  # u held over the step
        return f(t_i, x_i, s.u, s.p)

    step = ca.Function(
        f"{name}_rk4_step", [*txup, dt], [explicit_step(RK4, stage, s.t, s.x, dt)],
        [*txup_names, "dt"], ["x_next"],
    )  # fmt: skip

    # mapaccum feeds output 0 back into input 0, so the state comes first; t_k = k dt is
    # computed, not accumulated, as in symdyn.simulation.integrators.integrate_fixed. p and dt are
    # the same in every step (CasADi repeats them); an empty p is left out, because
    # CasADi 3.8.2 writes the repetition of an empty matrix as casadi_copy(0, 0, 0 + i*0),
    # an integer passed as a pointer, which compilers reject.
    x0 = ca.MX.sym("x0", model.n_states)
    U = ca.MX.sym("U", model.n_inputs, n_steps)
    p = ca.MX.sym("p", len(model.params))
    h = ca.MX.sym("dt")
    times = h * ca.DM(np.arange(n_steps, dtype=float)).T
    constant = [s.p, dt] if model.params else [dt]
    accumulated = ca.Function(
        "rk4_accumulated", [s.x, s.t, s.u, *constant], [step(s.t, s.x, s.u, s.p, dt)]
    )
    steps = accumulated.mapaccum("rk4_steps", n_steps)
    X = steps(x0, times, U, *([p, h] if model.params else [h]))
    trajectory = ca.Function(
        f"{name}_trajectory", [x0, U, p, h], [X], ["x0", "U", "p", "dt"], ["X"]
    )

    functions = [f, jac, step, trajectory]
    exact = symbolic_zoh(model)
    if isinstance(exact, str):
        return CFunctions(tuple(functions), n_steps, None, exact)
    try:
        functions.append(zoh_function(f"{name}_zoh", model, exact, s))
    except UntranslatableError as exc:
        reason = f"the exact ZOH has no CasADi form ({exc})"
        return CFunctions(tuple(functions), n_steps, None, reason)
    return CFunctions(tuple(functions), n_steps, exact, "")
