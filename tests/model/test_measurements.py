"""Measurements declared in a model: checked at declaration, and h, H, D and R derived.

References: sympy's own differentiation of the readings written out here (a range from the
origin), the covariance diag(sigma^2) by hand, and for the built-in quadrotor's sensors the
observability rank of its hover discretisation (symdyn.observability, a PBH test) against
what the physics says: yaw enters nothing at hover, so only a yaw reading makes it seen.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

from symdyn import Input, Measurement, Model, Parameter, State, load_model
from symdyn.cli import main
from symdyn.errors import ModelError, UndeclaredSymbolError
from symdyn.model.measurements import measurement_set

x, y, v, u, m, s = sp.symbols("x y v u m s")


def planar(*measurements: Measurement, **changes) -> Model:
    fields = dict(
        name="planar", states=[State("x", "m"), State("y", "m"), State("v", "m/s")],
        inputs=[Input("u", "N")], params=[Parameter("m", 2.0, "kg", positive=True),
                                          Parameter("s", 0.1, "m", positive=True)],
        f=[v, v, u / m], measurements=measurements,
    )  # fmt: skip
    fields.update(changes)
    return Model(**fields)


RANGE = Measurement("range", sp.sqrt(x**2 + y**2), s, "m", "distance from the origin")


def test_h_its_jacobians_and_r():
    model = planar(RANGE, Measurement("thrust_cmd", u + x, 0.5, "N"))
    ms = measurement_set(model)
    assert ms.names == ("range", "thrust_cmd") and ms.units == ("m", "N")
    H, D = ms.jacobians()
    r = sp.sqrt(x**2 + y**2)
    assert sp.simplify(H - sp.Matrix([[x / r, y / r, 0], [1, 0, 0]])) == sp.zeros(2, 3)
    assert D == sp.Matrix([[0], [1]])
    np.testing.assert_array_equal(ms.covariance(), np.diag([0.1**2, 0.5**2]))
    np.testing.assert_array_equal(ms.covariance({"s": 0.3}), np.diag([0.3**2, 0.5**2]))
    assert measurement_set(model, ["thrust_cmd"]).names == ("thrust_cmd",)


def test_a_reading_written_with_assumptions_is_the_declared_state():
    # sympy's Symbol("x", real=True) is another symbol; the model adopts its declared x
    model = planar(Measurement("x_fix", sp.Symbol("x", real=True), 0.01, "m"))
    H, _ = measurement_set(model).jacobians()
    assert H == sp.Matrix([[1, 0, 0]])


def test_copies_keep_the_measurements():
    model = planar(RANGE)
    assert model.with_defaults(m=3.0).measurements == model.measurements


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda: Measurement("1x", x, 0.1), ModelError, "not a valid identifier"),
        (lambda: Measurement("x_fix", 1.0, 0.1), ModelError, "expr must be a sympy expression"),
        (lambda: Measurement("x_fix", x, 0.0), ModelError, "sigma must be positive"),
        (lambda: Measurement("x_fix", x, float("nan")), ModelError, "sigma must be positive"),
        (lambda: Measurement("x_fix", x, True), ModelError, "sigma must be a number"),
        (lambda: planar(Measurement("w_fix", sp.Symbol("w"), 0.1)), UndeclaredSymbolError,
         "not declared: w"),
        (lambda: planar(Measurement("x", x, 0.1)), ModelError, "also a declared quantity"),
        (lambda: planar(RANGE, RANGE), ModelError, "declared twice"),
        (lambda: planar(Measurement("x_fix", x, v)), UndeclaredSymbolError,
         "not allowed there: v"),
        (lambda: planar(Measurement("x_fix", x, s - 1)), ModelError,
         "must be positive, it is -0.9"),
        (lambda: planar("x"), ModelError, "must be Measurement objects"),
    ],
    ids=["name", "expr", "sigma-zero", "sigma-nan", "sigma-bool", "undeclared", "clash",
         "twice", "sigma-of-a-state", "sigma-negative-at-defaults", "not-a-measurement"],
)  # fmt: skip
def test_bad_declarations_are_refused(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_choosing_measurements_by_name():
    model = planar(RANGE)
    with pytest.raises(ModelError, match="no measurement 'rang'.*did you mean 'range'"):
        measurement_set(model, ["rang"])
    with pytest.raises(ModelError, match="given twice"):
        measurement_set(model, ["range", "range"])
    with pytest.raises(ModelError, match="declares no measurements"):
        measurement_set(planar())
    assert measurement_set(model, "range").names == ("range",)  # one name


def test_every_built_in_reading_is_of_the_model_s_states():
    for name, readings in [("double_integrator", ["x_fix"]), ("bicycle", ["x_fix", "y_fix"]),
                           ("mars_entry", ["h_alt", "V_nav"])]:  # fmt: skip
        model = load_model(name)
        ms = measurement_set(model)
        assert list(ms.names) == readings
        H, D = ms.jacobians()
        assert D == sp.zeros(*D.shape)  # no sensor reads an input
        assert all(sum(abs(e) for e in H.row(i)) == 1 for i in range(H.rows))  # one state each


def test_the_quadrotor_s_yaw_is_seen_only_by_its_attitude_reading():
    import symdyn

    quad = load_model("quadrotor")
    d = symdyn.discretize_linearization(symdyn.linearize(quad, "hover"), 0.01)

    def rank(names):
        H, _ = measurement_set(quad, names).jacobians()
        return symdyn.observability(d, np.array(H, dtype=float))

    full = rank(None)
    assert (full.rank, full.n) == (12, 12)
    # position fix and gyro: the tilt shows in the accelerations, but yaw enters nothing at
    # hover (the thrust is along the yaw axis), so psi is the one mode no reading sees
    partial = rank(["x_fix", "y_fix", "z_fix", "p_gyro", "q_gyro", "r_gyro"])
    assert partial.rank == 11
    assert any("psi" in states for states in partial.unobservable_states)
    assert rank(["x_fix", "y_fix", "z_fix", "p_gyro", "q_gyro", "r_gyro", "psi_att"]).rank == 12


def test_show_lists_the_measurements():
    text = CliRunner().invoke(main, ["show", "quadrotor"]).output
    assert "Measurements" in text and "p_gyro" in text and "rad/s" in text
    html = load_model("bicycle")._repr_html_()
    assert "Measurements" in html and "x_fix" in html and "GNSS" in html
