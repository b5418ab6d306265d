"""Elementary rotations, the 3-2-1 direction-cosine matrix and Euler-rate kinematics.

Conventions (the lecture's): the matrices are *frame* (passive) rotations. A vector with
inertial coordinates ``[X, Y, Z]`` has body coordinates

    [x, y, z]^T = R1(phi) R2(theta) R3(psi) [X, Y, Z]^T,

with yaw ``psi`` about z, then pitch ``theta`` about the new y, then roll ``phi`` about the new
x (the aerospace 3-2-1 sequence). :func:`dcm_321` is that product, the inertial-to-body
direction-cosine matrix ``C_BI``; its transpose maps body coordinates to inertial ones.

The Euler rates follow from the body angular velocity ``omega_B = [p, q, r]`` through
``[phidot, thetadot, psidot]^T = W(phi, theta) [p, q, r]^T``. ``W`` is singular where
``cos(theta) = 0`` (gimbal lock). Symbolically it is returned as it is; evaluated at numbers,
:func:`euler_rate_matrix` raises :class:`~symdyn.errors.GimbalLockError` when
``|cos(theta)| < GIMBAL_LOCK_TOLERANCE`` instead of returning rates of 1e16 rad/s.
"""

from __future__ import annotations

from typing import Literal

import sympy as sp

from ..errors import GimbalLockError

__all__ = [
    "GIMBAL_LOCK_TOLERANCE",
    "EulerKinematics",
    "R1",
    "R2",
    "R3",
    "dcm_321",
    "euler_rate_matrix",
    "check_gimbal_lock",
]

#: Numeric guard of the Euler-rate kinematics: ``|cos(theta)|`` below this is gimbal lock.
#: At ``|cos(theta)| = 1e-6`` the rates are already amplified a million-fold, so values
#: closer to the pole carry no useful information.
GIMBAL_LOCK_TOLERANCE: float = 1e-6

#: How Euler-angle rates are obtained from body rates: ``"exact"`` uses ``W(phi, theta)``;
#: ``"small_angle"`` is the lecture's shortcut ``omega_B = d/dt [phi, theta, psi]``, valid only
#: near level attitude.
EulerKinematics = Literal["exact", "small_angle"]


def R1(phi: sp.Expr | float) -> sp.Matrix:
    """Elementary frame rotation by ``phi`` about the x axis.

    Parameters
    ----------
    phi : sympy expression or float
        Rotation angle in radians.

    Returns
    -------
    sympy.Matrix, shape (3, 3)
        ``[[1, 0, 0], [0, cos, sin], [0, -sin, cos]]``.

    Examples
    --------
    >>> import sympy as sp
    >>> R1(sp.Symbol("phi"))[1, 2]
    sin(phi)
    """
    c, s = sp.cos(phi), sp.sin(phi)
    return sp.Matrix([[1, 0, 0], [0, c, s], [0, -s, c]])


def R2(theta: sp.Expr | float) -> sp.Matrix:
    """Elementary frame rotation by ``theta`` about the y axis.

    Parameters
    ----------
    theta : sympy expression or float
        Rotation angle in radians.

    Returns
    -------
    sympy.Matrix, shape (3, 3)
        ``[[cos, 0, -sin], [0, 1, 0], [sin, 0, cos]]``.
    """
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def R3(psi: sp.Expr | float) -> sp.Matrix:
    """Elementary frame rotation by ``psi`` about the z axis.

    Parameters
    ----------
    psi : sympy expression or float
        Rotation angle in radians.

    Returns
    -------
    sympy.Matrix, shape (3, 3)
        ``[[cos, sin, 0], [-sin, cos, 0], [0, 0, 1]]``.
    """
    c, s = sp.cos(psi), sp.sin(psi)
    return sp.Matrix([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def dcm_321(phi: sp.Expr | float, theta: sp.Expr | float, psi: sp.Expr | float) -> sp.Matrix:
    """Inertial-to-body direction-cosine matrix of the 3-2-1 Euler sequence.

    Parameters
    ----------
    phi, theta, psi : sympy expression or float
        Roll, pitch and yaw in radians.

    Returns
    -------
    sympy.Matrix, shape (3, 3)
        ``C_BI = R1(phi) R2(theta) R3(psi)``: body coordinates = ``C_BI`` @ inertial ones.

    Examples
    --------
    >>> import sympy as sp
    >>> phi, theta, psi = sp.symbols("phi theta psi")
    >>> dcm_321(phi, theta, psi)[0, 2]
    -sin(theta)
    """
    return R1(phi) * R2(theta) * R3(psi)


def check_gimbal_lock(theta: sp.Expr | float, tolerance: float = GIMBAL_LOCK_TOLERANCE) -> None:
    """Raise :class:`GimbalLockError` if a numeric pitch angle is at gimbal lock.

    Symbolic angles pass unchecked: the singularity is then part of the expression.

    Parameters
    ----------
    theta : sympy expression or float
        Pitch angle in radians.
    tolerance : float
        ``|cos(theta)|`` below this counts as gimbal lock.
    """
    value = sp.sympify(theta)
    if not value.is_number:
        return
    c = abs(complex(sp.N(sp.cos(value))))
    if c < tolerance:
        raise GimbalLockError(
            f"Euler-rate kinematics are singular at theta = {float(sp.N(value)):.17g} rad "
            f"(|cos(theta)| = {c:.3g} < {tolerance:g}): the 3-2-1 Euler angles cannot "
            "represent this attitude's rates. Use a different Euler sequence or quaternions "
            "for motions through pitch +-90 degrees."
        )


def euler_rate_matrix(
    phi: sp.Expr | float,
    theta: sp.Expr | float,
    kinematics: EulerKinematics = "exact",
) -> sp.Matrix:
    """Matrix ``W`` with ``[phidot, thetadot, psidot]^T = W [p, q, r]^T`` (3-2-1 angles).

    Parameters
    ----------
    phi, theta : sympy expression or float
        Roll and pitch in radians (yaw does not enter).
    kinematics : {"exact", "small_angle"}
        ``"exact"`` gives the full ``W(phi, theta)``; ``"small_angle"`` gives the identity,
        the lecture's shortcut ``omega_B = d/dt [phi, theta, psi]``.

    Returns
    -------
    sympy.Matrix, shape (3, 3)

    Raises
    ------
    GimbalLockError
        If ``theta`` is a number with ``|cos(theta)| < GIMBAL_LOCK_TOLERANCE`` (exact only).

    Examples
    --------
    >>> import sympy as sp
    >>> phi, theta = sp.symbols("phi theta")
    >>> euler_rate_matrix(phi, theta)[2, 2]
    cos(phi)/cos(theta)
    """
    if kinematics == "small_angle":
        return sp.eye(3)
    if kinematics != "exact":
        raise ValueError(f"kinematics must be 'exact' or 'small_angle', not {kinematics!r}")
    check_gimbal_lock(theta)
    sphi, cphi = sp.sin(phi), sp.cos(phi)
    ttheta, ctheta = sp.tan(theta), sp.cos(theta)
    return sp.Matrix(
        [
            [1, sphi * ttheta, cphi * ttheta],
            [0, cphi, -sphi],
            [0, sphi / ctheta, cphi / ctheta],
        ]
    )
