"""Propagating a batch of samples to their end: a terminal event, the final time, or divergence.

The batch advances in segments of :data:`SEGMENT` steps on the fixed grid ``t_k = k dt``
(segment boundaries are multiples of :data:`SEGMENT` steps from ``t = 0``, whatever the
batch). After each segment the event function is evaluated on every grid point of every
trajectory still running; a trajectory whose event function crosses zero between ``t_k`` and
``t_k+1`` stops there, its crossing located on the cubic Hermite interpolant of that step
(:func:`symdyn.model.events.locate_crossings`, errors of the order of RK4's), and leaves the batch.

Each sample ends with one status (:data:`STATUS`):

- ``event`` (0): the terminal event happened; ``t_end`` and the end state are the crossing;
- ``diverged`` (1): the state became NaN or infinite before any event; ``t_end`` is the
  first grid time at which it was, the end state NaN;
- ``no_event`` (2): ``t_final`` came first (or there is no event); the end state is the state
  at ``t_final``;
- ``started_past_event`` (3): the initial state already lies beyond the event (e.g. below
  the deployment altitude), so the event cannot happen; the end state is the initial state;
- ``rejected`` (4): the sample's parameters violate the model's constraints; nothing was
  integrated, the end state is NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..model.events import Event, crossing_steps, event_function, locate_crossings
from ..model.model import TIME
from .engines import AbstractEngine, Segment

__all__ = ["SEGMENT", "STATUS", "Outcome", "propagate"]

#: Steps per segment: the event check's granularity (memory 8 (SEGMENT + 1) N n bytes).
SEGMENT = 32

#: The status codes of a sample's end.
STATUS = MappingProxyType(
    {0: "event", 1: "diverged", 2: "no_event", 3: "started_past_event", 4: "rejected"}
)
EVENT, DIVERGED, NO_EVENT, STARTED_PAST_EVENT, REJECTED = range(5)


@dataclass(frozen=True, eq=False)
class Outcome:
    """The end of every sample of a batch.

    Attributes
    ----------
    t_end : ndarray, shape (N,)
    x_end : ndarray, shape (N, n)
    status : ndarray of int8, shape (N,)
        Codes of :data:`STATUS`.
    """

    t_end: np.ndarray
    x_end: np.ndarray
    status: np.ndarray


def _past(g: np.ndarray, direction: int) -> np.ndarray:
    """Where an event of ``direction`` can no longer happen from its value ``g``."""
    if direction < 0:
        return ~(g > 0.0)
    if direction > 0:
        return ~(g < 0.0)
    return g == 0.0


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

    Returns
    -------
    Outcome
    """
    N, n = x0.shape
    status = np.full(N, NO_EVENT, dtype=np.int8)
    t_end = np.full(N, n_steps * dt)
    x_end = np.full((N, n), np.nan)
    active = np.ones(N, dtype=bool) if rejected is None else ~rejected
    if rejected is not None:
        status[rejected] = REJECTED
        t_end[rejected] = np.nan
    g = None
    if event is not None:
        g = event_function(engine.model, event)
        with np.errstate(all="ignore"):
            past = _past(g(x0, u, p), event.direction) & active
        status[past], t_end[past], x_end[past] = STARTED_PAST_EVENT, 0.0, x0[past]
        active &= ~past
    rows = np.flatnonzero(active)
    x = x0[rows]
    k = 0
    while rows.size and k < n_steps:
        steps = min(SEGMENT - k % SEGMENT, n_steps - k)
        seg = engine.advance(x, u[rows], p[rows], k * dt, dt, steps, path=g is not None)
        done = np.zeros(rows.size, dtype=bool)
        if g is not None:
            S = seg.states  # (steps + 1, Na, n)
            with np.errstate(all="ignore"):
                G = g(S, u[rows], p[rows])  # (steps + 1, Na)
            first = crossing_steps(G, event.direction)
            hit = np.flatnonzero(first >= 0)
            if hit.size:
                kk = first[hit]
                xa, xb = S[kk, hit], S[kk + 1, hit]
                ua, pa = u[rows[hit]], p[rows[hit]]
                ta = (k + kk) * dt
                fa = _rhs_at(engine, ta, xa, ua, pa)
                fb = _rhs_at(engine, ta + dt, xb, ua, pa)
                ts, xs = locate_crossings(
                    lambda X, ua=ua, pa=pa: g(X, ua, pa), ta, dt, xa, fa, xb, fb,
                    event.direction,
                )  # fmt: skip
                status[rows[hit]], t_end[rows[hit]], x_end[rows[hit]] = EVENT, ts, xs
                done[hit] = True
            last = S[-1]
        else:
            last = seg.states[0]
        gone = seg.diverged & ~done
        if gone.any():
            status[rows[gone]] = DIVERGED
            t_end[rows[gone]] = _first_bad_time(seg, gone, k, dt)
            done |= gone
        keep = ~done
        rows, x = rows[keep], last[keep]
        k += steps
    x_end[rows] = x
    return Outcome(t_end=t_end, x_end=x_end, status=status)


def _first_bad_time(seg: Segment, gone: np.ndarray, k: int, dt: float) -> np.ndarray:
    """The first grid time at which each diverged trajectory was non-finite."""
    S = seg.states
    if S.shape[0] == 1:  # no path: only known to lie within the segment
        return np.full(int(gone.sum()), np.nan)
    bad = ~np.isfinite(S[:, gone]).all(axis=2)  # (steps + 1, G)
    return (k + np.argmax(bad, axis=0)) * dt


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
