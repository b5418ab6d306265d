"""Equations of motion of a rigid body in a plane: 3 degrees of freedom, 6 states.

:func:`rigid_body_3dof` is :func:`~symdyn.physics.eom.rigid_body_6dof` restricted to the
inertial x-y plane: the body turns about the z axis only, by the heading angle ``theta`` (the
6-DOF yaw ``psi`` with roll and pitch zero), so that

    [x, y]'   = [vx, vy]                               (inertial)
    [vx, vy]' = (F_inertial + R3(theta)^T F_body) / m  (x and y components)
    theta'    = omega
    omega'    = M_z / I                                (I: moment of inertia about z)

The loads are the same pieces as in 3-D (:mod:`symdyn.physics.actuators`): a
:class:`~symdyn.physics.actuators.Thruster` whose direction and position lie in the body x-y
plane, :class:`~symdyn.physics.actuators.Gravity` along an in-plane direction (``(0, -1, 0)``
for y up), drag. A load that pushes out of the plane (a force along z, a moment about x or y)
is refused: in a planar model it would silently vanish.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from ..errors import ModelError, ParameterError
from ..model.constraints import Constraint
from ..model.variables import State
from .actuators import AbstractLoad, BodyKinematics, total_wrench
from .eom import EquationsOfMotion, _collect_inputs, _load_constraints
from .rigid_body import RigidBody
from .rotations import R3

__all__ = ["DEFAULT_3DOF_STATES", "rigid_body_3dof"]

#: State names of :func:`rigid_body_3dof`, in order: the position, the heading, their rates.
DEFAULT_3DOF_STATES: tuple[str, ...] = ("x", "y", "theta", "vx", "vy", "omega")

_3DOF_META: tuple[tuple[str, str, str | None], ...] = (
    ("m", "position, inertial x", None),
    ("m", "position, inertial y", None),
    ("rad", "heading: angle from inertial x to body x, about z", None),
    ("m/s", "velocity, inertial x", "v_x"),
    ("m/s", "velocity, inertial y", "v_y"),
    ("rad/s", "body rate about z", None),
)


def _out_of_plane(load: AbstractLoad, kinematics: BodyKinematics) -> list[str]:
    """The out-of-plane components of one load's wrench that are not identically zero."""
    wrench = load.wrench(kinematics)
    parts = [("force z", sp.Matrix(wrench.force)[2])]
    parts += [(f"moment {axis}", sp.Matrix(wrench.moment)[i]) for i, axis in enumerate("xy")]
    return [f"{what} = {value}" for what, value in parts if sp.simplify(value) != 0]


def _inertia_constraint(inertia: sp.Expr | float) -> Constraint:
    constraint = Constraint("moment of inertia about z", sp.sympify(inertia), "positive")
    if not constraint.expr.free_symbols:  # a number: checked now, as RigidBody checks its own
        try:
            constraint.check({})
        except ParameterError as exc:
            raise ParameterError(f"rigid_body_3dof: {exc}") from None
    return constraint


def rigid_body_3dof(
    mass: sp.Expr | float,
    inertia: sp.Expr | float,
    loads: Sequence[AbstractLoad],
    *,
    state_names: Sequence[str] = DEFAULT_3DOF_STATES,
) -> EquationsOfMotion:
    """Newton-Euler equations of a rigid body moving in the inertial x-y plane (6 states).

    Parameters
    ----------
    mass : sympy expression or float
        Mass ``m`` (``> 0``; a symbol becomes a constraint checked when values are bound).
    inertia : sympy expression or float
        Moment of inertia ``I`` about the body z axis, perpendicular to the plane (``> 0``).
    loads : sequence of AbstractLoad
        Actuators and passive loads, with forces in the x-y plane and moments about z; their
        inputs become the model's inputs, in order.
    state_names : sequence of 6 str
        Names of the position (2), the heading angle, the inertial velocity (2) and the body
        rate; default ``x, y, theta, vx, vy, omega``.

    Returns
    -------
    EquationsOfMotion
        States: position, heading, velocity, rate. No singularity: one angle has no gimbal lock.

    Raises
    ------
    ModelError
        For a wrong number of state names, or a load with a force along z or a moment about x
        or y (out of the plane).
    ParameterError
        For a numeric mass or moment of inertia that is not positive.

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn.physics.actuators import Thruster
    >>> m, I, l = sp.symbols("m I l")
    >>> eom = rigid_body_3dof(m, I, [Thruster("F", (1, 0, 0), position=(0, l, 0))])
    >>> eom.f.T
    Matrix([[vx, vy, omega, F*cos(theta)/m, F*sin(theta)/m, -F*l/I]])
    """
    if len(state_names) != 6:
        raise ModelError(f"state_names must have 6 entries, got {len(state_names)}")
    states = tuple(
        State(name, unit, desc, latex=latex if name == default else None)
        for name, default, (unit, desc, latex) in zip(state_names, DEFAULT_3DOF_STATES, _3DOF_META)
    )
    x, y, theta, vx, vy, omega = (s.symbol for s in states)
    kinematics = BodyKinematics(
        velocity=sp.Matrix([vx, vy, 0]), C_BI=R3(theta), mass=sp.sympify(mass)
    )
    for load in loads:
        out = _out_of_plane(load, kinematics)
        if out:
            raise ModelError(
                f"rigid_body_3dof: the load {load!r} acts out of the x-y plane ({', '.join(out)}); "
                "give in-plane forces and moments about z (e.g. Gravity(g, direction=(0, -1, 0)))"
            )
    body = RigidBody(mass)
    force, moment = total_wrench(loads, kinematics)
    acceleration = body.acceleration(force)
    f = sp.Matrix([vx, vy, omega, acceleration[0], acceleration[1], moment[2] / inertia])
    return EquationsOfMotion(
        states=states,
        inputs=_collect_inputs(loads),
        f=f,
        constraints=(*body.constraints(), _inertia_constraint(inertia), *_load_constraints(loads)),
    )
