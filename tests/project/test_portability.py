"""Same inputs, same outputs, same verdicts on every machine, fast or slow, with any thread count.

No wall-clock budget may decide what symdyn generates, commits, returns or tests: where an
exact computation might be slow, the choice is made by structure (exact exponentials by the
blocks of the matrix, the C target's ZOH by the block structure of Van Loan's matrix, the
quadrotor's hover by 50-digit rank tests, trim by whether the equations are linear in the
unknowns). These tests prove it by making every remaining timer expire at once
(``SYMDYN_TEST_EXPIRE_TIMERS=1``, see conftest.py), which is what a machine infinitely slower
than this one would see, and by running the golden and generated-code checks with one and
with two BLAS/OpenMP threads.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp
from conftest import EXPIRE_TIMERS

import symdyn
import symdyn._budget
from symdyn import NoClosedFormError, SymbolicBudgetExceeded, load_model

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "linearization"

#: The checks whose verdicts must not depend on the machine's speed or thread count: the
#: linearisation goldens (and that each golden file still has its operating point), the
#: Monte-Carlo footprint golden, and the switch itself ...
NUMERIC_CHECKS = (
    "tests/linear/test_accuracy.py::test_regression_against_golden",
    "tests/linear/test_accuracy.py::test_every_golden_file_has_its_operating_point",
    "tests/montecarlo/test_montecarlo_runner.py::test_footprint_statistics_regression",
    "tests/project/test_portability.py::test_the_expiry_switch",
)
#: ... and every target's generated code, which is symbolic (no BLAS, no threads): checked once.
GENERATION_CHECKS = ("tests/cli/test_cli_generate.py::test_committed_generated_code_is_fresh",)


@pytest.fixture
def expired(monkeypatch):
    """Every budget expires at once, in this process."""

    def run(compute, seconds, what, numeric_alternative):
        if seconds is None:
            return compute()
        raise SymbolicBudgetExceeded(f"{what} was stopped at its budget of {seconds:g} s")

    monkeypatch.setattr(symdyn._budget, "run_within_budget", run)


def test_the_expiry_switch():
    """With SYMDYN_TEST_EXPIRE_TIMERS=1 (the subprocesses below) a budget of an hour expires at
    once; without it, budgets are symdyn's own and a quick exact response completes. (The
    budgets left are lti_response's, for sympy's integrals of an input, and trim's.)"""
    A, B, t = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1]), sp.Symbol("t")
    expected = sp.Matrix([t**2 / 2, t])  # the double integrator's unit-force response
    if os.environ.get(EXPIRE_TIMERS) == "1":
        with pytest.raises(SymbolicBudgetExceeded, match=EXPIRE_TIMERS):
            symdyn.lti_response(A, B, [0, 0], 1, t, budget=3600)
    else:
        assert symdyn.lti_response(A, B, [0, 0], 1, t, budget=3600) == expected
    assert symdyn.lti_response(A, B, [0, 0], 1, t, budget=None) == expected


def test_exact_exponentials_never_consult_a_timer(monkeypatch):
    """expm_symbolic, expm_plan and the exact ZOH and FOH give the same results with every
    timer expired as without (the lecture's bicycle, a symbolic rotation, a rational
    oscillator's FOH, the 12x12 hover), and refuse a dense symbolic 5x5 the same way: no timer
    is ever started (the guard is replaced by one that records any call and expires)."""
    t, w = sp.Symbol("t"), sp.Symbol("w")
    dt = sp.Symbol("dt", positive=True)
    hover = symdyn.linearize_symbolic(load_model("quadrotor"), "hover")
    oscillator = sp.Matrix([[0, 1], [-4, -sp.Rational(1, 5)]])
    dense = sp.Matrix(5, 5, lambda i, j: sp.Symbol(f"a{i}{j}"))

    def results() -> list:
        out = [
            symdyn.expm_symbolic(sp.Matrix([[0, w], [0, 0]]), t),
            symdyn.expm_symbolic(sp.Matrix([[0, -w], [w, 0]]), t),
            symdyn.expm_plan(hover.A),
            symdyn.discretize_symbolic(oscillator, sp.Matrix([0, 1]), dt, "foh").Bd1,
            symdyn.discretize_linearization(hover, dt).Ad,
        ]
        try:
            symdyn.expm_symbolic(dense, t)
        except NoClosedFormError as exc:  # NoStructuralRuleError, before any work
            out.append(str(exc))
        return out

    before = results()
    calls = []

    def expired(compute, seconds, what, numeric_alternative):
        calls.append(what)
        raise SymbolicBudgetExceeded(f"{what} was stopped at its budget of {seconds} s")

    monkeypatch.setattr(symdyn._budget, "run_within_budget", expired)
    assert results() == before
    assert calls == []
    assert "coupled in a cycle" in before[-1]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("threads", "checks"),
    [(1, NUMERIC_CHECKS + GENERATION_CHECKS), (2, NUMERIC_CHECKS)],
    ids=["1-thread", "2-threads"],
)
def test_verdicts_with_every_timer_expired(threads, checks):
    """The golden and generated-code checks pass with every budget expired at once and with
    ``threads`` BLAS/OpenMP threads: a verdict that depends on the machine fails here first."""
    env = {**os.environ, EXPIRE_TIMERS: "1", "PYTHONHASHSEED": str(threads)}
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                 "BLIS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):  # fmt: skip
        env[name] = str(threads)
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o",
               "addopts=", *checks]  # fmt: skip
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr[-2000:]
    assert " passed" in result.stdout and "skipped" not in result.stdout, result.stdout[-2000:]


def test_expired_timers_change_no_operating_point(expired):
    """Every built-in model keeps its operating points, with the same values, when every
    budget expires (the quadrotor's hover used to vanish after 5 s of sympy)."""
    for info in symdyn.list_models():
        model = load_model(info.name)
        names = {p.name for p in model.operating_points}
        golden = {f.stem.split("-", 1)[1] for f in GOLDEN.glob(f"{info.name}-*.json")}
        assert names == golden, info.name
    quad = load_model("quadrotor")
    assert dict(quad.operating_points[0].u) == {f"T{i}": quad.parse("g*m/4") for i in (1, 2, 3, 4)}


def test_no_wall_clock_budget_in_the_models():
    """The model files use only public API and decide by structure: no budget, no timer."""
    for path in sorted((ROOT / "models").glob("*.py")):
        text = path.read_text(encoding="utf-8")
        for word in ("budget", "_budget", "time.", "signal."):
            assert word not in text, f"{path.name} mentions {word!r}"
        assert "symdyn._" not in text, f"{path.name} imports private symdyn API"


@pytest.mark.parametrize(
    "tilt",
    [[(0, 0.1), (-0.1, 0), (0, -0.1), (0.1, 0)], [(0, -0.1), (0.1, 0), (0, 0.1), (-0.1, 0)]],
    ids=["canted-out", "canted-in"],
)
def test_hover_of_canted_rotors_is_found_in_closed_form(tilt):
    """Reference: four rotors canted by a = 0.1 rad about their arms (outward or inward) keep
    their horizontal forces and moments in balance, so the vertical balance alone fixes
    4 T cos(a) = m g: T = m g / (4 cos a)."""
    model = load_model("quadrotor", tilt=tilt)
    (hover,) = model.operating_points
    expected = model.parse("g*m") / (4 * sp.cos(sp.Rational(1, 10)))
    assert all(sp.simplify(v - expected) == 0 for v in hover.u.values())
    f = model.evaluate(*model.operating_point_values("hover"))
    assert max(abs(v) for v in f) <= 1e-12 * 9.81  # rounding of m g: an equilibrium


def test_an_irregular_tilt_has_no_level_hover_and_says_so_quickly(expired):
    """Four different tilts: no thrusts hold the vehicle level and at rest. Decided by the
    rank and consistency tests (deterministic 50-digit arithmetic), where sympy's linsolve
    ran for minutes; bounded in work, not in time: the test runs with every timer expired."""
    tilt = [(0.13, 0.02), (0.07, 0.11), (-0.05, 0.3), (0.2, -0.17)]
    model = load_model("quadrotor", layout="x", tilt=tilt)
    assert model.operating_points == ()
    with pytest.raises(symdyn.TrimError):
        symdyn.trim(model, method="numeric")  # level at rest: infeasible, it says so


def test_the_c_zoh_is_decided_by_structure(expired):
    """mars_entry's ZOH has no closed form by structure (a cycle h -> V -> gamma -> h), the
    quadrotor's has one (triangular after a permutation); neither depends on a timer."""
    from symdyn.codegen.targets.c.zoh import symbolic_zoh

    mars = symbolic_zoh(load_model("mars_entry"))
    assert mars.zoh is None and "cycle" in mars.why_series and mars.offset
    quad = symbolic_zoh(load_model("quadrotor"))
    assert quad.zoh is not None and not quad.offset
    values = {sp.Symbol(k): v for k, v in load_model("quadrotor").defaults.items()}
    Ad = quad.zoh.Ad.subs({**values, sp.Symbol("dt", positive=True): 0.1})
    assert math.isclose(float(Ad[0, 3]), (1 - math.exp(-0.1 * 0.1)) / 0.1, rel_tol=1e-12)
