"""Propagating a batch of samples to their end: a terminal event, the final time, or divergence.

The batch runs on the fixed-grid driver :func:`symdyn.simulation.driver.run_fixed_grid`, the
same as :func:`symdyn.simulate`, with the campaign's engine (the C batch kernel or NumPy RK4)
plugged in to advance it in segments of :data:`SEGMENT` steps on the grid ``t_k = k dt``
(segment boundaries are multiples of :data:`SEGMENT` steps from ``t = 0``, whatever the
batch). After each segment the event function is evaluated on every new grid point of every
trajectory still running; a trajectory whose event function crosses zero between ``t_k`` and
``t_k+1`` stops there, its crossing located on the cubic Hermite interpolant of that step
(:func:`symdyn.simulation.event_location.locate_crossings`, errors of the order of RK4's), and
leaves the batch.

Where the engine runs to events itself (the C batch kernel, ``engine.events_in_kernel``), the
whole batch is one call instead: the kernel tests the event after every step and locates the
crossing in C by the same method on the same interpolant (the results agree with the segments'
to rounding: the tests demand 1e-9 s), each sample's numbers still its own.

Each sample ends with one status (:data:`STATUS`):

- ``event`` (0): the terminal event happened; ``t_end`` and the end state are the crossing;
- ``diverged`` (1): the state became NaN or infinite before any event; ``t_end`` is the
  first grid time at which it was, the end state NaN;
- ``no_event`` (2): ``t_final`` came first (or there is no event); the end state is the state
  at ``t_final``;
- ``started_past_event`` (3): the initial state already lies beyond the event (e.g. below
  the deployment altitude), so the event cannot happen; the end state is the initial state;
- ``rejected`` (4): the sample's parameters violate the model's constraints, or its inputs
  leave their bounds at its own parameters (:func:`symdyn.montecarlo.chunk.bounds_check`);
  nothing was integrated, the end state is NaN;
- ``singular`` (5): the state reached a singularity the model declares (gimbal lock) before
  any event; ``t_end`` is the grid time at which it did, the end state NaN (the engines
  freeze such a trajectory like a diverged one and flag it apart).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..errors import CampaignError
from ..model.events import Event, event_function
from ..model.model import TIME
from ..simulation.driver import (
    DIVERGED,
    EVENT,
    NO_EVENT,
    STARTED_PAST_EVENT,
    Advance,
    TerminalEvent,
    run_fixed_grid,
)
from ..simulation.driver import SKIPPED as REJECTED
from .engines import AbstractEngine, LinearLaw
from .filter_updates import FilterUpdates

__all__ = ["SEGMENT", "SINGULAR", "STATUS", "Outcome", "propagate"]

#: Steps per segment: the event check's granularity (memory 8 (SEGMENT + 1) N n bytes).
SEGMENT = 32

#: A sample that reached a declared singularity (the driver's codes are 0 to 4).
SINGULAR = 5

#: The status codes of a sample's end (those of :mod:`symdyn.simulation.driver`).
STATUS = MappingProxyType(
    {
        EVENT: "event",
        DIVERGED: "diverged",
        NO_EVENT: "no_event",
        STARTED_PAST_EVENT: "started_past_event",
        REJECTED: "rejected",
        SINGULAR: "singular",
    }
)


@dataclass(frozen=True, eq=False)
class Outcome:
    """The end of every sample of a batch.

    Attributes
    ----------
    t_end : ndarray, shape (N,)
    x_end : ndarray, shape (N, n)
    status : ndarray of int8, shape (N,)
        Codes of :data:`STATUS`.
    clipped : ndarray of bool, shape (N,), or None
        With a feedback law: the samples whose input was clipped to its bounds at some stage.
    """

    t_end: np.ndarray
    x_end: np.ndarray
    status: np.ndarray
    clipped: np.ndarray | None = None


def propagate(
    engine: AbstractEngine,
    x0: np.ndarray,
    u: np.ndarray,
    p: np.ndarray,
    *,
    dt: float,
    n_steps: int,
    event: Event | None = None,
    rejected: np.ndarray | None = None,
    law: LinearLaw | None = None,
    offsets: np.ndarray | None = None,
    updates: FilterUpdates | None = None,
) -> Outcome:
    """Advance every sample from ``t = 0`` to its event, ``n_steps dt``, or its divergence.

    Parameters
    ----------
    engine : AbstractEngine
    x0 : ndarray, shape (N, n)
    u : ndarray, shape (N, m)
        Each sample's inputs, held constant.
    p : ndarray, shape (N, np)
        Each sample's parameters (valid ones; see ``rejected``).
    dt : float
    n_steps : int
    event : Event, optional
        A terminal event of the model.
    rejected : ndarray of bool, shape (N,), optional
        Samples not to integrate (their parameters are invalid).
    law : LinearLaw, optional
        A feedback every sample runs under, ``u`` its ``u0`` (:class:`LinearLaw`).
    offsets : ndarray, shape (N, n_steps, m), optional
        With ``law``: added to each sample's ``u0`` over each step (its noise,
        :mod:`symdyn.montecarlo.noise`); the event's inputs are those of the step.
    updates : FilterUpdates, optional
        The discrete updates of a closed-loop filter: the engine advances to each grid point
        at which a reading is taken, and the update map jumps the filter's states there, with
        the inputs of the step that ends there. The grid state there is the updated one (the
        event is located on the steps' interpolants, of the updated end states: the truth
        does not jump).

    Returns
    -------
    Outcome
    """
    if offsets is not None and law is None:
        raise CampaignError("offsets are offsets of a feedback law's u0: give law")
    in_kernel = engine.events_in_kernel and updates is None  # a jump between kernel steps
    if event is not None and in_kernel and event in engine.model.events:
        return _in_kernel(engine, x0, u, p, dt, n_steps, event, rejected, law, offsets)

    def inputs(rows: np.ndarray, X: np.ndarray, step: np.ndarray | None = None) -> np.ndarray:
        if law is None:
            return u[rows]
        if offsets is None or step is None:
            return law.at(X, u[rows])
        lead = X.shape[:-1]  # (rows,) or (points, rows): u0 of each point's step
        cols, steps = np.broadcast_to(rows, lead), np.broadcast_to(step, lead)
        return law.at(X, u[cols] + offsets[cols, steps])

    def event_at(rows: np.ndarray, X: np.ndarray, step: np.ndarray | None = None) -> np.ndarray:
        """g at the rows' states ``X`` (rows, n) or (points, rows, n), each with its input."""
        if law is None or X.ndim == 2:
            return np.asarray(g(X, inputs(rows, X, step), p[rows]))
        U = inputs(rows, X, step)
        return np.stack([np.asarray(g(Xs, Us, p[rows])) for Xs, Us in zip(X, U)])

    terminal = None
    if event is not None:
        g = event_function(engine.model, event)
        terminal = TerminalEvent(
            g=lambda rows, t, X, *step: event_at(rows, X, *step),
            rhs=lambda rows, t, X, *step: _rhs_at(engine, t, X, inputs(rows, X, *step), p[rows]),
            direction=event.direction,
            stepwise=offsets is not None,
        )
    singular = np.zeros(x0.shape[0], dtype=bool)
    clipped = np.zeros(x0.shape[0], dtype=bool)
    run = run_fixed_grid(
        _engine_advance(engine, u, p, dt, singular, clipped, law, offsets, updates), x0, dt=dt,
        n_steps=n_steps,
        event=terminal, segment=SEGMENT, skip=rejected,
    )  # fmt: skip
    # the driver ends a frozen trajectory as diverged; the engine said which were singular
    status = run.status.copy()
    status[singular & (status == DIVERGED)] = SINGULAR
    return Outcome(t_end=run.t_end, x_end=run.x_end, status=status,
                   clipped=None if law is None else clipped)  # fmt: skip


def _in_kernel(
    engine: AbstractEngine, x0: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float,
    n_steps: int, event: Event, rejected: np.ndarray | None, law: LinearLaw | None,
    offsets: np.ndarray | None,
) -> Outcome:  # fmt: skip
    """The batch to ``event`` in one call of the engine, rejected samples left out.

    The samples go in the order given: the kernel's lanes take them in turn, each lane the
    next one as soon as its own has ended, so no order wastes steps (nor changes a bit of a
    sample's numbers).
    """
    N, n = x0.shape
    if N and (rejected is None or not np.any(rejected)):  # every row: no copies of the samples
        t_end, x_end, status, clipped = engine.run_to_event(x0, u, p, dt, n_steps, event, law,
                                                            offsets)  # fmt: skip
        return Outcome(t_end=t_end, x_end=x_end, status=np.asarray(status, dtype=np.int8),
                       clipped=None if law is None else clipped)  # fmt: skip
    status = np.full(N, REJECTED, dtype=np.int8)
    t_end = np.full(N, np.nan)
    x_end = np.full((N, n), np.nan)
    clipped = np.zeros(N, dtype=bool)
    rows = np.flatnonzero(
        np.ones(N, dtype=bool) if rejected is None else ~np.asarray(rejected, dtype=bool)
    )
    if rows.size:
        t_end[rows], x_end[rows], status[rows], clipped[rows] = engine.run_to_event(
            x0[rows],
            u[rows],
            p[rows],
            dt,
            n_steps,
            event,
            law,
            None if offsets is None else offsets[rows],
        )
    return Outcome(t_end=t_end, x_end=x_end, status=status,
                   clipped=None if law is None else clipped)  # fmt: skip


def _engine_advance(
    engine: AbstractEngine, u: np.ndarray, p: np.ndarray, dt: float, singular: np.ndarray,
    clipped: np.ndarray, law: LinearLaw | None, offsets: np.ndarray | None,
    updates: FilterUpdates | None = None,
) -> Advance:  # fmt: skip
    """The driver's ``advance``: the engine on a segment, with the rows' inputs and parameters
    (and, with ``updates``, the filter's jumps at the readings inside it).

    A trajectory the engine froze at a singularity ends for the driver as a diverged one; it
    is marked in ``singular`` (N,), by batch row; one whose feedback was clipped in
    ``clipped``.
    """

    def piece(
        rows: np.ndarray, x: np.ndarray, k: int, steps: int, path: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        segment = None if offsets is None else offsets[rows, k : k + steps]
        seg = engine.advance(x, u[rows], p[rows], k * dt, dt, steps, path=path, law=law,
                             offsets=segment)  # fmt: skip
        singular[rows[seg.singular]] = True
        clipped[rows[seg.clipped]] = True
        return seg.states, seg.diverged | seg.singular

    if updates is None:
        return piece

    def advance(
        rows: np.ndarray, x: np.ndarray, k: int, steps: int, path: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        parts: list[np.ndarray] = []
        bad, end = np.zeros(len(rows), dtype=bool), k + steps
        while k < end:
            stop = min(end, updates.next_after(k))
            states, gone = piece(rows, x, k, stop - k, path)
            bad |= gone
            if updates.due(stop):
                states = np.array(states)  # the engine's arrays may be views of its buffers
                last = states[-1]
                U = u[rows] if law is None else law.at(last, u[rows] + (
                    0.0 if offsets is None else offsets[rows, stop - 1]))  # fmt: skip
                states[-1] = updates.apply(stop, last, U, p[rows])
                broken = ~np.isfinite(states[-1]).all(axis=1) & ~bad
                states[-1, broken] = np.nan  # an update that is not finite: diverged there
                bad |= broken
            parts.append(states if not parts or not path else states[1:])
            x, k = states[-1], stop
        if not path:  # the last state only
            return parts[-1], bad
        return (np.concatenate(parts) if len(parts) > 1 else parts[0]), bad

    return advance


def _rhs_at(
    engine: AbstractEngine, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
) -> np.ndarray:
    """``f`` at the rows' own times ``t`` (one call for a model that does not depend on t)."""
    if TIME not in engine.model.f.free_symbols:
        return engine.rhs(0.0, x, u, p)
    out = np.empty_like(x)
    for time in np.unique(t):
        sel = t == time
        out[sel] = engine.rhs(float(time), x[sel], u[sel], p[sel])
    return out
