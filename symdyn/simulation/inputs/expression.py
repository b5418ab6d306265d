"""The :class:`Expression` input law: expressions of ``t``, the states and the parameters.

Text is parsed (never ``eval``), parameters become numbers, and the exact Jacobian ``du/dx``
comes from sympy. :func:`default_inputs` gives the inputs a law leaves out.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ...errors import (
    ExpressionError,
    InputSpecError,
    ModelError,
    NonFiniteError,
    UndeclaredSymbolError,
)
from ...model.expressions import parse_expression
from ...model.lowering import numeric_function
from ...model.model import TIME
from ...suggest import with_hint
from .base import AbstractInput, finite_time, finite_vector, state_array

if TYPE_CHECKING:
    from ...model.model import Model
    from ...model.params import BoundParams

__all__ = ["Expression", "default_inputs"]


def default_inputs(
    model: Model, defaults: Any, params: Mapping[str, Any] | BoundParams | None
) -> np.ndarray:
    """The inputs not given: zeros (``None``), an operating point's ``u0`` (its name) or values."""
    if defaults is None:
        return np.zeros(model.n_inputs)
    if isinstance(defaults, str):
        return model.operating_point_values(defaults, params)[1]
    return model.vector(defaults, "u")


def _real_derivative(expr: sp.Expr, wrt: Sequence[sp.Symbol]) -> list[sp.Expr]:
    # Model symbols carry no assumptions, so sympy would differentiate abs(x) into re/im parts;
    # differentiate in real dummies instead. Steps (floor, sign) have derivative 0 almost
    # everywhere: drop the DiracDelta and unevaluated Derivative terms they leave.
    real = {s: sp.Dummy(s.name, real=True) for s in (*wrt, TIME)}
    back = {d: s for s, d in real.items()}
    expr_r = expr.xreplace(real)
    out = []
    for s in wrt:
        d = sp.diff(expr_r, real[s])
        d = d.replace(lambda e: isinstance(e, (sp.DiracDelta, sp.Derivative)), lambda e: 0)
        out.append(d.xreplace(back))
    return out


def _real(expr: sp.Expr, name: str, spec: Any) -> sp.Expr:
    """``expr``, refused where it is complex: ``log(-1)`` is ``I*pi``, ``asin(2)`` too."""
    imaginary = expr.has(sp.I)
    if not imaginary and expr.is_number:
        imaginary = complex(expr.evalf()).imag != 0
    if imaginary:
        raise ExpressionError(
            f"input law for {name!r} = {spec!r} is complex ({expr}), an input must be real: "
            "check for a log or a square root of a negative number, or an asin or acos "
            "outside [-1, 1]"
        )
    return expr


class Expression(AbstractInput):
    """Inputs given as expressions of ``t``, the states and the parameters.

    Parameters
    ----------
    model : Model
    laws : mapping of input name to str, sympy expression or number
        Text is read with :func:`~symdyn.model.expressions.parse_expression` (never ``eval``).
        Parameters are replaced by their values; inputs may not depend on other inputs.
    defaults : None, str or array_like, shape (m,)
        Values of the inputs not in ``laws``: zeros, the ``u0`` of the named operating point, or
        the given values.
    params : mapping of str to float, or BoundParams, optional
        Overrides of the model's default parameter values (checked).

    Attributes
    ----------
    expressions : dict of str to sympy.Expr
        Every input's expression, parameters replaced by numbers.

    Examples
    --------
    >>> from symdyn import load_model
    >>> law = Expression(load_model("bicycle"), {"delta": "-0.5*y + 0.1*sin(t/L)"})
    >>> law.closed_loop, law(0.0, np.array([0.0, 0.2, 0.0])).tolist()
    (True, [-0.1])
    """

    def __init__(
        self,
        model: Model,
        laws: Mapping[str, str | sp.Expr | float],
        defaults: None | str | Sequence[float] | np.ndarray = None,
        *,
        params: Mapping[str, Any] | BoundParams | None = None,
    ) -> None:
        unknown = [k for k in laws if k not in model.input_names]
        if unknown:
            message = (
                f"model {model.name!r} has no input {', '.join(map(repr, unknown))}; inputs "
                f"are {', '.join(model.input_names) or 'none'}"
            )
            raise ModelError(with_hint(message, unknown, model.input_names))
        bound = model.bind(params)  # checked once, for the defaults and the expressions
        u0 = default_inputs(model, defaults, bound)
        values = bound.values
        to_number = {model.namespace[k]: sp.Float(v) for k, v in values.items()}
        names = {"t": TIME, **{k: model.namespace[k] for k in (*model.state_names, *values)}}
        allowed = frozenset(names.values())
        exprs: dict[str, sp.Expr] = {}
        used: set[sp.Basic] = set()
        for i, name in enumerate(model.input_names):
            spec = laws.get(name, u0[i])
            if isinstance(spec, str):
                expr = parse_expression(spec, names)
            elif isinstance(spec, sp.Expr):
                expr = spec
                extra = expr.free_symbols - allowed
                if extra:
                    raise UndeclaredSymbolError(
                        f"input law for {name!r} holds {', '.join(sorted(map(str, extra)))}; "
                        f"it may use only {', '.join(names)}"
                    )
            elif isinstance(spec, numbers.Real) and not isinstance(spec, bool):
                expr = sp.Float(finite_vector(spec, f"input {name!r}")[0])
            else:
                raise InputSpecError(
                    f"input law for {name!r} must be a string, a sympy expression or a number, "
                    f"not {spec!r}"
                )
            used |= expr.free_symbols & set(to_number)
            exprs[name] = _real(expr.xreplace(to_number), name, spec)
        self.model_name = model.name
        self.expressions = exprs
        #: The parameter values the laws were built with, of the parameters they use.
        self.param_values = {str(p): values[str(p)] for p in sorted(used, key=str)}
        self.m = model.n_inputs
        self.n = model.n_states
        x_syms = list(model.x)
        self.closed_loop = any(e.free_symbols & set(x_syms) for e in exprs.values())
        args = [TIME, *x_syms]
        self._u = numeric_function(args, list(exprs.values()))
        jac = [d for e in exprs.values() for d in _real_derivative(e, x_syms)]
        self._jac = numeric_function(args, jac)

    def _evaluate(self, fn: Callable[..., list[Any]], t: float, x: np.ndarray) -> np.ndarray:
        xa = state_array(x, self.n)
        batch = xa.shape[:-1]
        # Constant entries come back as scalars: broadcast them to the batch.
        parts = [
            np.broadcast_to(np.asarray(v, dtype=float), batch) for v in fn(finite_time(t), *xa.T)
        ]
        out = np.stack(parts, axis=-1) if parts else np.zeros((*batch, 0))
        # sqrt(y) at y < 0 gives NaN from a finite state: an error, not an input. A state
        # already non-finite is the integrator's to report; a batch's rows are flagged there.
        if xa.ndim == 1 and not np.all(np.isfinite(out)) and np.all(np.isfinite(xa)):
            what = "input law" if fn is self._u else "Jacobian of the input law"
            raise NonFiniteError(
                f"the {what} is not finite at t = {t!r}, x = {xa.tolist()} ({out.tolist()}); "
                "check its expressions for a log, a square root or a division outside its domain"
            )
        return out

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return self._evaluate(self._u, t, x)

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray | None:
        """Exact ``du/dx`` from sympy, shape (m, n) or (N, m, n); ``None`` for open loop."""
        if not self.closed_loop:
            return None
        flat = self._evaluate(self._jac, t, x)
        return flat.reshape(*flat.shape[:-1], self.m, self.n)
