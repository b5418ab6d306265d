"""The exact sympy -> CasADi translation, and a model's f and Jacobians as ``casadi.Function``.

:func:`to_casadi` walks the sympy expression tree and builds the same expression from CasADi
operations, node by node: no strings, no ``eval``, no numeric sampling. Anything it does not
know raises :class:`UntranslatableError` instead of being approximated. CasADi computes in
doubles, so numbers become the nearest double: an integer or a rational ``p/q`` is rounded
once (Python's correctly rounded ``p / q``), and a rational factor of a product stays a
division, ``x/3`` rather than ``x * 0.333...``, so it is rounded only once too.

:func:`casadi_rhs` and :func:`casadi_jacobians` give a model's ``f(t, x, u[, p])`` and
``A = df/dx``, ``B = df/du`` as named CasADi Functions over ``SX`` symbols named like the
model's states, inputs and parameters. CasADi cannot raise at a singularity (gimbal lock gives
huge rates there); guard with ``Model.check_singularities`` or ``NumpyRHS.check``, as symdyn's
own CasADi routes do (``simulate``'s CasADi methods check the guards at the start point and on
the output grid, :mod:`symdyn.model.path_guards`; ``CompiledModel`` at every call).

CasADi is imported when a function here is first called, so importing symdyn does not pay
for it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from functools import cache, reduce
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import sympy as sp

from ..errors import ParameterError, UndeclaredSymbolError, UntranslatableError
from ..model.model import TIME, Model
from ..model.params import BoundParams

if TYPE_CHECKING:  # annotations only: the import itself is deferred to the functions
    import casadi

__all__ = [
    "CasadiSymbols",
    "UntranslatableError",
    "casadi_jacobians",
    "casadi_rhs",
    "casadi_symbols",
    "supported",
    "to_casadi",
]


_Handler = Callable[["_Translator", sp.Basic], Any]


@cache
def _handlers() -> dict[type, _Handler]:
    import casadi as ca

    def unary(fn: Callable[[Any], Any]) -> _Handler:
        return lambda tr, e: fn(tr(e.args[0]))

    def fold(fn: Callable[[Any, Any], Any]) -> _Handler:
        return lambda tr, e: reduce(fn, (tr(a) for a in e.args))

    def relation(fn: Callable[[Any, Any], Any]) -> _Handler:
        return lambda tr, e: fn(tr(e.lhs), tr(e.rhs))

    return {
        sp.Symbol: _Translator.symbol,
        sp.Integer: lambda tr, e: tr.constant(float(e.p)),
        sp.Rational: lambda tr, e: tr.constant(e.p / e.q),  # correctly rounded
        sp.Float: lambda tr, e: tr.constant(float(e)),
        sp.NumberSymbol: lambda tr, e: tr.constant(float(e)),  # pi, E, ...: nearest double
        sp.core.numbers.Infinity: lambda tr, e: tr.constant(math.inf),
        sp.core.numbers.NegativeInfinity: lambda tr, e: tr.constant(-math.inf),
        sp.logic.boolalg.BooleanTrue: lambda tr, e: tr.constant(1.0),
        sp.logic.boolalg.BooleanFalse: lambda tr, e: tr.constant(0.0),
        sp.Add: fold(lambda a, b: a + b),
        sp.Mul: _Translator.mul,
        sp.Pow: _Translator.pow,
        sp.sin: unary(ca.sin),
        sp.cos: unary(ca.cos),
        sp.tan: unary(ca.tan),
        sp.sec: unary(lambda a: 1 / ca.cos(a)),
        sp.csc: unary(lambda a: 1 / ca.sin(a)),
        sp.cot: unary(lambda a: 1 / ca.tan(a)),
        sp.asin: unary(ca.asin),
        sp.acos: unary(ca.acos),
        sp.atan: unary(ca.atan),
        sp.atan2: lambda tr, e: ca.atan2(tr(e.args[0]), tr(e.args[1])),  # atan2(y, x) in both
        sp.sinh: unary(ca.sinh),
        sp.cosh: unary(ca.cosh),
        sp.tanh: unary(ca.tanh),
        sp.asinh: unary(ca.asinh),
        sp.acosh: unary(ca.acosh),
        sp.atanh: unary(ca.atanh),
        sp.exp: unary(ca.exp),
        sp.log: unary(ca.log),  # sympy writes log(x, b) as log(x)/log(b)
        sp.erf: unary(ca.erf),
        sp.Abs: unary(ca.fabs),
        sp.sign: unary(ca.sign),  # both give 0 at 0
        sp.floor: unary(ca.floor),
        sp.ceiling: unary(ca.ceil),
        sp.Min: fold(ca.fmin),
        sp.Max: fold(ca.fmax),
        sp.Heaviside: _Translator.heaviside,
        sp.Piecewise: _Translator.piecewise,
        sp.StrictLessThan: relation(lambda a, b: a < b),
        sp.LessThan: relation(lambda a, b: a <= b),
        sp.StrictGreaterThan: relation(lambda a, b: a > b),
        sp.GreaterThan: relation(lambda a, b: a >= b),
        sp.Equality: relation(lambda a, b: a == b),
        sp.Unequality: relation(lambda a, b: a != b),
        sp.And: fold(ca.logic_and),
        sp.Or: fold(ca.logic_or),
        sp.Not: unary(ca.logic_not),
    }


def supported() -> tuple[str, ...]:
    """Names of the sympy classes :func:`to_casadi` translates, sorted.

    Examples
    --------
    >>> "Piecewise" in supported() and "gamma" not in supported()
    True
    """
    return tuple(sorted({cls.__name__ for cls in _handlers()}, key=str.lower))


class _Translator:
    """One translation: the symbol table, the kind of result (SX or MX), and a memo so that a
    subexpression that sympy shares (``cos(theta)`` in many entries) becomes one CasADi node."""

    def __init__(self, symbols: Mapping[sp.Symbol, Any]) -> None:
        import casadi as ca

        self.ca = ca
        kinds = {type(v) for v in symbols.values()} & {ca.SX, ca.MX}
        if kinds == {ca.SX, ca.MX}:
            raise UntranslatableError("the symbol table maps to both casadi.SX and casadi.MX")
        self.kind = ca.MX if kinds == {ca.MX} else ca.SX
        self.table: dict[sp.Symbol, Any] = {}
        for sym, value in symbols.items():
            if not isinstance(sym, sp.Symbol):
                raise UntranslatableError(f"symbol table keys must be sympy Symbols, got {sym!r}")
            if isinstance(value, numbers.Real) and not isinstance(value, bool):
                value = self.kind(float(value))
            elif isinstance(value, ca.DM):
                value = self.kind(value)
            elif not isinstance(value, self.kind):
                raise UntranslatableError(
                    f"symbol {sym} maps to {value!r}; give a casadi.SX, MX or DM, or a number"
                )
            if value.shape != (1, 1):
                raise UntranslatableError(f"symbol {sym} maps to a {value.shape} matrix, not 1x1")
            self.table[sym] = value
        self.memo: dict[sp.Basic, Any] = {}

    def __call__(self, expr: sp.Basic) -> Any:
        if expr in self.memo:
            return self.memo[expr]
        handlers = _handlers()
        for cls in type(expr).__mro__:
            if cls in handlers:
                out = handlers[cls](self, expr)
                break
        else:
            raise UntranslatableError(_unsupported(expr))
        self.memo[expr] = out
        return out

    def constant(self, value: float) -> Any:
        return self.kind(value)

    def symbol(self, expr: sp.Symbol) -> Any:
        try:
            return self.table[expr]
        except KeyError:
            known = ", ".join(sorted(map(str, self.table))) or "none"
            raise UndeclaredSymbolError(
                f"symbol {expr} has no CasADi counterpart in the symbol table (it maps: {known})"
            ) from None

    def mul(self, expr: sp.Mul) -> Any:
        # x * y**-2 / 3 as (x) / (y**2 * 3): each division is rounded once, as sympy means it.
        numerator: list[Any] = []
        denominator: list[Any] = []
        for factor in expr.args:
            if isinstance(factor, sp.Rational) and not isinstance(factor, sp.Integer):
                if factor.p != 1:
                    numerator.append(self.constant(float(factor.p)))
                denominator.append(self.constant(float(factor.q)))
            elif factor.is_Pow and factor.exp.is_Number and factor.exp.is_negative:
                denominator.append(self(sp.Pow(factor.base, -factor.exp)))
            else:
                numerator.append(self(factor))
        top = reduce(lambda a, b: a * b, numerator) if numerator else self.constant(1.0)
        if not denominator:
            return top
        return top / reduce(lambda a, b: a * b, denominator)

    def pow(self, expr: sp.Pow) -> Any:
        ca = self.ca
        base, exponent = expr.args
        if exponent == sp.S.Half:
            return ca.sqrt(self(base))
        if exponent.is_Integer:
            n = int(exponent)
            if n < 0:
                return 1 / ca.constpow(self(base), -n)
            return ca.constpow(self(base), n)
        if exponent.is_Number and exponent.is_negative:
            return 1 / self(sp.Pow(base, -exponent))
        # Rational and float exponents as doubles; a negative base gives NaN in CasADi where
        # sympy takes the principal complex root.
        return ca.power(self(base), self(exponent))

    def heaviside(self, expr: sp.Heaviside) -> Any:
        x, at_zero = expr.args  # sympy always stores H(0), 1/2 unless given
        ca = self.ca
        x = self(x)
        return ca.if_else(x > 0, 1.0, ca.if_else(x < 0, 0.0, self(at_zero)))

    def piecewise(self, expr: sp.Piecewise) -> Any:
        # Nested if_else, last piece innermost; sympy leaves a Piecewise undefined where no
        # condition holds, hence NaN there. SX's if_else zeroes the branch not taken, so a
        # NaN or inf in it does not leak.
        out = self.constant(math.nan)
        for value, condition in reversed(expr.args):
            if condition == sp.true:
                out = self(value)
            else:
                out = self.ca.if_else(self(condition), self(value), out)
        return out


def _unsupported(expr: sp.Basic) -> str:
    from sympy.core.function import AppliedUndef

    name = type(expr).__name__
    if isinstance(expr, AppliedUndef):
        what = f"the undefined function {name} (sympy.Function({name!r}))"
    else:
        what = f"sympy {name}"
    shown = str(expr) if len(str(expr)) <= 120 else str(expr)[:117] + "..."
    supported_names = ", ".join(supported())
    return f"cannot translate {what} in {shown} to CasADi exactly; supported: {supported_names}"


# Returns Any: SX or MX as the symbols are, and casadi's stubs take no union of the two.
def to_casadi(expr: Any, symbols: Mapping[sp.Symbol, Any]) -> Any:
    """A sympy expression or matrix as the same CasADi expression, node by node.

    Parameters
    ----------
    expr : sympy expression or Matrix
        Built from the classes listed by :func:`supported`.
    symbols : mapping of sympy.Symbol to casadi.SX, casadi.MX or float
        What each free symbol becomes (scalars; all SX or all MX).

    Returns
    -------
    casadi.SX or casadi.MX
        1x1 for an expression, the same shape for a matrix.

    Raises
    ------
    UntranslatableError
        For a function or object without an exact CasADi counterpart (``gamma``,
        ``besselj``, an undefined ``Function('g')``, a ``Derivative``, ...).
    UndeclaredSymbolError
        For a free symbol that ``symbols`` does not map.

    Examples
    --------
    >>> import casadi as ca
    >>> import sympy as sp
    >>> x = sp.Symbol("x")
    >>> to_casadi(sp.sin(x)**2 / 3, {x: ca.SX.sym("x")})
    SX((sq(sin(x))/3))
    """
    if isinstance(expr, str):
        raise UntranslatableError("strings are not translated; parse them with Model.parse")
    translate = _Translator(symbols)
    if isinstance(expr, sp.MatrixBase):
        rows, cols = expr.shape
        if rows == 0 or cols == 0:
            return translate.kind(rows, cols)
        ca = translate.ca
        return ca.vertcat(*(ca.horzcat(*(translate(e) for e in expr.row(i))) for i in range(rows)))
    if isinstance(expr, (int, float)) and not isinstance(expr, bool):
        expr = sp.Float(expr) if isinstance(expr, float) else sp.Integer(expr)
    if not isinstance(expr, sp.Basic):
        raise UntranslatableError(f"not a sympy expression: {expr!r} ({type(expr).__name__})")
    return translate(expr)


class CasadiSymbols(NamedTuple):
    """A model's time, states, inputs and parameters as CasADi ``SX`` symbols.

    ``x``, ``u``, ``p`` are column vectors of scalar symbols named like the model's (so
    printed and generated code reads ``phi``, ``T1``, ...); ``table`` maps each sympy symbol
    to its CasADi one.
    """

    t: casadi.SX
    x: casadi.SX
    u: casadi.SX
    p: casadi.SX
    table: Mapping[sp.Symbol, casadi.SX]


def casadi_symbols(model: Model) -> CasadiSymbols:
    """The model's ``t``, ``x``, ``u`` and ``p`` as named CasADi ``SX`` symbols.

    Examples
    --------
    >>> from symdyn import load_model
    >>> casadi_symbols(load_model("bicycle")).x
    SX([x, y, theta])
    """
    import casadi as ca

    def column(symbols: Iterable[sp.Symbol]) -> tuple[ca.SX, dict[sp.Symbol, ca.SX]]:
        table = {s: ca.SX.sym(s.name) for s in symbols}
        return (ca.vertcat(*table.values()) if table else ca.SX(0, 1)), table

    x, xs = column(model.x)
    u, us = column(model.u)
    p, ps = column(model.p)
    t = ca.SX.sym(TIME.name)
    return CasadiSymbols(t, x, u, p, {TIME: t, **xs, **us, **ps})


def _translated(
    model: Model,
    params: Literal["numeric", "symbolic"],
    values: Mapping[str, Any] | BoundParams | None,
) -> tuple[CasadiSymbols, Any, list[Any], list[str]]:
    if params not in ("numeric", "symbolic"):
        raise ParameterError(f"params must be 'numeric' or 'symbolic', not {params!r}")
    syms = casadi_symbols(model)
    table = dict(syms.table)
    inputs, names = [syms.t, syms.x, syms.u], ["t", "x", "u"]
    if params == "symbolic":
        if values is not None:
            raise ParameterError("values are substituted only with params='numeric'")
        inputs.append(syms.p)
        names.append("p")
    else:
        # The checked values enter as constants: CasADi folds them as model.evaluate would.
        numbers = model.bind(values).values
        table.update({s: float(numbers[s.name]) for s in model.p})
    return syms, to_casadi(sp.Matrix(model.f), table), inputs, names


def casadi_rhs(
    model: Model,
    *,
    params: Literal["numeric", "symbolic"] = "numeric",
    values: Mapping[str, Any] | BoundParams | None = None,
) -> casadi.Function:
    """A model's right-hand side as the CasADi Function ``f``: ``xdot = f(t, x, u[, p])``.

    Parameters
    ----------
    model : Model
    params : {"numeric", "symbolic"}
        ``"numeric"``: parameters are fixed to their checked values (the defaults with
        ``values`` applied). ``"symbolic"``: they are a fourth input ``p``, in declaration
        order, and nothing checks them.
    values : mapping of str to float, or BoundParams, optional
        Parameter overrides, with ``params="numeric"`` only; checked once
        (:meth:`symdyn.Model.bind`).

    Returns
    -------
    casadi.Function
        Named ``"f"``, inputs ``t`` (1x1), ``x`` (n), ``u`` (m)[, ``p``], output ``xdot`` (n).

    Raises
    ------
    ParameterError
        Bad parameter values, an unknown ``params``, or ``values`` with symbolic parameters.
    UntranslatableError
        If ``f`` holds a function without a CasADi counterpart.

    Examples
    --------
    >>> from symdyn import load_model
    >>> f = casadi_rhs(load_model("double_integrator"), values={"m": 2.0})
    >>> f.name_in(), f.name_out()
    (['t', 'x', 'u'], ['xdot'])
    >>> f(0.0, [0.0, 1.0], 4.0).T
    DM([[1, 2]])
    """
    import casadi as ca

    _, xdot, inputs, names = _translated(model, params, values)
    return ca.Function("f", inputs, [xdot], names, ["xdot"])


def casadi_jacobians(
    model: Model,
    *,
    params: Literal["numeric", "symbolic"] = "numeric",
    values: Mapping[str, Any] | BoundParams | None = None,
) -> casadi.Function:
    """The Jacobians of a model's ``f`` as the CasADi Function ``jac_f``: ``(A, B)``.

    ``A = df/dx`` (n x n) and ``B = df/du`` (n x m) come from CasADi's own differentiation of
    the translated ``f``. Parameters and inputs are as in :func:`casadi_rhs`.

    Returns
    -------
    casadi.Function
        Named ``"jac_f"`` (CasADi reserves ``"jac"``; ``jac_f`` is its own name for the
        Jacobian of ``f``), inputs ``t``, ``x``, ``u``[, ``p``], outputs ``A`` and ``B``.

    Examples
    --------
    >>> from symdyn import load_model
    >>> jac = casadi_jacobians(load_model("double_integrator"))
    >>> A, B = jac(0.0, [0.0, 0.0], 0.0)
    >>> A.full().tolist(), B.full().tolist()
    ([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]])
    """
    import casadi as ca

    syms, xdot, inputs, names = _translated(model, params, values)
    A = ca.jacobian(xdot, syms.x)
    B = ca.jacobian(xdot, syms.u)
    return ca.Function("jac_f", inputs, [A, B], names, ["A", "B"])
