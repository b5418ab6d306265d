"""Shared pytest options and hooks.

``--update-golden`` rewrites the committed golden files on purpose. The environment variable
``SYMDYN_TEST_EXPIRE_TIMERS=1`` makes every wall-clock budget in symdyn expire at once, as on
an infinitely slow machine (tests/project/test_portability.py runs the golden and generated-code
checks so, to prove that no result depends on the machine's speed).

The ``decay*`` fixtures are a tiny model file and campaign spec for the Monte-Carlo integrity
and fault tests.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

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


# A small, fast campaign for the montecarlo integrity and fault tests (tests/montecarlo):
# exponential decay, x' = -k x, with an event ``low`` (x falls through 0.1) that the specs
# do not use. Its exact solution is not what those tests check (they check files, signals
# and bits); the model is only cheap to build and to integrate, on the NumPy backend.
DECAY = textwrap.dedent("""\
    import sympy as sp
    from symdyn import Event, Model, OperatingPoint, Parameter, State

    def build():
        x, k = sp.symbols("x k")
        return Model("decay", [State("x")], [], [Parameter("k", 1.0)], [-k * x],
                     operating_points=[OperatingPoint("start", x={"x": 1.0}, u={})],
                     events=[Event("low", x - 0.1, direction=-1)])
    """)

#: dt = 0.01 s to t = 15 s: 1500 RK4 steps a chunk, so that a chunk takes a moment (a run of
#: a few chunks can be interrupted in the middle), and no event: every sample ends no_event.
DECAY_SPEC = textwrap.dedent("""\
    seed = 5

    [simulation]
    dt = 0.01
    t_final = 15.0

    [x0]
    x = { dist = "uniform", low = 0.5, high = 2.0 }

    [params]
    k = { dist = "normal", mean = 1.0, std = 0.05 }
    """)


@pytest.fixture(scope="session")
def decay_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The decay model file and its spec file."""
    folder = tmp_path_factory.mktemp("decay")
    (folder / "decay.py").write_text(DECAY)
    (folder / "decay.toml").write_text(DECAY_SPEC)
    return folder / "decay.py", folder / "decay.toml"


@pytest.fixture(scope="session")
def decay(decay_files):
    from symdyn import load_model

    return load_model(decay_files[0])


@pytest.fixture(scope="session")
def decay_spec(decay_files):
    from symdyn.montecarlo import load_spec

    return load_spec(decay_files[1])


@pytest.fixture(scope="session")
def decay_fast_spec():
    """The decay spec to t = 1 s (100 steps a chunk): for tests that run many campaigns."""
    from symdyn.montecarlo import load_spec

    return load_spec({"seed": 5, "simulation": {"dt": 0.01, "t_final": 1.0},
                      "x0": {"x": {"dist": "uniform", "low": 0.5, "high": 2.0}},
                      "params": {"k": {"dist": "normal", "mean": 1.0, "std": 0.05}}})  # fmt: skip
