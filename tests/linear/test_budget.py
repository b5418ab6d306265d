"""The wall-clock guard of the symbolic routines that still have one (lti_response and trim).

Exact exponentials no longer use it (they are decided by structure: tests/linear/test_expm.py);
sympy's integrals of arbitrary inputs (lti_response) and symbolic solves (trim) still do. The
guard itself is :func:`symdyn._budget.run_within_budget`; a computation that can never finish
(a Python loop) stands for the hard case, so that nothing here depends on how fast sympy is.
"""

from __future__ import annotations

import re
import signal
import threading
import time

import pytest
import sympy as sp

from symdyn import _budget
from symdyn.errors import BudgetError, SymbolicBudgetExceeded
from symdyn.linear.lti import lti_response

t = sp.Symbol("t")


def forever() -> None:
    """Never returns on its own: only the alarm ends it."""
    while True:
        pass


def test_budget_stops_a_hard_case_and_restores_the_previous_handler():
    """A computation that cannot finish is stopped at budget=0.5, and the caller's SIGALRM
    handler and timer are back in place afterwards (the timer resumed, charged with the time
    that passed).

    Robust on a slow or loaded machine: the stop is checked by what the error reports and
    by the state of the handler and timer, and the only bound on elapsed time is a generous
    one (below)."""
    fired = []

    def previous_handler(signum, frame):
        fired.append(signum)

    caller_delay = 600.0  # the caller's own timer: far longer than this test can take
    old = signal.signal(signal.SIGALRM, previous_handler)
    try:
        start = time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, caller_delay)
        with pytest.raises(
            SymbolicBudgetExceeded,
            match=r"lti_response ran \d+\.\d\d s and was stopped at its budget of 0\.5 s: "
            r"use simulate",
        ) as info:
            _budget.run_within_budget(forever, 0.5, "lti_response", "simulate")
        remaining, _ = signal.getitimer(signal.ITIMER_REAL)
        elapsed = time.monotonic() - start
        # the reported run time: not before the budget (SIGALRM never comes early), and no
        # longer than the call took (0.005: the message's rounding to 2 decimals)
        reported = float(re.search(r"ran (\d+\.\d\d) s", str(info.value)).group(1))
        assert 0.5 - 0.005 <= reported <= elapsed + 0.005
        # Promptness is the feature, so it keeps a bound, sized for any machine: unguarded,
        # this loop runs forever; guarded, the alarm lands at 0.5 s and is acted on at the
        # next bytecode. 60 s = 120 budgets is crossed only by a guard that failed, never by
        # a slow or loaded machine.
        assert elapsed < 60.0
        assert signal.getsignal(signal.SIGALRM) is previous_handler
        # resumed, not restarted: charged at least the budget's 0.5 s; and not charged more
        # than the time that passed (2 * elapsed covers the few statements between the
        # module's clock reading and its pause of the timer, however the machine stretches
        # them); 0.01 s for the timer's and the clock's granularity
        assert caller_delay - 2 * elapsed - 0.01 <= remaining <= caller_delay - 0.5 + 0.01
        assert fired == []
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_budget_is_not_enforced_outside_the_main_thread():
    """Documented: SIGALRM belongs to the main thread, so a worker thread runs unbounded (here a
    quick case, which must still work)."""
    results = []
    A, B = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1])
    worker = threading.Thread(
        target=lambda: results.append(lti_response(A, B, [0, 0], 1, t, budget=0.5))
    )
    worker.start()
    worker.join(timeout=30)
    assert results == [sp.Matrix([t**2 / 2, t])]


@pytest.mark.parametrize("budget", [0, -1.0, float("nan"), "fast", True])
def test_bad_budgets_are_refused(budget):
    with pytest.raises(BudgetError, match="positive number of seconds"):
        _budget.check_budget(budget)


def test_no_budget_means_no_limit():
    assert _budget.check_budget(None) is None and _budget.check_budget(float("inf")) is None
    assert _budget.run_within_budget(lambda: 7, None, "lti_response", "simulate") == 7


def test_a_caller_timer_due_during_the_computation_fires_just_after():
    """The caller's timer is paused while the budget runs, then resumed: one that fell due in
    the meantime fires right after the call, into the caller's own handler."""
    fired = []
    old = signal.signal(signal.SIGALRM, lambda signum, frame: fired.append(signum))

    def longer_than_the_caller_timer() -> int:
        # 20 ms of work, far longer than the caller's 1 ms: were the timer not paused, it
        # would fall due into the guard's handler and end the call early
        deadline = time.monotonic() + 0.02
        while time.monotonic() < deadline:
            pass
        return 1

    try:
        signal.setitimer(signal.ITIMER_REAL, 1e-3)
        # a finite budget, so that the guard (which pauses the caller's timer) is in force,
        # but one that no machine runs out of: this test is about the caller's timer
        result = _budget.run_within_budget(
            longer_than_the_caller_timer, 3600, "lti_response", "simulate"
        )
        # resumed with at least 1 ms left: wait for it (the 60 s only bounds a broken timer)
        deadline = time.monotonic() + 60.0
        while not fired and time.monotonic() < deadline:
            time.sleep(1e-3)
        assert fired == [signal.SIGALRM]
        assert result == 1
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
