"""A wall-clock budget for symbolic computations (sympy cannot be cancelled otherwise)."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import SymbolicBudgetExceeded

__all__ = ["time_budget"]


@contextmanager
def time_budget(seconds: float | None, what: str, instead: str) -> Iterator[None]:
    """Raise :class:`SymbolicBudgetExceeded` if the block runs longer than ``seconds``.

    Enforced with ``SIGALRM`` in the main thread of a POSIX process; elsewhere (threads,
    Windows) the block runs unbounded. ``None`` means no budget.

    Parameters
    ----------
    seconds : float or None
    what : str
        The computation, for the message ("symbolic trim of 'quadrotor'").
    instead : str
        What to do instead, for the message ("use method='numeric'").
    """
    usable = (
        seconds is not None
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return
    if seconds <= 0:
        raise ValueError(f"budget must be positive seconds, got {seconds!r}")
    start = time.perf_counter()

    def expire(signum: int, frame: object) -> None:
        elapsed = time.perf_counter() - start
        raise SymbolicBudgetExceeded(
            f"{what} stopped after {elapsed:.1f} s (budget {seconds:g} s); {instead}, "
            "or allow a larger budget"
        )

    previous = signal.signal(signal.SIGALRM, expire)
    old_timer = signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if old_timer[0] > 0:  # an outer timer was running: give it the time it had left
            remaining = old_timer[0] - (time.perf_counter() - start)
            signal.setitimer(signal.ITIMER_REAL, max(remaining, 1e-3), old_timer[1])
