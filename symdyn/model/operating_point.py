"""Operating points: a model's named points, and resolving a point from names and values.

An :class:`OperatingPoint` is a named ``(x0, u0)`` that a model declares (``"hover"``), with
values that may depend on parameters. :func:`resolve_point`, shared by linearisation and trim,
turns a name and/or values into a value for every state and input: ``at="hover"`` takes a
model's named point, ``x`` and ``u`` give values by name (on top of the named point, or on
their own, when they must name every state and input), and sequences in declaration order are
accepted too.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..errors import ModelError, NonFiniteError, ShapeError
from ..suggest import with_hint
from .bounds import check_point_bounds

if TYPE_CHECKING:  # the model holds operating points: here it is an annotation only
    from .model import Model

__all__ = ["OperatingPoint", "PointValues", "resolve_point"]

PointValues = Mapping[str, Any] | Sequence[Any] | np.ndarray


@dataclass(frozen=True)
class OperatingPoint:
    """A named point (x0, u0), e.g. ``"hover"``; values may depend on parameters.

    Parameters
    ----------
    name : str
        Identifier of the point.
    x, u : mapping of str to float or sympy expression
        A value for every state and every input, as numbers or expressions of parameters
        (``{"T1": m * g / 4, ...}``).
    description : str
        One line.
    """

    name: str
    # Given as numbers or expressions; stored sympified (read-only), so always sympy values.
    x: Mapping[str, sp.Expr]
    u: Mapping[str, sp.Expr]
    description: str = ""

    def __post_init__(self) -> None:
        for part in ("x", "u"):
            values = dict(getattr(self, part))
            for key, value in values.items():
                # strings are refused rather than sympified: sympify would run them as code
                if (
                    isinstance(value, str | bytes)
                    or not isinstance(value, numbers.Number | sp.Basic)
                    or isinstance(value, bool)
                ):
                    raise ModelError(
                        f"operating point {self.name!r}: {part}[{key!r}] must be a number or a "
                        f"sympy expression of parameters, not {value!r}"
                    )
            frozen = MappingProxyType({k: sp.sympify(v) for k, v in values.items()})
            object.__setattr__(self, part, frozen)


def _as_mapping(
    values: PointValues | None, names: tuple[str, ...], what: str, model: Model
) -> dict[str, Any]:
    if values is None:
        return {}
    if isinstance(values, Mapping):
        unknown = [k for k in values if k not in names]
        if unknown:
            message = (
                f"model {model.name!r} has no {what} {', '.join(map(repr, unknown))}; "
                f"its {what}s are {', '.join(names) or 'none'}"
            )
            raise ModelError(with_hint(message, unknown, names))
        return dict(values)
    if isinstance(values, np.ndarray) and values.ndim != 1:
        raise ShapeError(f"{what} values must be a 1-D sequence, got shape {values.shape}")
    seq = values.tolist() if isinstance(values, np.ndarray) else list(values)
    if len(seq) != len(names):
        raise ShapeError(
            f"model {model.name!r} has {len(names)} {what}s {list(names)}, got {len(seq)} values"
        )
    return dict(zip(names, seq))


def _check_value(name: str, value: Any, exact: bool) -> sp.Expr:
    if isinstance(value, str) or isinstance(value, bool):
        raise ModelError(f"value of {name!r} must be a number or expression, not {value!r}")
    if exact and isinstance(value, float | np.floating) and np.isfinite(value):
        # 5.0 -> 5 and 0.1 -> 1/10, so that symbolic results stay exact
        value = sp.Rational(repr(float(value)))
    expr = sp.sympify(value)
    if expr.is_number and expr.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise NonFiniteError(f"value of {name!r} is not finite: {value!r}")
    if expr.is_number and not expr.is_real:
        raise ModelError(f"value of {name!r} must be real, got {value!r}")
    return expr


def resolve_point(
    model: Model,
    at: str | None = None,
    x: PointValues | None = None,
    u: PointValues | None = None,
    *,
    default: float | None = None,
    exact: bool = False,
    params: Any = None,
) -> tuple[dict[str, sp.Expr], dict[str, sp.Expr]]:
    """The values of every state and input at an operating point, as sympy expressions.

    Parameters
    ----------
    model : Model
    at : str, optional
        Name of one of the model's operating points, the base of the point.
    x, u : mapping of name to value, or sequence in declaration order, optional
        Values (numbers or expressions of parameters) that set or override the base.
    default : float, optional
        Value of the states and inputs neither ``at`` nor ``x``/``u`` give; when omitted,
        every state and input must be given.
    exact : bool
        Turn floats into the exact rationals of their decimal form (``0.1 -> 1/10``), for
        symbolic work.
    params : mapping of str to float, or BoundParams, optional
        The parameters the point is used at: when given, its inputs are checked against the
        model's bounds there (:func:`symdyn.model.bounds.check_point_bounds`): a named point
        whose own inputs violate them is refused, an explicit value outside them warned about.

    Returns
    -------
    x0, u0 : dict of str to sympy expression

    Raises
    ------
    ModelError
        Unknown operating point or name, or a missing value.
    ShapeError
        A sequence of the wrong length.
    InfeasiblePointError
        With ``params``: the named point's own inputs violate the bounds.

    Warns
    -----
    InputBoundsWarning
        With ``params``: an explicit input lies outside its bounds.
    """
    xs = _as_mapping(x, model.state_names, "state", model)
    us = _as_mapping(u, model.input_names, "input", model)
    base_x: dict[str, Any] = {}
    base_u: dict[str, Any] = {}
    if at is not None:
        op = model.operating_point(at)
        base_x, base_u = dict(op.x), dict(op.u)
    elif default is not None:
        base_x = dict.fromkeys(model.state_names, default)
        base_u = dict.fromkeys(model.input_names, default)
    x0 = {**base_x, **xs}
    u0 = {**base_u, **us}
    missing = [n for n in model.state_names if n not in x0]
    missing += [n for n in model.input_names if n not in u0]
    if missing:
        points = ", ".join(op.name for op in model.operating_points) or "none"
        raise ModelError(
            f"model {model.name!r}: no value for {', '.join(missing)}; give an operating point "
            f"(at=..., the model has: {points}) or values for every state and input"
        )
    x0 = {n: _check_value(n, x0[n], exact) for n in model.state_names}
    u0 = {n: _check_value(n, u0[n], exact) for n in model.input_names}
    allowed = frozenset(model.p)
    for name, value in {**x0, **u0}.items():
        extra = value.free_symbols - allowed
        if extra:
            raise ModelError(
                f"value of {name!r} may depend on parameters only, but holds "
                f"{', '.join(sorted(map(str, extra)))}"
            )
    if params is not None and model.inputs:
        # an explicit value equal to the point's own is the point's (the CLI passes both)
        own = base_u if at is not None else {}
        explicit = {k for k, v in us.items() if k not in own or sp.sympify(v) != own[k]}
        check_point_bounds(model, at, u0, params, explicit)
    return x0, u0
