"""From the usual shorthands to an input law: :func:`as_input`.

A mapping of expressions, an array of constants, a function of time, or ``None`` (the
defaults) becomes an :class:`~symdyn.simulation.inputs.AbstractInput` with the model's number
of inputs.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ...errors import InputSpecError, ShapeError
from .base import AbstractInput
from .expression import Expression, default_inputs
from .open_loop import OpenLoop

if TYPE_CHECKING:
    from ...model.model import Model
    from ...model.params import BoundParams

__all__ = ["as_input"]


def as_input(
    model: Model,
    spec: Any,
    *,
    defaults: None | str | Sequence[float] | np.ndarray = None,
    params: Mapping[str, Any] | BoundParams | None = None,
) -> AbstractInput:
    """An input law for ``model`` from any of the usual shorthands.

    Parameters
    ----------
    model : Model
    spec : AbstractInput, callable, mapping, array_like or None
        An input law (returned as is); a function ``fn(t)`` (:class:`OpenLoop`); a mapping
        ``{input name: text, sympy expression or number}`` (:class:`Expression`); constant
        values, shape (m,) (:meth:`OpenLoop.constant`); or ``None``: the defaults.
    defaults : None, str or array_like, shape (m,)
        Inputs not given: zeros, the ``u0`` of the named operating point, or these values.
    params : mapping of str to float, or BoundParams, optional
        Parameter overrides, used by expressions and operating points.

    Raises
    ------
    InputSpecError
        (a ``TypeError``) for a spec of another kind, e.g. a bare string.
    ModelError
        For an input name the model does not have (the message lists its inputs).
    ShapeError
        For constants of the wrong length, or a law with the wrong number of inputs.

    Examples
    --------
    >>> from symdyn import load_model
    >>> bike = load_model("bicycle")
    >>> as_input(bike, {"delta": "0.1*sin(0.5*t)"}).closed_loop
    False
    >>> as_input(bike, None)(0.0, np.zeros(3)).tolist()
    [0.0]
    """
    m = model.n_inputs
    if isinstance(spec, AbstractInput):
        law = spec
    elif isinstance(spec, Mapping):
        law = Expression(model, spec, defaults, params=params)
    elif spec is None:
        law = OpenLoop.constant(default_inputs(model, defaults, params))
    elif isinstance(spec, (str, bytes)):
        raise InputSpecError(
            f"an input spec cannot be a bare string ({spec!r}); give a mapping "
            f"{{input name: expression}}, e.g. {{{model.input_names[0]!r}: {spec!r}}}"
            if m
            else f"model {model.name!r} has no inputs; give None"
        )
    elif callable(spec):
        law = OpenLoop(spec, m)
    elif isinstance(spec, (Sequence, np.ndarray, numbers.Real)) and not isinstance(spec, bool):
        # a number is a vector for a one-input model (as_vector); VectorLike has no scalar
        law = OpenLoop.constant(model.vector(cast(Any, spec), "u"))
    else:
        raise InputSpecError(
            f"cannot make an input law from {type(spec).__name__} {spec!r}: give an "
            "AbstractInput, a function of t, a mapping {input name: expression}, an array of "
            f"{m} constants, or None"
        )
    if law.m != m:
        raise ShapeError(
            f"model {model.name!r} has {m} input{'s' * (m != 1)}, the input law gives {law.m}"
        )
    return law
