"""Discretising the built-in models' linearisations, and ``symdyn discretize``.

References: python-control's ``c2d`` (numeric ZOH of the 12-state hover model), the lecture's
double-integrator ZOH ``Ad = [[1, dt], [0, 1]]``, ``Bd = [dt^2/(2m), dt/m]``, and the exact
motion ``x_k = x_0 + k v dt`` of the bicycle driving straight (the offset f0 = v).
"""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

from symdyn import (
    NonFiniteError,
    ShapeError,
    discretize,
    discretize_linearization,
    linearize,
    linearize_symbolic,
    load_model,
)
from symdyn.cli import main


def test_numeric_zoh_of_the_hover_model_agrees_with_control_c2d():
    lin = linearize(load_model("quadrotor"), "hover")
    dt = 0.02
    d = discretize(lin.A, lin.B, dt)
    ref = control.c2d(control.ss(lin.A, lin.B, np.eye(12), np.zeros((12, 4))), dt, method="zoh")
    np.testing.assert_allclose(d.Ad, ref.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d.Bd, ref.B, rtol=0, atol=1e-12)


def test_symbolic_hover_zoh_evaluates_to_the_numeric_one():
    """The headline: exact Ad(dt, p), Bd(dt, p) of the quadrotor hover model."""
    model = load_model("quadrotor")
    dt = sp.Symbol("dt", positive=True)
    d = discretize_linearization(linearize_symbolic(model, "hover"), dt)
    assert d.offset is None and d.Ad.free_symbols <= {dt, *model.p}
    values = {s: sp.Rational(repr(v)) for s, v in zip(model.p, model.defaults.values())}
    values[dt] = sp.Rational(1, 50)
    Ad = np.array(d.Ad.xreplace(values).evalf(30), dtype=float)
    Bd = np.array(d.Bd.xreplace(values).evalf(30), dtype=float)
    numeric = discretize(*(lambda lin: (lin.A, lin.B))(linearize(model, "hover")), 0.02)
    np.testing.assert_allclose(Ad, numeric.Ad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Bd, numeric.Bd, rtol=0, atol=1e-12)


def test_double_integrator_model_zoh_equals_lecture():
    model = load_model("double_integrator")
    dt = sp.Symbol("dt", positive=True)
    m = model.symbol("m")
    d = discretize_linearization(linearize_symbolic(model, "rest"), dt)
    assert sp.simplify(d.Ad - sp.Matrix([[1, dt], [0, 1]])) == sp.zeros(2, 2)
    assert sp.simplify(d.Bd - sp.Matrix([dt**2 / (2 * m), dt / m])) == sp.zeros(2, 1)


def test_budget_of_discretize_linearization_is_deprecated_and_changes_nothing():
    """budget= warns (DeprecationWarning) and has no effect, even a microsecond."""
    lin = linearize_symbolic(load_model("double_integrator"), "rest")
    dt = sp.Symbol("dt", positive=True)
    with pytest.warns(DeprecationWarning, match="budget no longer has an effect"):
        d = discretize_linearization(lin, dt, budget=1e-6)
    expected = discretize_linearization(lin, dt)
    assert all(getattr(d, f.name) == getattr(expected, f.name) for f in dataclasses.fields(d))


@pytest.mark.parametrize("method", ["zoh", "foh", "tustin", "euler", "backward-euler"])
def test_offset_of_a_moving_point_is_kept(method):
    """Bicycle driving straight: x' = v; every method must advance x by v dt per step."""
    lin = linearize(load_model("bicycle"), "straight", params={"v": 2.0}, warn=False)
    d = discretize_linearization(lin, 0.25, method)
    np.testing.assert_allclose(d.offset, [0.5, 0.0, 0.0], rtol=1e-14, atol=1e-15)
    dx = np.zeros(3)
    for _ in range(8):
        dx = d.Ad @ dx + d.offset
    assert dx[0] == pytest.approx(8 * 2.0 * 0.25, rel=1e-14)


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_cli_discretize_json():
    result = run("discretize", "quadrotor", "--at", "hover", "--dt", "0.02", "--format", "json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    for key in ("model", "states", "inputs", "params", "x0", "u0", "f0", "A", "B", "dt",
                "method", "Ad", "Bd"):  # fmt: skip
        assert key in data
    assert data["dt"] == 0.02 and data["method"] == "zoh"
    lin = linearize(load_model("quadrotor"), "hover")
    d = discretize(lin.A, lin.B, 0.02)
    np.testing.assert_array_equal(np.array(data["Ad"]), d.Ad)
    np.testing.assert_array_equal(np.array(data["Bd"]), d.Bd)


def test_cli_discretize_symbolic_double_integrator():
    result = run("discretize", "double_integrator", "--at", "rest", "--symbolic", "--format",
                 "json")  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["Ad"] == [[1.0, "dt"], [0.0, 1.0]]
    assert data["Bd"] == [["dt**2/(2*m)"], ["dt/m"]]
    assert data["dt"] == "dt"


def test_cli_discretize_offset_and_methods():
    result = run("discretize", "bicycle", "--at", "straight", "--dt", "0.5", "--method", "tustin",
                 "--format", "json")  # fmt: skip
    assert result.exit_code == 0
    data = json.loads(result.stdout)
    assert data["method"] == "tustin" and data["offset"] == [0.5, 0.0, 0.0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--dt", "0"], "finite number > 0"),
        (["--dt", "-0.1"], "finite number > 0"),
        (["--dt", "nan"], "finite number > 0"),
        (["--dt", "inf"], "finite number > 0"),
        (["--dt", "fast"], "not a valid float"),
        ([], "give the time step with --dt"),
        (["--dt", "0.1", "--method", "rk4"], "'rk4' is not one of"),
    ],
)
def test_cli_discretize_usage_errors(args, message):
    result = run("discretize", "quadrotor", "--at", "hover", *args)
    assert result.exit_code == 2, result.output
    assert message in result.output


def test_gimbal_lock_point_is_refused():
    result = run("discretize", "quadrotor", "--at", "hover", "--dt", "0.1", "--x",
                 f"theta={math.pi / 2!r}")  # fmt: skip
    assert result.exit_code == 2 and "gimbal lock" in result.output


def test_evaluating_the_exact_hover_zoh_and_its_generic_singularity():
    """Ad(dt, p) holds m/D terms: valid for D != 0; at D = 0 evaluate() refuses instead of nan."""
    model = load_model("quadrotor")
    dt = sp.Symbol("dt", positive=True)
    d = discretize_linearization(linearize_symbolic(model, "hover"), dt)
    numeric = d.evaluate({**model.defaults, "dt": 0.02})
    lin = linearize(model, "hover")
    ref = discretize(lin.A, lin.B, 0.02)
    np.testing.assert_allclose(numeric.Ad, ref.Ad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(numeric.Bd, ref.Bd, rtol=0, atol=1e-12)
    assert numeric.dt == 0.02
    with pytest.raises(NonFiniteError, match="singular at these values"):
        d.evaluate({**model.defaults, "D": 0.0, "dt": 0.02})
    with pytest.raises(ShapeError, match="no value for D, Ix, Iy, Iz, g, k, l, m$"):
        d.evaluate({"dt": 0.02})
    # the drag-free case done the right way round: substitute D = 0 first
    no_drag = linearize_symbolic(model, "hover")
    A0 = no_drag.A.xreplace({model.symbol("D"): 0})
    d0 = discretize_linearization(dataclasses.replace(no_drag, A=A0), dt)
    lin0 = linearize(model, "hover", params={"D": 0.0})
    np.testing.assert_allclose(
        d0.evaluate({**model.defaults, "D": 0.0, "dt": 0.02}).Ad,
        discretize(lin0.A, lin0.B, 0.02).Ad, rtol=0, atol=1e-12,
    )  # fmt: skip
