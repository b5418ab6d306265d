"""``simulate(..., backend="c")``: a checked simulation request run by the C simulator.

:func:`simulate_c` is registered as the ``"c"`` backend of :mod:`symdyn.simulation.backends`
when this module is imported. It takes what :func:`symdyn.simulate` checked (the initial state,
the bound parameters, the input law wrapped in its saturation, the stability of ``dt`` at the
start) and turns the law into the simulator's inputs, once, before the loop:

- a constant (:meth:`~symdyn.simulation.inputs.OpenLoop.constant`): one row for every stage;
- :class:`~symdyn.simulation.inputs.Sampled` (``zoh`` or ``linear``): the law's value at every
  stage time ``t_k + c_i dt``, computed as the NumPy path computes those times, so the C run
  sees exactly the inputs the NumPy run sees (a grid-sampled ZOH gives the last stage the next
  sample, as there);
- :class:`~symdyn.simulation.inputs.LinearFeedback`: evaluated in C on every stage state.

Anything else (a Python function of time, an expression law, a general closed loop) is refused
with :class:`~symdyn.errors.InputSpecError`, as are ``post_step``, batches and backward Euler.
A terminal event is checked as the NumPy path checks it (terminal, not already past), detected
in C at every grid state (the loop stops after the crossing step) and located inside that one
step by the NumPy driver's method (:func:`~symdyn.simulation.event_location.locate_crossings`
on the step's Hermite cubic). The result is the NumPy path's
:class:`~symdyn.simulation.trajectory.Trajectory`, the inputs and their saturation recorded at
the grid times.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputSpecError, ModelError, SingularityError, UnknownMethodError
from ..model.lowering import lower
from ..simulation import integrators
from ..simulation.backends import BackendRun, register_backend
from ..simulation.event_location import locate_crossings
from ..simulation.inputs import AbstractInput, LinearFeedback, OpenLoop, Sampled, Saturated
from ..simulation.integrators import get_stepper
from ..simulation.integrators.integrate import _divergence
from ..simulation.simulate import _terminal_event
from ..simulation.step_check import check_step
from ..simulation.trajectory import Trajectory
from .simulator import simulator_for

__all__ = ["SUPPORTED_INPUTS", "simulate_c"]

#: What the C backend takes as ``u``, for the messages.
SUPPORTED_INPUTS = (
    "constants (OpenLoop.constant, an array of m values), Sampled (zoh or linear) and "
    "LinearFeedback, each with or without saturation"
)


def _refuse(run: BackendRun, method: str) -> None:
    from ..codegen.targets.sim_c import METHODS

    if method not in METHODS:
        raise UnknownMethodError(
            f"backend 'c' runs the methods {', '.join(METHODS)}, not {run.method!r}; use "
            "backend='numpy' for it"
        )
    if run.post_step is not None:
        raise ModelError("post_step hooks run on backend='numpy' only")
    if run.x0.ndim != 1:
        raise ModelError("backend 'c' runs one trajectory; for batches use BatchKernel or "
                         "backend='numpy'")  # fmt: skip


def _sampled(law: Sampled, times: np.ndarray) -> np.ndarray:
    """``law`` at each of ``times`` (any shape), as its ``__call__`` computes it: (..., m)."""
    if law.hold == "zoh":
        k = np.searchsorted(law.times, times, side="right") - 1
        return law.values[np.clip(k, 0, law.times.size - 1)]
    return np.stack([np.interp(times, law.times, col) for col in law.values.T], axis=-1)


def _stage_times(run: BackendRun, method: str) -> np.ndarray:
    """``t_k + c_i dt`` (n_steps, s) as the NumPy stepper computes them."""
    from ..codegen.targets.sim_c import METHODS

    t = np.arange(run.n_steps) * run.dt
    columns = []
    for c_i, _ in METHODS[method].step_plan:
        columns.append(t if c_i == 0.0 else t + (run.dt if c_i is None else c_i * run.dt))
    return np.stack(columns, axis=1)


def _inputs(run: BackendRun, method: str, law: AbstractInput) -> dict:
    """The simulator's table (and its strides) or feedback for ``law``."""
    m = run.model.n_inputs
    if isinstance(law, OpenLoop) and law.constant_value is not None:
        return {"table": np.ascontiguousarray(law.constant_value, dtype=float).reshape(-1)
                if m else np.zeros(1), "strides": (0, 0), "feedback": None}  # fmt: skip
    if isinstance(law, Sampled):
        table = np.ascontiguousarray(_sampled(law, _stage_times(run, method)), dtype=float)
        return {"table": table, "strides": (table.shape[1] * m, m), "feedback": None}
    if isinstance(law, LinearFeedback):
        feedback = tuple(np.ascontiguousarray(a, dtype=float) for a in (law.u0, law.K, law.x0))
        return {"table": None, "strides": (0, 0), "feedback": feedback}
    raise InputSpecError(
        f"backend 'c' takes {SUPPORTED_INPUTS}, not {type(law).__name__}; use backend='numpy' "
        "for other input laws"
    )


def _recorded(law: AbstractInput, grid: np.ndarray, X: np.ndarray | None) -> np.ndarray:
    """``law`` (not saturated) at the grid points, vectorised: (K, m)."""
    if isinstance(law, OpenLoop):
        assert law.constant_value is not None  # the only OpenLoop _inputs takes
        return np.tile(law.constant_value, (grid.size, 1))
    if isinstance(law, Sampled):
        return _sampled(law, grid)
    assert isinstance(law, LinearFeedback) and X is not None
    return law.u0 - (X - law.x0) @ law.K.T


def _check_start(run: BackendRun, stepper: Any, law: AbstractInput) -> None:
    """The NumPy path's checks at the start point, on the lowering's cached code: a declared
    singularity, then the stability of ``dt`` for the closed loop's Jacobian ``f_x + f_u du/dx``
    (:func:`~symdyn.simulation.step_check.check_step`)."""
    model, x = run.model, run.x0
    n, m = model.n_states, model.n_inputs
    u = np.asarray(law(0.0, x), dtype=float).reshape(m)
    p = run.params.array
    model.check_singularities(x, u, p)
    lowered = lower(model)
    values = [0.0, *x.tolist(), *u.tolist(), *p.tolist()]
    J = np.array(lowered.point(lowered.jacobian_x, "txup", values)).reshape(n, n)
    du = law.jacobian(0.0, x) if law.closed_loop else None
    if du is not None and m:
        J = J + np.array(lowered.point(lowered.jacobian_u, "txup", values)).reshape(n, m) @ du
    check_step(stepper, J, run.dt, method=run.method, allow_unstable=run.allow_unstable,
               where=lambda row: "at the start point")  # fmt: skip


def _saturated(
    U: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """``U`` clipped to the bounds and where it was (as ``Saturated`` and ``saturate`` do);
    rows all equal (a constant law) are clipped once."""
    if lower is None or upper is None:
        return U, np.zeros(U.shape, dtype=bool)
    rows = U[:1] if U.shape[0] and (U == U[0]).all() else U
    mask = (rows < lower) | (rows > upper)
    clipped = np.minimum(np.maximum(rows, lower), upper)  # NaN-free here: U is finite
    if rows is U:
        return clipped, mask
    return np.repeat(clipped, U.shape[0], axis=0), np.repeat(mask, U.shape[0], axis=0)


def _event(run: BackendRun, law: AbstractInput, inputs: dict) -> tuple[Any, tuple] | None:
    """The terminal event as the NumPy driver takes it (its checks: terminal, not already
    past) and the C loop's event arguments; None without an event."""
    if run.event is None:
        return None
    model, p = run.model, run.params.array
    lowered = lower(model)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        u = np.asarray(run.law(t, x), dtype=float).reshape(-1)
        return np.array(lowered.point(lowered.f, "txup", [t, *x.tolist(), *u.tolist(), *p]))

    terminal = _terminal_event(model, run.event, run.law, run.params, run.x0, rhs)
    index = [ev.name for ev in model.events].index(run.event)
    grid = np.arange(run.n_steps + 1) * run.dt
    if inputs["feedback"] is not None:
        u_grid, stride = None, 0
    elif inputs["strides"] == (0, 0):
        u_grid, stride = inputs["table"], 0
    else:
        u_grid = np.ascontiguousarray(_recorded(law, grid, None), dtype=float)
        stride = run.model.n_inputs
    return terminal, (index, terminal.direction, u_grid, stride)


def _located(run: BackendRun, terminal: Any, X: np.ndarray, k: int) -> tuple[float, np.ndarray]:
    """The crossing inside step ``k - 1 -> k``, located as the NumPy driver locates it."""
    rows, dt = np.zeros(1, dtype=np.int64), run.dt
    ta = np.array([(k - 1) * dt])
    xa, xb = X[k - 1][None], X[k][None]
    fa, fb = terminal.rhs(rows, ta, xa), terminal.rhs(rows, ta + dt, xb)
    ts, xs = locate_crossings(lambda Y: terminal.g(rows, ta, Y), ta, dt, xa, fa, xb, fb,
                              terminal.direction)  # fmt: skip
    return float(ts[0]), xs[0]


def _singular(run: BackendRun, step: int, x: np.ndarray, u: np.ndarray) -> SingularityError:
    """The model's own error for the stage point of ``step`` at a singularity."""
    where = f"backend 'c', in step {step + 1} (from t = {step * run.dt:.9g} s)"
    try:
        run.model.check_singularities(x, u, run.params.array)
    except SingularityError as exc:
        return type(exc)(f"{where}: {exc}")
    return SingularityError(f"{where}: the state {x.tolist()} is at a declared singularity")


def simulate_c(run: BackendRun) -> Trajectory:
    """Run a request of :func:`symdyn.simulate` on the C simulator (see the module docstring).

    Raises
    ------
    UnknownMethodError, EventError, ModelError, InputSpecError
        What the C backend does not run.
    DivergenceError, SingularityError
        As the NumPy path raises them.
    """
    hand_written = run.method in integrators.METHODS  # "heun" is "rk2"; "cvodes" is not ours
    method = get_stepper(run.method).name if hand_written else str(run.method)
    _refuse(run, method)
    stepper = get_stepper(method)
    law, lower, upper = run.law, None, None
    if isinstance(law, Saturated):
        law, lower, upper = law.law, law.lower, law.upper
    inputs = _inputs(run, method, law)  # refuses a law the C loop cannot take, first
    _check_start(run, stepper, run.law)
    event = _event(run, law, inputs)
    simulator = simulator_for(run.model)
    result = simulator.call(method, np.ascontiguousarray(run.x0, dtype=float), run.dt,
                            run.n_steps, np.ascontiguousarray(run.params.array, dtype=float),
                            bounds=(lower, upper), every=1, event=event and event[1],
                            **inputs)  # fmt: skip
    if result.status == "diverged":
        k = result.steps_done + 1
        raise _divergence(stepper, k, k * run.dt, run.dt, np.isfinite(result.x_bad))
    if result.status == "singular":
        raise _singular(run, result.steps_done, result.x_bad, result.u_bad)
    grid, X, notes = np.arange(result.steps_done + 1) * run.dt, result.x, ()
    if event is not None and result.status == "event":
        grid[-1], X[-1] = _located(run, event[0], X, result.steps_done)
        notes = (f"event {run.event!r} at t = {grid[-1]:.9g} (terminal; the last point)",)
    elif event is not None:
        notes = (f"event {run.event!r} did not happen before t_final",)
    model = run.model
    U, mask = _saturated(_recorded(law, grid, X).reshape(grid.size, model.n_inputs), lower, upper)
    return Trajectory(
        t=grid, x=X, u=U,
        state_names=model.state_names, input_names=model.input_names,
        state_units=tuple(s.unit for s in model.states),
        input_units=tuple(i.unit for i in model.inputs),
        model=model.name, method=method, dt=run.dt, saturated=mask,
        n_evals=result.steps_done * stepper.tableau.stages, wall_time=result.wall_time,
        notes=notes,
    )  # fmt: skip


register_backend("c", simulate_c)
