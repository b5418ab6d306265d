"""Rotations: the lecture's elementary rotations and 3-2-1 DCM, Euler-rate kinematics.

References: the lecture's DCM (typed in below from the slide "Dynamics of Quadrotor"), and
sympy.physics.vector as an independent implementation of body-fixed rotations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from sympy.physics.vector import ReferenceFrame, dynamicsymbols

from symdyn import R1, R2, R3, GimbalLockError, dcm_321, euler_rate_matrix, load_model
from symdyn.physics.rotations import GIMBAL_LOCK_TOLERANCE

phi, theta, psi = sp.symbols("phi theta psi")


def is_zero(m: sp.Matrix) -> bool:
    return sp.simplify(m) == sp.zeros(*m.shape)


def test_dcm_equals_lecture_matrix_entry_by_entry():
    """The 3-2-1 DCM R1(phi) R2(theta) R3(psi), against the lecture's printed matrix."""
    c, s = sp.cos, sp.sin
    lecture = sp.Matrix(
        [
            [c(theta) * c(psi), c(theta) * s(psi), -s(theta)],
            [
                -c(phi) * s(psi) + s(phi) * s(theta) * c(psi),
                c(phi) * c(psi) + s(phi) * s(theta) * s(psi),
                s(phi) * c(theta),
            ],
            [
                s(phi) * s(psi) + c(phi) * s(theta) * c(psi),
                -s(phi) * c(psi) + c(phi) * s(theta) * s(psi),
                c(phi) * c(theta),
            ],
        ]
    )
    C = dcm_321(phi, theta, psi)
    for i in range(3):
        for j in range(3):
            assert sp.simplify(C[i, j] - lecture[i, j]) == 0, (i, j)


@pytest.mark.parametrize("R", [R1, R2, R3])
def test_elementary_rotations_are_proper_orthogonal(R):
    a = sp.Symbol("a")
    M = R(a)
    assert is_zero(M * M.T - sp.eye(3))
    assert sp.simplify(M.det()) == 1
    assert M.subs(a, 0) == sp.eye(3)


def test_dcm_is_proper_orthogonal():
    C = dcm_321(phi, theta, psi)
    assert is_zero(C * C.T - sp.eye(3))
    assert is_zero(C.T * C - sp.eye(3))
    assert sp.simplify(C.det()) == 1


def test_frame_rotation_sense():
    """Passive convention: after yawing the frame by +90 deg, inertial X lies along body -y."""
    X_inertial = sp.Matrix([1, 0, 0])
    assert R3(sp.pi / 2) * X_inertial == sp.Matrix([0, -1, 0])
    # body x axis (first row of C_BI) points along inertial Y after a +90 deg yaw
    assert dcm_321(0, 0, sp.pi / 2)[0, :] == sp.Matrix([[0, 1, 0]])


def test_dcm_matches_sympy_physics_vector():
    """Independent implementation: body-fixed Z-Y-X orientation in sympy.physics.vector."""
    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    B.orient_body_fixed(N, (psi, theta, phi), "ZYX")
    assert is_zero(B.dcm(N) - dcm_321(phi, theta, psi))


def test_euler_rate_matrix_inverts_the_angular_velocity_map():
    """omega_B from sympy.physics.vector's angular velocity equals W^-1 [phidot thetadot psidot].

    W itself is checked by W(phi, theta) * omega_B(rates) == rates.
    """
    q = dynamicsymbols("phi theta psi")
    t = dynamicsymbols._t
    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    B.orient_body_fixed(N, (q[2], q[1], q[0]), "ZYX")
    w = B.ang_vel_in(N)
    omega_B = sp.Matrix([w.dot(B.x), w.dot(B.y), w.dot(B.z)])
    rates = sp.Matrix([qi.diff(t) for qi in q])
    W = euler_rate_matrix(q[0], q[1])
    assert is_zero(W * omega_B - rates)


def test_euler_rates_from_dcm_derivative():
    """Second, library-free derivation: dC/dt = -[omega x] C for the inertial-to-body DCM."""
    t = sp.Symbol("t")
    f_phi, f_theta, f_psi = (sp.Function(n)(t) for n in ("phi", "theta", "psi"))
    C = dcm_321(f_phi, f_theta, f_psi)
    skew = -C.diff(t) * C.T
    omega = sp.Matrix([skew[2, 1], skew[0, 2], skew[1, 0]])
    rates = sp.Matrix([f_phi.diff(t), f_theta.diff(t), f_psi.diff(t)])
    assert is_zero(skew + skew.T)
    assert is_zero(euler_rate_matrix(f_phi, f_theta) * omega - rates)


def test_small_angle_option_is_the_lecture_shortcut():
    assert euler_rate_matrix(phi, theta, "small_angle") == sp.eye(3)
    with pytest.raises(ValueError, match="exact' or 'small_angle"):
        euler_rate_matrix(phi, theta, "approximate")


@pytest.mark.parametrize("pitch", [sp.pi / 2, -sp.pi / 2, math.pi / 2, -math.pi / 2])
def test_gimbal_lock_is_an_error_not_a_huge_rate(pitch):
    with pytest.raises(GimbalLockError, match="singular at theta"):
        euler_rate_matrix(0.1, pitch)


def test_near_gimbal_lock_still_evaluates():
    pitch = math.pi / 2 - 10 * GIMBAL_LOCK_TOLERANCE
    W = np.array(euler_rate_matrix(0.0, pitch), dtype=float)
    assert np.isfinite(W).all()


@pytest.mark.parametrize("sign", [1, -1])
def test_model_evaluation_at_gimbal_lock_raises(sign):
    model = load_model("quadrotor")
    x = np.zeros(12)
    x[7] = sign * math.pi / 2
    x[9:12] = [0.1, 0.2, 0.3]
    with pytest.raises(GimbalLockError, match="gimbal lock"):
        model.evaluate(x, [1.0, 1.0, 1.0, 1.0])
    # the small-angle model has no such singularity (and no such guard)
    small = load_model("quadrotor", attitude="small_angle")
    assert np.isfinite(small.evaluate(x, [1.0, 1.0, 1.0, 1.0])).all()
