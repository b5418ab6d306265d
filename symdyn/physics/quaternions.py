"""Unit quaternions for attitude without singularities: products, kinematics, DCM, Euler angles.

Conventions: scalar-first Hamilton quaternions ``q = [q0, q1, q2, q3]`` (``q0`` the scalar
part), the product ``p (x) q`` of :func:`quaternion_product`. The attitude quaternion of a
body rotates its coordinates into the inertial frame's, ``v_I = q (x) [0, v_B] (x) q*``, so
with the body angular velocity ``omega_B = [p, q, r]`` (body axes) the kinematics are

    q' = 1/2 q (x) [0, omega_B]                         (:func:`quaternion_rate`)

with no singularity anywhere. The inertial-to-body direction-cosine matrix, the ``C_BI`` of
:func:`symdyn.physics.rotations.dcm_321`, is the transpose of ``q``'s rotation matrix
(:func:`dcm_from_quaternion`). The 3-2-1 Euler angles of the lecture and a quaternion are
related by :func:`quaternion_from_euler_321` (``q = q_z(psi) (x) q_y(theta) (x) q_x(phi)``)
and :func:`euler_321_from_quaternion` (derived outputs; the pitch's ``asin`` is where the
Euler angles, not the quaternion, meet their singularity).

The kinematics keep ``|q|`` constant exactly (``d|q|^2/dt = 2 q . q' = 0``); a numerical
integrator keeps it only to its own error, so the models that carry quaternions declare the
unit norm a model must keep.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import sympy as sp

from ..errors import ModelError

__all__ = [
    "dcm_from_quaternion",
    "euler_321_from_quaternion",
    "quaternion_from_euler_321",
    "quaternion_product",
    "quaternion_rate",
]

#: A 3- or 4-vector: a sympy Matrix (column or row) or a sequence of entries.
Vector: TypeAlias = "sp.Matrix | Sequence[sp.Expr | float]"


def _column(v: Vector, size: int, what: str) -> sp.Matrix:
    out = sp.Matrix(v)
    if out.shape not in ((size, 1), (1, size)):
        raise ModelError(f"{what} must have {size} entries, got shape {out.shape}")
    return out.reshape(size, 1)


def quaternion_product(p: Vector, q: Vector) -> sp.Matrix:
    """The Hamilton product ``p (x) q`` of scalar-first quaternions, a (4, 1) column.

    Examples
    --------
    >>> quaternion_product([0, 1, 0, 0], [0, 0, 1, 0]).T  # i j = k
    Matrix([[0, 0, 0, 1]])
    """
    a, b = _column(p, 4, "p"), _column(q, 4, "q")
    s, v = a[0], a[1:, 0]
    t, w = b[0], b[1:, 0]
    return sp.Matrix.vstack(sp.Matrix([s * t - v.dot(w)]), s * w + t * v + v.cross(w))


def quaternion_rate(q: Vector, omega: Vector) -> sp.Matrix:
    """``q' = 1/2 q (x) [0, omega]``: the attitude quaternion's rate for the body rates
    ``omega`` (body axes).

    Examples
    --------
    >>> import sympy as sp
    >>> r = sp.Symbol("r")
    >>> quaternion_rate([1, 0, 0, 0], [0, 0, r]).T  # a yaw rate turns about z
    Matrix([[0, 0, 0, r/2]])
    """
    w = _column(omega, 3, "omega")
    return quaternion_product(q, [0, w[0], w[1], w[2]]) / 2


def dcm_from_quaternion(q: Vector) -> sp.Matrix:
    """``C_BI``, the inertial-to-body direction-cosine matrix of the attitude quaternion ``q``
    (unit norm assumed: the transpose of its rotation matrix).

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn.physics.rotations import dcm_321
    >>> angles = (0.1, -0.4, 2.0)
    >>> C = dcm_from_quaternion(quaternion_from_euler_321(*angles))
    >>> bool((C - dcm_321(*angles)).norm() < 1e-14)
    True
    """
    q0, q1, q2, q3 = _column(q, 4, "q")
    R = sp.Matrix([
        [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)],
    ])  # fmt: skip
    return R.T


def quaternion_from_euler_321(
    phi: sp.Expr | float, theta: sp.Expr | float, psi: sp.Expr | float
) -> sp.Matrix:
    """The attitude quaternion of the 3-2-1 Euler angles (yaw ``psi``, pitch ``theta``, roll
    ``phi``): ``q_z(psi) (x) q_y(theta) (x) q_x(phi)``, with ``q0 >= 0`` for ``|angles| <=
    pi/2``."""
    half = [sp.sympify(a) / 2 for a in (phi, theta, psi)]
    c = [sp.cos(a) for a in half]
    s = [sp.sin(a) for a in half]
    return sp.Matrix([
        c[0] * c[1] * c[2] + s[0] * s[1] * s[2],
        s[0] * c[1] * c[2] - c[0] * s[1] * s[2],
        c[0] * s[1] * c[2] + s[0] * c[1] * s[2],
        c[0] * c[1] * s[2] - s[0] * s[1] * c[2],
    ])  # fmt: skip


def euler_321_from_quaternion(q: Vector) -> sp.Matrix:
    """The 3-2-1 Euler angles ``[phi, theta, psi]`` of a unit attitude quaternion (derived
    outputs): ``atan2`` for roll and yaw, ``asin`` for pitch, its argument clipped to [-1, 1]
    against rounding. At ``theta = +-pi/2`` roll and yaw are not separable: the angles, not
    the attitude, are singular there."""
    q0, q1, q2, q3 = _column(q, 4, "q")
    sine = 2 * (q0 * q2 - q3 * q1)
    return sp.Matrix([
        sp.atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1**2 + q2**2)),
        sp.asin(sp.Min(1, sp.Max(-1, sine))),
        sp.atan2(2 * (q0 * q3 + q1 * q2), 1 - 2 * (q2**2 + q3**2)),
    ])  # fmt: skip
