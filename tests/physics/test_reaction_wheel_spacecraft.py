"""The reaction-wheel spacecraft (a gyrostat): its invariants and a quaternion attitude control.

References:
- the invariants of a free gyrostat: its kinetic energy ``omega' J_s omega / 2 + sum h^2 /
  (2 J_w)`` (symbolically constant along f without torques, and to RK4's error with the
  slope test) and its angular momentum in inertial axes, ``R(q) (J_s omega + h)``, constant
  whatever the wheels do (internal torques), to RK4's error, slope 4;
- python-control's ``lqr`` on the error state's (dtheta, omega) part, and the closed form of
  the end of a slew: all the momentum the body had is in the wheels, ``h = H_I``.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import symdyn
from symdyn import attitude_error, linearize_error_state
from symdyn.numeric import numpy_rhs

J_S = np.array([10.0, 12.0, 8.0]) - 0.01  # the defaults, less the wheels' axial inertia
J_W = 0.01


@pytest.fixture(scope="module")
def craft():
    return symdyn.load_model("reaction_wheel_spacecraft")


def _energy(x: np.ndarray) -> np.ndarray:
    return 0.5 * np.sum(J_S * x[..., 4:7] ** 2, -1) + 0.5 * np.sum(x[..., 7:] ** 2, -1) / J_W


def _momentum(x: np.ndarray) -> np.ndarray:
    """H in inertial axes, R(q) H_B, row by row."""
    R = [np.array(symdyn.dcm_from_quaternion(row[:4]), dtype=float).T for row in x]
    return np.array([r @ (J_S * row[4:7] + row[7:]) for r, row in zip(R, x)])


def test_the_free_gyrostat_s_energy_is_constant_symbolically(craft):
    w, h = sp.Matrix(craft.x[4:7]), sp.Matrix(craft.x[7:])
    J = sp.diag(*[craft.symbol(n) - craft.symbol("Jw") for n in ("Jx", "Jy", "Jz")])
    T = (w.T * J * w)[0] / 2 + (h.T * h)[0] / (2 * craft.symbol("Jw"))
    rate = (sp.Matrix([T]).jacobian(sp.Matrix(craft.x)) * craft.f)[0]
    assert sp.simplify(rate.xreplace(dict.fromkeys(craft.u, 0))) == 0


X0 = np.array([1.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.5, 0.5, 1.0, -0.3])  # tumbling, wheels spun


@pytest.mark.parametrize("wheels", ["free", "driven"])
def test_rk4_keeps_the_invariants_to_its_order(craft, wheels):
    """20 s by RK4 at dt = 0.2, 0.1, 0.05: the drift of the inertial angular momentum (and,
    with the wheels free, of the energy) falls as dt^4 (slopes within 0.2 of 4)."""
    if wheels == "free":
        u = np.zeros(6)
    else:  # the motors drive the wheels: internal torques, H_I stays, the energy does not
        u = symdyn.as_input(craft, lambda t: np.array([0.05 * np.sin(t), 0.05 * np.cos(0.7 * t),
                                                       -0.03, 0.0, 0.0, 0.0]))  # fmt: skip
    drift: dict[str, list[float]] = {"H": [], "T": []}
    steps = (0.2, 0.1, 0.05)
    for dt in steps:
        run = symdyn.simulate(craft, x0=X0, u=u, t_final=20.0, dt=dt, method="rk4",
                              backend="numpy")  # fmt: skip
        H = _momentum(run.x)
        drift["H"].append(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]))
        T = _energy(run.x)
        drift["T"].append(np.max(np.abs(T - T[0])) / T[0])
    for name in ("H", "T") if wheels == "free" else ("H",):
        slopes = np.diff(np.log(drift[name])) / np.diff(np.log(steps))
        assert np.all(np.abs(slopes - 4) < 0.2), (name, slopes)
    if wheels == "driven":
        assert drift["T"][-1] > 1e-3  # the motors did work: the energy is no invariant now


def test_a_quaternion_lqr_slews_the_spacecraft_with_its_wheels(craft):
    """LQR on the error state's (dtheta, omega) at rest, wheel torques clipped at 0.1 N m,
    from 0.55 rad off and tumbling at 0.02 rad/s: after 300 s (the slowest mode, -0.10 1/s,
    leaves e^-31 of the error) the attitude is back to 1e-9, and the wheels hold all the
    momentum the body had, h = H_I (the invariant; DOP853 at rtol 1e-10: 1e-8)."""
    lin = linearize_error_state(craft, "rest")
    assert lin.state_names[:6] == ("dtheta_x", "dtheta_y", "dtheta_z", "p", "q", "r")
    K, _, E = control.lqr(lin.A[:6, :6], lin.B[:6, :3], np.diag([1.0] * 3 + [100.0] * 3),
                          10 * np.eye(3))  # fmt: skip
    assert np.all(E.real < -0.1)
    f, q_ref = numpy_rhs(craft), np.array([1.0, 0.0, 0.0, 0.0])

    def law(x: np.ndarray) -> np.ndarray:
        e = np.concatenate([attitude_error(x[:4], q_ref), x[4:7]])
        return np.concatenate([np.clip(-K @ e, -0.1, 0.1), np.zeros(3)])

    x0 = np.zeros(10)
    x0[:4] = np.ravel(np.array(symdyn.quaternion_from_euler_321(0.2, -0.1, 0.5), dtype=float))
    x0[4:7] = [0.01, -0.02, 0.01]
    run = solve_ivp(lambda t, x: f(t, x, law(x)), (0.0, 300.0), x0, method="DOP853",
                    rtol=1e-10, atol=1e-12)  # fmt: skip
    end = run.y[:, -1]
    assert np.max(np.abs(attitude_error(end[:4], q_ref))) < 1e-9
    assert np.max(np.abs(end[4:7])) < 1e-9
    assert np.allclose(end[7:], _momentum(x0[None])[0], rtol=0, atol=1e-8)
