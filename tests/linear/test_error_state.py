"""The multiplicative error state of a quaternion model: A, B, and LQR on it.

References:
- the Euler-angle quadrotor's own linearisation at hover (where the attitude error and the
  Euler angles agree to first order, so the two linear models are one);
- central finite differences on the manifold: the error state's rate ``T f(q* (x) dq(z))``
  perturbed in ``z`` and ``u`` at a point that is no equilibrium, against ``T A S`` and
  ``T B``;
- the nonlinear quadrotor flown by scipy's DOP853 under the LQR gain of the error state
  (python-control's ``lqr`` through :func:`symdyn.lqr`), from 30 deg of roll, 60 deg of yaw
  and a metre off.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import symdyn
from symdyn.errors import ModelError
from symdyn.linear.error_state import (
    attitude_error,
    linearize_error_state,
    quaternion_left_matrix,
)
from symdyn.numeric import numpy_rhs

RNG = np.random.default_rng(12)


@pytest.fixture(scope="module")
def quat():
    return symdyn.load_model("quadrotor", attitude="quaternion")


def test_at_hover_the_error_state_is_the_euler_model(quat):
    error = linearize_error_state(quat, "hover")
    euler = symdyn.linearize(symdyn.load_model("quadrotor"), "hover")
    assert error.state_names[6:9] == ("dtheta_x", "dtheta_y", "dtheta_z")
    assert np.allclose(error.A, euler.A, rtol=0, atol=1e-12)
    assert np.allclose(error.B, euler.B, rtol=0, atol=1e-12)
    assert np.array_equal(error.x0, np.zeros(12)) and np.array_equal(error.f0, np.zeros(12))


def _unit(v):
    return v / np.linalg.norm(v)


def test_a_and_b_are_finite_differences_on_the_manifold(quat):
    """At a tumbling, accelerating point: z -> q = q* (x) [sqrt(1 - |z|^2/4), z/2], the
    error's rate 2 vec(q*^-1 (x) q'), central differences with h = 1e-5 (truncation ~h^2 =
    1e-10 times third derivatives of order 1e2, rounding ~1e-16 |f| / h = 1e-9): 1e-8
    relative to the largest entry."""
    f = numpy_rhs(quat)
    x0 = RNG.normal(size=13)
    x0[6:10] = q_ref = _unit(RNG.normal(size=4))
    u0 = 2.0 + 0.5 * RNG.normal(size=4)
    lin = linearize_error_state(quat, x=x0, u=u0, warn=False)
    L = quaternion_left_matrix(q_ref)

    def error_rate(z: np.ndarray, u: np.ndarray) -> np.ndarray:
        dtheta = z[6:9]
        dq = np.concatenate([[np.sqrt(1 - dtheta @ dtheta / 4)], dtheta / 2])
        x = np.concatenate([z[:6], L @ dq, z[9:]])
        rate = f(0.0, x, u)
        return np.concatenate([rate[:6], 2 * (L.T @ rate[6:10])[1:], rate[10:]])

    z0 = np.concatenate([x0[:6], np.zeros(3), x0[10:]])
    h = 1e-5
    for M, vector, which in ((lin.A, z0, "z"), (lin.B, u0, "u")):
        fd = np.empty_like(M)
        for j in range(len(vector)):
            step = np.zeros(len(vector))
            step[j] = h
            if which == "z":
                fd[:, j] = (error_rate(z0 + step, u0) - error_rate(z0 - step, u0)) / (2 * h)
            else:
                fd[:, j] = (error_rate(z0, u0 + step) - error_rate(z0, u0 - step)) / (2 * h)
        assert np.max(np.abs(fd - M)) < 1e-8 * np.max(np.abs(M)), which
    assert np.allclose(lin.f0, error_rate(z0, u0), rtol=0, atol=1e-12)


def test_lqr_on_the_error_state_holds_the_quaternion_quadrotor_in_hover(quat):
    """From 30 deg of roll, 60 deg of yaw and (1, -1, 0.5) m off, the nonlinear model under
    u = u* - K [x - x*, dtheta(q), omega] (DOP853, rtol 1e-10) is back at hover within
    1e-6 after 20 s: the loop's slowest mode, -1.0 1/s, shrinks the error by e^-20."""
    lin = linearize_error_state(quat, "hover")
    K, _, E = symdyn.lqr(lin, np.eye(12), np.eye(4))
    assert (E.real < 0).all()
    f = numpy_rhs(quat)
    u_hover, q_ref = lin.u0, np.array([1.0, 0.0, 0.0, 0.0])

    def law(x: np.ndarray) -> np.ndarray:
        e = np.concatenate([x[:6], attitude_error(x[6:10], q_ref), x[10:]])
        return u_hover - K @ e

    start = np.zeros(13)
    start[:3] = [1.0, -1.0, 0.5]
    start[6:10] = np.ravel(np.array(symdyn.quaternion_from_euler_321(np.pi / 6, 0.0, np.pi / 3),
                                    dtype=float))  # fmt: skip
    run = solve_ivp(lambda t, x: f(t, x, law(x)), (0.0, 20.0), start, method="DOP853",
                    rtol=1e-10, atol=1e-12)  # fmt: skip
    end = run.y[:, -1]
    assert np.max(np.abs(np.concatenate([end[:6], end[7:]]))) < 1e-6
    assert abs(end[6] - 1.0) < 1e-6


def test_the_attitude_error_is_one_for_q_and_minus_q():
    q_ref = _unit(RNG.normal(size=4))
    q = _unit(q_ref + 0.05 * RNG.normal(size=4))
    assert np.allclose(attitude_error(q, q_ref), attitude_error(-q, q_ref), rtol=0, atol=0)
    assert np.allclose(attitude_error(q_ref, q_ref), 0.0, rtol=0, atol=1e-15)


def test_what_has_no_error_state_is_refused(quat):
    with pytest.raises(ModelError, match="declares no quaternion"):
        linearize_error_state(symdyn.load_model("quadrotor"), "hover")
    with pytest.raises(ModelError, match="not of unit norm"):
        linearize_error_state(quat, "hover", x={"q0": 0.9}, warn=False)
