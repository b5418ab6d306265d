"""A campaign of the quaternion quadrotor under LQR: the gain of the error state, run as K E.

References: the Euler-angle quadrotor's LQR gain at hover (python-control's ``lqr`` through
:func:`symdyn.lqr`): at level attitude the error state's linearisation is the Euler model's,
so the gains are one, the attitude columns doubled onto ``q1..q3`` (``dtheta = 2 vec(q)``
at ``q* = 1``); the two engines against each other (1e-12).
"""

from __future__ import annotations

import numpy as np
import pytest

import symdyn
from symdyn.compiled import has_compiler
from symdyn.montecarlo import load_campaign, load_spec, run_campaign

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

SPEC = {
    "seed": 4, "simulation": {"dt": 0.01, "t_final": 5.0, "start": "hover"},
    "x0": {**{k: {"dist": "normal", "mean": 0.0, "std": 0.5} for k in ("x", "y", "z")},
           **{k: {"dist": "normal", "mean": 0.0, "std": 0.3} for k in ("p", "q", "r")}},
    "control": {"at": "hover", "lqr": {"Q": [1.0] * 12, "R": [1.0] * 4}},
}  # fmt: skip


@pytest.fixture(scope="module")
def quat():
    return symdyn.load_model("quadrotor", attitude="quaternion")


def test_the_gain_is_the_euler_model_s_on_the_error_state(quat):
    """Two Riccati solutions of one problem: 1e-9."""
    spec = load_spec(SPEC)
    law, _ = spec.control.law(quat, quat.bind())
    euler = symdyn.load_model("quadrotor")
    K, _, _ = symdyn.lqr(symdyn.linearize(euler, "hover"), np.eye(12), np.eye(4))
    assert law.K.shape == (4, 13)
    keep = [0, 1, 2, 3, 4, 5, 10, 11, 12]
    assert np.allclose(law.K[:, keep], K[:, [0, 1, 2, 3, 4, 5, 9, 10, 11]], rtol=0, atol=1e-9)
    assert np.allclose(law.K[:, 7:10], 2 * K[:, 6:9], rtol=0, atol=1e-9)
    assert np.allclose(law.K[:, 6], 0.0, rtol=0, atol=1e-12)  # q0 is second order in dtheta


@needs_cc
def test_every_sample_returns_to_hover_in_both_engines(quat, tmp_path):
    """2000 samples, 0.5 m and 0.3 rad/s off: after 5 s the slowest closed-loop mode (-1.0
    1/s) leaves e^-5 = 0.7 % of offsets up to 2 m (4 sigma), so every state is within 0.05
    of hover; |q| = 1 to two ulps; the engines agree to 1e-12."""
    ends = {}
    for backend in ("c", "numpy"):
        run_campaign(quat, load_spec(SPEC), 2000, tmp_path / backend, backend=backend,
                     progress=False)  # fmt: skip
        ends[backend] = load_campaign(tmp_path / backend).columns
    table = ends["c"]
    assert np.all(table["status"] == 2)
    for name in ("x", "y", "z", "vx", "vy", "vz", "q1", "q2", "q3", "p", "q", "r"):
        assert np.max(np.abs(table[name])) < 0.05, name
    norm = np.sqrt(table["q0"] ** 2 + table["q1"] ** 2 + table["q2"] ** 2 + table["q3"] ** 2)
    assert np.max(np.abs(norm - 1)) < 4.5e-16
    for name in quat.state_names:
        assert np.max(np.abs(ends["c"][name] - ends["numpy"][name])) < 1e-12, name
