"""The transport theorem and the Newton-Euler equations of a rigid body.

Translational motion is written in the inertial frame, ``F = m dv/dt``; rotational motion in
the body frame, where the transport theorem turns ``N = d(I omega)/dt|_inertial`` into
Euler's equation ``N = I omegadot + omega x (I omega)`` for a constant body-frame inertia
tensor ``I`` (any symmetric positive-definite 3x3 matrix; diagonal is the common case).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from ..errors import ModelError, ParameterError
from ..model.constraints import Constraint

__all__ = [
    "transport_theorem",
    "inertia_tensor",
    "RigidBody",
]


def _vector(v: sp.Matrix | Sequence[sp.Expr], what: str) -> sp.Matrix:
    m = sp.Matrix(v)
    if m.shape != (3, 1):
        raise ValueError(f"{what} must be a 3-vector, got shape {m.shape}")
    return m


def transport_theorem(
    x_body: sp.Matrix | Sequence[sp.Expr], omega: sp.Matrix | Sequence[sp.Expr], t: sp.Symbol
) -> sp.Matrix:
    """Inertial time derivative of a vector given by its rotating-frame components.

    ``dx/dt|_inertial = dx/dt|_body + omega x x``, all expressed in the rotating (body) frame.

    Parameters
    ----------
    x_body : 3-vector of sympy expressions in ``t``
        Components of the vector along the body axes, e.g. ``[x_i(t), x_j(t), x_k(t)]``.
    omega : 3-vector of sympy expressions
        Angular velocity of the body frame relative to the inertial frame, in body axes.
    t : sympy.Symbol
        Time.

    Returns
    -------
    sympy.Matrix, shape (3, 1)
        Body-frame components of the inertial derivative.

    Examples
    --------
    >>> import sympy as sp
    >>> t, w = sp.symbols("t omega")
    >>> transport_theorem([1, 0, 0], [0, 0, w], t).T  # a body-fixed unit vector i
    Matrix([[0, omega, 0]])
    """
    x = _vector(x_body, "x_body")
    w = _vector(omega, "omega")
    return x.diff(t) + w.cross(x)


def inertia_tensor(
    Ixx: sp.Expr | float,
    Iyy: sp.Expr | float,
    Izz: sp.Expr | float,
    Ixy: sp.Expr | float = 0,
    Ixz: sp.Expr | float = 0,
    Iyz: sp.Expr | float = 0,
) -> sp.Matrix:
    """Symmetric inertia tensor about the centre of mass, in body axes.

    The products of inertia enter with the convention ``I = [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz],
    [Ixz, Iyz, Izz]]`` (pass the negated integrals ``-int x y dm`` as ``Ixy`` if your source
    tabulates the positive ones).

    Returns
    -------
    sympy.Matrix, shape (3, 3)
    """
    return sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])


@dataclass(frozen=True)
class RigidBody:
    """Mass and body-frame inertia tensor of a rigid body, with its Newton-Euler equations.

    Parameters
    ----------
    mass : sympy expression or float
        Mass ``m``.
    inertia : sympy.Matrix, shape (3, 3), optional
        Symmetric inertia tensor about the centre of mass in body axes; omit for a point mass.

    Raises
    ------
    ModelError
        A non-symmetric inertia tensor, or one that is not 3x3.
    ParameterError
        A numeric mass that is not positive, or a numeric inertia tensor that is not positive
        definite or violates the triangle inequality of its principal moments. The same
        conditions on symbols are :meth:`constraints`, checked when values are bound.

    Examples
    --------
    >>> import sympy as sp
    >>> m, Ix, Iy, Iz = sp.symbols("m Ix Iy Iz")
    >>> body = RigidBody(m, sp.diag(Ix, Iy, Iz))
    >>> body.acceleration(sp.Matrix([0, 0, m * 9.81])).T
    Matrix([[0, 0, 9.81]])
    """

    mass: sp.Expr | float
    inertia: sp.Matrix | None = None

    def __post_init__(self) -> None:
        if self.inertia is not None:
            inertia = sp.ImmutableMatrix(self.inertia)
            if inertia.shape != (3, 3):
                raise ModelError(f"inertia must be 3x3, got shape {inertia.shape}")
            asymmetric = [(i, j) for i in range(3) for j in range(i + 1, 3)
                          if inertia[i, j] != inertia[j, i]]  # fmt: skip
            if any(sp.simplify(inertia[i, j] - inertia[j, i]) != 0 for i, j in asymmetric):
                raise ModelError(f"inertia tensor must be symmetric, got {inertia.tolist()}")
            object.__setattr__(self, "inertia", inertia)
        # Numbers are checked now; conditions on symbols are declared (constraints()) and
        # checked whenever parameter values are bound (Model.bind).
        for constraint in self.constraints():
            if not constraint.expr.free_symbols:
                try:
                    constraint.check({})
                except ParameterError as exc:
                    raise ParameterError(f"RigidBody: {exc}") from None

    def acceleration(self, force_inertial: sp.Matrix) -> sp.Matrix:
        """Translational acceleration ``dv/dt = F / m`` (inertial frame, constant mass)."""
        force = sp.Matrix(force_inertial)
        return force / self.mass

    def angular_acceleration(self, moment_body: sp.Matrix, omega: sp.Matrix) -> sp.Matrix:
        """Euler's equation solved for ``omegadot = I^-1 (N - omega x I omega)`` (body frame).

        Parameters
        ----------
        moment_body : sympy.Matrix, shape (3, 1)
            Sum of moments about the centre of mass, body axes.
        omega : sympy.Matrix, shape (3, 1)
            Body angular velocity ``[p, q, r]``.
        """
        inertia = self._require_inertia()
        w = _vector(omega, "omega")
        rhs = _vector(moment_body, "moment_body") - w.cross(inertia * w)
        if inertia.is_diagonal():
            return sp.Matrix([rhs[i] / inertia[i, i] for i in range(3)])
        return sp.Matrix(inertia.LUsolve(rhs))

    def euler_residual(
        self, moment_body: sp.Matrix, omega: sp.Matrix, omegadot: sp.Matrix
    ) -> sp.Matrix:
        """``I omegadot + omega x I omega - N``: zero along any motion of the body."""
        inertia = self._require_inertia()
        w = _vector(omega, "omega")
        return (
            inertia * _vector(omegadot, "omegadot") + w.cross(inertia * w) - sp.Matrix(moment_body)
        )

    def angular_momentum(self, omega: sp.Matrix) -> sp.Matrix:
        """Body-frame angular momentum ``H_B = I omega``."""
        return self._require_inertia() * _vector(omega, "omega")

    def rotational_kinetic_energy(self, omega: sp.Matrix) -> sp.Expr:
        """``omega^T I omega / 2``."""
        w = _vector(omega, "omega")
        return (w.T * self._require_inertia() * w)[0, 0] / 2

    def constraints(self) -> tuple[Constraint, ...]:
        """Physical conditions on the parameters: ``m > 0``, ``I`` positive definite and the
        triangle inequalities of the principal moments (``I1 + I2 >= I3``)."""
        found = [Constraint("mass", sp.sympify(self.mass), "positive")]
        if self.inertia is not None:
            found.append(Constraint("inertia tensor", self.inertia, "inertia"))
        return tuple(found)

    def _require_inertia(self) -> sp.Matrix:
        if self.inertia is None:
            raise ValueError("this body is a point mass: give an inertia tensor for rotation")
        return sp.Matrix(self.inertia)
