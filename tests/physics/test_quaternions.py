"""Quaternion attitude: the algebra, the kinematics, and the quadrotor that carries it.

References:
- the 3-2-1 direction-cosine matrix of :mod:`symdyn.physics.rotations` (the lecture's
  ``R1(phi) R2(theta) R3(psi)``) and its Euler-rate kinematics ``W(phi, theta) omega``: the
  quaternion of the same angles must give the same matrix, and its rate along the Euler
  kinematics must be ``1/2 q (x) [0, omega]``;
- the quaternion algebra's closed forms (``i j = k``, the norm's product rule) and the first
  integral ``|q|^2`` (symbolically);
- scipy's DOP853 at ``rtol = 1e-12``, integrating the Euler-angle and the quaternion
  quadrotor through the same manoeuvre: the two models of one motion must agree.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from references import tumbling_thrusts
from scipy.integrate import solve_ivp

import symdyn
from symdyn.errors import ModelError
from symdyn.numeric import numpy_rhs
from symdyn.physics.quaternions import (
    dcm_from_quaternion,
    euler_321_from_quaternion,
    quaternion_from_euler_321,
    quaternion_product,
    quaternion_rate,
)
from symdyn.physics.rotations import dcm_321, euler_rate_matrix

RNG = np.random.default_rng(18)


def _angles(k: int) -> np.ndarray:
    """Random 3-2-1 angles away from gimbal lock: |theta| < 1.4 rad."""
    return np.column_stack([RNG.uniform(-3, 3, k), RNG.uniform(-1.4, 1.4, k),
                            RNG.uniform(-3, 3, k)])  # fmt: skip


def test_the_quaternion_product_is_hamilton_s():
    i, j, k, one = ([0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 0, 0, 0])
    assert list(quaternion_product(i, j)) == k
    assert list(quaternion_product(j, i)) == [0, 0, 0, -1]
    assert list(quaternion_product(i, i)) == [-1, 0, 0, 0]
    assert list(quaternion_product(one, k)) == k
    p, q = sp.Matrix(sp.symbols("a0:4")), sp.Matrix(sp.symbols("b0:4"))
    norm = sp.expand(sum(c**2 for c in quaternion_product(p, q)))
    assert sp.expand(norm - sum(c**2 for c in p) * sum(c**2 for c in q)) == 0


def test_a_quaternion_and_its_euler_angles_give_one_direction_cosine_matrix():
    """To rounding (1e-14: entries of order 1, a few operations)."""
    for phi, theta, psi in _angles(50):
        q = quaternion_from_euler_321(phi, theta, psi)
        assert abs(sum(c**2 for c in q) - 1) < 1e-14
        C = np.array(dcm_from_quaternion(q), dtype=float)
        assert np.allclose(C, np.array(dcm_321(phi, theta, psi), dtype=float), rtol=0, atol=1e-14)
        back = np.array(euler_321_from_quaternion(q), dtype=float).ravel()
        assert np.allclose(back, [phi, theta, psi], rtol=0, atol=1e-12)


def test_the_quaternion_rate_is_the_euler_kinematics_written_in_q():
    """d/dt q(phi, theta, psi) along [phi, theta, psi]' = W omega equals 1/2 q (x) [0, omega]
    (at random points, 1e-14), and |q|^2 is a first integral (symbolically)."""
    angles = sp.symbols("phi theta psi")
    omega = sp.Matrix(sp.symbols("p q r"))
    q = quaternion_from_euler_321(*angles)
    chain = q.jacobian(angles) * euler_rate_matrix(angles[0], angles[1], "exact") * omega
    residual = chain - quaternion_rate(q, omega)
    for point in _angles(20):
        values = {**dict(zip(angles, point)), **dict(zip(omega, RNG.normal(size=3)))}
        assert max(abs(float(e.xreplace(values))) for e in residual) < 1e-14
    Q = sp.Matrix(sp.symbols("q0:4"))
    assert sp.expand((Q.T * quaternion_rate(Q, omega))[0]) == 0


def test_bad_shapes_are_refused():
    with pytest.raises(ModelError, match="4 entries"):
        quaternion_product([1, 0, 0], [1, 0, 0, 0])
    with pytest.raises(ModelError, match="3 entries"):
        quaternion_rate([1, 0, 0, 0], [1, 0])


def test_the_quaternion_quadrotor_flies_as_the_euler_one():
    """Both models through the same 5 s manoeuvre by DOP853 (rtol 1e-12, atol 1e-12: each
    trajectory to about 1e-10): the states they share, and the Euler angles derived from q,
    agree to 1e-9 at every output time."""
    euler = symdyn.load_model("quadrotor")
    quat = symdyn.load_model("quadrotor", attitude="quaternion")
    assert quat.n_states == 13 and not quat.singularities
    f_e, f_q = numpy_rhs(euler), numpy_rhs(quat)
    t = np.linspace(0.0, 5.0, 51)
    x_e = np.zeros(12)
    x_q = np.zeros(13)
    x_q[6] = 1.0
    runs = [
        solve_ivp(
            lambda s, x, f=f: f(s, x, tumbling_thrusts(s)),
            (0.0, 5.0),
            x0,
            method="DOP853",
            t_eval=t,
            rtol=1e-12,
            atol=1e-12,
        )
        for f, x0 in ((f_e, x_e), (f_q, x_q))
    ]
    e, q = runs[0].y.T, runs[1].y.T
    assert np.max(np.abs(e[:, 6])) > 2.5 and 1.2 < np.max(np.abs(e[:, 7])) < 1.45  # tumbling
    shared = [0, 1, 2, 3, 4, 5, 9, 10, 11]
    assert np.max(np.abs(e[:, shared] - q[:, [0, 1, 2, 3, 4, 5, 10, 11, 12]])) < 1e-9
    angles = sp.lambdify(sp.symbols("q0:4"), euler_321_from_quaternion(sp.symbols("q0:4")))
    derived = np.array([np.ravel(angles(*row[6:10])) for row in q])
    assert np.max(np.abs(derived - e[:, 6:9])) < 1e-9
    assert np.max(np.abs(np.linalg.norm(q[:, 6:10], axis=1) - 1)) < 1e-9
