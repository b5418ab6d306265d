"""Simulation: a model, an initial state and an input law, stepped on a fixed time grid.

:func:`simulate` runs the project's own fixed-step methods (``euler``, ``rk2``, ``rk4``,
``backward-euler``, see :mod:`symdyn.simulation.integrators`) on the NumPy backend, or CasADi's
integrators (``casadi-rk``, ``cvodes``, ``idas``, ``collocation``, see
:mod:`symdyn.simulation.casadi_integrators`), on the same grid and returning the same
:class:`~symdyn.simulation.trajectory.Trajectory`. ``backend="c"`` hands the checked run to a
backend of :mod:`symdyn.simulation.backends` (the whole loop in generated C).

Conventions:

- the grid is ``t_k = k dt``, ``k = 0..K`` with ``K = t_final / dt``; a ``t_final`` that is
  not a whole number of steps is an error (no silent partial step);
- the input law is evaluated wherever the method evaluates ``f`` (RK4: at ``t_k``,
  ``t_k + dt/2`` and ``t_k + dt``), on the stage state for closed-loop laws: the simulated
  system is the continuous-time closed loop ``x' = f(t, x, sat(u(t, x)))``;
- saturation to the model's input bounds is applied to every evaluation (one-sided thrusters
  never push back); the result records, per grid time, which inputs were saturated, and a run
  that was clipped warns once with :class:`SaturationWarning`;
- a state that becomes non-finite stops the run with
  :class:`~symdyn.errors.DivergenceError`, which for an explicit method names the stability
  limit and the fastest mode of the model's Jacobian at the start.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import sympy as sp

from ..checks import positive_real, time_step
from ..errors import (
    DivergenceError,
    EventError,
    ModelError,
    ShapeError,
    TimeStepError,
    UnknownMethodError,
)
from ..model.events import event_function
from ..model.model import Model
from ..model.operating_point import resolve_point
from ..model.params import BoundParams
from ..numeric.numpy import numpy_rhs
from ..suggest import with_hint
from .backends import BackendRun, choose_backend, run_backend, with_notes
from .driver import EVENT, GridRun, StepperAdvance, TerminalEvent, run_fixed_grid
from .event_location import past_event
from .inputs import AbstractInput, Saturated, as_input
from .integrators import METHODS, get_stepper
from .quaternion_norm import quaternion_projection
from .recording import record_inputs
from .step_check import GROWTH_LIMIT, check_step, first_growth, growth_guard, method_stepper
from .trajectory import Trajectory

__all__ = [
    "CASADI_METHODS",
    "HAND_WRITTEN_METHODS",
    "SaturationWarning",
    "check_method",
    "simulate",
    "time_grid",
    "initial_state",
]

#: The project's own fixed-step methods.
HAND_WRITTEN_METHODS: tuple[str, ...] = ("euler", "rk2", "rk4", "backward-euler")
#: CasADi's integrators, on the same grid.
CASADI_METHODS: tuple[str, ...] = ("casadi-rk", "cvodes", "idas", "collocation")


def check_method(method: str) -> None:
    """Refuse an integration ``method`` :func:`simulate` does not know, suggesting a close one.

    Raises
    ------
    UnknownMethodError
        Naming the valid methods (:data:`HAND_WRITTEN_METHODS`, their aliases, and
        :data:`CASADI_METHODS`) and the close matches of ``method``.
    """
    valid = (*METHODS, *CASADI_METHODS)
    if not isinstance(method, str) or method not in valid:
        message = f"unknown integration method {method!r}; valid methods are: {', '.join(valid)}"
        raise UnknownMethodError(with_hint(message, str(method), valid))


class SaturationWarning(UserWarning):
    """A simulation clipped its inputs to the model's bounds: the run is of the saturated system.

    Emitted once per :func:`simulate` call; ``Trajectory.saturated`` says which input was
    clipped at which grid time, ``Trajectory.u_saturated`` at how many.
    """


def _warn_saturation(traj: Trajectory) -> None:
    """Warn, from simulate's caller, if any input of ``traj`` was clipped."""
    counts = np.atleast_1d(traj.u_saturated)
    if not counts.any():
        return
    hit = np.asarray(traj.saturated.reshape(-1, len(traj.input_names)).any(axis=0))
    inputs = ", ".join(n for n, h in zip(traj.input_names, hit) if h)
    if traj.is_batch:
        runs = int(np.count_nonzero(counts))
        where = (
            f"in {runs} of {counts.size} runs, at up to {int(counts.max())} of {traj.t.size} "
            "grid times"
        )
        see = "traj.u_saturated (per run) and traj.saturated (per grid time, run and input)"
    else:
        where = f"at {int(counts[0])} of {traj.t.size} grid times"
        see = "traj.u_saturated and traj.saturated (per grid time and input)"
    warnings.warn(
        f"model {traj.model!r}: inputs clipped to their bounds {where} ({inputs}); the run is "
        f"of the saturated system, not of the commanded law. Details: {see}",
        SaturationWarning,
        stacklevel=3,
    )


#: The most steps ``K`` of a time grid (:func:`time_grid`): 10^9, whose grid alone takes 8 GB.
MAX_GRID_STEPS = 10**9


def time_grid(t_final: float, dt: float) -> tuple[np.ndarray, int]:
    """The grid ``k dt``, ``k = 0..K``, and ``K``; ``t_final`` must be a whole number of steps.

    ``K`` is at most :data:`MAX_GRID_STEPS` (10^9). The cap is a fixed number, not the memory
    of the machine, so that the same arguments are refused (or not) everywhere; it is checked
    before anything is allocated. At 10^9 steps the grid alone takes 8 GB and each state as
    much again, more than a single run sensibly holds; a run within the cap that still does
    not fit fails with ``MemoryError``.

    Raises
    ------
    TimeStepError
        ``dt <= 0``, ``t_final <= 0``, either non-finite, ``t_final / dt`` not an integer
        (to 1e-9 relative): choose ``dt = t_final / K``; or ``t_final / dt`` above
        :data:`MAX_GRID_STEPS` (the message says how many steps and bytes were asked).
    """
    dt = time_step(dt)
    t_final = positive_real(t_final, "t_final", error=TimeStepError)
    ratio = t_final / dt  # inf for t_final = 1e300, dt = 1e-300: refused here, not in round()
    if not ratio <= MAX_GRID_STEPS + 0.5:
        raise TimeStepError(
            f"t_final / dt = {t_final!r} / {dt!r} = {ratio:.3g} steps is more than symdyn's "
            f"limit of {MAX_GRID_STEPS:.0e} steps: the time grid alone would take "
            f"{8 * (ratio + 1) / 2**30:.3g} GiB, and each state as much again; raise dt or lower "
            f"t_final (dt >= {t_final / MAX_GRID_STEPS:.3g} for this t_final)"
        )
    steps = round(ratio)
    if steps < 1 or abs(steps * dt - t_final) > 1e-9 * t_final:
        raise TimeStepError(
            f"t_final = {t_final!r} is not a whole number of steps of dt = {dt!r} "
            f"({t_final / dt:.6g} steps); symdyn takes no partial last step: use "
            f"dt = {t_final / max(math.ceil(t_final / dt), 1):.6g} or t_final = {steps * dt:.6g}"
        )
    return np.arange(steps + 1) * dt, steps


def initial_state(
    model: Model,
    x0: Mapping[str, float] | np.ndarray | list[float] | None,
    at: str | None = None,
    params: Mapping[str, Any] | BoundParams | None = None,
) -> np.ndarray:
    """The initial state as an array (n,) or (N, n): by name (others 0 or from ``at``) or full.

    Raises
    ------
    ModelError
        An unknown state name.
    ShapeError, NonFiniteError
        A wrong shape, or NaN or infinity.
    """
    if isinstance(x0, Mapping) or x0 is None:
        xs, _ = resolve_point(model, at, dict(x0 or {}), None, default=0)
        subs = {sp.Symbol(k): v for k, v in model.bind(params).values.items()}
        return model.vector([float(xs[n].xreplace(subs)) for n in model.state_names], "x")
    arr = np.asarray(x0, dtype=float)
    if arr.ndim == 2:
        if arr.shape[1] != model.n_states:
            raise ShapeError(
                f"a batch of initial states must have shape (N, {model.n_states}), got {arr.shape}"
            )
        for row in arr:
            model.vector(row, "x")  # finiteness, per row
        return arr
    return model.vector(arr, "x")


def _default_input(model: Model, u: Any, at: str | None, params: BoundParams) -> Any:
    if u is not None or at is None:
        return u
    _, u0 = model.operating_point_values(at, params)
    return u0


def simulate(
    model: Model,
    x0: Mapping[str, float] | np.ndarray | list[float] | None = None,
    u: Any = None,
    *,
    t_final: float,
    dt: float,
    method: str = "rk4",
    params: Mapping[str, Any] | BoundParams | None = None,
    at: str | None = None,
    saturate: bool = True,
    post_step: Callable[[float, np.ndarray], np.ndarray] | None = None,
    tolerance: float = 1e-10,
    event: str | None = None,
    allow_unstable: bool = False,
    backend: str = "numpy",
) -> Trajectory:
    """Simulate ``x' = f(t, x, u)`` on the grid ``0, dt, ..., t_final``, or to a terminal event.

    Parameters
    ----------
    model : Model
    x0 : mapping of state name to value, array (n,), or batch (N, n)
        Initial state; named states not given start at 0, or at operating point ``at``.
    u : input specification, optional
        Anything :func:`symdyn.simulation.inputs.as_input` accepts: an input law (open loop,
        sampled,
        an expression of t and the states, linear feedback, a callable ``fn(t)``), a mapping
        ``{name: expression}``, or constants. Default: the operating point's ``u0`` when
        ``at`` is given, else zeros.
    t_final, dt : float
        Horizon and step (s); ``t_final`` must be a whole number of steps.
    method : str
        ``"euler"``, ``"rk2"``, ``"rk4"``, ``"backward-euler"``, or CasADi's ``"casadi-rk"``,
        ``"cvodes"``, ``"idas"``, ``"collocation"``.
    params : mapping of str to float, or BoundParams, optional
        Parameter overrides, checked once (:meth:`symdyn.Model.bind`).
    at : str, optional
        Operating point supplying unnamed initial states and the default input.
    saturate : bool
        Clip inputs to the model's bounds (recorded in the result, and a
        :class:`SaturationWarning` when it happens).
    post_step : callable, optional
        ``x = post_step(t, x)`` after each step (e.g. angle wrapping); hand-written methods only
        (which first normalise quaternions: :mod:`symdyn.simulation.quaternion_norm`).
    tolerance : float
        Relative and absolute tolerance of the adaptive CasADi methods (cvodes, idas).
    event : str, optional
        A terminal event of the model (e.g. ``"deploy"`` of ``mars_entry``): the run stops
        at the first step across which the event function crosses zero in the event's
        direction; the last point of the trajectory is the crossing, located on the step's
        cubic Hermite interpolant (:func:`symdyn.simulation.event_location.locate_crossings`, by
        the fixed-grid driver :func:`symdyn.simulation.driver.run_fixed_grid`), and a note
        says so. Without a crossing the run goes to ``t_final`` (and a note says that too).
        Hand-written methods and single trajectories only.
    allow_unstable : bool
        Run an explicit method (``euler``, ``rk2``, ``rk4``, ``casadi-rk``) even where ``dt``
        is outside its stability region at the start point. By default such a run is refused
        before the first step (:func:`symdyn.simulation.step_check.check_step`: the closed
        loop's Jacobian at the start, every row of a batch); allowed, it is stopped with
        :class:`~symdyn.errors.DivergenceError` once the states grow past
        :data:`~symdyn.simulation.step_check.GROWTH_LIMIT` times their initial scale.
    backend : str
        ``"numpy"``, ``"c"``: the whole loop in generated C (:mod:`symdyn.compiled.simulator`;
        euler, rk2, rk4, backward-euler; constant, sampled, feedback and expression inputs;
        events; no post_step), or ``"auto"``: ``"c"`` where it runs the request, else numpy.

    Returns
    -------
    Trajectory

    Warns
    -----
    SaturationWarning
        Once, if the inputs were clipped to the model's bounds at any grid time: on how many,
        which inputs, and where to look (``Trajectory.saturated``, ``Trajectory.u_saturated``).

    Raises
    ------
    TimeStepError
        Bad ``dt`` or ``t_final``.
    UnstableStepError
        An explicit method whose ``dt`` is unstable at the start point (a ``TimeStepError``):
        the message names the fastest offending mode and the largest stable ``dt``.
    UnknownMethodError
        An unknown method.
    DivergenceError
        The states became non-finite (with the stability limit for explicit methods), or,
        with ``allow_unstable``, grew past the growth limit.
    SingularityError
        The trajectory reached a declared singularity (gimbal lock).
    EventError
        An unknown or non-terminal event, an event with a CasADi method or a batch, or an
        initial state already past the event.

    Examples
    --------
    >>> from symdyn import load_model
    >>> traj = simulate(load_model("double_integrator"), {"v": 1.0}, [0.0], t_final=1.0, dt=0.1)
    >>> round(float(traj.x_final[0]), 12)  # x = v t
    1.0
    """
    check_method(method)
    grid, steps = time_grid(t_final, dt)
    params = model.bind(params)  # checked once: every stage below takes the bound values
    x_start = initial_state(model, x0, at, params)
    law = as_input(model, _default_input(model, u, at, params), params=params)
    if saturate:
        lower, upper = model.input_bounds(params)
        law = Saturated(law, lower, upper)
    request = BackendRun(model, x_start, law, float(dt), steps, method, params, event,
                         post_step, allow_unstable)  # fmt: skip
    backend, picked = choose_backend(backend, request)  # "auto": "c" where it runs, else numpy
    if backend != "numpy":  # symdyn.simulation.backends (which checks dt's stability too)
        traj = run_backend(backend, request, notes=picked)
        _warn_saturation(traj)
        return traj
    if method in CASADI_METHODS:
        if post_step is not None:
            raise ModelError("post_step hooks run only with the hand-written methods")
        if event is not None:
            raise EventError("events stop the hand-written methods only, not CasADi's")
        traj = with_notes(_simulate_casadi(model, x_start, law, grid, method, params,
                                           tolerance, allow_unstable), picked)  # fmt: skip
        _warn_saturation(traj)
        return traj
    stepper = get_stepper(method)
    f = numpy_rhs(model, params)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return f(t, x, law(t, x))

    terminal = None
    if event is not None:
        terminal = _terminal_event(model, event, law, params, x_start, rhs)

    jac = None
    if stepper.implicit:
        jac = _closed_loop_jacobian(f, law)

    # numpy_rhs checks the declared singularities (gimbal lock) on every evaluation
    hint = _unstable_start(method, f, law, x_start, dt, allow_unstable)
    hook = quaternion_projection(model, post_step)  # |q| = 1 after each step
    if hint is not None:  # allowed to run: stop it once it has visibly diverged
        hook = growth_guard(hint, stepper.name, x_start, post_step, stepper.stability_limit)
    single = x_start.ndim == 1
    advance = StepperAdvance(stepper, rhs, float(dt), jac=jac, post_step=hook, single=single)
    start = time.perf_counter()
    try:
        # one step per segment with an event: no step is taken past the crossing's step
        run = run_fixed_grid(advance, x_start[None] if single else x_start, dt=float(dt),
                             n_steps=steps, event=terminal, segment=1 if terminal else steps,
                             keep_path=True)  # fmt: skip
    except DivergenceError as exc:
        if hint is None or hint in str(exc):
            raise
        raise DivergenceError(f"{exc} {hint}", stability_limit=exc.stability_limit) from None
    grid, X, notes = _path(run, grid, single, event)
    n_evals = advance.n_evals
    wall = time.perf_counter() - start
    U, mask = record_inputs(law, grid, X)
    traj = Trajectory(
        t=grid, x=X, u=U,
        state_names=model.state_names, input_names=model.input_names,
        state_units=tuple(s.unit for s in model.states),
        input_units=tuple(i.unit for i in model.inputs),
        model=model.name, method=stepper.name, dt=float(dt), saturated=mask,
        n_evals=int(n_evals), wall_time=wall, notes=(*notes, *picked),
    )  # fmt: skip
    _warn_saturation(traj)
    return traj


def _terminal_event(
    model: Model,
    name: str,
    law: AbstractInput,
    params: BoundParams,
    x_start: np.ndarray,
    rhs: Callable[[float, np.ndarray], np.ndarray],
) -> TerminalEvent:
    """A terminal event of the model as the driver takes it, with the law's input in ``g``."""
    ev = model.event(name)
    if not ev.terminal:
        raise EventError(f"event {name!r} of model {model.name!r} is not terminal: it cannot "
                         "end a simulation")  # fmt: skip
    if x_start.ndim != 1:
        raise EventError("an event ends a single trajectory; for batches use symdyn.montecarlo")
    fn = event_function(model, ev)
    p = params.array

    def g(rows: np.ndarray, t: Any, X: np.ndarray) -> np.ndarray:
        shape = X.shape[:-1]
        points = X.reshape(-1, X.shape[-1])
        times = np.ravel(t) if np.shape(t) == shape else np.broadcast_to(t, shape).ravel()
        U = np.array([law(float(time), x) for time, x in zip(times, points)])
        return fn(points, U, p).reshape(shape)

    def f_at(rows: np.ndarray, t: np.ndarray, X: np.ndarray) -> np.ndarray:
        return np.stack([rhs(float(time), x) for time, x in zip(t, X)])

    g0 = float(g(np.zeros(1, dtype=np.int64), np.float64(0.0), x_start[None])[0])
    if past_event(np.array(g0), ev.direction):
        raise EventError(
            f"the initial state is already at or past event {name!r} ({ev.expr} = {g0:.6g}), "
            "so it cannot happen"
        )
    return TerminalEvent(g=g, rhs=f_at, direction=ev.direction)


def _path(
    run: GridRun, grid: np.ndarray, single: bool, event: str | None
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The grid, the states and the notes of a run; a terminal event's crossing is the last."""
    assert run.path is not None  # the driver was asked for it
    X = run.path[:, 0] if single else run.path
    grid = grid[: X.shape[0]].copy()
    if event is None:
        return grid, X, ()
    if run.status[0] != EVENT:
        return grid, X, (f"event {event!r} did not happen before t_final",)
    grid[-1], X[-1] = run.t_end[0], run.x_end[0]
    return grid, X, (f"event {event!r} at t = {run.t_end[0]:.9g} (terminal; the last point)",)


def _closed_loop_jacobian(f: Any, law: AbstractInput) -> Callable[[float, np.ndarray], np.ndarray]:
    """d/dx f(t, x, u(t, x)) = f_x + f_u du/dx (du/dx = 0 for open-loop laws)."""

    def jac(t: float, x: np.ndarray) -> np.ndarray:
        u = law(t, x)
        fx = f.jacobian_x(t, x, u)
        if not law.closed_loop:
            return fx
        du = law.jacobian(t, x)
        if du is None:
            raise ModelError(
                "backward-euler needs du/dx of the closed-loop law; give a law with a "
                "jacobian (Expression, LinearFeedback, ClosedLoop(..., jacobian=...))"
            )
        return fx + f.jacobian_u(t, x, u) @ du

    return jac


def _unstable_start(
    method: str, f: Any, law: AbstractInput, x0: np.ndarray, dt: float, allow_unstable: bool
) -> str | None:
    """:func:`~symdyn.simulation.step_check.check_step` at the start point (every row).

    The Jacobian is the closed loop's, ``f_x + f_u du/dx``; for a closed-loop law without
    ``du/dx`` only the open-loop part ``f_x`` is judged. Implicit and adaptive methods: None.
    """
    found = method_stepper(method)
    if found is None:
        return None
    stepper, substeps = found
    try:
        J = _closed_loop_jacobian(f, law)(0.0, x0)
    except ModelError:  # a closed-loop law without du/dx: judge the open-loop part
        J = f.jacobian_x(0.0, x0, law(0.0, x0))

    def where(row: int | None) -> str:
        place = "at the start point"
        return place if row is None else f"{place} of batch row {row} of {len(x0)}"

    return check_step(stepper, J, dt, method=method, substeps=substeps,
                      allow_unstable=allow_unstable, where=where)  # fmt: skip


def _simulate_casadi(
    model: Model,
    x_start: np.ndarray,
    law: AbstractInput,
    grid: np.ndarray,
    method: str,
    params: BoundParams,
    tolerance: float,
    allow_unstable: bool,
) -> Trajectory:
    """CasADi's integrator on ``grid``, with casadi-rk's stability check before and the
    divergence check after (non-finite states; with an allowed instability, also growth)."""
    from .casadi_integrators import simulate_casadi

    hint = None
    if method_stepper(method) is not None:  # numpy_rhs checks singularities at the start too
        dt = float(grid[1] - grid[0])
        hint = _unstable_start(method, numpy_rhs(model, params), law, x_start, dt,
                               allow_unstable)  # fmt: skip
    traj = simulate_casadi(model, x_start, law, grid, method, params, tolerance)
    t_bad = first_growth(traj.t, traj.x, x_start if hint is not None else None)
    why = (
        ": the solution itself blows up here, or f met an invalid operation"
        if hint is None
        else f" (the states grew past {GROWTH_LIMIT:.0e} times their initial scale): {hint}"
    )
    if t_bad is not None:
        raise DivergenceError(f"{method} diverged by t = {t_bad:.6g} s{why}", t=t_bad)
    return traj
