"""The closed form of an input law as sympy expressions: :func:`symbolic_law`.

For integrators that need the closed loop symbolically (CasADi) and for exact responses.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ...errors import ModelError, NoClosedFormError, ShapeError
from .base import AbstractInput
from .expression import Expression
from .feedback import LinearFeedback
from .open_loop import OpenLoop
from .saturation import Saturated

if TYPE_CHECKING:
    from ...model.model import Model
    from ...model.params import BoundParams

__all__ = ["symbolic_law"]


def symbolic_law(
    model: Model,
    law: AbstractInput,
    params: Mapping[str, Any] | BoundParams | None = None,
    *,
    allow_saturation: bool = True,
) -> tuple[sp.Expr, ...]:
    """The closed form of an input law: one sympy expression of ``t`` and the states per input.

    For integrators that need the closed loop ``f(t, x, u(t, x))`` symbolically (CasADi) and
    for exact responses. Parameters appear as numbers.

    Parameters
    ----------
    model : Model
    law : AbstractInput
        An :class:`Expression`, a :class:`LinearFeedback`, constants
        (:meth:`OpenLoop.constant`), or one of these :class:`Saturated`.
    params : mapping of str to float, or BoundParams, optional
        The parameter values of the simulation; an :class:`Expression` must have been built
        with the same values of the parameters it uses.
    allow_saturation : bool
        Whether finite bounds of a :class:`Saturated` law may appear (as ``Min``/``Max``);
        when False they raise :class:`~symdyn.errors.NoClosedFormError`.

    Returns
    -------
    tuple of sympy.Expr, length m

    Raises
    ------
    NoClosedFormError
        For laws given as Python functions or samples, or saturation when not allowed.
    ModelError
        For an :class:`Expression` built with other parameter values than ``params``.

    Examples
    --------
    >>> from symdyn import load_model
    >>> bike = load_model("bicycle")
    >>> law = Saturated.from_model(Expression(bike, {"delta": "-2*y"}), bike)
    >>> symbolic_law(bike, law)
    (Min(1.5707963267949, Max(-1.5707963267949, -2*y)),)
    """
    if law.m != model.n_inputs:
        raise ShapeError(f"model {model.name!r} has {model.n_inputs} inputs, the law {law.m}")
    if isinstance(law, Saturated):
        inner = symbolic_law(model, law.law, params, allow_saturation=allow_saturation)
        bounded = np.isfinite(law.lower) | np.isfinite(law.upper)
        if bounded.any() and not allow_saturation:
            raise NoClosedFormError(
                "the law is saturated at finite bounds, which are not allowed here"
            )
        out = []
        for expr, lo, hi in zip(inner, law.lower, law.upper):
            if np.isfinite(lo):
                expr = sp.Max(expr, sp.Float(lo))
            if np.isfinite(hi):
                expr = sp.Min(expr, sp.Float(hi))
            out.append(expr)
        return tuple(out)
    if isinstance(law, Expression):
        wanted = model.param_values(params)
        differ = [k for k, v in law.param_values.items() if wanted[k] != v]
        if differ:
            shown = ", ".join(f"{k}={law.param_values[k]} (not {wanted[k]})" for k in differ)
            raise ModelError(
                f"the input law was built with {shown}; build it with the simulation's "
                "parameters (as_input(model, spec, params=params))"
            )
        return tuple(law.expressions.values())
    if isinstance(law, LinearFeedback):
        if law.x0.size != model.n_states:
            raise ShapeError(
                f"the feedback law has {law.x0.size} states, the model {model.n_states}"
            )
        dx = sp.Matrix(model.x) - sp.Matrix(law.x0.tolist())
        u = sp.Matrix(law.u0.tolist()) - sp.Matrix(law.K.tolist()) * dx
        return tuple(u)
    if isinstance(law, OpenLoop) and law.constant_value is not None:
        return tuple(sp.Float(v) for v in law.constant_value)
    raise NoClosedFormError(
        f"a {type(law).__name__} law has no closed form; give an Expression (text or sympy), "
        "a LinearFeedback or constants, optionally Saturated"
    )
