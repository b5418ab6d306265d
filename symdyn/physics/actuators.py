"""Actuators and loads: composable pieces whose forces and moments the core sums.

Every piece is a :class:`AbstractLoad`. Given the body's kinematics (:class:`BodyKinematics`:
inertial velocity, inertial-to-body rotation, mass) it returns a :class:`Wrench`: a force, in
the frame the piece naturally works in, and a moment about the centre of mass in body axes.
:func:`total_wrench` adds them up into the inertial force and the body moment that the
Newton-Euler equations need. Pieces that are commanded declare their inputs, with bounds: a
one-sided thruster or a rotor has ``thrust >= 0`` and an optional maximum.

To add an actuator, subclass :class:`AbstractLoad`, declare ``inputs`` and implement
``wrench``; nothing else in symdyn needs to change.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, cast

import sympy as sp

from ..errors import ParameterError
from ..model.constraints import Constraint
from ..model.variables import Input
from .rotations import R1, R2

__all__ = [
    "BodyKinematics",
    "Wrench",
    "AbstractLoad",
    "Thruster",
    "Rotor",
    "ForceInput",
    "LinearDrag",
    "Gravity",
    "rotor_orientation",
    "total_wrench",
]

Frame = Literal["body", "inertial"]

_E3 = sp.Matrix([0, 0, 1])


def _vec3(v: sp.Matrix | Sequence[sp.Expr | float], what: str) -> sp.Matrix:
    m = sp.Matrix(v)
    if m.shape == (1, 3):
        m = m.T
    if m.shape != (3, 1):
        raise ValueError(f"{what} must be a 3-vector, got shape {m.shape}")
    return m


def _unit(v: sp.Matrix | Sequence[sp.Expr | float], what: str) -> sp.Matrix:
    m = _vec3(v, what)
    norm = sp.sqrt(sum(c**2 for c in m))
    if norm.is_zero:
        raise ValueError(f"{what} must not be the zero vector")
    return sp.simplify(m / norm) if norm != 1 else m


@dataclass(frozen=True)
class BodyKinematics:
    """What a load may depend on.

    Parameters
    ----------
    velocity : sympy.Matrix, shape (3, 1)
        Velocity of the centre of mass in inertial axes.
    C_BI : sympy.Matrix, shape (3, 3)
        Inertial-to-body rotation (identity for a point mass, whose axes are inertial).
    mass : sympy expression
        Mass of the body.
    """

    velocity: sp.Matrix
    C_BI: sp.Matrix
    mass: sp.Expr


@dataclass(frozen=True)
class Wrench:
    """A force (in ``frame`` axes) and a moment about the centre of mass (body axes)."""

    force: sp.Matrix
    moment: sp.Matrix
    frame: Frame = "body"


class AbstractLoad(ABC):
    """A source of force and moment on a body.

    Subclasses must

    1. set ``inputs``, the tuple of :class:`~symdyn.model.variables.Input` they are commanded by
       (empty for passive loads such as gravity or drag);
    2. implement :meth:`wrench`.
    """

    inputs: tuple[Input, ...] = ()

    @abstractmethod
    def wrench(self, kinematics: BodyKinematics) -> Wrench:
        """Force and moment this load applies, given the body's kinematics."""

    def constraints(self) -> tuple[Constraint, ...]:
        """Physical conditions on the parameters the load's numbers depend on (none here).

        The equations of motion (:mod:`symdyn.physics.eom`) add them to the model's, so that
        binding a value that breaks one is refused (:meth:`symdyn.Model.bind`).
        """
        return ()


def _physical(what: str, value: sp.Expr | float | None, kind: str) -> Constraint | None:
    """``value > 0`` (``kind="positive"``) or ``>= 0``: checked now for a number (a
    :class:`ParameterError` naming ``what``), declared as a :class:`Constraint` for an
    expression of parameters (checked when they are bound), None for None."""
    if value is None:
        return None
    expr = sp.sympify(value)
    constraint = Constraint(what, expr, kind)  # type: ignore[arg-type]
    if expr.free_symbols:
        return constraint
    number = float(expr) if expr.is_number and expr.is_real else None
    if number is None or not number > 0.0 and not (kind == "nonnegative" and number == 0.0):
        need = "a positive number" if kind == "positive" else "a number >= 0"
        raise ParameterError(f"{what} must be {need}, got {value!r}")
    return None


@dataclass(frozen=True)
class Thruster(AbstractLoad):
    """A one-sided thruster: force ``f * direction`` (``f >= 0``) applied at ``position``.

    Parameters
    ----------
    name : str
        Name of the thrust input, e.g. ``"f_xp"`` for the lecture's ``f_{x+}``.
    direction : 3-vector
        Direction of the force on the body, body axes (normalised here).
    position : 3-vector
        Point of application relative to the centre of mass, body axes.
    max_thrust : float or sympy expression, optional
        Upper bound of the thrust; unbounded above when omitted.
    latex, description : str, optional
        For printing.
    psd : float or sympy expression, optional
        Power spectral density of a white disturbance on the input (N^2 s): the model's
        declared process noise (:attr:`symdyn.Input.psd`).
    """

    name: str
    direction: sp.Matrix | Sequence[sp.Expr | float]
    position: sp.Matrix | Sequence[sp.Expr | float] = (0, 0, 0)
    max_thrust: float | sp.Expr | None = None
    latex: str | None = None
    description: str = ""
    psd: float | sp.Expr | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", _unit(self.direction, f"{self.name} direction"))
        object.__setattr__(self, "position", _vec3(self.position, f"{self.name} position"))
        _physical(f"thruster {self.name}: max_thrust", self.max_thrust, "positive")
        inp = Input(
            self.name,
            unit="N",
            description=self.description or "thrust (one-sided, >= 0)",
            latex=self.latex,
            lower=0.0,
            upper=self.max_thrust,
            psd=self.psd,
        )
        object.__setattr__(self, "inputs", (inp,))

    def wrench(self, kinematics: BodyKinematics) -> Wrench:
        force = sp.Symbol(self.name) * self.direction
        position = cast(sp.Matrix, self.position)  # a Matrix since __post_init__ (_vec3)
        return Wrench(force, position.cross(force), "body")

    def constraints(self) -> tuple[Constraint, ...]:
        """``max_thrust > 0`` where it is an expression of parameters."""
        found = _physical(f"thruster {self.name}: max_thrust", self.max_thrust, "positive")
        return () if found is None else (found,)


def rotor_orientation(tilt_roll: sp.Expr | float = 0, tilt_pitch: sp.Expr | float = 0) -> sp.Matrix:
    """Rotation ``R_{R,B}`` from a rotor-plane frame to body axes.

    The rotor frame is the body frame turned by ``tilt_pitch`` about y, then ``tilt_roll``
    about the new x (the 3-2-1 convention of :func:`~symdyn.physics.rotations.dcm_321` without yaw):
    ``C_RB = R1(tilt_roll) R2(tilt_pitch)`` maps body to rotor coordinates and ``R_{R,B}``
    is its transpose. The rotor axis in body axes is ``R_{R,B} z_R``; a positive
    ``tilt_pitch`` tips the thrust ``-T R_{R,B} z_R`` towards ``-x_B``, a positive
    ``tilt_roll`` towards ``+y_B``.
    """
    return (R1(tilt_roll) * R2(tilt_pitch)).T


@dataclass(frozen=True)
class Rotor(AbstractLoad):
    """A rotor: thrust ``T >= 0`` along ``-z`` of its (possibly tilted) plane, plus drag torque.

    Force ``-T R_{R,B} z_R``; moment ``N_i + l x (-T R_{R,B} z_R)`` with the reaction torque
    ``N_i = s k T R_{R,B} z_R`` about the rotor axis (``s = +1`` or ``-1``: spin direction).

    Parameters
    ----------
    name : str
        Name of the thrust input, e.g. ``"T1"``.
    position : 3-vector
        Arm vector ``l_i`` from the centre of mass to the rotor hub, body axes.
    spin : {+1, -1}
        Sign of the reaction torque about the rotor axis.
    torque_coefficient : sympy expression or float
        ``k`` in ``N_i = s k T_i`` (torque per unit thrust, metres).
    orientation : sympy.Matrix, shape (3, 3)
        ``R_{R,B}``, rotor-plane frame to body axes (identity: an untilted rotor; see
        :func:`rotor_orientation`).
    max_thrust : float or sympy expression, optional
        Upper bound of the thrust.
    psd : float or sympy expression, optional
        Power spectral density of a white disturbance on the input (N^2 s): the model's
        declared process noise (:attr:`symdyn.Input.psd`).
    """

    name: str
    position: sp.Matrix | Sequence[sp.Expr | float]
    spin: int
    torque_coefficient: sp.Expr | float
    orientation: sp.Matrix | None = None
    max_thrust: float | sp.Expr | None = None
    latex: str | None = None
    description: str = ""
    psd: float | sp.Expr | None = None

    def __post_init__(self) -> None:
        if self.spin not in (1, -1):
            raise ValueError(f"rotor {self.name}: spin must be +1 or -1, not {self.spin!r}")
        object.__setattr__(self, "position", _vec3(self.position, f"{self.name} position"))
        orientation = sp.eye(3) if self.orientation is None else sp.Matrix(self.orientation)
        if orientation.shape != (3, 3):
            raise ValueError(f"rotor {self.name}: orientation must be 3x3")
        object.__setattr__(self, "orientation", orientation)
        _physical(f"rotor {self.name}: max_thrust", self.max_thrust, "positive")
        _physical(f"rotor {self.name}: torque_coefficient", self.torque_coefficient,
                  "nonnegative")  # fmt: skip
        inp = Input(
            self.name,
            unit="N",
            description=self.description or "rotor thrust (>= 0)",
            latex=self.latex,
            lower=0.0,
            upper=self.max_thrust,
            psd=self.psd,
        )
        object.__setattr__(self, "inputs", (inp,))

    @property
    def axis(self) -> sp.Matrix:
        """Rotor axis ``R_{R,B} z_R`` in body axes."""
        return self.orientation * _E3

    def wrench(self, kinematics: BodyKinematics) -> Wrench:
        thrust = sp.Symbol(self.name)
        force = -thrust * self.axis
        reaction = self.spin * self.torque_coefficient * thrust * self.axis
        position = cast(sp.Matrix, self.position)  # a Matrix since __post_init__ (_vec3)
        return Wrench(force, reaction + position.cross(force), "body")

    def constraints(self) -> tuple[Constraint, ...]:
        """``max_thrust > 0`` where it is an expression of parameters (the torque
        coefficient's sign is ``spin``'s: a number is checked ``>= 0`` when the rotor is made,
        a symbol is the model's to declare, as a positive parameter)."""
        found = _physical(f"rotor {self.name}: max_thrust", self.max_thrust, "positive")
        return () if found is None else (found,)


@dataclass(frozen=True)
class ForceInput(AbstractLoad):
    """A directly commanded, two-sided force ``u * direction`` through the centre of mass.

    Parameters
    ----------
    name : str
        Name of the input.
    direction : 3-vector
        Direction of the force (normalised here).
    frame : {"body", "inertial"}
        Axes in which ``direction`` is fixed.
    lower, upper : float, optional
        Bounds of the input.
    psd : float or sympy expression, optional
        Power spectral density of a white disturbance on the input (N^2 s): the model's
        declared process noise (:attr:`symdyn.Input.psd`).
    """

    name: str
    direction: sp.Matrix | Sequence[sp.Expr | float] = (1, 0, 0)
    frame: Frame = "body"
    lower: float | None = None
    upper: float | None = None
    latex: str | None = None
    description: str = ""
    psd: float | sp.Expr | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", _unit(self.direction, f"{self.name} direction"))
        inp = Input(
            self.name,
            unit="N",
            description=self.description or "commanded force",
            latex=self.latex,
            lower=self.lower,
            upper=self.upper,
            psd=self.psd,
        )
        object.__setattr__(self, "inputs", (inp,))

    def wrench(self, kinematics: BodyKinematics) -> Wrench:
        return Wrench(sp.Symbol(self.name) * self.direction, sp.zeros(3, 1), self.frame)


@dataclass(frozen=True)
class LinearDrag(AbstractLoad):
    """Linear drag ``-D v`` on the inertial velocity, through the centre of mass.

    Parameters
    ----------
    coefficient : sympy expression or float
        Drag coefficient ``D`` (N s/m).
    """

    coefficient: sp.Expr | float

    def __post_init__(self) -> None:
        if not sp.sympify(self.coefficient).free_symbols:  # a number: drag cannot push
            _physical("LinearDrag coefficient", self.coefficient, "nonnegative")

    def wrench(self, kinematics: BodyKinematics) -> Wrench:
        velocity = sp.Matrix(kinematics.velocity)
        return Wrench(-self.coefficient * velocity, sp.zeros(3, 1), "inertial")


@dataclass(frozen=True)
class Gravity(AbstractLoad):
    """Uniform gravity ``m g e`` through the centre of mass.

    Parameters
    ----------
    g : sympy expression or float
        Magnitude of the gravitational acceleration.
    direction : 3-vector
        Inertial direction of gravity: ``e_D = (0, 0, 1)`` in a north-east-down frame
        (default), ``(0, 0, -1)`` for a z-up frame.
    """

    g: sp.Expr | float
    direction: sp.Matrix | Sequence[sp.Expr | float] = (0, 0, 1)

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", _unit(self.direction, "gravity direction"))
        if not sp.sympify(self.g).free_symbols:  # a number: its sign is the direction's
            _physical("Gravity g", self.g, "nonnegative")

    def wrench(self, kinematics: BodyKinematics) -> Wrench:
        return Wrench(kinematics.mass * self.g * self.direction, sp.zeros(3, 1), "inertial")


def total_wrench(
    loads: Sequence[AbstractLoad], kinematics: BodyKinematics
) -> tuple[sp.Matrix, sp.Matrix]:
    """Sum of the loads: the total force in inertial axes and the moment in body axes.

    Body-axis forces are rotated to inertial axes with ``C_BI^T``.

    Returns
    -------
    force_inertial, moment_body : sympy.Matrix, shape (3, 1)
    """
    force_body = sp.zeros(3, 1)
    force_inertial = sp.zeros(3, 1)
    moment = sp.zeros(3, 1)
    for load in loads:
        w = load.wrench(kinematics)
        if w.frame == "body":
            force_body += sp.Matrix(w.force)
        else:
            force_inertial += sp.Matrix(w.force)
        moment += sp.Matrix(w.moment)
    # Body forces are summed before the one rotation, so that sum(T_i) appears once.
    force_body = force_body.applyfunc(sp.factor_terms)
    return force_inertial + sp.Matrix(kinematics.C_BI).T * force_body, moment
