"""Transport theorem and Newton-Euler equations.

References: the lecture's proof of the transport theorem (unit-vector derivatives typed in
from the slide), sympy.physics.vector's frame derivatives as an independent implementation,
and the lecture's component form of Euler's equation for a diagonal inertia.
"""

from __future__ import annotations

import pytest
import sympy as sp
from sympy.physics.vector import ReferenceFrame, dynamicsymbols

from symdyn import (
    BodyKinematics,
    RigidBody,
    inertia_tensor,
    load_model,
    total_wrench,
    transport_theorem,
)
from symdyn.physics.actuators import Rotor

t = sp.Symbol("t")


def is_zero(m: sp.Matrix) -> bool:
    return sp.simplify(m) == sp.zeros(*m.shape)


def test_transport_theorem_reproduces_the_lecture_proof():
    """d x/dt = sum(dx_n/dt e_n) + sum(x_n de_n/dt) with the lecture's de_n/dt."""
    xi, xj, xk = (sp.Function(n)(t) for n in ("x_i", "x_j", "x_k"))
    wi, wj, wk = sp.symbols("omega_i omega_j omega_k")
    i, j, k = (sp.eye(3)[:, n] for n in range(3))
    # Rotation of the unit vectors, as on the slide
    di = wk * j - wj * k
    dj = wi * k - wk * i
    dk = wj * i - wi * j
    chain_rule = xi.diff(t) * i + xj.diff(t) * j + xk.diff(t) * k + xi * di + xj * dj + xk * dk
    # The slide's intermediate line: the unit-vector terms collect into omega x x
    frame_change = xi * di + xj * dj + xk * dk
    lecture_line = (xk * wj - xj * wk) * i + (xi * wk - xk * wi) * j + (xj * wi - xi * wj) * k
    assert is_zero(frame_change - lecture_line)
    omega = sp.Matrix([wi, wj, wk])
    x = sp.Matrix([xi, xj, xk])
    assert is_zero(frame_change - omega.cross(x))
    assert is_zero(transport_theorem(x, omega, t) - chain_rule)
    # and each unit-vector derivative is itself the transport theorem of a body-fixed vector
    for e, de in ((i, di), (j, dj), (k, dk)):
        assert is_zero(transport_theorem(e, omega, t) - de)


def test_transport_theorem_matches_sympy_physics_vector():
    """Inertial derivative of a body-frame vector in a body rotating with 3-2-1 angles."""
    q = dynamicsymbols("phi theta psi")
    tt = dynamicsymbols._t
    comps = dynamicsymbols("a b c")
    N = ReferenceFrame("N")
    B = ReferenceFrame("B")
    B.orient_body_fixed(N, (q[2], q[1], q[0]), "ZYX")
    vec = comps[0] * B.x + comps[1] * B.y + comps[2] * B.z
    reference = vec.dt(N)
    reference_B = sp.Matrix([reference.dot(B.x), reference.dot(B.y), reference.dot(B.z)])
    w = B.ang_vel_in(N)
    omega_B = sp.Matrix([w.dot(B.x), w.dot(B.y), w.dot(B.z)])
    assert is_zero(transport_theorem(comps, omega_B, tt) - reference_B)


def test_euler_equation_residual_vanishes_for_a_full_inertia_tensor():
    """omegadot = I^-1 (N - w x I w) satisfies I omegadot + w x I w = N (full symmetric I)."""
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz = sp.symbols("Ixx Iyy Izz Ixy Ixz Iyz")
    body = RigidBody(sp.Symbol("m"), inertia_tensor(Ixx, Iyy, Izz, Ixy, Ixz, Iyz))
    w = sp.Matrix(sp.symbols("p q r"))
    N = sp.Matrix(sp.symbols("N_x N_y N_z"))
    wdot = body.angular_acceleration(N, w)
    assert is_zero(body.euler_residual(N, w, wdot))


def test_rigid_body_rejects_asymmetric_inertia():
    with pytest.raises(ValueError, match="symmetric"):
        RigidBody(1.0, sp.Matrix([[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]))


def test_quadrotor_small_angle_rotation_equals_lecture_component_form():
    """With omega_B = d/dt[phi theta psi] and I = diag(Ix, Iy, Iz), Euler's equation is

    N = [Ix phi'' + theta' psi' (Iz - Iy), Iy theta'' + phi' psi' (Ix - Iz),
         Iz psi'' + phi' theta' (Iy - Ix)]       (lecture, "Dynamics of Quadrotor: EOM").
    """
    model = load_model("quadrotor", attitude="small_angle")
    s = model.namespace
    p, q, r = s["p"], s["q"], s["r"]
    Ix, Iy, Iz = s["Ix"], s["Iy"], s["Iz"]
    f = model.f
    # small-angle kinematics: phi' = p, theta' = q, psi' = r, so phi'' = p' etc.
    assert list(f[6:9]) == [p, q, r]
    phid, thetad, psid = p, q, r
    phidd, thetadd, psidd = f[9], f[10], f[11]
    lecture = sp.Matrix(
        [
            Ix * phidd + thetad * psid * (Iz - Iy),
            Iy * thetadd + phid * psid * (Ix - Iz),
            Iz * psidd + phid * thetad * (Iy - Ix),
        ]
    )
    # N computed independently of the rigid-body code: the rotor wrench sum alone
    l, k = s["l"], s["k"]
    rotors = [
        Rotor(f"T{i + 1}", arm, spin, k)
        for i, (arm, spin) in enumerate(
            [((l, 0, 0), 1), ((0, l, 0), -1), ((-l, 0, 0), 1), ((0, -l, 0), -1)]
        )
    ]
    kin = BodyKinematics(sp.zeros(3, 1), sp.eye(3), s["m"])
    _, N = total_wrench(rotors, kin)
    assert is_zero(lecture - N)
