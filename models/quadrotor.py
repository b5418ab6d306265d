"""Quadrotor: 6-DOF rigid body with four rotors, 3-2-1 Euler angles, NED frame (lecture 2)."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Literal

import sympy as sp

from symdyn import (
    Constraint,
    Gravity,
    LinearDrag,
    Model,
    OperatingPoint,
    Parameter,
    RigidBody,
    Rotor,
    SymbolicBudgetExceeded,
    rigid_body_6dof,
    rotor_orientation,
)
from symdyn._budget import run_within_budget

CONVENTIONS = """\
Inertial frame: north-east-down (NED), z down, gravity +m g along z. Position (x, y, z) and
velocity (vx, vy, vz) are inertial. Body frame: x_B forward, y_B right, z_B down. Attitude:
3-2-1 Euler angles (yaw psi, pitch theta, roll phi); body = R1(phi) R2(theta) R3(psi) inertial.
Body rates (p, q, r) about x_B, y_B, z_B. Euler-rate kinematics are singular at theta = +-pi/2.
Rotors thrust along -z of their rotor plane (up for an untilted rotor).
Plus layout: rotor 1 on +x_B, 2 on +y_B, 3 on -x_B, 4 on -y_B, all at arm length l.
X layout: the plus layout turned by 45 deg about z_B: rotor 1 front-right (+x_B +y_B),
2 rear-right, 3 rear-left, 4 front-left.
Reaction torque: +k T_i about the rotor axis (z_B when untilted) for rotors 1 and 3, -k T_i for
rotors 2 and 4. Linear drag -D v on the inertial velocity.
Rotor tilt (option): rotor plane turned by (tilt_roll, tilt_pitch) from the body, see
symdyn.rotor_orientation."""

PARAMS = (
    Parameter("m", 1.0, "kg", "mass", positive=True),
    Parameter("g", 9.81, "m/s^2", "gravitational acceleration", positive=True),
    Parameter("l", 0.2, "m", "arm length, centre of mass to rotor hub", positive=True),
    Parameter("k", 0.02, "m", "rotor torque coefficient, N_i = k T_i", positive=True),
    Parameter("Ix", 0.01, "kg m^2", "moment of inertia about x_B", positive=True, latex="I_x"),
    Parameter("Iy", 0.01, "kg m^2", "moment of inertia about y_B", positive=True, latex="I_y"),
    Parameter("Iz", 0.02, "kg m^2", "moment of inertia about z_B", positive=True, latex="I_z"),
    Parameter("D", 0.1, "N s/m", "linear drag coefficient", latex="D_b"),
)

_SPINS = (1, -1, 1, -1)

#: Seconds allowed for the exact hover solve (exotic tilts can make sympy slow).
HOVER_BUDGET = 5.0


def _arms(layout: str, l: sp.Symbol) -> list[tuple[sp.Expr, sp.Expr, int]]:
    if layout == "plus":
        return [(l, 0, 0), (0, l, 0), (-l, 0, 0), (0, -l, 0)]
    if layout == "x":
        a = l * sp.sqrt(2) / 2
        return [(a, a, 0), (-a, a, 0), (-a, -a, 0), (a, -a, 0)]
    raise ValueError(f"layout must be 'plus' or 'x', not {layout!r}")


def _exact(angle: float | sp.Expr) -> sp.Expr:
    # Decimal angles become exact rationals (0.1 -> 1/10): the hover solve stays exact and fast.
    if isinstance(angle, sp.Basic) and angle.is_real is not False:
        return angle
    if isinstance(angle, bool) or not isinstance(angle, numbers.Real) or not math.isfinite(angle):
        raise ValueError(f"tilt angles must be finite real numbers in radians, not {angle!r}")
    return sp.Rational(repr(float(angle)))


def _tilts(tilt: Sequence[float] | Sequence[Sequence[float]] | None) -> list[tuple[float, float]]:
    if tilt is None:
        return [(0, 0)] * 4
    items = list(tilt) if isinstance(tilt, (list, tuple)) else []
    if len(items) == 2 and not any(isinstance(v, (list, tuple)) for v in items):
        return [(_exact(items[0]), _exact(items[1]))] * 4
    if len(items) == 4 and all(isinstance(p, (list, tuple)) and len(p) == 2 for p in items):
        return [(_exact(pair[0]), _exact(pair[1])) for pair in items]
    raise ValueError(
        "tilt must be one (tilt_roll, tilt_pitch) pair in radians for all rotors, "
        f"or four pairs, one per rotor; got {tilt!r}"
    )


def _hover(f: sp.Matrix, states: Sequence[sp.Symbol], thrusts: Sequence[sp.Symbol]):
    """Thrusts that hold the vehicle level and at rest, or None if the geometry has none."""
    at_rest = f.xreplace({s: 0 for s in states})
    solutions = sp.linsolve(list(at_rest), list(thrusts))
    if not solutions:
        return None
    (solution,) = solutions
    if any(value.free_symbols & set(thrusts) for value in solution):
        return None  # not unique
    defaults = {p.symbol: p.default for p in PARAMS}
    if any(v.xreplace(defaults) < 0 for v in solution):
        return None  # would need negative thrust
    return dict(zip((str(t) for t in thrusts), (sp.simplify(v) for v in solution)))


def build(
    layout: Literal["plus", "x"] = "plus",
    tilt: Sequence[float] | Sequence[Sequence[float]] | None = None,
    attitude: Literal["exact", "small_angle"] = "exact",
    max_thrust: float | None = None,
) -> Model:
    """The lecture's quadrotor.

    Parameters
    ----------
    layout : {"plus", "x"}
        Rotor arrangement (see CONVENTIONS).
    tilt : (tilt_roll, tilt_pitch) or four such pairs, optional
        Rotor-plane tilt in radians, for all rotors or per rotor.
    attitude : {"exact", "small_angle"}
        Euler-rate kinematics: exact ``W(phi, theta) omega``, or the lecture's small-angle
        shortcut ``[phi, theta, psi]' = [p, q, r]``.
    max_thrust : float, optional
        Upper bound of each rotor thrust (N).
    """
    m, g, l, k, Ix, Iy, Iz, D = (p.symbol for p in PARAMS)
    rotors = [
        Rotor(
            f"T{i + 1}",
            position=arm,
            spin=spin,
            torque_coefficient=k,
            orientation=rotor_orientation(*tilt_i),
            max_thrust=max_thrust,
            latex=f"T_{i + 1}",
            description=f"thrust of rotor {i + 1} (>= 0)",
        )
        for i, (arm, spin, tilt_i) in enumerate(zip(_arms(layout, l), _SPINS, _tilts(tilt)))
    ]
    body = RigidBody(m, sp.diag(Ix, Iy, Iz))
    eom = rigid_body_6dof(body, [*rotors, LinearDrag(D), Gravity(g)], kinematics=attitude)
    states = [s.symbol for s in eom.states]
    try:
        hover = run_within_budget(
            lambda: _hover(eom.f, states, [r.inputs[0].symbol for r in rotors]),
            HOVER_BUDGET, "the hover solve", "symdyn.trim(model, method='numeric')",
        )  # fmt: skip
    except SymbolicBudgetExceeded:
        hover = None  # no closed form in time: trim numerically instead
    operating_points = ()
    if hover is not None:
        operating_points = (
            OperatingPoint(
                "hover",
                x={s.name: 0 for s in eom.states},
                u=hover,
                description="level and at rest at the origin, thrusts balancing gravity",
            ),
        )
    return Model.from_eom(
        "quadrotor",
        eom,
        PARAMS,
        conventions=CONVENTIONS,
        operating_points=operating_points,
        constraints=(Constraint("drag coefficient D", D, "nonnegative"),),
        options={"layout": layout, "tilt": tilt, "attitude": attitude, "max_thrust": max_thrust},
    )
