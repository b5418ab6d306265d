"""The fixed-grid driver: a batch stepped on ``t_k = k dt`` to a terminal event, the end, or NaN.

:func:`run_fixed_grid` is the one loop that :func:`~symdyn.simulation.simulate.simulate` (a
single trajectory, ``N = 1``, or a batch without an event) and the Monte-Carlo propagation
(:func:`symdyn.montecarlo.propagate`, N samples) both run. They differ only in what they plug
in:

- an :data:`Advance` function, which advances the trajectories still running by a segment of
  steps: :class:`StepperAdvance` (a fixed-step method of
  :mod:`symdyn.simulation.integrators` on NumPy arrays, one step per segment for
  ``simulate``), or a campaign engine (the C batch kernel or NumPy RK4, in segments of 32
  steps, for the propagation);
- optionally a :class:`TerminalEvent`: the event function ``g`` and the right-hand side ``f``
  at given rows, times and states, with the event's direction.

The driver owns the rest. After each segment it evaluates ``g`` at the segment's new grid
points (each grid point once: a segment's start is the previous segment's end), finds each
trajectory's first step across which ``g`` crosses zero in the event's direction
(:func:`~symdyn.simulation.event_location.crossing_steps`), locates the crossing inside that
step on the step's cubic Hermite interpolant
(:func:`~symdyn.simulation.event_location.locate_crossings`, with ``f`` at both ends of the
step) and takes the trajectory out of the batch. It records, per trajectory, how it ended
(``status``: one of :data:`EVENT`, :data:`DIVERGED`, :data:`NO_EVENT`,
:data:`STARTED_PAST_EVENT`, :data:`SKIPPED`), the time and state of the end (the crossing for
an event) and the grid index it stopped at, and, if asked, the whole path on the grid.

Segment boundaries are multiples of ``segment`` steps from ``t = 0``, whatever the batch, and
every trajectory's numbers depend only on its own rows of data: a trajectory ends the same
way, to the bit, in a batch of any size or alone (if the plugged-in functions have that
property, as every engine of symdyn does).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..checks import count, time_step
from ..errors import EventError, ShapeError, TimeStepError
from .event_location import _check_direction, crossing_steps, locate_crossings, past_event
from .integrators import JAC, RHS, AbstractStepper
from .integrators.integrate import _divergence

__all__ = [
    "DIVERGED", "EVENT", "NO_EVENT", "SKIPPED", "STARTED_PAST_EVENT", "Advance",
    "GridRun", "StepperAdvance", "TerminalEvent", "run_fixed_grid",
]  # fmt: skip

#: How a trajectory ended: its terminal event happened; ``t_end`` and the end state are the
#: located crossing.
EVENT = 0
#: Its state became NaN or infinite before any event (the advance function flagged it); the end
#: state is NaN, ``t_end`` the first grid time it was non-finite (NaN where no path was kept).
DIVERGED = 1
#: It reached the last grid time (with or without an event to watch for).
NO_EVENT = 2
#: Its initial state already lies past the event, which cannot happen; nothing was integrated.
STARTED_PAST_EVENT = 3
#: Not integrated, as the caller asked (``skip``); end time and state NaN.
SKIPPED = 4

#: ``advance(rows, x, k, steps, path) -> (states, diverged)``: advance the trajectories
#: ``rows`` (indices into the batch, shape (Na,)) from their states ``x`` (Na, n) at grid time
#: ``k dt`` by ``steps`` steps. ``states`` has shape (steps + 1, Na, n), the segment's grid
#: points from its start, when ``path`` is true, else (1, Na, n), the last state only;
#: ``diverged`` (Na,) flags the trajectories that became non-finite (NaN from then on).
Advance = Callable[[np.ndarray, np.ndarray, int, int, bool], tuple[np.ndarray, np.ndarray]]
#: ``fn(rows, t, x)``: ``x`` (..., M, n) holds points of the trajectories ``rows`` (M,) at times
#: ``t``, an array broadcastable to ``x.shape[:-1]``.
#: (With ``TerminalEvent.stepwise``, a fourth argument: the steps, see there.)
AtRows = Callable[..., np.ndarray]


@dataclass(frozen=True)
class TerminalEvent:
    """A terminal event as the driver needs it: ``g``, ``f`` and the direction.

    Parameters
    ----------
    g : callable
        ``g(rows, t, x) -> ndarray, shape x.shape[:-1]``: the event function at the points
        ``x`` (..., M, n) of the trajectories ``rows`` (M,), at times ``t`` (broadcastable
        to ``x.shape[:-1]``: a grid time per row of ``x`` (S, 1) on a segment's path, a time
        per trajectory (M,) inside a step, 0.0 at the start). The trajectory's inputs and
        parameters are the caller's to bind (by ``rows``).
    rhs : callable
        ``rhs(rows, t, x) -> ndarray, shape (M, n)``: ``f`` at states ``x`` (M, n) of the
        trajectories ``rows`` at their times ``t`` (M,), for the Hermite interpolant.
    direction : {-1, 0, 1}
        -1: ``g`` falls through zero; +1: rises; 0: either
        (see :func:`~symdyn.simulation.event_location.crossing_steps`).
    stepwise : bool
        Also pass ``g`` and ``rhs`` a fourth argument, the step whose inputs hold at each
        point (broadcastable like ``t``): the step that reached a grid point (0 for the
        start), the step located in (both of its ends included). For inputs held over each
        step, which a time alone cannot tell at a step's end.

    Raises
    ------
    EventError
        ``direction`` is not -1, 0 or 1.
    """

    g: AtRows
    rhs: AtRows
    direction: int
    stepwise: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", _check_direction(self.direction))


@dataclass(frozen=True, eq=False)
class GridRun:
    """How every trajectory of a batch ended on the grid.

    Attributes
    ----------
    status : ndarray of int8, shape (N,)
        :data:`EVENT`, :data:`DIVERGED`, :data:`NO_EVENT`, :data:`STARTED_PAST_EVENT` or
        :data:`SKIPPED`.
    t_end : ndarray, shape (N,)
        The event's time, the first non-finite grid time, ``n_steps dt``, 0.0 or NaN.
    x_end : ndarray, shape (N, n)
        The state at the event, at ``n_steps dt`` or at the start (started past the event);
        NaN for diverged and skipped trajectories.
    end_step : ndarray of int, shape (N,)
        The last grid index each trajectory reached: the end of the step across which its
        event happened, the segment's end or its first non-finite point (diverged),
        ``n_steps``, or 0.
    path : ndarray, shape (K + 1, N, n), or None
        With ``keep_path``: the states at the grid points ``0 .. K``, ``K = end_step.max()``,
        each trajectory's up to its ``end_step`` and NaN after (the event's crossing is in
        ``t_end``, ``x_end``, not in the path).
    """

    status: np.ndarray
    t_end: np.ndarray
    x_end: np.ndarray
    end_step: np.ndarray
    path: np.ndarray | None


class StepperAdvance:
    """The :data:`Advance` of a fixed-step method on NumPy arrays (what ``simulate`` plugs in).

    Steps ``x_{j+1} = step(rhs, j dt, x_j, dt)`` with the grid time formed as ``j dt``, never
    accumulated; calls ``post_step(t_{j+1}, x_{j+1})`` after each step; counts the calls of
    ``rhs`` in :attr:`n_evals` (a call on a batch counts once).

    Parameters
    ----------
    stepper : AbstractStepper
        E.g. ``get_stepper("rk4")``.
    rhs : callable
        ``rhs(t, x) -> dx/dt`` for ``x`` of shape (n,) or (N, n).
    dt : float
    jac : callable, optional
        ``jac(t, x) -> d rhs/dx``; required by implicit steppers.
    post_step : callable, optional
        ``x = post_step(t, x)`` after each step.
    single : bool
        Hand ``rhs`` (and the hooks) one state of shape (n,) instead of the batch (1, n).

    Raises
    ------
    DivergenceError
        When called: a state became non-finite (the run stops there, with the method's
        stability limit, as :func:`~symdyn.simulation.integrators.integrate_fixed` says).
    ShapeError
        When called: ``post_step`` returned another shape.
    """

    def __init__(
        self,
        stepper: AbstractStepper,
        rhs: RHS,
        dt: float,
        *,
        jac: JAC | None = None,
        post_step: Callable[[float, np.ndarray], np.ndarray] | None = None,
        single: bool = False,
    ) -> None:
        if not isinstance(stepper, AbstractStepper):
            raise TypeError(
                f"stepper must be an AbstractStepper (see get_stepper), got {stepper!r}"
            )
        self.stepper, self.rhs, self.dt = stepper, rhs, time_step(dt)
        self.jac, self.post_step, self.single = jac, post_step, bool(single)
        self.n_evals = 0

    def __call__(
        self, rows: np.ndarray, x: np.ndarray, k: int, steps: int, path: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``x`` (Na, n) from ``k dt`` by ``steps`` steps (see :data:`Advance`)."""
        stepper, dt = self.stepper, self.dt
        if self.single and x.shape[0] != 1:
            raise ShapeError(f"a single trajectory has one row, got x of shape {x.shape}")
        y = x[0] if self.single else x
        states = np.empty((steps + 1 if path else 1, *x.shape))
        states[0] = x
        # overflow is how divergence shows; it is reported once, below
        with np.errstate(over="ignore", invalid="ignore"):
            for j in range(k, k + steps):
                y, n = stepper.step(self.rhs, j * dt, y, dt, self.jac)
                self.n_evals += n
                finite = np.isfinite(y)
                if not finite.all():
                    raise _divergence(stepper, j + 1, (j + 1) * dt, dt, finite)
                if self.post_step is not None:
                    z = np.asarray(self.post_step((j + 1) * dt, y), dtype=float)
                    if z.shape != y.shape:
                        raise ShapeError(
                            f"post_step(t, x) returned shape {z.shape} for x of shape {y.shape}"
                        )
                    y = z
                if path:
                    states[j - k + 1] = y
        if not path:
            states[0] = y
        return states, np.zeros(x.shape[0], dtype=bool)


def run_fixed_grid(
    advance: Advance,
    x0: np.ndarray,
    *,
    dt: float,
    n_steps: int,
    segment: int,
    event: TerminalEvent | None = None,
    skip: np.ndarray | None = None,
    keep_path: bool = False,
) -> GridRun:
    """Advance every trajectory from ``t = 0`` to its terminal event, ``n_steps dt``, or NaN.

    Parameters
    ----------
    advance : callable
        Advances the trajectories still running by a segment (see :data:`Advance`).
    x0 : ndarray, shape (N, n)
        The initial states.
    dt : float
        The step; grid times are ``k dt``.
    n_steps : int
        The last grid index (>= 1).
    segment : int
        Steps per call of ``advance`` at most (boundaries at multiples of ``segment``); the
        event is tested once a segment is done, so a trajectory is advanced up to the end of
        the segment in which its event happens.
    event : TerminalEvent, optional
        Stops each trajectory at the first crossing, located inside its step.
    skip : ndarray of bool, shape (N,), optional
        Trajectories not to integrate (:data:`SKIPPED`).
    keep_path : bool
        Ask ``advance`` for every state and return the path.

    Returns
    -------
    GridRun

    Raises
    ------
    ShapeError
        ``x0`` is not (N, n), or ``skip`` is not (N,).
    TimeStepError
        ``dt`` is not a positive finite number, or ``n_steps`` or ``segment`` not an integer
        >= 1.

    Examples
    --------
    Free fall from 10 m, ``h = 10 - 9.81 t^2 / 2``, by RK4 (exact on this quadratic), to the
    ground at ``sqrt(20 / 9.81)``:

    >>> import numpy as np
    >>> from symdyn.simulation.integrators import get_stepper
    >>> f = lambda t, X: np.stack([X[:, 1], np.full(len(X), -9.81)], axis=1)
    >>> ground = TerminalEvent(g=lambda rows, t, X: X[..., 0], rhs=lambda rows, t, X: f(t, X),
    ...                        direction=-1)
    >>> run = run_fixed_grid(StepperAdvance(get_stepper("rk4"), f, 0.1), np.array([[10.0, 0.0]]),
    ...                      dt=0.1, n_steps=100, event=ground, segment=1)
    >>> int(run.status[0]) == EVENT, bool(abs(run.t_end[0] - np.sqrt(20 / 9.81)) < 1e-12)
    (True, True)
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 2:
        raise ShapeError(f"x0 must have shape (N, n), got {x0.shape}")
    dt = time_step(dt)
    n_steps = count(n_steps, "n_steps", error=TimeStepError)
    segment = count(segment, "segment", error=TimeStepError)
    N, n = x0.shape
    status = np.full(N, NO_EVENT, dtype=np.int8)
    t_end = np.full(N, n_steps * dt)
    x_end = np.full((N, n), np.nan)
    end_step = np.full(N, n_steps, dtype=np.int64)
    running = np.ones(N, dtype=bool)
    if skip is not None:
        skip = np.asarray(skip, dtype=bool)
        if skip.shape != (N,):
            raise ShapeError(f"skip must have shape ({N},), got {skip.shape}")
        status[skip], t_end[skip], end_step[skip] = SKIPPED, np.nan, 0
        running &= ~skip
    rows = np.flatnonzero(running)
    path = np.full((n_steps + 1, N, n), np.nan) if keep_path else None
    if path is not None:
        path[0, rows] = x0[rows]
    record = (status, t_end, x_end, end_step)
    g_last = None
    if event is not None:
        rows, g_last = _start_past_events(event, rows, x0, record)
    x = x0[rows]
    k = 0
    while rows.size and k < n_steps:
        steps = min(segment - k % segment, n_steps - k)
        states, diverged = advance(rows, x, k, steps, event is not None or keep_path)
        if path is not None:
            path[k + 1 : k + steps + 1, rows if rows.size < N else slice(None)] = states[1:]
        done = np.zeros(rows.size, dtype=bool)
        ended = False
        if event is not None:
            assert g_last is not None  # _start_past_events gave it: there is an event
            g_last, ended = _stop_at_events(event, rows, states, g_last, k, dt, done, record, path)
        if diverged.any():
            gone = diverged & ~done
            status[rows[gone]] = DIVERGED
            t_end[rows[gone]], end_step[rows[gone]] = _first_bad(states, gone, k, steps, dt)
            done |= gone
            ended = True
        x = states[-1]
        if ended:
            rows, x = rows[~done], x[~done]
            g_last = None if g_last is None else g_last[~done]
        k += steps
    x_end[rows] = x
    if path is not None and end_step.max(initial=0) < n_steps:  # a copy: free the rest
        path = path[: int(end_step.max(initial=0)) + 1].copy()
    return GridRun(status=status, t_end=t_end, x_end=x_end, end_step=end_step, path=path)


def _start_past_events(
    event: TerminalEvent, rows: np.ndarray, x0: np.ndarray, record: tuple[np.ndarray, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """Record the trajectories that start past the event; the others and their ``g``."""
    with np.errstate(all="ignore"):
        t0 = cast(np.ndarray, np.float64(0.0))  # a NumPy scalar broadcasts as a 0-d array
        at = (np.int64(0),) if event.stepwise else ()
        g0 = np.asarray(event.g(rows, t0, x0[rows], *at), dtype=float)
    if g0.shape != rows.shape:
        raise EventError(f"the event function returned shape {g0.shape} for "
                         f"{rows.size} initial states")  # fmt: skip
    past = past_event(g0, event.direction)
    status, t_end, x_end, end_step = record
    gone = rows[past]
    status[gone], t_end[gone], x_end[gone], end_step[gone] = STARTED_PAST_EVENT, 0.0, x0[gone], 0
    return rows[~past], g0[~past]


def _stop_at_events(
    event: TerminalEvent, rows: np.ndarray, states: np.ndarray, g_start: np.ndarray, k: int,
    dt: float, done: np.ndarray, record: tuple[np.ndarray, ...], path: np.ndarray | None,
) -> tuple[np.ndarray, bool]:  # fmt: skip
    """Find, locate and record the crossings of a segment: ``g`` at its end, and whether any."""
    steps = states.shape[0] - 1
    times = np.arange(k + 1, k + steps + 1)[:, None] * dt
    with np.errstate(all="ignore"):
        at = (np.arange(k, k + steps)[:, None],) if event.stepwise else ()
        G_new = np.asarray(event.g(rows, times, states[1:], *at), dtype=float)
    if G_new.shape != (steps, rows.size):
        raise EventError(f"the event function returned shape {G_new.shape} for "
                         f"{steps} grid points of {rows.size} trajectories")  # fmt: skip
    G = np.concatenate([g_start[None], G_new])  # (steps + 1, Na)
    first = crossing_steps(G, event.direction)
    hit = np.flatnonzero(first >= 0)
    if hit.size:
        status, t_end, x_end, end_step = record
        kk, r = first[hit], rows[hit]
        xa, xb = states[kk, hit], states[kk + 1, hit]
        ta = (k + kk) * dt
        at = (k + kk,) if event.stepwise else ()
        fa = event.rhs(r, ta, xa, *at)
        fb = event.rhs(r, ta + dt, xb, *at)
        ts, xs = locate_crossings(
            lambda X: event.g(r, ta, X, *at), ta, dt, xa, fa, xb, fb, event.direction
        )
        status[r], t_end[r], x_end[r], end_step[r] = EVENT, ts, xs, k + kk + 1
        done[hit] = True
        if path is not None:
            for row, last in zip(r, k + kk + 1):
                path[last + 1 :, row] = np.nan
    return G[-1], bool(hit.size)


def _first_bad(
    states: np.ndarray, gone: np.ndarray, k: int, steps: int, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """The first non-finite grid time and index of each diverged trajectory."""
    if states.shape[0] == 1:  # no path: only known to lie within the segment
        return np.full(int(gone.sum()), np.nan), np.full(int(gone.sum()), k + steps)
    bad = ~np.isfinite(states[:, gone]).all(axis=2)  # (steps + 1, G)
    index = k + np.argmax(bad, axis=0)
    return index * dt, index
