"""Linearisation-accuracy regression: error scaling, validity envelope, golden files.

References: the exact Taylor order of the remainder along each direction (from sympy), the
closed-form envelopes of the small-angle approximations (cos(theta) ~ 1, sin(phi) ~ phi,
tan(delta) ~ delta off by 1 %, solved here with scipy's brentq), and the committed golden
files in tests/golden/linearization, regenerated only with ``pytest --update-golden``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import symdyn.linear.accuracy
from symdyn import list_models, load_model
from symdyn.linear.accuracy import compare_to_golden, linearization_accuracy

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "linearization"
CASES = [
    (info.name, op.name) for info in list_models() for op in load_model(info.name).operating_points
]


@pytest.mark.parametrize(("name", "point"), CASES)
def test_regression_against_golden(name, point, update_golden):
    report = linearization_accuracy(load_model(name), point)
    path = GOLDEN / f"{name}-{point}.json"
    if update_golden:
        path.write_text(json.dumps(report.to_dict(), indent=2) + "\n")
        pytest.skip(f"rewrote {path.name}")
    assert path.exists(), f"no golden file {path}: run pytest --update-golden once"
    problems = compare_to_golden(report, json.loads(path.read_text()))
    assert not problems, "\n".join(problems)


def test_every_golden_file_has_its_operating_point():
    """A golden file whose operating point vanished (the quadrotor's hover, once lost to a
    5 s timer) would otherwise drop out of the parametrisation above unnoticed."""
    committed = sorted(path.stem for path in GOLDEN.glob("*.json"))
    assert committed == sorted(f"{name}-{point}" for name, point in CASES)


@pytest.mark.parametrize(("name", "point"), CASES)
def test_error_is_second_order_where_the_model_is_nonlinear(name, point):
    report = linearization_accuracy(load_model(name), point)
    for d in report.directions:
        if d.expected_order is not None:
            assert abs(d.slope - d.expected_order) <= 0.2, d
        if d.response_slope is not None and report.equilibrium:
            assert abs(d.response_slope - 2.0) <= 0.2, d


def test_linear_models_are_exact_in_every_direction():
    for name, point in (("point_mass_spacecraft", "hover"), ("double_integrator", "rest")):
        report = linearization_accuracy(load_model(name), point)
        assert all(d.expected_order is None and d.response_slope is None for d in report.directions)
        assert all(math.isinf(d.envelope) for d in report.directions)


def test_bicycle_small_angle_envelope_matches_closed_form():
    """theta: x' = v cos(theta) vs v, off by 1 % of v cos(theta) at cos(theta) = 1/1.01;
    delta: theta' = v tan(delta)/L vs v delta/L, 1 % at delta = 0.99 tan(delta)."""
    report = linearization_accuracy(load_model("bicycle"), "straight", threshold=0.01)
    by_name = {d.name: d for d in report.directions}
    assert by_name["theta"].envelope == pytest.approx(math.acos(1 / 1.01), rel=1e-9)
    assert by_name["theta"].limiting == "x"
    delta_star = brentq(lambda d: (math.tan(d) - d) - 0.01 * math.tan(d), 1e-3, 1.0, xtol=1e-15)
    assert by_name["delta"].envelope == pytest.approx(delta_star, rel=1e-9)
    assert by_name["delta"].limiting == "theta"
    # tan(delta) - delta = delta^3/3 + ...: the remainder is third order along delta
    assert by_name["delta"].expected_order == 3 and by_name["theta"].expected_order == 2


def test_quadrotor_roll_envelope_and_uncaptured_vertical_acceleration():
    """vy' = g sin(phi) vs g phi: 1 % at phi = 1.01 sin(phi); vz' = g (1 - cos(phi)) is not
    moved at first order, so it is listed as uncaptured rather than ending the envelope."""
    report = linearization_accuracy(load_model("quadrotor"), "hover")
    roll = next(d for d in report.directions if d.name == "phi")
    phi_star = brentq(lambda p: (p - math.sin(p)) - 0.01 * math.sin(p), 1e-3, 1.0, xtol=1e-15)
    assert roll.envelope == pytest.approx(phi_star, rel=1e-9)
    assert roll.limiting == "vy" and roll.uncaptured == ("vz",)
    thrust = next(d for d in report.directions if d.name == "T1")
    assert thrust.expected_order is None  # f is linear in T1 alone at level attitude ...
    assert thrust.response_slope == pytest.approx(2.0, abs=0.2)  # ... the response is not


def test_a_worse_linearisation_fails_the_golden_comparison():
    report = linearization_accuracy(load_model("bicycle"), "straight")
    golden = json.loads((GOLDEN / "bicycle-straight.json").read_text())
    assert compare_to_golden(report, golden) == []
    # 10x the error plus 10x its noise floor: what a dropped term does, far beyond a libm's ulps
    worse = dataclasses.replace(
        report,
        directions=tuple(
            dataclasses.replace(
                d,
                error_at_reference=10 * (d.error_at_reference + d.error_noise),
                envelope=0.5 * d.envelope,
                response_error=10 * (d.response_error + d.response_noise),
            )  # fmt: skip
            for d in report.directions
        ),
    )
    problems = compare_to_golden(worse, golden)
    assert any("error" in p and "exceeds golden" in p for p in problems)
    assert any("envelope" in p and "below golden" in p for p in problems)
    assert any("response error" in p for p in problems)


def test_noise_level_differences_pass_the_golden_comparison():
    """The case that failed on a second machine: mars_entry's h response error 9.486e-10 against
    a golden 9.404e-10, and an exact direction's remainder of one ulp of 5800 against another
    ulp. Both are noise by the code's own classification, so they pass; every golden file
    states its tolerances."""
    golden = json.loads((GOLDEN / "mars_entry-entry.json").read_text())
    assert golden["tolerances"] == dict(symdyn.linear.accuracy.TOLERANCES)
    g = {d["name"]: d for d in golden["directions"]}
    report = linearization_accuracy(load_model("mars_entry"), "entry")
    noisier = dataclasses.replace(
        report,
        directions=tuple(
            dataclasses.replace(
                d,
                error_at_reference=g[d.name]["error_at_reference"] + 2 * math.ulp(5800.0),
                response_error=g[d.name]["response_error"] * 1.01,
            )
            if d.expected_order is None
            else d
            for d in report.directions
        ),
    )
    assert compare_to_golden(noisier, golden) == []


@pytest.mark.parametrize(
    ("name", "point", "row", "column"),
    [("bicycle", "straight", "y", "theta"), ("quadrotor", "hover", "vy", "phi"),
     ("mars_entry", "entry", "gamma", "V")],
)  # fmt: skip
def test_a_wrong_sign_in_A_fails_the_golden_comparison(name, point, row, column, monkeypatch):
    """Mutation test: the golden check must catch a real regression (one entry of A with the
    wrong sign) on every model, whatever headroom it leaves for noise."""
    model = load_model(name)
    i, j = model.state_names.index(row), model.state_names.index(column)
    exact = symdyn.linear.accuracy.linearize

    def wrong(*args, **kwargs):
        lin = exact(*args, **kwargs)
        A = np.array(lin.A, dtype=float)
        assert A[i, j] != 0
        A[i, j] = -A[i, j]
        return dataclasses.replace(lin, A=A)

    monkeypatch.setattr(symdyn.linear.accuracy, "linearize", wrong)
    report = linearization_accuracy(model, point, directions=[column])
    golden = json.loads((GOLDEN / f"{name}-{point}.json").read_text())
    golden["directions"] = [d for d in golden["directions"] if d["name"] == column]
    problems = compare_to_golden(report, golden)
    assert any(f"direction {column}: error" in p for p in problems), problems


def test_bad_accuracy_requests():
    with pytest.raises(ValueError, match="threshold"):
        linearization_accuracy(load_model("bicycle"), "straight", threshold=1.5)
    with pytest.raises(ValueError, match="unknown directions \\['w'\\]"):
        linearization_accuracy(load_model("bicycle"), "straight", directions=["w"])
