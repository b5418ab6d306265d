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
- :class:`~symdyn.simulation.inputs.LinearFeedback`: evaluated in C on every stage state;
- :class:`~symdyn.simulation.inputs.Expression`: printed into the simulator's source through
  the lowering (:func:`symdyn.codegen.targets.sim_c.blocks.law_code`), evaluated in C at every
  stage time and state (one compiled simulator per (model, law), cached on disk).

Anything else (a Python function of time, a general closed loop) is refused with
:class:`~symdyn.errors.InputSpecError`, as are ``post_step`` and batches. Backward Euler runs
the Newton iteration of :class:`~symdyn.simulation.integrators.implicit.BackwardEuler` in C
(the closed loop's exact Jacobian ``f_x + f_u du/dx``, the same predictor, stopping rule,
tolerance and iteration limit); a failed iteration raises the same
:class:`~symdyn.errors.NewtonError`. A run allowed to be unstable (``allow_unstable``) is
watched in C by the NumPy path's growth guard (:data:`~symdyn.simulation.step_check.
GROWTH_LIMIT` times the initial scale) and stops with the same
:class:`~symdyn.errors.DivergenceError`. :func:`accepts` says whether a request is one this
backend runs (``backend="auto"``).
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

from ..errors import (
    DivergenceError,
    InputSpecError,
    ModelError,
    NewtonError,
    NonFiniteError,
    SingularityError,
    UnknownMethodError,
)
from ..model.lowering import lower
from ..simulation import integrators
from ..simulation.backends import BackendRun, register_backend
from ..simulation.event_location import locate_crossings
from ..simulation.inputs import (
    AbstractInput,
    Expression,
    LinearFeedback,
    OpenLoop,
    Sampled,
    Saturated,
)
from ..simulation.integrators import get_stepper
from ..simulation.integrators.integrate import _divergence
from ..simulation.recording import record_inputs
from ..simulation.simulate import _terminal_event
from ..simulation.step_check import GROWTH_LIMIT, check_step, initial_scale
from ..simulation.trajectory import Trajectory
from .simulator import CSimResult, simulator_for

__all__ = ["SUPPORTED_INPUTS", "accepts", "simulate_c"]

#: What the C backend takes as ``u``, for the messages.
SUPPORTED_INPUTS = (
    "constants (OpenLoop.constant, an array of m values), Sampled (zoh or linear), "
    "LinearFeedback and Expression laws, each with or without saturation"
)


def _method(run: BackendRun) -> str:
    """The method's own name (``"heun"`` is ``"rk2"``; ``"cvodes"`` is not ours)."""
    if isinstance(run.method, str) and run.method in integrators.METHODS:
        return get_stepper(run.method).name
    return str(run.method)


def _unwrapped(law: AbstractInput) -> AbstractInput:
    return law.law if isinstance(law, Saturated) else law


def _refusal(run: BackendRun, method: str) -> Exception | None:
    """Why the C backend does not run ``run``, as the error to raise; None if it does."""
    from ..codegen.targets.sim_c import ALL_METHODS

    if method not in ALL_METHODS:
        return UnknownMethodError(
            f"backend 'c' runs the methods {', '.join(ALL_METHODS)}, not {run.method!r}; use "
            "backend='numpy' for it"
        )
    if run.post_step is not None:
        return ModelError("post_step hooks run on backend='numpy' only")
    if run.x0.ndim != 1:
        return ModelError("backend 'c' runs one trajectory; for batches use BatchKernel or "
                          "backend='numpy'")  # fmt: skip
    law = _unwrapped(run.law)
    if not (
        (isinstance(law, OpenLoop) and law.constant_value is not None)
        or isinstance(law, (Sampled, LinearFeedback, Expression))
    ):
        return InputSpecError(
            f"backend 'c' takes {SUPPORTED_INPUTS}, not {type(law).__name__}; use "
            "backend='numpy' for other input laws"
        )
    return None


def accepts(run: BackendRun) -> str | None:
    """Why the C backend would not run ``run`` (for ``backend="auto"``), or None if it would:
    a C compiler is found, and the method, the input law, one trajectory and no ``post_step``
    are what :func:`simulate_c` runs."""
    from .compile import has_compiler

    refusal = _refusal(run, _method(run))
    if refusal is not None:
        return str(refusal)
    if not has_compiler():
        return "no C compiler was found"
    return None


def _sampled(law: Sampled, times: np.ndarray) -> np.ndarray:
    """``law`` at each of ``times`` (any shape), as its ``__call__`` computes it: (..., m)."""
    if law.hold == "zoh":
        k = np.searchsorted(law.times, times, side="right") - 1
        return law.values[np.clip(k, 0, law.times.size - 1)]
    return np.stack([np.interp(times, law.times, col) for col in law.values.T], axis=-1)


def _stage_times(run: BackendRun, method: str) -> np.ndarray:
    """``t_k + c_i dt`` (n_steps, s) as the NumPy stepper computes them."""
    from ..codegen.targets.sim_c import STAGE_TIMES

    t = np.arange(run.n_steps) * run.dt
    columns = []
    for c_i in STAGE_TIMES[method]:
        columns.append(t if c_i == 0.0 else t + (run.dt if c_i is None else c_i * run.dt))
    return np.stack(columns, axis=1)


def _inputs(run: BackendRun, method: str, law: AbstractInput) -> dict:
    """The simulator's table (and its strides), feedback, or expression law for ``law``."""
    m = run.model.n_inputs
    if isinstance(law, OpenLoop):  # a constant: _refusal took no other OpenLoop
        return {"table": np.ascontiguousarray(law.constant_value, dtype=float).reshape(-1)
                if m else np.zeros(1), "strides": (0, 0), "feedback": None}  # fmt: skip
    if isinstance(law, Sampled):
        table = np.ascontiguousarray(_sampled(law, _stage_times(run, method)), dtype=float)
        return {"table": table, "strides": (table.shape[1] * m, m), "feedback": None}
    if isinstance(law, LinearFeedback):
        feedback = tuple(np.ascontiguousarray(a, dtype=float) for a in (law.u0, law.K, law.x0))
        return {"table": None, "strides": (0, 0), "feedback": feedback}
    assert isinstance(law, Expression)
    return {"table": None, "strides": (0, 0), "feedback": None, "law": True}


def _recorded(law: AbstractInput, grid: np.ndarray, X: np.ndarray | None) -> np.ndarray:
    """``law`` (not saturated) at the grid points, vectorised: (K, m)."""
    if isinstance(law, OpenLoop):
        assert law.constant_value is not None  # the only OpenLoop _inputs takes
        return np.tile(law.constant_value, (grid.size, 1))
    if isinstance(law, Sampled):
        return _sampled(law, grid)
    assert isinstance(law, LinearFeedback) and X is not None
    return law.u0 - (X - law.x0) @ law.K.T


#: The start checks passed, (id of the model, what they depend on) -> (model, their result):
#: a planner or a gain sweep that repeats a request pays the Jacobian's eigenvalues once.
_STARTS: dict[tuple[Any, ...], tuple[Any, str | None]] = {}
#: The most start checks kept (the oldest dropped first).
_MAX_STARTS = 256


def _law_key(law: AbstractInput) -> tuple[Any, ...] | None:
    """What ``law`` (not saturated) is, as bytes and text, for :data:`_STARTS`; None if it
    cannot be told cheaply (then the checks run every time)."""
    if isinstance(law, OpenLoop) and law.constant_value is not None:
        return ("constant", np.asarray(law.constant_value, dtype=float).tobytes())
    if isinstance(law, LinearFeedback):
        return (
            "feedback",
            *(np.asarray(a, dtype=float).tobytes() for a in (law.u0, law.K, law.x0)),
        )
    if isinstance(law, Sampled):
        return ("sampled", law.hold, law.times.tobytes(), law.values.tobytes())
    if isinstance(law, Expression):
        return ("expression", *(str(e) for e in law.expressions.values()))
    return None


def _check_start(run: BackendRun, stepper: Any, law: AbstractInput) -> str | None:
    """:func:`_start_checks`, remembered for the request's model, start point, parameters,
    law, bounds, step, method and ``allow_unstable`` (what the checks depend on: a check that
    raised is not remembered, so it raises again)."""
    inner = law.law if isinstance(law, Saturated) else law
    what = _law_key(inner)
    if what is None:
        return _start_checks(run, stepper, law)
    bounds = (law.lower.tobytes(), law.upper.tobytes()) if isinstance(law, Saturated) else ()
    key = (id(run.model), run.method, run.dt, run.allow_unstable, run.x0.tobytes(),
           run.params.array.tobytes(), bounds, what)  # fmt: skip
    found = _STARTS.get(key)
    if found is not None and found[0] is run.model:
        return found[1]
    hint = _start_checks(run, stepper, law)
    for old in list(_STARTS)[: max(0, len(_STARTS) - _MAX_STARTS + 1)]:
        del _STARTS[old]
    _STARTS[key] = (run.model, hint)
    return hint


def _start_checks(run: BackendRun, stepper: Any, law: AbstractInput) -> str | None:
    """The NumPy path's checks at the start point, on the lowering's cached code: a declared
    singularity, then the stability of ``dt`` for the closed loop's Jacobian ``f_x + f_u du/dx``
    (:func:`~symdyn.simulation.step_check.check_step`); its reason when ``allow_unstable``."""
    model, x = run.model, run.x0
    n, m = model.n_states, model.n_inputs
    u = np.asarray(law(0.0, x), dtype=float).reshape(m)
    p = run.params.array
    model.check_singularities(x, u, p)
    if stepper.implicit:  # check_step judges explicit methods only
        return None
    lowered = lower(model)
    values = [0.0, *x.tolist(), *u.tolist(), *p.tolist()]
    J = np.array(lowered.point(lowered.jacobian_x, "txup", values)).reshape(n, n)
    du = law.jacobian(0.0, x) if law.closed_loop else None
    if du is not None and m:
        J = J + np.array(lowered.point(lowered.jacobian_u, "txup", values)).reshape(n, m) @ du
    return check_step(stepper, J, run.dt, method=run.method, allow_unstable=run.allow_unstable,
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
    if inputs["feedback"] is not None or inputs.get("law"):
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


def _law_error(run: BackendRun, t: float, x: np.ndarray) -> Exception:
    """The expression law's own error at the stage point (t, x) where C found it not finite."""
    law = _unwrapped(run.law)
    try:
        law(t, x)
        law.jacobian(t, x)
    except NonFiniteError as exc:
        return exc
    return NonFiniteError(f"the input law is not finite at t = {t!r}, x = {x.tolist()}")


#: A failed Newton iteration's status -> what BackwardEuler's message says.
_NEWTON = {
    "newton-singular": "the Newton matrix I - dt J is singular",
    "newton-nonfinite": "the Newton iterate became non-finite",
}


def _stop_error(run: BackendRun, stepper: Any, result: CSimResult, hint: str | None) -> Exception:
    """The error the NumPy path raises where the C loop stopped (not at the end or an event)."""
    step, dt = result.steps_done, run.dt
    if result.status == "diverged":
        exc = _divergence(stepper, step + 1, (step + 1) * dt, dt, np.isfinite(result.x_bad))
        if hint is None:
            return exc
        return DivergenceError(f"{exc} {hint}", stability_limit=exc.stability_limit)
    if result.status == "grown":  # growth_guard's error, at the step's end
        t = step * dt
        return DivergenceError(
            f"{stepper.name} diverged by t = {t:.6g} s (the states grew past "
            f"{GROWTH_LIMIT:.0e} times their initial scale): {hint}",
            stability_limit=stepper.stability_limit, t=t,
        )  # fmt: skip
    if result.status == "singular":
        return _singular(run, step, result.x_bad, result.u_bad)
    if result.status == "law-nonfinite":
        return _law_error(run, result.residual, result.x_bad)
    what = _NEWTON.get(
        result.status, f"Newton's method did not converge in {stepper.max_iter} iterations"
    )
    # BackwardEuler's own wording (one row: the trajectory's)
    error = stepper._error(what, step * dt, dt, [0], np.array([result.residual]), True)
    assert isinstance(error, NewtonError)
    return error


def simulate_c(run: BackendRun) -> Trajectory:
    """Run a request of :func:`symdyn.simulate` on the C simulator (see the module docstring).

    Raises
    ------
    UnknownMethodError, EventError, ModelError, InputSpecError
        What the C backend does not run.
    DivergenceError, SingularityError, NewtonError
        As the NumPy path raises them.
    """
    method = _method(run)
    refusal = _refusal(run, method)
    if refusal is not None:
        raise refusal
    stepper = get_stepper(method)
    law, lower, upper = run.law, None, None
    if isinstance(law, Saturated):
        lower, upper = law.lower, law.upper
        law = law.law
    inputs = _inputs(run, method, law)
    hint = _check_start(run, stepper, run.law)
    event = _event(run, law, inputs)
    growth = float(GROWTH_LIMIT * initial_scale(run.x0)) if hint is not None else np.inf
    expressions = law.expressions if isinstance(law, Expression) else None
    simulator = simulator_for(run.model, law=expressions)
    result = simulator.call(method, np.ascontiguousarray(run.x0, dtype=float), run.dt,
                            run.n_steps, np.ascontiguousarray(run.params.array, dtype=float),
                            bounds=(lower, upper), every=1, event=event and event[1],
                            growth=growth, **inputs)  # fmt: skip
    if result.status not in ("ok", "event"):
        raise _stop_error(run, stepper, result, hint)
    grid, X = np.arange(result.steps_done + 1) * run.dt, result.x
    notes: tuple[str, ...] = ()
    if event is not None and result.status == "event":
        grid[-1], X[-1] = _located(run, event[0], X, result.steps_done)
        notes = (f"event {run.event!r} at t = {grid[-1]:.9g} (terminal; the last point)",)
    elif event is not None:
        notes = (f"event {run.event!r} did not happen before t_final",)
    model = run.model
    if isinstance(law, Expression):  # the NumPy path's recording
        U, mask = record_inputs(run.law, grid, X)
    elif isinstance(law, OpenLoop) and lower is not None and upper is not None:
        # a constant: one row clipped, as Saturated clips it, for every grid point
        row = np.asarray(law.constant_value, dtype=float).reshape(1, -1)
        U = np.repeat(np.minimum(np.maximum(row, lower), upper), grid.size, axis=0)
        mask = np.repeat((row < lower) | (row > upper), grid.size, axis=0)
    else:
        U, mask = _saturated(_recorded(law, grid, X).reshape(grid.size, model.n_inputs),
                             lower, upper)  # fmt: skip
    return Trajectory(
        t=grid, x=X, u=U,
        state_names=model.state_names, input_names=model.input_names,
        state_units=tuple(s.unit for s in model.states),
        input_units=tuple(i.unit for i in model.inputs),
        model=model.name, method=method, dt=run.dt, saturated=mask,
        n_evals=result.evals, wall_time=result.wall_time, notes=notes,
    )  # fmt: skip


register_backend("c", simulate_c, accepts=accepts)
