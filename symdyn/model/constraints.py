"""Conditions a model declares about itself: parameter constraints and singularities.

A :class:`Constraint` is a condition on parameter values (a mass is positive, an inertia tensor
is positive definite), checked whenever numeric parameter values are formed. A
:class:`Singularity` marks where the equations stop being valid (``cos(theta) = 0`` for
3-2-1 Euler rates), checked whenever the equations are evaluated numerically.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import sympy as sp

from ..errors import ParameterError, SingularityError
from .lowering import lower

if TYPE_CHECKING:
    from .model import Model

__all__ = ["Constraint", "Singularity", "check_param_rows"]

ConstraintKind = Literal["positive", "nonnegative", "positive_definite", "inertia"]

# Relative slack for "nonnegative" conditions: Ix + Iy = Iz (a flat plate) is physical, and
# decimal inputs like 0.01 + 0.01 - 0.02 may round to a few ulps below zero.
_NONNEGATIVE_RTOL = 1e-9


def _numeric(expr: sp.Basic, values: Mapping[sp.Symbol, float]) -> sp.Basic:
    return expr.xreplace({s: sp.Float(v, 17) for s, v in values.items()})


@dataclass(frozen=True)
class Constraint:
    """A condition on parameter values that a model must satisfy.

    Parameters
    ----------
    description : str
        What the condition means, used in the error message (``"inertia tensor"``).
    expr : sympy expression or Matrix
        The quantity that is tested, in terms of parameters only.
    kind : {"positive", "nonnegative", "positive_definite", "inertia"}
        ``expr > 0``; ``expr >= 0`` (with a relative slack of 1e-9 of ``scale``); a
        symmetric matrix with all eigenvalues > 0; or a physical inertia tensor: positive
        definite, and its principal moments satisfy the triangle inequalities
        ``I1 + I2 >= I3`` (equality is a flat plate), with a relative slack of 1e-9.
    scale : sympy expression, optional
        Magnitude against which the "nonnegative" slack is measured (default ``|expr|``'s
        terms).
    """

    description: str
    expr: sp.Basic
    kind: ConstraintKind = "positive"
    scale: sp.Basic | None = None

    def __str__(self) -> str:
        condition = {
            "positive": f"{self.expr} > 0",
            "nonnegative": f"{self.expr} >= 0",
            "positive_definite": "positive definite",
            "inertia": "positive definite, principal moments with I1 + I2 >= I3",
        }[self.kind]
        return f"{self.description}: {condition}"

    def check(self, values: Mapping[sp.Symbol, float]) -> None:
        """Raise :class:`ParameterError` unless the condition holds at ``values``."""
        expr = _numeric(self.expr, values)
        if expr.free_symbols:
            names = ", ".join(sorted(str(s) for s in expr.free_symbols))
            raise ParameterError(f"{self.description}: no value given for {names}")
        if self.kind in ("positive_definite", "inertia"):
            matrix = np.array(sp.Matrix(expr).evalf(), dtype=float)
            if not np.allclose(matrix, matrix.T, rtol=1e-12, atol=0.0):
                raise ParameterError(f"{self.description} must be symmetric, got {matrix.tolist()}")
            eig = np.linalg.eigvalsh(matrix)
            if eig.min() <= 0.0:
                raise ParameterError(
                    f"{self.description} must be positive definite, but its eigenvalues are "
                    f"{eig.tolist()}"
                )
            if self.kind == "inertia" and eig[0] + eig[1] < eig[2] * (1.0 - _NONNEGATIVE_RTOL):
                raise ParameterError(
                    f"{self.description} is not physical: its principal moments {eig.tolist()} "
                    "violate the triangle inequality I1 + I2 >= I3"
                )
            return
        value = float(expr)
        if self.kind == "positive" and not value > 0.0:
            raise ParameterError(f"{self.description} must be positive, got {value!r}")
        if self.kind == "nonnegative":
            scale_expr = (
                self.scale
                if self.scale is not None
                else sp.Add(*[abs(term) for term in sp.Add.make_args(self.expr)])
            )
            scale = abs(float(_numeric(scale_expr, values)))
            if value < -_NONNEGATIVE_RTOL * scale:
                raise ParameterError(
                    f"{self.description} must hold, but {self.expr} = {value!r} < 0"
                )


@dataclass(frozen=True)
class Singularity:
    """Where a model's equations are singular: ``|expr| < tolerance``.

    Parameters
    ----------
    expr : sympy expression
        A function of states, inputs and parameters that vanishes at the singularity.
    description : str
        What happens there and what to do instead; used in the error message.
    tolerance : float
        ``|expr|`` below this is treated as the singularity.
    error : type of SingularityError
        The exception raised (e.g. :class:`~symdyn.errors.GimbalLockError`).
    """

    expr: sp.Expr
    description: str
    tolerance: float = 1e-6
    error: type[SingularityError] = field(default=SingularityError)

    def check(self, values: Mapping[sp.Symbol, float]) -> None:
        """Raise ``self.error`` if ``|expr| < tolerance`` at the numeric ``values``."""
        value = abs(complex(_numeric(self.expr, values).evalf()))
        if value < self.tolerance:
            shown = ", ".join(
                f"{s} = {float(values[s]):.17g}"
                for s in sorted(self.expr.free_symbols, key=str)
                if s in values
            )
            raise self.error(
                f"{self.description} (|{self.expr}| = {value:.3g} < {self.tolerance:g} at {shown})"
            )


def _row_values(model: Model, P: np.ndarray) -> Iterator[tuple[Constraint, Any, Any]]:
    """Each constraint with its values (k, N) and (for "nonnegative") its scale (N,) at ``P``.

    Evaluated by the model's lowering (its code is made once per model and kept).
    """
    lowered = lower(model)
    for c in model.constraints:
        scale = None
        if c.kind == "nonnegative":
            terms = sp.Add.make_args(c.expr) if c.scale is None else (c.scale,)
            scale = sp.Add(*[abs(t) for t in terms])
        values, scales = lowered.constraint_values(c.expr, scale, P)
        yield c, values, scales


def check_param_rows(model: Model, P: np.ndarray, collect: bool = False) -> dict[int, str]:
    """The model's parameter checks on every column of ``P`` (np, N), vectorised.

    A screen, slightly stricter than :meth:`Model.param_values`, finds the suspect
    trajectories; the model's own check then decides each and raises its error.

    Parameters
    ----------
    model : Model
    P : ndarray, shape (np, N)
        One column of parameter values per trajectory, rows in ``model.param_names`` order.
    collect : bool
        Return the refused trajectories instead of raising for the first.

    Returns
    -------
    dict of int to str
        The refused trajectories and the model's reasons (empty unless ``collect``).

    Raises
    ------
    ParameterError
        Without ``collect``: for the first trajectory whose parameters the model refuses.
    """
    refused: dict[int, str] = {}
    N = P.shape[1]
    suspect = np.zeros(N, dtype=bool)
    for j, p in enumerate(model.params):
        if p.positive:
            suspect |= ~(P[j] > 0.0)
    for c, values, scale in _row_values(model, P):
        if c.kind == "positive":
            suspect |= ~(values[0] > 0.0)
        elif c.kind == "nonnegative":
            slack = 0.5 * _NONNEGATIVE_RTOL * np.abs(scale)
            suspect |= ~(values[0] >= -slack)
        else:
            k = int(round(math.sqrt(values.shape[0])))
            M = values.T.reshape(N, k, k)
            asymmetric = ~np.isclose(M, M.transpose(0, 2, 1), rtol=1e-13, atol=0.0).all(axis=(1, 2))
            eig = np.linalg.eigvalsh(np.where(asymmetric[:, None, None], np.eye(k), M))
            bad = asymmetric | ~(eig[:, 0] > 0.0)
            if c.kind == "inertia" and k >= 3:
                bad |= eig[:, 0] + eig[:, 1] < eig[:, 2] * (1.0 - 0.5 * _NONNEGATIVE_RTOL)
            suspect |= bad
    for i in np.flatnonzero(suspect):
        try:
            model.param_values(dict(zip(model.param_names, P[:, i].tolist())))
        except ParameterError as exc:
            if not collect:
                raise ParameterError(f"trajectory {i}: {exc}") from None
            refused[int(i)] = str(exc)
    return refused
