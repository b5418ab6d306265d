"""The lecture's models, built from the core, against the lecture's equations.

References: the equations on the lecture's slides (point-mass spacecraft, kinematic bicycle,
double integrator, steering conversions), typed in below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from symdyn import (
    SingularityError,
    curvature_to_steering,
    curvature_to_turn_rate,
    load_model,
    steering_to_curvature,
    steering_to_turn_rate,
    turn_rate_to_curvature,
    turn_rate_to_steering,
)


def is_zero(m: sp.Matrix) -> bool:
    return sp.simplify(m) == sp.zeros(*m.shape)


def test_point_mass_spacecraft_equals_lecture():
    """x' = [xdot, ydot, zdot, 0, 0, 0] + 1/m [0, 0, 0, fx+ - fx-, fy+ - fy-, fz+ - fz- - m g]."""
    model = load_model("point_mass_spacecraft")
    assert model.state_names == ("x", "y", "z", "xdot", "ydot", "zdot")
    assert model.input_names == ("f_xp", "f_xm", "f_yp", "f_ym", "f_zp", "f_zm")
    s = model.namespace
    xd, yd, zd, m, g = (s[n] for n in ("xdot", "ydot", "zdot", "m", "g"))
    fxp, fxm, fyp, fym, fzp, fzm = (s[n] for n in model.input_names)
    lecture = (
        sp.Matrix([xd, yd, zd, 0, 0, 0])
        + sp.Matrix([0, 0, 0, fxp - fxm, fyp - fym, fzp - fzm - m * g]) / m
    )
    assert is_zero(model.f - lecture)


def test_point_mass_thrusters_are_one_sided():
    model = load_model("point_mass_spacecraft")
    lower, upper = model.input_bounds()
    assert lower.tolist() == [0.0] * 6
    assert np.isinf(upper).all()
    lower, upper = load_model("point_mass_spacecraft", max_thrust=5.0).input_bounds()
    assert upper.tolist() == [5.0] * 6


def test_point_mass_is_lti_superposition_holds():
    """f is affine in (x, u): f(a x1 + b x2, a u1 + b u2) = a f1 + b f2 + (1 - a - b) f(0, 0)."""
    model = load_model("point_mass_spacecraft")
    rng = np.random.default_rng(0)
    x1, x2 = rng.normal(size=(2, 6))
    u1, u2 = rng.uniform(0, 3, size=(2, 6))
    a, b = 0.3, 1.7
    lhs = model.evaluate(a * x1 + b * x2, a * u1 + b * u2)
    f0 = model.evaluate(np.zeros(6), np.zeros(6))
    rhs = a * model.evaluate(x1, u1) + b * model.evaluate(x2, u2) + (1 - a - b) * f0
    np.testing.assert_allclose(lhs, rhs, rtol=1e-13, atol=1e-13)


def test_point_mass_hover_balances_gravity():
    model = load_model("point_mass_spacecraft")
    x0, u0 = model.operating_point_values("hover", {"m": 2.5})
    assert u0[4] == pytest.approx(2.5 * 9.81)
    np.testing.assert_allclose(model.evaluate(x0, u0, {"m": 2.5}), 0.0, atol=1e-14)


def test_bicycle_equals_lecture():
    """x' = v cos(theta), y' = v sin(theta), theta' = v/L tan(delta)."""
    model = load_model("bicycle")
    s = model.namespace
    v, L, theta, delta = s["v"], s["L"], s["theta"], s["delta"]
    lecture = sp.Matrix([v * sp.cos(theta), v * sp.sin(theta), v / L * sp.tan(delta)])
    assert is_zero(model.f - lecture)


@pytest.mark.parametrize(
    ("choice", "name", "rate"),
    [("turn_rate", "omega", lambda u, v, L: u), ("curvature", "kappa", lambda u, v, L: v * u)],
)
def test_bicycle_alternative_inputs(choice, name, rate):
    model = load_model("bicycle", input=choice)
    assert model.input_names == (name,)
    s = model.namespace
    assert sp.simplify(model.f[2] - rate(s[name], s["v"], s["L"])) == 0


def test_steering_conversions_round_trip_both_directions():
    """The lecture's conversions: theta' = v tan(delta) / L, kappa = tan(delta) / L."""
    v, L = 2.0, 1.5
    for delta in np.linspace(-1.4, 1.4, 9):
        rate = float(steering_to_turn_rate(delta, v, L))
        kappa = float(steering_to_curvature(delta, L))
        assert rate == pytest.approx(v * math.tan(delta) / L, rel=1e-14, abs=1e-15)
        assert kappa == pytest.approx(math.tan(delta) / L, rel=1e-14, abs=1e-15)
        assert float(turn_rate_to_steering(rate, v, L)) == pytest.approx(delta, abs=1e-14)
        assert float(curvature_to_steering(kappa, L)) == pytest.approx(delta, abs=1e-14)
        assert float(turn_rate_to_curvature(rate, v)) == pytest.approx(kappa, rel=1e-14, abs=1e-15)
        assert float(curvature_to_turn_rate(kappa, v)) == pytest.approx(rate, rel=1e-14, abs=1e-15)
    d, vs, Ls = sp.symbols("delta v L")
    assert sp.simplify(turn_rate_to_curvature(steering_to_turn_rate(d, vs, Ls), vs)
                       - steering_to_curvature(d, Ls)) == 0  # fmt: skip


def test_steering_conversions_refuse_singular_points():
    with pytest.raises(SingularityError, match="v = 0"):
        turn_rate_to_steering(0.1, 0.0, 1.0)
    with pytest.raises(SingularityError, match="v = 0"):
        turn_rate_to_curvature(0.1, 0)
    with pytest.raises(SingularityError, match="tan"):
        steering_to_turn_rate(sp.pi / 2, 1.0, 1.0)


def test_bicycle_steering_singularity_in_evaluation():
    model = load_model("bicycle")
    with pytest.raises(SingularityError, match="delta"):
        model.evaluate([0.0, 0.0, 0.0], [math.pi / 2])
    assert np.isfinite(model.evaluate([0.0, 0.0, 0.0], [1.5])).all()


def test_double_integrator_equals_lecture():
    """m x'' = u: d/dt [x, v] = [[0, 1], [0, 0]] [x, v] + [0, 1/m] u."""
    model = load_model("double_integrator")
    assert model.state_names == ("x", "v") and model.input_names == ("u",)
    s = model.namespace
    A = sp.Matrix([[0, 1], [0, 0]])
    B = sp.Matrix([0, 1 / s["m"]])
    lecture = A * sp.Matrix([s["x"], s["v"]]) + B * s["u"]
    assert is_zero(model.f - lecture)


def test_quadrotor_layout_and_defaults():
    model = load_model("quadrotor")
    assert model.state_names == (
        "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
    )  # fmt: skip
    assert model.input_names == ("T1", "T2", "T3", "T4")
    assert model.defaults == {
        "m": 1.0, "g": 9.81, "l": 0.2, "k": 0.02, "Ix": 0.01, "Iy": 0.01, "Iz": 0.02, "D": 0.1,
    }  # fmt: skip
    lower, _ = model.input_bounds()
    assert lower.tolist() == [0.0] * 4
