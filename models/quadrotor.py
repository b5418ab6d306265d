"""Quadrotor: 6-DOF rigid body with four rotors, 3-2-1 Euler angles, NED frame."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Literal

import mpmath
import sympy as sp

from symdyn import (
    Constraint,
    ForceInput,
    Gravity,
    LinearDrag,
    Measurement,
    Model,
    OperatingPoint,
    Parameter,
    RigidBody,
    Rotor,
    State,
    rigid_body_6dof,
    rotor_orientation,
)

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

#: The attitude of CONVENTIONS with attitude = "quaternion", in place of its Euler angles.
QUATERNION_ATTITUDE = """\
Attitude: the unit quaternion (q0, q1, q2, q3), scalar first, rotating body coordinates into
inertial ones (q0 = 1: level, heading north); q' = 1/2 q (x) (0, p, q, r), singular nowhere;
the 3-2-1 Euler angles are derived outputs (symdyn.euler_321_from_quaternion).
Body rates (p, q, r) about x_B, y_B, z_B."""


def _conventions(attitude: str) -> str:
    """CONVENTIONS, its attitude sentences those of ``attitude``."""
    if attitude != "quaternion":
        return CONVENTIONS
    start = CONVENTIONS.index("Attitude:")
    end = CONVENTIONS.index("pi/2.") + len("pi/2.")
    return CONVENTIONS[:start].rstrip() + "\n" + QUATERNION_ATTITUDE + CONVENTIONS[end:]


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

#: Working precision (decimal digits) of the hover's rank and consistency tests ...
_DIGITS = 50
#: ... and the relative size below which a singular value or residual is zero there: far
#: above the 1e-50 rounding of a 50-digit evaluation, far below any real geometry's values.
_ZERO = mpmath.mpf("1e-30")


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


def _numeric(matrix: sp.Matrix, values: dict) -> list[list[mpmath.mpf]]:
    """``matrix`` at ``values`` as rows of mpmath numbers (at the working precision)."""
    return [[mpmath.mpf(sp.N(e.xreplace(values), _DIGITS)) for e in row] for row in matrix.tolist()]


def _rank(rows: list[list[mpmath.mpf]]) -> int:
    if not rows:
        return 0
    singular = mpmath.svd_r(mpmath.matrix(rows), compute_uv=False)
    largest = max(singular)
    return sum(1 for v in singular if v > _ZERO * largest)


def _norm(rows: list[list[mpmath.mpf]]) -> mpmath.mpf:
    return max((abs(v) for row in rows for v in row), default=mpmath.mpf(0))


def _hover(f: sp.Matrix, states: Sequence[sp.Symbol], thrusts: Sequence[sp.Symbol]):
    """Thrusts that hold the vehicle level and at rest, or None if the geometry has none.

    ``f = 0`` at rest is linear in the thrusts, ``M T = b``, with entries holding sines and
    cosines of the tilt angles, whose zero tests are what makes sympy's ``linsolve`` take
    minutes on an irregular tilt. So the structure is decided numerically, with 50 digits at
    the default parameters (deterministic: mpmath on every machine): the rank of ``M``
    (unique thrusts need 4), four independent rows, solved exactly by sympy; then every row
    of ``M T = b`` must vanish, at the defaults and at a second set of parameter values (so
    that the thrusts hold in closed form, not at one coincidence), and no thrust may be
    negative at the defaults.
    """
    at_rest = f.xreplace({s: 0 for s in states})
    try:
        M, b = sp.linear_eq_to_matrix(list(at_rest), list(thrusts))
    except (ValueError, sp.PolynomialError):  # not linear in the thrusts
        return None
    defaults = {p.symbol: sp.Rational(repr(p.default)) for p in PARAMS}
    other = {s: v * sp.Rational(11 + i, 10) for i, (s, v) in enumerate(defaults.items())}
    with mpmath.workdps(_DIGITS):
        rows: list[int] = []
        for values in (defaults, other):
            Mn, bn = _numeric(M, values), _numeric(b, values)
            if not rows:
                if _rank(Mn) < len(thrusts):
                    return None  # not unique
                for i in range(M.rows):  # the first independent rows, in order
                    if _rank([Mn[k] for k in (*rows, i)]) > len(rows):
                        rows.append(i)
            T = mpmath.lu_solve(mpmath.matrix([Mn[k] for k in rows]),
                                mpmath.matrix([bn[k] for k in rows]))  # fmt: skip
            residual = max(abs(mpmath.fdot(row, T) - bi[0]) for row, bi in zip(Mn, bn))
            if residual > _ZERO * (1 + _norm(bn)):
                return None  # no level hover: the rows left out are not satisfied
            if values is defaults and any(v < -_ZERO * (1 + _norm(bn)) for v in T):
                return None  # would need negative thrust
    solution = M.extract(rows, list(range(M.cols))).LUsolve(b.extract(rows, [0]))
    # cancel, not simplify: the thrusts are rational in the parameters, and sympy's simplify
    # imports sympy.physics.units on its first call (0.3 s of every command that loads this)
    return dict(zip((str(t) for t in thrusts), (sp.cancel(v) for v in solution)))


def _sensors(states: Sequence[State]) -> tuple[Measurement, ...]:
    """A position fix (GNSS-like, sigma 0.5 m), the attitude (sigma 0.02 rad) and a gyro on the
    body rates (sigma 0.01 rad/s); with quaternions or other states, those that exist."""
    kinds = {"x": (0.5, "m", "position fix"), "y": (0.5, "m", "position fix"),
             "z": (0.5, "m", "position fix (down)"), "phi": (0.02, "rad", "attitude, roll"),
             "theta": (0.02, "rad", "attitude, pitch"), "psi": (0.02, "rad", "attitude, yaw"),
             "p": (0.01, "rad/s", "gyro, body x"), "q": (0.01, "rad/s", "gyro, body y"),
             "r": (0.01, "rad/s", "gyro, body z")}  # fmt: skip
    suffix = {"m": "fix", "rad": "att", "rad/s": "gyro"}
    return tuple(
        Measurement(
            f"{s.name}_{suffix[unit]}", s.symbol, sigma, unit, f"{what} (sigma {sigma} {unit})"
        )
        for s in states
        if s.name in kinds
        for sigma, unit, what in [kinds[s.name]]
    )


def build(
    layout: Literal["plus", "x"] = "plus",
    tilt: Sequence[float] | Sequence[Sequence[float]] | None = None,
    attitude: Literal["exact", "small_angle", "quaternion"] = "exact",
    max_thrust: float | None = None,
    wind: bool = False,
) -> Model:
    """The lecture's quadrotor.

    Parameters
    ----------
    layout : {"plus", "x"}
        Rotor arrangement (see CONVENTIONS).
    tilt : (tilt_roll, tilt_pitch) or four such pairs, optional
        Rotor-plane tilt in radians, for all rotors or per rotor.
    attitude : {"exact", "small_angle", "quaternion"}
        Euler-rate kinematics: exact ``W(phi, theta) omega``, or the lecture's small-angle
        shortcut ``[phi, theta, psi]' = [p, q, r]``; or the attitude quaternion
        ``q0, q1, q2, q3`` (13 states, no gimbal lock).
    max_thrust : float, optional
        Upper bound of each rotor thrust (N).
    wind : bool
        Add the inputs ``w_x``, ``w_y``, ``w_z``: a wind gust's force on the body in inertial
        axes (N), each declaring a process noise of 0.01 N^2 s (a gust of 0.1 N/sqrt(Hz)), for
        campaigns that drive them with ``[noise]`` and filters that expect them.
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
            psd=1e-4,  # thrust noise of 0.01 N/sqrt(Hz): the process noise a filter assumes
        )
        for i, (arm, spin, tilt_i) in enumerate(zip(_arms(layout, l), _SPINS, _tilts(tilt)))
    ]
    gusts = [
        ForceInput(f"w_{axis}", direction, frame="inertial", psd=1e-2,
                   description=f"wind gust force along {axis}_I")
        for axis, direction in (("x", (1, 0, 0)), ("y", (0, 1, 0)), ("z", (0, 0, 1)))
    ] if wind else []  # fmt: skip
    body = RigidBody(m, sp.diag(Ix, Iy, Iz))
    loads = [*rotors, *gusts, LinearDrag(D), Gravity(g)]
    eom = rigid_body_6dof(body, loads, kinematics=attitude)
    level = {s.name: 1 if s.name == "q0" else 0 for s in eom.states}  # q0 = 1: level
    calm = eom.f.xreplace({g.inputs[0].symbol: 0 for g in gusts})  # hover in still air
    calm = calm.xreplace({s.symbol: v for s in eom.states if (v := level[s.name])})
    hover = _hover(calm, [s.symbol for s in eom.states], [r.inputs[0].symbol for r in rotors])
    operating_points = ()
    if hover is not None:
        operating_points = (
            OperatingPoint(
                "hover",
                x=level,
                u={**hover, **{g.name: 0 for g in gusts}},
                description="level and at rest at the origin, thrusts balancing gravity",
            ),
        )
    return Model.from_eom(
        "quadrotor",
        eom,
        PARAMS,
        conventions=_conventions(attitude),
        operating_points=operating_points,
        constraints=(Constraint("drag coefficient D", D, "nonnegative"),),
        measurements=_sensors(eom.states),
        options={
            "layout": layout,
            "tilt": tilt,
            "attitude": attitude,
            "max_thrust": max_thrust,
            **({"wind": True} if wind else {}),
        },
    )
