"""symdyn.checks: the one implementation of the scalar validators, and a guard that it stays one."""

from __future__ import annotations

import ast
import math
import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn.checks import count, finite_real, positive_real, symbolic_time_step, time_step
from symdyn.errors import (
    CampaignError,
    DispersionError,
    NonFiniteError,
    NonFiniteTimeStepError,
    ParameterError,
    ShapeError,
    TimeStepError,
)

NOT_NUMBERS = ["0.1", "", None, [0.1], (0.1,), np.array([0.1]), 0.1j, sp.Symbol("h"), object()]
BOOLS = [True, False, np.bool_(True), np.array(True)]
NUMERIC = [
    (0.25, 0.25),
    (2, 2.0),
    (np.float64(0.5), 0.5),
    (np.float32(0.5), 0.5),
    (np.int64(3), 3.0),
    (np.array(0.5), 0.5),
    (np.array(4, dtype=np.int32), 4.0),
    (Fraction(1, 4), 0.25),
    (sp.Rational(1, 20), 0.05),
    (sp.Float(0.5), 0.5),
]


# -------------------------------------------------------------------------------- time_step


@pytest.mark.parametrize(("value", "expected"), NUMERIC)
def test_time_step_accepts_numbers_numpy_scalars_0d_arrays_and_sympy_numbers(value, expected):
    out = time_step(value)
    assert type(out) is float and out == expected


@pytest.mark.parametrize("bad", [0, 0.0, -0.0, -1e-3, -np.float64(2), sp.Integer(-1)])
def test_time_step_refuses_non_positive(bad):
    with pytest.raises(TimeStepError, match=r"^dt must be a finite number > 0, got "):
        time_step(bad)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan"), sp.oo, sp.nan,
                                 sp.zoo, np.array(np.inf), 10**400])  # fmt: skip
def test_time_step_refuses_non_finite_as_both_error_types(bad):
    with pytest.raises(NonFiniteTimeStepError, match=r"^dt must be a finite number > 0") as info:
        time_step(bad)
    assert isinstance(info.value, TimeStepError) and isinstance(info.value, NonFiniteError)


@pytest.mark.parametrize("bad", NOT_NUMBERS + BOOLS)
def test_time_step_refuses_non_numbers_and_bools(bad):
    with pytest.raises(TimeStepError, match=r"^dt must be a real number of seconds, got "):
        time_step(bad)


def test_time_step_name_and_error_are_the_callers():
    with pytest.raises(DispersionError, match=r"^simulation\.dt must be a finite number > 0"):
        time_step(math.nan, name="simulation.dt", error=DispersionError)
    with pytest.raises(DispersionError, match=r"^simulation\.dt must be a real number"):
        time_step("0.1", name="simulation.dt", error=DispersionError)


def test_time_step_is_the_one_behind_every_entry_point():
    from symdyn.linear.discretize import discretize
    from symdyn.simulation.integrators import get_stepper, integrate_fixed

    A, B = np.zeros((1, 1)), np.ones((1, 1))
    entries = [
        lambda dt: discretize(A, B, dt),
        lambda dt: integrate_fixed(get_stepper("rk4"), lambda t, x: -x, 0.0, [1.0], dt, 1),
        lambda dt: symdyn.simulate(symdyn.load_model("double_integrator"), None, [0.0],
                                   t_final=1.0, dt=dt),
    ]  # fmt: skip
    for entry in entries:
        for bad, message in ((0.0, "finite number > 0"), (math.nan, "finite number > 0"),
                             (True, "real number of seconds")):  # fmt: skip
            with pytest.raises(TimeStepError, match=f"dt must be a {message}"):
                entry(bad)


# -------------------------------------------------------------------------------- symbolic


def test_symbolic_time_step_keeps_symbols_and_numbers():
    h = sp.Symbol("h")
    assert symbolic_time_step(h) == h
    assert symbolic_time_step(sp.Symbol("h", positive=True) * 2).is_positive
    assert symbolic_time_step(0.5) == sp.Float(0.5)
    assert symbolic_time_step(sp.Rational(1, 3)) == sp.Rational(1, 3)


@pytest.mark.parametrize("bad", [0, -1, sp.Symbol("h", negative=True), sp.I])
def test_symbolic_time_step_refuses_known_non_positive(bad):
    with pytest.raises(TimeStepError, match="dt must be positive, got .*known not to be positive"):
        symbolic_time_step(bad)


@pytest.mark.parametrize("bad", [sp.oo, sp.nan, math.inf])
def test_symbolic_time_step_refuses_non_finite(bad):
    with pytest.raises(NonFiniteTimeStepError, match="dt must be finite"):
        symbolic_time_step(bad)


@pytest.mark.parametrize("bad", ["h", sp.Matrix([1])])
def test_symbolic_time_step_refuses_strings_and_matrices(bad):
    with pytest.raises(TimeStepError, match="dt must be a (sympy|scalar) expression"):
        symbolic_time_step(bad)


# -------------------------------------------------------------------------------- finite_real


@pytest.mark.parametrize(("value", "expected"), [*NUMERIC, (0, 0.0), (-2.5, -2.5)])
def test_finite_real_accepts_any_real_number(value, expected):
    out = finite_real(value, "t0")
    assert type(out) is float and out == expected


@pytest.mark.parametrize("bad", [math.nan, -math.inf, np.float32("inf"), sp.oo, np.array(np.nan)])
def test_finite_real_refuses_non_finite(bad):
    with pytest.raises(NonFiniteError, match=r"^t0 must be a finite real number, got "):
        finite_real(bad, "t0")


@pytest.mark.parametrize("bad", NOT_NUMBERS + BOOLS)
def test_finite_real_refuses_non_numbers(bad):
    with pytest.raises(NonFiniteError, match=r"^t0 must be a finite real number, got "):
        finite_real(bad, "t0")
    with pytest.raises(ShapeError, match="t0 must be a finite real number"):
        finite_real(bad, "t0", type_error=ShapeError)


def test_finite_real_error_choice():
    with pytest.raises(DispersionError):
        finite_real(math.nan, "mean", error=DispersionError)
    with pytest.raises(NonFiniteError):  # type_error is for non-numbers only
        finite_real(math.nan, "k", type_error=CampaignError)


# -------------------------------------------------------------------------------- positive_real


def test_positive_real():
    assert positive_real(np.float32(0.5), "tol", error=ParameterError) == 0.5
    for bad in (0, -1.0, math.nan, math.inf, True, "1e-9"):
        with pytest.raises(ParameterError, match="^tol must be a (finite number > 0|real number)"):
            positive_real(bad, "tol", error=ParameterError)
    with pytest.raises(NonFiniteError):
        positive_real(math.nan, "tol", error=ParameterError, nonfinite_error=NonFiniteError)


# -------------------------------------------------------------------------------- count


@pytest.mark.parametrize("value", [1, 7, np.int64(3), np.uint8(2), np.int32(1)])
def test_count_accepts_integer_types(value):
    out = count(value, "n", error=CampaignError)
    assert type(out) is int and out == int(value)


@pytest.mark.parametrize("bad", [0, -4, 2.0, 1.5, math.nan, "3", None, np.array(3), *BOOLS])
def test_count_refuses_the_rest(bad):
    with pytest.raises(CampaignError, match=r"^n must be an integer >= 1, got "):
        count(bad, "n", error=CampaignError)


def test_count_minimum():
    assert count(0, "start", error=ValueError, minimum=0) == 0
    assert count(-5, "start", error=ValueError, minimum=None) == -5
    with pytest.raises(ValueError, match="^start must be an integer, got 0.5"):
        count(0.5, "start", error=ValueError, minimum=None)
    with pytest.raises(ValueError, match="^k must be an integer >= 2, got 1"):
        count(1, "k", error=ValueError, minimum=2)


# ---------------------------------------------------------------------- one implementation

PACKAGE = Path(symdyn.__file__).parent
#: A time-step message written out by hand: what symdyn.checks alone should say.
DT_MESSAGE = re.compile(
    r"\b(dt|time step) must be (a (finite|real|positive)|positive|finite|> ?0|>= ?0)"
)
#: (file, function) that may raise a time-step error of their own: a rule checks.py cannot know
#: (``time_grid``: t_final a whole number of steps of dt).
OWN_TIME_STEP_RULES = {("simulation/simulate.py", "time_grid")}


def _string_parts(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            yield node.lineno, node.value


def _sources():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel != "checks.py":
            yield rel, ast.parse(path.read_text(encoding="utf-8"), filename=rel)


def test_no_hand_written_time_step_message_outside_checks():
    found = [
        f"{rel}:{line}: {text!r}"
        for rel, tree in _sources()
        for line, text in _string_parts(tree)
        if DT_MESSAGE.search(text)
    ]
    assert not found, "validate dt with symdyn.checks.time_step instead:\n" + "\n".join(found)


def test_no_time_step_error_raised_outside_checks():
    found = []
    for rel, tree in _sources():
        for func in ast.walk(tree):
            if not isinstance(func, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(func):
                if (
                    isinstance(node, ast.Raise)
                    and isinstance(node.exc, ast.Call)
                    and isinstance(node.exc.func, ast.Name)
                    and node.exc.func.id in {"TimeStepError", "NonFiniteTimeStepError"}
                    and (rel, func.name) not in OWN_TIME_STEP_RULES
                ):
                    found.append(f"{rel}:{node.lineno} in {func.name}")
    assert not found, "validate dt with symdyn.checks.time_step instead:\n" + "\n".join(found)


def test_the_guard_sees_a_hand_written_check():
    tree = ast.parse('def f(dt):\n    raise TimeStepError(f"dt must be positive, got {dt}")\n')
    assert any(DT_MESSAGE.search(text) for _, text in _string_parts(tree))
