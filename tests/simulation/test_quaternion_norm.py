"""Quaternions kept of unit norm by the fixed-step methods: a flip through 90 deg of pitch.

References: the closed form of a rotation at a constant rate about a principal axis,
``q(t) = [cos(w t / 2), 0, sin(w t / 2), 0]`` (torque-free: the rotors' thrusts cancel no
moment, the rate stays); scipy's DOP853 at ``rtol = 1e-13`` for the convergence slope of RK4
with the projection on a tumbling flight.
"""

from __future__ import annotations

import numpy as np
import pytest
from references import tumbling_thrusts
from scipy.integrate import solve_ivp

import symdyn
from symdyn.compiled import has_compiler
from symdyn.montecarlo.engines import select_engine
from symdyn.numeric import numpy_rhs

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

RATE = 2.0  # rad/s of pitch: through 90 deg at 0.785 s, upside down at 1.57 s


@pytest.fixture(scope="module")
def quat():
    return symdyn.load_model("quadrotor", attitude="quaternion")


def _flip_start(model) -> dict[str, float]:
    return {**{s: 0.0 for s in model.state_names}, "q0": 1.0, "q": RATE}


def test_the_quaternion_quadrotor_flips_through_90_deg_of_pitch(quat):
    """RK4 at dt = 0.01 for 2 s: |q| = 1 to rounding at every step, and q(t) the closed form
    to 1e-9 (RK4's global error, (w dt)^4 / 120 w t ~ 1e-10)."""
    hover = quat.operating_point("hover").u
    u = {name: float(v.subs({"g": 9.81, "m": 1.0})) for name, v in hover.items()}
    run = symdyn.simulate(quat, x0=_flip_start(quat), u=u, t_final=2.0, dt=0.01, method="rk4",
                          backend="numpy")  # fmt: skip
    q = run.x[:, 6:10]
    assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1)) < 4e-16
    exact = np.column_stack([np.cos(RATE * run.t / 2), 0 * run.t, np.sin(RATE * run.t / 2),
                             0 * run.t])  # fmt: skip
    assert np.max(np.abs(q - exact)) < 1e-9
    turned = 2 * np.arctan2(q[:, 2], q[:, 0])  # the rotation about y_B: through 90 deg, 180 deg
    assert np.unwrap(turned)[-1] > 3.9


def test_rk4_with_the_projection_keeps_its_order(quat):
    """The tumbling flight of references.tumbling_thrusts for 2 s, RK4 with the
    projection at dt = 0.02, 0.01, 0.005 against DOP853 (rtol 1e-13): the error's slope
    in dt is 4 (within 0.3: the asymptotic range of a smooth problem)."""
    manoeuvre = tumbling_thrusts
    f = numpy_rhs(quat)
    x0 = np.zeros(13)
    x0[6] = 1.0
    reference = solve_ivp(lambda t, x: f(t, x, manoeuvre(t)), (0.0, 2.0), x0, method="DOP853",
                          rtol=1e-13, atol=1e-13).y[:, -1]  # fmt: skip
    law = symdyn.as_input(quat, manoeuvre)
    errors = []
    for dt in (0.02, 0.01, 0.005):
        run = symdyn.simulate(quat, x0=x0, u=law, t_final=2.0, dt=dt, method="rk4",
                              backend="numpy")  # fmt: skip
        errors.append(np.max(np.abs(run.x[-1] - reference)))
    slopes = np.diff(np.log(errors)) / np.diff(np.log([0.02, 0.01, 0.005]))
    assert np.all(np.abs(slopes - 4) < 0.3), slopes


@needs_cc
def test_the_c_simulator_normalises_as_numpy_does(quat):
    """The flip by the sim-c target: |q| = 1 to rounding, NumPy's trajectory to 1e-12."""
    u = {name: 9.81 / 4 for name in quat.input_names}
    runs = [symdyn.simulate(quat, x0=_flip_start(quat), u=u, t_final=2.0, dt=0.01,
                            method="rk4", backend=b) for b in ("c", "numpy")]  # fmt: skip
    assert np.max(np.abs(np.linalg.norm(runs[0].x[:, 6:10], axis=1) - 1)) < 4e-16
    assert np.max(np.abs(runs[0].x - runs[1].x)) < 1e-12


@pytest.mark.parametrize("backend", ["numpy", pytest.param("c", marks=needs_cc)])
def test_the_campaign_engines_normalise_after_every_step(quat, backend):
    """The flip in both engines: |q| = 1 to rounding (4e-16: two ulps) at every step, and
    the kernel's states the NumPy engine's to 1e-12."""
    x = np.array([[*[0.0] * 6, 1.0, 0.0, 0.0, 0.0, 0.0, RATE, 0.0]])
    u = np.full((1, 4), 9.81 / 4)
    p = quat.bind().array[None]
    seg = select_engine(quat, backend).advance(x, u, p, 0.0, 0.01, 200, path=True)
    norms = np.linalg.norm(seg.states[:, 0, 6:10], axis=1)
    assert np.max(np.abs(norms - 1)) < 4e-16
    reference = select_engine(quat, "numpy").advance(x, u, p, 0.0, 0.01, 200, path=True)
    assert np.max(np.abs(seg.states - reference.states)) < 1e-12
