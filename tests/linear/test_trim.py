"""Trim: closed-form references (hover, steady forward flight), impossible and infeasible trims.

References: hover thrust m g / 4 (weight shared by four rotors); steady level flight at speed
V with linear drag: tan(theta) = -D V / (m g), sum(T) = sqrt((m g)^2 + (D V)^2) (force
balance in the x-z plane); the point-mass spacecraft's +Z thruster balancing m g.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import symdyn._budget
from symdyn import (
    ModelError,
    SymbolicBudgetExceeded,
    Trim,
    TrimError,
    UnknownMethodError,
    load_model,
    trim,
)


@pytest.fixture(scope="module")
def quad():
    return load_model("quadrotor")


def test_quadrotor_hover_is_solved_symbolically(quad):
    result = trim(quad)
    m, g = quad.symbol("m"), quad.symbol("g")
    assert isinstance(result, Trim) and result.method == "symbolic"
    assert result.expressions == {f"T{i}": m * g / 4 for i in range(1, 5)}
    np.testing.assert_allclose(result.u0, 9.81 / 4, rtol=1e-15)
    assert result.residual <= 1e-14
    other = trim(quad, params={"m": 1.5, "g": 3.71})
    np.testing.assert_allclose(other.u0, 1.5 * 3.71 / 4, rtol=1e-15)


def test_numeric_trim_agrees_with_symbolic(quad):
    result = trim(quad, method="numeric")
    assert result.method == "numeric" and result.expressions is None
    np.testing.assert_allclose(result.u0, 9.81 / 4, rtol=1e-12)


def test_steady_forward_flight_with_a_free_pitch_angle(quad):
    """Level flight at vx = V: the thrust tilts forward to cancel drag."""
    V, D, m, g = 5.0, 0.1, 1.0, 9.81
    rows = [n for n in quad.state_names if n not in ("x", "y", "z")]
    # budget=None: sympy's solve takes ~8 s here, and a verdict must not depend on the machine
    for method in ("symbolic", "numeric"):
        result = trim(quad, x={"vx": V}, free_states=["theta"], rows=rows, method=method,
                      budget=None)  # fmt: skip
        assert result.x["theta"] == pytest.approx(-math.atan(D * V / (m * g)), abs=1e-12)
        assert sum(result.u.values()) == pytest.approx(math.hypot(m * g, D * V), rel=1e-12)
        assert result.x["vx"] == V


def test_position_rows_of_a_moving_vehicle_cannot_vanish(quad):
    with pytest.raises(TrimError, match=r"d\(x\)/dt = 5 does not depend on the unknowns"):
        trim(quad, x={"vx": 5}, free_states=["theta"])
    bike = load_model("bicycle")
    with pytest.raises(TrimError, match=r"d\(x\)/dt = v"):
        trim(bike)
    assert trim(bike, rows=["theta"]).u == {"delta": 0.0}


def test_point_mass_free_thrusters_take_their_lower_bound():
    craft = load_model("point_mass_spacecraft")
    result = trim(craft)
    assert result.u == {"f_xp": 0.0, "f_xm": 0.0, "f_yp": 0.0, "f_ym": 0.0,
                        "f_zp": 9.81, "f_zm": 0.0}  # fmt: skip
    assert set(result.at_lower_bound) == {"f_xm", "f_ym", "f_zm"}
    assert result.expressions["f_zp"] == craft.symbol("m") * craft.symbol("g")


def test_one_sided_thruster_cannot_trim_with_negative_thrust():
    """Only the -Z thruster free: holding against gravity would need f_zm = -m g < 0."""
    craft = load_model("point_mass_spacecraft")
    for method in ("symbolic", "numeric"):
        with pytest.raises(TrimError, match="f_zm = -9.81 < 0"):
            trim(craft, free_inputs=["f_zm"], method=method)


def test_no_trim_exists_for_uniformly_tilted_rotors():
    """All rotors pitched by 0.1 rad: a net -x force at level attitude that no thrusts cancel."""
    tilted = load_model("quadrotor", tilt=(0, 0.1))
    with pytest.raises(TrimError, match="no trim of 'quadrotor' exists"):
        trim(tilted)
    with pytest.raises(TrimError, match="no trim of 'quadrotor' found"):
        trim(tilted, method="numeric")


def test_canted_rotors_trim_matches_the_model_hover():
    a = 0.1
    canted = load_model("quadrotor", tilt=[(a, 0), (0, -a), (-a, 0), (0, a)])
    result = trim(canted)
    np.testing.assert_allclose(result.u0, 9.81 / (4 * math.cos(a)), rtol=1e-14)
    op = result.operating_point("hover")
    assert op.u == canted.operating_point("hover").u


def test_bad_trim_requests(quad):
    with pytest.raises(ModelError, match="no state 'alpha'"):
        trim(quad, free_states=["alpha"])
    with pytest.raises(ModelError, match="no input 'T9'"):
        trim(quad, free_inputs=["T9"])
    with pytest.raises(ModelError, match="rows \\['w'\\]"):
        trim(quad, rows=["w"])
    with pytest.raises(ModelError, match="nothing to trim"):
        trim(quad, free_inputs=[])


def test_auto_chooses_by_structure_not_by_time(quad, monkeypatch):
    """Reference: the structure of f = 0 in the unknowns. Linear (hover: the thrusts) is solved
    by sympy, nonlinear (forward flight: sin and cos of theta) by scipy, whatever the clock
    says; an expired timer raises instead of switching methods."""
    rows = [n for n in quad.state_names if n not in ("x", "y", "z")]
    forward = trim(quad, x={"vx": 5.0}, free_states=["theta"], rows=rows)
    assert forward.method == "numeric" and forward.expressions is None
    assert trim(quad).method == "symbolic"

    def expired(compute, seconds, what, alternative):
        if seconds is None:
            return compute()
        raise SymbolicBudgetExceeded(f"{what} was stopped at its budget of {seconds:g} s")

    monkeypatch.setattr(symdyn._budget, "run_within_budget", expired)
    again = trim(quad, x={"vx": 5.0}, free_states=["theta"], rows=rows)
    assert again.method == "numeric" and again.x == forward.x and again.u == forward.u
    with pytest.raises(SymbolicBudgetExceeded, match="budget of 10 s"):
        trim(quad)  # linear: sympy's, and the guard raises rather than answer otherwise
    assert trim(quad, budget=None).expressions["T1"] == quad.parse("g*m/4")


def test_unknown_trim_method(quad):
    with pytest.raises(UnknownMethodError, match="unknown trim method 'foo'.*auto, symbolic"):
        trim(quad, method="foo")


# ------------------------------------------------------------------ the starting point
def test_a_start_nobody_gave_is_zero_and_said_so(quad):
    """Reference: hover thrust m g / 4 whatever the start (the linear trim is unique)."""
    result = trim(quad)
    inputs = quad.input_names
    assert result.start == dict.fromkeys(inputs, 0.0)
    assert result.start_defaulted == inputs
    assert result.notes == (
        "started T1, T2, T3, T4 from 0: no start given (by at, x or u); the solution is "
        "unique, so the start did not matter",
    )
    np.testing.assert_allclose(result.u0, 9.81 / 4, rtol=1e-15)  # the numbers did not change
    assert "note: started T1, T2, T3, T4 from 0" in result.to_text()


def test_a_start_from_at_or_u_is_recorded_without_a_note(quad):
    hover = trim(quad, "hover")
    assert hover.start == dict.fromkeys(quad.input_names, 9.81 / 4)
    assert hover.start_defaulted == () and hover.notes == ()
    partly = trim(quad, u={"T1": 1.0}, method="numeric")
    assert partly.start == {"T1": 1.0, "T2": 0.0, "T3": 0.0, "T4": 0.0}
    assert partly.start_defaulted == ("T2", "T3", "T4")
    assert partly.notes == ("started T2, T3, T4 from 0: no start given (by at, x or u)",)
    np.testing.assert_allclose(partly.u0, 9.81 / 4, rtol=1e-12)
    free_pitch = trim(quad, x={"theta": 0.0}, free_states=["theta"], method="numeric")
    assert list(free_pitch.start) == ["theta", *quad.input_names]
    assert free_pitch.start_defaulted == quad.input_names  # theta's 0 was given by x


def test_the_start_picks_the_root_of_a_nonlinear_trim():
    """x' = u^2 - 1: roots u = +-1; the numeric search goes to the one its start leads to, and
    a trim from the default start (0, between the roots) says that it started there."""
    import sympy as sp

    from symdyn import Input, Model, State

    x, u = sp.symbols("x u")
    model = Model("roots", [State("x", "m")], [Input("u", "N")], [], [u**2 - 1])
    assert trim(model, u={"u": 2.0}).u == {"u": pytest.approx(1.0, abs=1e-12)}
    low = trim(model, u={"u": -0.5})
    assert low.u == {"u": pytest.approx(-1.0, abs=1e-12)}
    assert low.start == {"u": -0.5} and low.notes == ()
    default = trim(model)
    assert abs(default.u["u"]) == pytest.approx(1.0, abs=1e-12)
    assert default.start == {"u": 0.0} and default.start_defaulted == ("u",)
    assert default.notes == ("started u from 0: no start given (by at, x or u)",)


def test_trim_renders_as_json_and_html(quad):
    import json

    result = trim(quad)
    data = json.loads(json.dumps(result.to_dict()))
    assert data["u"] == dict(result.u) and data["x"] == dict(result.x)
    assert data["start"] == dict.fromkeys(quad.input_names, 0.0)
    assert data["expressions"]["T1"] == "g*m/4" and data["units"]["T1"] == "N"
    assert data["notes"] == list(result.notes) and data["unknowns"] == list(quad.input_names)
    page = result._repr_html_()
    assert page.startswith('<div class="symdyn symdyn-trim">')
    assert "<caption>states</caption>" in page and "<caption>inputs</caption>" in page
    assert "<td>T1</td><td>2.4525</td><td>N</td><td>0 (default)</td>" in page
    assert "<td>vx</td><td>0</td><td>m/s</td><td>fixed</td>" in page
    assert "residual max|f| = 0" in page and "note: started T1, T2, T3, T4 from 0" in page
