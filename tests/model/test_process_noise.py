"""Process noise declared on a model's inputs (``Input(..., psd=...)``) and where it is used.

References: the declarations themselves (each built-in model's psd, written in its file), and
the filters and the steady-state design given the same noise explicitly: a filter built from
the declaration must be the filter built from the numbers, exactly (the same arithmetic).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

import symdyn
from symdyn import Input, Model, Parameter, State, process_noise
from symdyn.cli import main
from symdyn.errors import ModelError, UndeclaredSymbolError
from symdyn.estimation.design import kalman_design

DECLARED = {  # model -> (inputs with a psd, their psd), as the model files write them
    "quadrotor": (("T1", "T2", "T3", "T4"), 1e-4),
    "point_mass_spacecraft": (("f_xp", "f_xm", "f_yp", "f_ym", "f_zp", "f_zm"), 1e-4),
    "bicycle": (("delta",), 0.01),
    "double_integrator": (("u",), 0.5),
    "mars_entry": (("sigma",), 1e-4),
}


@pytest.mark.parametrize("name", sorted(DECLARED))
def test_every_built_in_model_declares_its_process_noise(name):
    noise = process_noise(symdyn.load_model(name))
    inputs, psd = DECLARED[name]
    assert noise.inputs == inputs
    assert noise.Qc.tolist() == (psd * np.eye(len(inputs))).tolist()


def _model(psd, name="w"):
    x, w, q = sp.symbols(f"x {name} q")
    return Model("drift", [State("x", "m")], [Input(name, "m/s", psd=psd)],
                 [Parameter("q", 0.3, positive=True)], [w])  # fmt: skip


def test_a_psd_may_be_an_expression_of_parameters():
    q = sp.Symbol("q")
    model = _model(2 * q)
    assert process_noise(model).Qc.tolist() == [[0.6]]
    assert process_noise(model, params={"q": 1.0}).Qc.tolist() == [[2.0]]
    assert model.inputs[0].psd_unit == "(m/s)^2 s"


@pytest.mark.parametrize(
    ("psd", "error", "match"),
    [
        (0.0, ModelError, "psd must be a finite number > 0"),
        (-1.0, ModelError, "psd must be a finite number > 0"),
        (float("nan"), ModelError, "psd must be a finite number > 0"),
        (float("inf"), ModelError, "psd must be a finite number > 0"),
        (True, ModelError, "psd must be a number"),
        ("0.1", ModelError, "psd must be a number"),
        (-sp.Symbol("q"), ModelError, "must be positive, it is -0.3"),
        (sp.Symbol("x"), UndeclaredSymbolError, "psd of input 'w'"),
    ],
)  # fmt: skip
def test_bad_densities_are_refused_with_the_input_named(psd, error, match):
    with pytest.raises(error, match=match):
        _model(psd)


def test_asking_for_noise_that_is_not_declared():
    model = symdyn.load_model("bicycle")
    with pytest.raises(ModelError, match="no input 'delt'.*did you mean 'delta'"):
        process_noise(model, ["delt"])
    with pytest.raises(ModelError, match="given twice"):
        process_noise(model, ["delta", "delta"])
    x, w = sp.symbols("x w")
    quiet = Model("quiet", [State("x")], [Input("w")], [], [w])
    with pytest.raises(ModelError, match="declares no process noise"):
        process_noise(quiet)
    with pytest.raises(ModelError, match="input 'w' of model 'quiet' declares no psd"):
        symdyn.ExtendedKalmanFilter(quiet, 0.1, noise_inputs=["w"])


def test_filters_take_the_declared_noise_when_given_none():
    quad = symdyn.load_model("quadrotor")
    declared = symdyn.ExtendedKalmanFilter(quad, 0.02)
    explicit = symdyn.ExtendedKalmanFilter(quad, 0.02, 1e-4 * np.eye(4),
                                           noise_inputs=["T1", "T2", "T3", "T4"])  # fmt: skip
    x, u = quad.operating_point_values("hover")
    est = symdyn.Estimate(x, 0.01 * np.eye(12))
    a, b = declared.predict(est, u), explicit.predict(est, u)
    assert np.array_equal(a.P, b.P) and np.array_equal(a.x, b.x)
    # a subset of the inputs, their declared densities
    two = symdyn.UnscentedKalmanFilter(quad, 0.02, noise_inputs=["T1", "T3"])
    assert two.noise_inputs == ("T1", "T3") and two.Qc.tolist() == [[1e-4, 0.0], [0.0, 1e-4]]
    with pytest.raises(ModelError, match="with G, give Qc"):
        symdyn.ExtendedKalmanFilter(quad, 0.02, G=np.eye(12))


def test_kalman_design_and_the_cli_use_the_declared_density():
    di = symdyn.load_model("double_integrator")
    declared = kalman_design(di, 0.1, at="rest")
    explicit = kalman_design(di, 0.1, at="rest", psd=0.5)
    assert declared.Qc.tolist() == [[0.5]] and np.array_equal(declared.Qd, explicit.Qd)
    out = CliRunner().invoke(main, ["kalman", "double_integrator", "--at", "rest", "--dt",
                                    "0.1", "--format", "json"])  # fmt: skip
    assert out.exit_code == 0, out.output
    data = json.loads(out.output)
    assert data["Qc"] == [[0.5]] and np.array_equal(data["Qd"], explicit.Qd)
    shown = CliRunner().invoke(main, ["show", "bicycle"])
    assert "Process noise (white, on the inputs):" in shown.output
    assert "delta  0.01  rad^2 s" in shown.output
    as_json = json.loads(CliRunner().invoke(main, ["show", "quadrotor", "--format", "json"]).output)
    assert as_json["process_noise"] == {f"T{i}": "0.0001" for i in range(1, 5)}
