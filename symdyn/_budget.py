"""A wall-clock budget for exact (symbolic) computations, which sympy cannot cancel.

Shared by :mod:`symdyn.linear.expm`, :mod:`symdyn.discretize`, :mod:`symdyn.linear.lti` and
:mod:`symdyn.trim`. A budget is a user-facing guard only: running past it raises
:class:`~symdyn.errors.SymbolicBudgetExceeded`, naming the limit and how to lift it. Nothing
in symdyn catches that error to do something else instead, so no result, generated file or
operating point depends on how fast the machine is; callers reach this module's function as
``_budget.run_within_budget`` so that a test can make every timer expire at once (see
tests/project/test_portability.py).
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable
from typing import TypeVar

from .errors import BudgetError, SymbolicBudgetExceeded

__all__ = ["check_budget", "run_within_budget"]

_T = TypeVar("_T")


class _BudgetAlarm(BaseException):
    """Raised by the SIGALRM handler.

    A BaseException, like KeyboardInterrupt, so that sympy's ``except Exception`` fallbacks
    cannot swallow it.
    """


class _Alarm:
    """A one-shot SIGALRM handler: raises once, and only while armed."""

    def __init__(self) -> None:
        self.armed = True
        self.fired = False

    def handle(self, signum: int, frame: object) -> None:
        self.fired = True
        if self.armed:
            self.armed = False  # never twice: the clean-up below must not be interrupted
            raise _BudgetAlarm


def check_budget(budget: float | None) -> float | None:
    """``budget`` in seconds (``None`` for no limit, as is ``math.inf``); refuses the rest."""
    if budget is None:
        return None
    try:
        seconds = float(budget)
    except (TypeError, ValueError):
        seconds = math.nan
    if isinstance(budget, bool) or not seconds > 0:
        raise BudgetError(
            f"budget must be a positive number of seconds (or None for no limit), got {budget!r}"
        )
    return None if math.isinf(seconds) else seconds


def run_within_budget(
    compute: Callable[[], _T], seconds: float | None, what: str, numeric_alternative: str
) -> _T:
    """``compute()``, interrupted by SIGALRM after ``seconds`` of wall-clock time.

    Enforced only in the main thread of a platform with ``signal.setitimer`` (POSIX); elsewhere
    ``compute`` runs unbounded. The caller's SIGALRM handler is restored afterwards and its
    timer resumed (one that fell due meanwhile fires just after).
    """
    enforceable = hasattr(signal, "setitimer") and threading.current_thread() is (
        threading.main_thread()
    )
    if seconds is None or not enforceable:
        return compute()
    alarm = _Alarm()
    start = time.monotonic()
    # pause the caller's timer first, so that it cannot fire into our handler
    previous_delay, previous_interval = signal.setitimer(signal.ITIMER_REAL, 0)
    previous_handler = signal.signal(signal.SIGALRM, alarm.handle)
    try:
        try:
            signal.setitimer(signal.ITIMER_REAL, seconds)
            result = compute()
        finally:
            alarm.armed = False  # if the alarm lands first, it disarms itself as it raises
    except _BudgetAlarm:
        pass
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous_handler)
        if previous_delay > 0:
            remaining = max(previous_delay - (time.monotonic() - start), 1e-3)
            signal.setitimer(signal.ITIMER_REAL, remaining, previous_interval)
    if alarm.fired:  # also when code inside compute() caught the alarm and went on
        raise SymbolicBudgetExceeded(
            f"{what} ran {time.monotonic() - start:.2f} s and was stopped at its budget of "
            f"{seconds:g} s: use {numeric_alternative} at numeric values of the symbols, "
            "or raise budget= (None for no limit)"
        )
    return result
