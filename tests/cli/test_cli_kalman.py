"""``symdyn kalman``: the steady-state filter of a model at a point, from the command line.

References: the gain against python-control's ``dlqe`` of the same ZOH model (the a-priori
covariance P, K = P H' (H P H' + R)^-1), the double integrator's Qd against its closed form
q [[dt^3/3, dt^2/2], [dt^2/2, dt]] / m^2, and the quadrotor's unseen yaw at hover (yaw
enters nothing there: see tests/model/test_measurements.py).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from symdyn.cli import main


def _run(*args: str):
    return CliRunner().invoke(main, ["kalman", *args])


def test_json_gain_is_python_control_s():
    control = pytest.importorskip("control")
    result = _run("double_integrator", "--at", "rest", "--dt", "0.1", "--psd", "0.5",
                  "--format", "json")  # fmt: skip
    assert result.exit_code == 0, result.output
    d = json.loads(result.output)
    Ad, Qd, H, R = (np.array(d[k]) for k in ("Ad", "Qd", "H", "R"))
    dt, q = 0.1, 0.5
    closed = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])  # m = 1
    # 16 eps: Van Loan's Qd of a nilpotent A against its closed form, to rounding
    assert np.abs(Qd - closed).max() <= 16 * np.finfo(float).eps * np.abs(closed).max()
    L, P, _ = control.dlqe(Ad, np.eye(2), H, Qd, R)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    # 1e-10: two Riccati solutions of a well-conditioned 2x2, rounding only
    assert np.abs(np.array(d["K"]) - K).max() < 1e-10 * np.abs(K).max()
    assert np.abs(np.array(d["P_prior"]) - P).max() < 1e-10 * np.abs(P).max()
    assert d["rank"] == 2 and d["unobservable"] == [] and d["note"] == ""


def test_text_names_the_tables_and_an_unseen_state():
    result = _run("quadrotor", "--at", "hover", "--dt", "0.02", "--measure", "x_fix",
                  "--measure", "y_fix", "--measure", "z_fix", "--measure", "p_gyro",
                  "--measure", "q_gyro", "--measure", "r_gyro")  # fmt: skip
    assert result.exit_code == 0, result.output
    text = result.output
    for title in ("Ad:", "Qd:", "H:", "R:"):
        assert title in text
    assert "observability rank 11 of 12; unseen: psi" in text
    assert "no steady state" in text and "K (update gain)" not in text


def test_sigma_replaces_the_declared_noise():
    out = _run("bicycle", "--at", "straight", "--dt", "0.1", "--sigma", "x_fix=2",
               "--format", "json")  # fmt: skip
    assert out.exit_code == 0, out.output
    R = np.array(json.loads(out.stdout)["R"])  # (stderr: straight driving is no equilibrium)
    assert R.tolist() == [[4.0, 0.0], [0.0, 0.1**2]]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("bicycle", "--at", "straight", "--dt", "0.1", "--measure", "z_fix"),
         "no measurement 'z_fix'"),
        (("bicycle", "--at", "straight", "--dt", "0.1", "--sigma", "h_alt=1"),
         "--sigma names 'h_alt'"),
        (("bicycle", "--at", "straight", "--dt", "0.1", "--noise", "steer"), "steer"),
        (("bicycle", "--at", "straight", "--dt", "-1"), "--dt"),
        (("bicycle", "--at", "straight", "--dt", "0.1", "--psd", "0"),
         "power spectral density must be positive"),
    ],
)  # fmt: skip
def test_usage_errors_exit_2(args, message):
    result = _run(*args)
    assert result.exit_code == 2 and message in result.output, result.output


UNSEEN = '''\
"""A pendulum that declares no measurements."""

import sympy as sp

from symdyn import Input, Model, State


def build():
    q, w, tau = sp.symbols("q w tau")
    return Model("unseen_pendulum", [State("q", "rad"), State("w", "rad/s")],
                 [Input("tau", "1/s^2")], [], [w, -sp.sin(q) + tau])
'''


def test_a_model_without_measurements_exits_2(tmp_path):
    model_file = tmp_path / "unseen_pendulum.py"
    model_file.write_text(UNSEEN, encoding="utf-8")
    result = _run(str(model_file), "--dt", "0.1", "--x0", "q=0", "--x0", "w=0",
                  "--u", "tau=0")  # fmt: skip
    assert result.exit_code == 2 and "declares no measurements" in result.output, result.output
