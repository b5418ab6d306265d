"""Planar kinematics and the input conversions of the kinematic bicycle.

The lecture's bicycle moves at speed ``v`` along its heading ``theta``:
``x' = v cos(theta), y' = v sin(theta)``, obtained here by rotating the body velocity
``[v, 0, 0]`` to inertial axes with ``R3(theta)^T``. Its heading rate can be commanded in
three equivalent ways, related by the lecture's conversions:

    turn rate   thetadot = v tan(delta) / L
    curvature   kappa    = tan(delta) / L = thetadot / v

Every conversion is given in both directions. They accept sympy expressions or numbers; with
numbers they refuse the points where the conversion does not exist (``cos(delta) = 0``,
``v = 0``) instead of returning an infinity.
"""

from __future__ import annotations

from typing import TypeAlias

import sympy as sp

from ..errors import SingularityError
from .rotations import R3

__all__ = [
    "planar_velocity",
    "steering_to_turn_rate",
    "turn_rate_to_steering",
    "steering_to_curvature",
    "curvature_to_steering",
    "turn_rate_to_curvature",
    "curvature_to_turn_rate",
]

Scalar: TypeAlias = sp.Expr | float


def _numeric_zero(value: Scalar, what: str) -> None:
    v = sp.sympify(value)
    if v.is_number and abs(complex(sp.N(v))) < 1e-12:
        raise SingularityError(what)


def planar_velocity(speed: Scalar, heading: Scalar) -> sp.Matrix:
    """Inertial ``[x', y']`` of a body moving at ``speed`` along ``heading`` (about z).

    Returns
    -------
    sympy.Matrix, shape (2, 1)
        ``[speed cos(heading), speed sin(heading)]``.
    """
    v_inertial = R3(heading).T * sp.Matrix([speed, 0, 0])
    return v_inertial[:2, :]


def steering_to_turn_rate(delta: Scalar, v: Scalar, L: Scalar) -> sp.Expr:
    """``thetadot = v tan(delta) / L``."""
    _numeric_zero(sp.cos(delta), f"steering angle delta = {delta} rad: tan(delta) is infinite")
    return v * sp.tan(delta) / L


def turn_rate_to_steering(turn_rate: Scalar, v: Scalar, L: Scalar) -> sp.Expr:
    """``delta = atan(L thetadot / v)``; undefined at ``v = 0``."""
    _numeric_zero(v, "speed v = 0: no steering angle gives a turn rate when standing still")
    return sp.atan(L * turn_rate / v)


def steering_to_curvature(delta: Scalar, L: Scalar) -> sp.Expr:
    """``kappa = tan(delta) / L``."""
    _numeric_zero(sp.cos(delta), f"steering angle delta = {delta} rad: tan(delta) is infinite")
    return sp.tan(delta) / L


def curvature_to_steering(kappa: Scalar, L: Scalar) -> sp.Expr:
    """``delta = atan(kappa L)``."""
    return sp.atan(kappa * L)


def turn_rate_to_curvature(turn_rate: Scalar, v: Scalar) -> sp.Expr:
    """``kappa = thetadot / v``; undefined at ``v = 0``."""
    _numeric_zero(v, "speed v = 0: curvature is undefined when standing still")
    return turn_rate / v


def curvature_to_turn_rate(kappa: Scalar, v: Scalar) -> sp.Expr:
    """``thetadot = v kappa``."""
    return v * kappa
