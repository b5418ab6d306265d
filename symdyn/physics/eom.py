"""Equations of motion assembled from a body and its loads.

:func:`point_mass` gives ``q' = v, v' = F / m`` along chosen inertial axes;
:func:`rigid_body_6dof` gives the 12-state rigid body with 3-2-1 Euler angles:

    position'  = v                                   (inertial)
    v'         = (F_inertial + C_BI^T F_body) / m    (inertial)
    [phi, theta, psi]' = W(phi, theta) omega         (or omega, small-angle option)
    omega'     = I^-1 (N - omega x I omega)          (body)

or, with ``kinematics="quaternion"``, the 13-state body whose attitude is the unit quaternion
``[q0, q1, q2, q3]`` (:mod:`.quaternions`), ``q' = 1/2 q (x) [0, omega]``: no singularity.

Both return :class:`EquationsOfMotion`, the states, inputs and right-hand side ``f`` that a
:class:`~symdyn.model.model.Model` is made from, together with the conditions the assembly knows
about (positive mass, physical inertia, gimbal lock).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import sympy as sp

from ..errors import GimbalLockError, ModelError
from ..model.constraints import Constraint, Singularity
from ..model.variables import Input, State
from .actuators import AbstractLoad, BodyKinematics, total_wrench
from .quaternions import dcm_from_quaternion, quaternion_rate
from .rigid_body import RigidBody
from .rotations import GIMBAL_LOCK_TOLERANCE, EulerKinematics, dcm_321, euler_rate_matrix

__all__ = [
    "EquationsOfMotion",
    "DEFAULT_6DOF_STATES",
    "QUATERNION_6DOF_STATES",
    "point_mass",
    "rigid_body_6dof",
]

#: State names of :func:`rigid_body_6dof`, in order.
DEFAULT_6DOF_STATES: tuple[str, ...] = (
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
)  # fmt: skip

#: State names of :func:`rigid_body_6dof` with ``kinematics="quaternion"``, in order.
QUATERNION_6DOF_STATES: tuple[str, ...] = (
    "x", "y", "z", "vx", "vy", "vz", "q0", "q1", "q2", "q3", "p", "q", "r",
)  # fmt: skip

_QUATERNION_META: tuple[tuple[str, str, str | None], ...] = (
    ("1", "attitude quaternion, scalar part", "q_0"),
    ("1", "attitude quaternion, x part", "q_1"),
    ("1", "attitude quaternion, y part", "q_2"),
    ("1", "attitude quaternion, z part", "q_3"),
)

_6DOF_META: tuple[tuple[str, str, str | None], ...] = (
    ("m", "position, inertial x", None),
    ("m", "position, inertial y", None),
    ("m", "position, inertial z", None),
    ("m/s", "velocity, inertial x", "v_x"),
    ("m/s", "velocity, inertial y", "v_y"),
    ("m/s", "velocity, inertial z", "v_z"),
    ("rad", "roll angle (3-2-1 Euler)", None),
    ("rad", "pitch angle (3-2-1 Euler)", None),
    ("rad", "yaw angle (3-2-1 Euler)", None),
    ("rad/s", "body roll rate", None),
    ("rad/s", "body pitch rate", None),
    ("rad/s", "body yaw rate", None),
)

_AXES = "xyz"


@dataclass(frozen=True)
class EquationsOfMotion:
    """States, inputs and right-hand side ``x' = f(t, x, u)`` of an assembled vehicle.

    Attributes
    ----------
    states : tuple of State
    inputs : tuple of Input
        Collected from the loads, in the order the loads were given.
    f : sympy.Matrix, shape (n, 1)
    constraints : tuple of Constraint
        Physical conditions on the parameters (mass, inertia, the loads' own such as a
        symbolic ``max_thrust > 0``).
    singularities : tuple of Singularity
        Where ``f`` is singular (gimbal lock of the Euler-rate kinematics).
    quaternions : tuple of four state names
        The states that form a unit attitude quaternion (:attr:`symdyn.Model.quaternions`).
    """

    states: tuple[State, ...]
    inputs: tuple[Input, ...]
    f: sp.Matrix
    constraints: tuple[Constraint, ...] = ()
    singularities: tuple[Singularity, ...] = ()
    quaternions: tuple[tuple[str, str, str, str], ...] = ()


def _collect_inputs(loads: Sequence[AbstractLoad]) -> tuple[Input, ...]:
    inputs: list[Input] = []
    seen: set[str] = set()
    for load in loads:
        for inp in load.inputs:
            if inp.name in seen:
                raise ModelError(f"two loads declare the same input name {inp.name!r}")
            seen.add(inp.name)
            inputs.append(inp)
    return tuple(inputs)


def _load_constraints(loads: Sequence[AbstractLoad]) -> tuple[Constraint, ...]:
    """The physical conditions the loads declare on parameters (``max_thrust > 0``, ...)."""
    return tuple(c for load in loads for c in load.constraints())


def point_mass(
    mass: sp.Expr | float,
    loads: Sequence[AbstractLoad],
    *,
    axes: str = "xyz",
    position_names: Sequence[str] | None = None,
    velocity_names: Sequence[str] | None = None,
) -> EquationsOfMotion:
    """Translational equations ``q' = v, m v' = F`` of a point mass along inertial axes.

    The body axes of a point mass are the inertial axes, so body-frame forces (thrusters)
    act along the inertial directions they name. Motion is restricted to ``axes``: force
    components along the other axes are taken up by constraints and do not appear.

    Parameters
    ----------
    mass : sympy expression or float
    loads : sequence of AbstractLoad
    axes : str
        Which inertial axes move, a subsequence of ``"xyz"``.
    position_names, velocity_names : sequence of str, optional
        State names; default ``x, y, z`` and ``xdot, ydot, zdot`` for the chosen axes.

    Returns
    -------
    EquationsOfMotion
        States: positions, then velocities.

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn.physics.actuators import ForceInput
    >>> m = sp.Symbol("m")
    >>> eom = point_mass(m, [ForceInput("u")], axes="x", velocity_names=["v"])
    >>> eom.f.T
    Matrix([[v, u/m]])
    """
    if not axes or any(a not in _AXES for a in axes) or len(set(axes)) != len(axes):
        raise ModelError(f"axes must be distinct letters from 'xyz', got {axes!r}")
    index = [_AXES.index(a) for a in axes]
    pos_names = list(position_names or axes)
    vel_names = list(velocity_names or [f"{a}dot" for a in axes])
    if len(pos_names) != len(axes) or len(vel_names) != len(axes):
        raise ModelError(f"give one position and one velocity name per axis of {axes!r}")
    pos = [State(n, "m", f"position along inertial {a}") for n, a in zip(pos_names, axes)]
    vel = [
        State(n, "m/s", f"velocity along inertial {a}", latex=rf"\dot{{{a}}}")
        if n == f"{a}dot"
        else State(n, "m/s", f"velocity along inertial {a}")
        for n, a in zip(vel_names, axes)
    ]
    v_full = sp.zeros(3, 1)
    for i, s in zip(index, vel):
        v_full[i] = s.symbol
    body = RigidBody(mass)
    kin = BodyKinematics(velocity=v_full, C_BI=sp.eye(3), mass=sp.sympify(mass))
    force, _ = total_wrench(loads, kin)
    accel = body.acceleration(force)
    f = sp.Matrix([s.symbol for s in vel] + [accel[i] for i in index])
    return EquationsOfMotion(
        states=tuple(pos + vel),
        inputs=_collect_inputs(loads),
        f=f,
        constraints=(*body.constraints(), *_load_constraints(loads)),
    )


def rigid_body_6dof(
    body: RigidBody,
    loads: Sequence[AbstractLoad],
    *,
    kinematics: EulerKinematics | Literal["quaternion"] = "exact",
    state_names: Sequence[str] | None = None,
) -> EquationsOfMotion:
    """Newton-Euler equations of a rigid body with 3-2-1 Euler angles (12 states), or with
    an attitude quaternion (13 states).

    Parameters
    ----------
    body : RigidBody
        Mass and body-frame inertia tensor (full symmetric or diagonal).
    loads : sequence of AbstractLoad
        Actuators and passive loads; their inputs become the model's inputs, in order.
    kinematics : {"exact", "small_angle", "quaternion"}
        Euler-rate kinematics: the exact ``W(phi, theta) omega`` or the lecture's
        small-angle shortcut ``[phi, theta, psi]' = omega``; or the attitude quaternion's
        ``q' = 1/2 q (x) [0, omega]`` (:mod:`symdyn.physics.quaternions`), with ``C_BI`` its
        direction-cosine matrix.
    state_names : sequence of str, optional
        Names of position (3), inertial velocity (3), Euler angles (3) or quaternion (4),
        body rates (3); :data:`DEFAULT_6DOF_STATES` or :data:`QUATERNION_6DOF_STATES` when
        omitted.

    Returns
    -------
    EquationsOfMotion
        With the gimbal-lock singularity ``cos(theta) = 0`` declared for exact kinematics.
    """
    if body.inertia is None:
        raise ModelError("a 6-DOF rigid body needs an inertia tensor")
    quaternion = kinematics == "quaternion"
    defaults, meta = DEFAULT_6DOF_STATES, _6DOF_META
    if quaternion:
        defaults, meta = QUATERNION_6DOF_STATES, (*_6DOF_META[:6], *_QUATERNION_META,
                                                  *_6DOF_META[9:])  # fmt: skip
    state_names = defaults if state_names is None else tuple(state_names)
    if len(state_names) != len(defaults):
        raise ModelError(f"state_names must have {len(defaults)} entries, got "
                         f"{len(state_names)}")  # fmt: skip
    states = tuple(
        State(name, unit, desc, latex=latex if name == default else None)
        for name, default, (unit, desc, latex) in zip(state_names, defaults, meta)
    )
    sym = [s.symbol for s in states]
    vel = sp.Matrix(sym[3:6])
    omega = sp.Matrix(sym[-3:])
    if quaternion:
        q = sp.Matrix(sym[6:10])
        C_BI, attitude_rate = dcm_from_quaternion(q), quaternion_rate(q, omega)
    else:
        phi, theta, psi = sym[6:9]
        C_BI = dcm_321(phi, theta, psi)
        attitude_rate = euler_rate_matrix(phi, theta, kinematics) * omega  # type: ignore[arg-type]
    kin = BodyKinematics(velocity=vel, C_BI=C_BI, mass=sp.sympify(body.mass))
    force, moment = total_wrench(loads, kin)
    f = sp.Matrix.vstack(
        vel, body.acceleration(force), attitude_rate, body.angular_acceleration(moment, omega)
    )
    singularities: tuple[Singularity, ...] = ()
    if kinematics == "exact":
        singularities = (
            Singularity(
                sp.cos(theta),
                f"gimbal lock: the 3-2-1 Euler-rate kinematics are singular at {theta} = +-pi/2",
                tolerance=GIMBAL_LOCK_TOLERANCE,
                error=GimbalLockError,
            ),
        )
    return EquationsOfMotion(
        states=states,
        inputs=_collect_inputs(loads),
        f=f,
        constraints=(*body.constraints(), *_load_constraints(loads)),
        singularities=singularities,
        quaternions=(tuple(state_names[6:10]),) if quaternion else (),  # type: ignore[arg-type]
    )
