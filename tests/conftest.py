"""Shared pytest options and hooks.

``--update-golden`` rewrites the committed golden files on purpose. The environment variable
``SYMDYN_TEST_EXPIRE_TIMERS=1`` makes every wall-clock budget in symdyn expire at once, as on
an infinitely slow machine (tests/project/test_portability.py runs the golden and generated-code
checks so, to prove that no result depends on the machine's speed).
"""

from __future__ import annotations

import os

import pytest

#: The environment variable that makes every budget expire at once.
EXPIRE_TIMERS = "SYMDYN_TEST_EXPIRE_TIMERS"


def pytest_configure(config: pytest.Config) -> None:
    if os.environ.get(EXPIRE_TIMERS) != "1":
        return
    import symdyn._budget
    from symdyn.errors import SymbolicBudgetExceeded

    def expired(compute, seconds, what, numeric_alternative):
        if seconds is None:  # no limit asked for: nothing to expire
            return compute()
        raise SymbolicBudgetExceeded(
            f"{what} was stopped at its budget of {seconds:g} s ({EXPIRE_TIMERS}=1)"
        )

    symdyn._budget.run_within_budget = expired


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-golden",
        action="store_true",
        default=False,
        help="rewrite tests/golden/* from the current code instead of comparing with them",
    )


@pytest.fixture
def update_golden(request: pytest.FixtureRequest) -> bool:
    return bool(request.config.getoption("--update-golden"))
