"""``symdyn linearize`` and ``symdyn envelope`` through click's CliRunner.

References: the library's own results (linearize, linearization_accuracy) are checked against
closed forms in test_linearize.py and test_accuracy.py; here the CLI must reproduce them and
fail cleanly (exit 2) on bad input.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from symdyn import linearize, load_model
from symdyn.cli import main
from symdyn.linear.accuracy import linearization_accuracy


def run(*args: str):
    return CliRunner().invoke(main, list(args))


def test_linearize_json_has_the_documented_keys_and_values():
    result = run("linearize", "quadrotor", "--at", "hover", "--format", "json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert list(data) == ["model", "states", "inputs", "params", "x0", "u0", "f0", "A", "B"]
    model = load_model("quadrotor")
    lin = linearize(model, "hover")
    assert data["states"] == list(model.state_names)
    assert data["inputs"] == list(model.input_names)
    assert data["params"] == model.defaults
    np.testing.assert_array_equal(np.array(data["A"]), lin.A)
    np.testing.assert_array_equal(np.array(data["B"]), lin.B)
    assert data["u0"] == [9.81 / 4] * 4
    assert np.array(data["A"]).shape == (12, 12) and np.array(data["B"]).shape == (12, 4)


def test_linearize_with_values_and_params():
    result = run(
        "linearize", "quadrotor", "--at", "hover", "--x0", "theta=0.1", "--param", "m=2",
        "--format", "json",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["params"]["m"] == 2.0 and data["x0"][7] == 0.1
    lin = linearize(load_model("quadrotor"), "hover", x={"theta": 0.1}, params={"m": 2.0},
                    warn=False)  # fmt: skip
    np.testing.assert_array_equal(np.array(data["A"]), lin.A)
    np.testing.assert_array_equal(np.array(data["f0"]), lin.f0)


def test_linearize_non_equilibrium_warns_on_stderr():
    result = CliRunner().invoke(main, ["linearize", "bicycle", "--at", "straight", "--format",
                                       "json"])  # fmt: skip
    assert result.exit_code == 0
    assert "not an equilibrium" in result.stderr
    assert json.loads(result.stdout)["f0"] == [1.0, 0.0, 0.0]


def test_linearize_symbolic_non_equilibrium_warns_as_the_numeric_one():
    """The bicycle driving straight (x' = v) is no equilibrium, exact or numeric."""
    args = ("linearize", "bicycle", "--at", "straight", "--format", "json")
    numeric = CliRunner().invoke(main, list(args))
    symbolic = CliRunner().invoke(main, [*args, "--symbolic"])
    assert symbolic.exit_code == 0, symbolic.output
    assert "not an equilibrium" in symbolic.stderr
    assert symbolic.stderr == numeric.stderr
    assert json.loads(symbolic.stdout)["f0"] == ["v", 0.0, 0.0]


def test_linearize_symbolic_json_has_expressions():
    result = run("linearize", "bicycle", "--at", "straight", "--symbolic", "--format", "json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["A"][1][2] == "v" and data["B"][2][0] == "v/L" and data["params"] is None


def test_linearize_text_and_latex():
    text = run("linearize", "double_integrator", "--at", "rest")
    assert text.exit_code == 0 and "A:" in text.output and "B:" in text.output
    latex = run("linearize", "double_integrator", "--at", "rest", "--symbolic", "--format",
                "latex")  # fmt: skip
    assert latex.exit_code == 0 and r"\frac{1}{m}" in latex.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["linearize", "quadrotor", "--at", "cruise"], "no operating point 'cruise'"),
        (["linearize", "quadrotor", "--at", "hover", "--x", "alpha=1"], "no state 'alpha'"),
        (["linearize", "quadrotor", "--at", "hover", "--x", "theta=abc"], "must be a number"),
        (["linearize", "quadrotor", "--at", "hover", "--x", "theta"],
         "--x expects NAME=VALUE, got 'theta'"),
        (["linearize", "quadrotor", "--at", "hover", "--param", "m=-1"], "must be positive"),
        (["linearize", "quadrotor", "--at", "hover", "--param", "m=nan"], "must be finite"),
        (["linearize", "quadrotor", "--x0", "theta"], "--x0 expects NAME=VALUE, got 'theta'"),
        (["linearize", "quadrotor", "--x0", "theta=0", "--x", "theta=1"], "given twice"),
        (["discretize", "double_integrator", "--u", "w=1", "--dt", "0.1"], "no input 'w'"),
        (["linearize", "quadrotor", "--at", "hover", "--x", "theta=1.5707963267948966"],
         "gimbal lock"),
        (["linearize", "hexacopter"], "built-in models are"),
        (["linearize", "quadrotor", "--at", "hover", "--symbolic", "--param", "m=2"],
         "exclude each other"),
        (["envelope", "bicycle", "--threshold", "2"], "threshold"),
        (["envelope", "bicycle", "--at", "parked"], "no operating point 'parked'"),
    ],
)  # fmt: skip
def test_usage_errors_exit_2(args, message):
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert message in result.output


def test_envelope_text_and_json():
    text = run("envelope", "bicycle")
    assert text.exit_code == 0, text.output
    assert "theta" in text.output and "0.14" in text.output
    data = json.loads(run("envelope", "bicycle", "--format", "json").output)
    by_name = {d["name"]: d for d in data["directions"]}
    assert by_name["theta"]["envelope"] == pytest.approx(0.1408, abs=1e-4)
    assert by_name["x"]["envelope"] is None  # exact: unbounded


def test_envelope_at_given_values_equals_the_library():
    # --x0, --u as in linearize: the point is --at's (default: the first one) with these values
    data = _json("envelope", "bicycle", "--x0", "theta=0.05", "--u", "delta=0.02")
    report = linearization_accuracy(load_model("bicycle"), "straight", x={"theta": 0.05},
                                    u={"delta": 0.02})  # fmt: skip
    assert data == json.loads(json.dumps(report.to_dict()))
    assert data["operating_point"] == "straight, theta=0.05, delta=0.02"
    # a point off the straight line: the theta direction's envelope is no longer 0.1408
    at_straight = {d["name"]: d for d in _json("envelope", "bicycle")["directions"]}
    moved = {d["name"]: d for d in data["directions"]}
    assert moved["theta"]["envelope"] != at_straight["theta"]["envelope"]


PENDULUM = '''\
"""A pendulum with a torque, and no operating point."""

import sympy as sp

from symdyn import Input, Model, State


def build():
    q, w, tau = sp.symbols("q w tau")
    return Model("torqued_pendulum", [State("q", "rad"), State("w", "rad/s")],
                 [Input("tau", "1/s^2")], [], [w, -sp.sin(q) + tau])
'''


def test_envelope_without_operating_points_takes_zero_for_what_is_not_given(tmp_path):
    # it refused ("has no operating points; give --at"): now the rest of the point is 0
    model_file = tmp_path / "torqued_pendulum.py"
    model_file.write_text(PENDULUM, encoding="utf-8")
    data = _json("envelope", str(model_file), "--x0", "q=0.3")
    report = linearization_accuracy(load_model(model_file), None, x={"q": 0.3, "w": 0.0},
                                    u={"tau": 0.0})  # fmt: skip
    assert data == json.loads(json.dumps(report.to_dict()))
    assert data["operating_point"] == "q=0.3, w=0, tau=0"


# ------------------------------------------- states and inputs not given: --at's, or 0


def _json(*args: str) -> dict:
    result = run(*args, "--format", "json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_linearize_without_at_takes_zero_for_the_states_and_inputs_not_given():
    # f of the bicycle does not depend on x or y: they were refused ("no value for x, y")
    data = _json("linearize", "bicycle", "--x0", "theta=0", "--u", "delta=0")
    model = load_model("bicycle")
    v, L = model.defaults["v"], model.defaults["L"]
    assert data["x0"] == [0.0, 0.0, 0.0] and data["u0"] == [0.0]
    # x' = v cos(theta), y' = v sin(theta), theta' = v/L tan(delta) at theta = delta = 0
    np.testing.assert_array_equal(np.array(data["A"]), [[0, 0, 0], [0, 0, v], [0, 0, 0]])
    np.testing.assert_array_equal(np.array(data["B"]), [[0], [0], [v / L]])
    assert data["f0"] == [v, 0.0, 0.0]
    lin = linearize(model, x={"x": 0, "y": 0, "theta": 0}, u={"delta": 0}, warn=False)
    np.testing.assert_array_equal(np.array(data["A"]), lin.A)
    # a value given wins over --at's; the others keep --at's
    at = _json("linearize", "bicycle", "--at", "straight", "--x0", "theta=0.5")
    lin = linearize(model, "straight", x={"theta": 0.5}, warn=False)
    assert at["x0"] == lin.x0.tolist()
    np.testing.assert_array_equal(np.array(at["A"]), lin.A)


def test_linearize_symbolic_takes_zero_too_and_the_general_point_without_values():
    data = _json("linearize", "bicycle", "--symbolic", "--x0", "theta=0")
    assert data["x0"] == [0.0, 0.0, 0.0] and data["u0"] == [0.0]  # exact zeros, as numbers
    assert data["A"][1][2] == "v" and data["B"][2][0] == "v/L"
    general = _json("linearize", "bicycle", "--symbolic")
    assert general["x0"] == ["x", "y", "theta"]


def test_discretize_a_linear_model_without_at():
    # the lecture's double integrator: Ad = [[1, dt], [0, 1]], Bd = [dt^2/(2m), dt/m]
    for args, m in (((), 1.0), (("--param", "m=2"), 2.0)):
        data = _json("discretize", "double_integrator", "--dt", "0.1", *args)
        np.testing.assert_allclose(np.array(data["Ad"]), [[1, 0.1], [0, 1]], rtol=0, atol=1e-15)
        np.testing.assert_allclose(np.array(data["Bd"]).reshape(-1), [0.005 / m, 0.1 / m],
                                   rtol=1e-14, atol=0)  # fmt: skip
        assert data["x0"] == [0.0, 0.0] and data["u0"] == [0.0]
    at_rest = _json("discretize", "double_integrator", "--at", "rest", "--dt", "0.1")
    assert at_rest["Ad"] == _json("discretize", "double_integrator", "--dt", "0.1")["Ad"]


def test_old_spelling_x_still_works_with_a_warning():
    old = CliRunner().invoke(main, ["linearize", "quadrotor", "--at", "hover", "--x",
                                    "theta=0.1", "--format", "json"])  # fmt: skip
    new = CliRunner().invoke(main, ["linearize", "quadrotor", "--at", "hover", "--x0",
                                    "theta=0.1", "--format", "json"])  # fmt: skip
    assert old.exit_code == 0 and new.exit_code == 0, old.output
    assert old.stdout == new.stdout
    assert "--x is deprecated: use --x0" in old.stderr
    assert "deprecated" not in new.stderr
    discretized = CliRunner().invoke(main, ["discretize", "double_integrator", "--dt", "0.1",
                                            "--x", "x=1"])  # fmt: skip
    assert discretized.exit_code == 0 and "--x is deprecated" in discretized.stderr
