"""The batch kernel's printer: a model's f(t, x, u, p) as C99 for one trajectory lane.

:func:`rhs_code` prepares the symbolic right-hand side for a kernel that evaluates it for a
block of trajectories at once, with every parameter a per-trajectory runtime value:

1. exact numbers (``sqrt(2)/2``, ``sin(tilt)``, ``pi``) become doubles, so nothing constant is
   recomputed at run time;
2. ``tan(a)`` becomes ``sin(a)/cos(a)``, ``sec(a)`` ``1/cos(a)``, ``csc(a)`` ``1/sin(a)`` and
   ``cot(a)`` ``cos(a)/sin(a)``: the quadrotor's Euler-rate kinematics then need one ``sin`` and
   one ``cos`` per angle, shared with the rotation matrix;
3. subexpressions of the parameters alone (``1/m``, ``g m``, ``1/Ix``) are lifted out: the
   kernel computes them once per trajectory, not at every Runge-Kutta stage;
4. ``sympy.cse`` removes common subexpressions, so every transcendental call (``sin``,
   ``cos``, ``exp``, ``sqrt``, ...) of a distinct argument appears once.

Each expression is printed by :class:`BatchCPrinter`, sympy's C99 printer with two changes:
small integer powers are products (``x*x``, not ``pow(x, 2)``), and names are the C
identifiers of :func:`c_names` (``x_phi``, ``u_T1``, ``p_m``), which no C keyword, macro or
argument of the kernel can shadow.
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Iterable
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from symdyn.errors import UnsupportedExpressionError
from symdyn.model.model import TIME, Model

__all__ = ["BatchCPrinter", "RhsCode", "UnsupportedExpressionError", "c_names", "rhs_code"]

#: Integer powers up to this exponent are printed as products (exact for 2, <= 1 ulp beyond).
MAX_PRODUCT_POWER = 4

#: The C math functions a printed expression may call (sympy name -> C name is the identity).
MATH_FUNCTIONS = frozenset({
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh",
    "acosh", "atanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "sqrt", "cbrt",
    "pow", "fabs", "fmin", "fmax", "floor", "ceil", "erf", "erfc", "hypot", "fmod",
})  # fmt: skip


class BatchCPrinter(C99CodePrinter):
    """sympy's C99 printer, with small integer powers written as products.

    ``pow(x, 2)`` is exact but opaque to a reader and, without ``-ffast-math``, ``pow(x, 3)``
    stays a library call; ``x*x*x`` is one or two multiplications the compiler vectorises.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> BatchCPrinter().doprint(x**3 / y**2 + sp.sqrt(x))
    'sqrt(x) + (x*x*x)/(y*y)'
    """

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and 2 <= abs(int(exponent)) <= MAX_PRODUCT_POWER:
            factor = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"])
            product = "*".join([factor] * abs(int(exponent)))
            # parenthesised: the caller treats a power as atomic (x/y**2 -> x/(y*y))
            return f"({product})" if exponent > 0 else f"(1.0/({product}))"
        return super()._print_Pow(expr)


def _c_identifier(name: str) -> str:
    # Model names are Python identifiers; anything else is replaced, never passed through.
    ident = re.sub(r"\W", "_", name)
    return ident if not keyword.iskeyword(ident) else ident + "_"


def c_names(model: Model) -> dict[sp.Symbol, sp.Symbol]:
    """The C name of every symbol of ``f``: ``x_<state>``, ``u_<input>``, ``p_<param>``, ``t``.

    Examples
    --------
    >>> from symdyn import load_model
    >>> names = c_names(load_model("bicycle"))
    >>> [str(names[s]) for s in load_model("bicycle").x]
    ['x_x', 'x_y', 'x_theta']
    """
    out = {TIME: sp.Symbol("t")}
    for prefix, symbols in (("x_", model.x), ("u_", model.u), ("p_", model.p)):
        for s in symbols:
            out[s] = sp.Symbol(prefix + _c_identifier(s.name))
    return out


def _fold_constants(exprs: sp.Matrix) -> sp.Matrix:
    """Numeric subexpressions (``sqrt(2)/2``, ``pi``) as the nearest doubles (30-digit evalf)."""

    def is_constant(e: sp.Basic) -> bool:
        return isinstance(e, sp.Expr) and e.is_number and e.is_real is True and not e.is_Rational

    def to_float(e: sp.Expr) -> sp.Expr:
        value = float(e.evalf(30))
        return sp.Integer(int(value)) if value.is_integer() else sp.Float(value)

    return exprs.replace(is_constant, to_float)


def _trig_as_sin_cos(exprs: sp.Matrix) -> sp.Matrix:
    """``tan``, ``sec``, ``csc`` and ``cot`` in terms of ``sin`` and ``cos`` of the same angle."""
    rules = {
        sp.tan: lambda a: sp.sin(a) / sp.cos(a),
        sp.sec: lambda a: 1 / sp.cos(a),
        sp.csc: lambda a: 1 / sp.sin(a),
        sp.cot: lambda a: sp.cos(a) / sp.sin(a),
    }
    return exprs.replace(lambda e: type(e) in rules, lambda e: rules[type(e)](e.args[0]))


class _ParameterTerms:
    """Lifts subexpressions of the parameters alone out of an expression, numbering them."""

    def __init__(self, params: Iterable[sp.Symbol]) -> None:
        self.params = frozenset(params)
        self.table: dict[sp.Expr, sp.Symbol] = {}

    def _only_params(self, e: sp.Basic) -> bool:
        return bool(e.free_symbols) and e.free_symbols <= self.params

    def _lift(self, e: sp.Expr) -> sp.Expr:
        if e.is_Atom:
            return e
        if e not in self.table:
            self.table[e] = sp.Symbol(f"q{len(self.table)}")
        return self.table[e]

    @staticmethod
    def _worth_lifting(func: type, fixed: list[sp.Expr]) -> bool:
        # A lone parameter is read anyway, and -p costs no more than p: lift the rest
        if not any(a.free_symbols for a in fixed):
            return False
        if len(fixed) == 1:
            return not fixed[0].is_Atom
        return not (func is sp.Mul and len(fixed) == 2 and sp.S.NegativeOne in fixed)

    def __call__(self, e: sp.Expr) -> sp.Expr:
        if e.is_Atom:
            return e
        if self._only_params(e):
            return self._lift(e)
        if isinstance(e, (sp.Add, sp.Mul)):
            # a product m*g*x lifts m*g; a sum of parameters inside a larger sum lifts too
            fixed = [a for a in e.args if not a.free_symbols or self._only_params(a)]
            rest = [self(a) for a in e.args if a.free_symbols and not self._only_params(a)]
            if self._worth_lifting(e.func, fixed):
                fixed = [self._lift(e.func(*fixed))]
            return e.func(*fixed, *rest)
        return e.func(*(self(a) for a in e.args))


@dataclass(frozen=True)
class RhsCode:
    """A model's ``f`` as C99 for one lane of a block, parameters at run time.

    Attributes
    ----------
    states, inputs, params : tuple of (C name, model name)
        In the model's order.
    per_trajectory : tuple of (C name, C expression)
        Subexpressions of the parameters alone, computed once per trajectory, in order.
    temporaries : tuple of (C name, C expression)
        Common subexpressions of one evaluation, in order.
    outputs : tuple of str
        The C expression of each ``f_i``, in the order of the states.
    uses_time : bool
        Whether ``f`` depends on ``t``.
    used : frozenset of str
        The C names of the states, inputs, parameters and parameter terms one evaluation reads.
    used_by_terms : frozenset of str
        The C names of the parameters the per-trajectory terms read.
    functions : frozenset of str
        The math functions it calls (``sin``, ``cos``, ...).
    operations : int
        ``sympy.count_ops`` of one evaluation (per-trajectory terms excluded).
    """

    states: tuple[tuple[str, str], ...]
    inputs: tuple[tuple[str, str], ...]
    params: tuple[tuple[str, str], ...]
    per_trajectory: tuple[tuple[str, str], ...]
    temporaries: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]
    uses_time: bool
    used: frozenset[str]
    used_by_terms: frozenset[str]
    functions: frozenset[str]
    operations: int

    def calls(self, function: str) -> list[str]:
        """The argument of every call of ``function`` in the code, as C text (to count them)."""
        code = "\n".join(e for _, e in (*self.per_trajectory, *self.temporaries))
        code += "\n" + "\n".join(self.outputs)
        out = []
        for match in re.finditer(rf"\b{function}\(", code):
            depth, start = 1, match.end()
            end = start
            while depth:
                depth += {"(": 1, ")": -1}.get(code[end], 0)
                end += 1
            out.append(code[start : end - 1])
        return out


def rhs_code(model: Model) -> RhsCode:
    """The C99 code of ``f(t, x, u, p)`` for the batch kernel (see the module docstring).

    Examples
    --------
    >>> from symdyn import load_model
    >>> code = rhs_code(load_model("bicycle"))
    >>> code.outputs
    ('p_v*cos(x_theta)', 'p_v*sin(x_theta)', 'q0*sin(u_delta)/cos(u_delta)')
    >>> code.per_trajectory
    (('q0', 'p_v/p_L'),)
    """
    names = c_names(model)
    f = sp.Matrix(model.f).xreplace(names)
    f = _trig_as_sin_cos(_fold_constants(f))
    lift = _ParameterTerms(names[s] for s in model.p)
    f = sp.Matrix([lift(e) for e in f])
    printer = BatchCPrinter()

    def c(expr: sp.Expr) -> str:
        try:
            return printer.doprint(expr)
        except PrintMethodNotImplementedError as exc:
            reason = str(exc).splitlines()[0].rpartition(": ")[2]
            raise UnsupportedExpressionError(
                f"model {model.name!r}: the batch-c target cannot print {reason}: C99 has no "
                "such function"
            ) from None

    per_trajectory = tuple((str(q), c(e)) for e, q in lift.table.items())
    replacements, reduced = sp.cse(list(f), symbols=sp.numbered_symbols("w"))
    temporaries = tuple((str(w), c(e)) for w, e in replacements)
    outputs = tuple(c(e) for e in reduced)
    code = "\n".join([e for _, e in (*per_trajectory, *temporaries)] + list(outputs))
    functions = frozenset(re.findall(r"\b([A-Za-z_]\w*)\(", code))
    unknown = functions - MATH_FUNCTIONS
    if unknown:
        raise UnsupportedExpressionError(
            f"model {model.name!r}: the batch-c target cannot print "
            f"{', '.join(sorted(unknown))}: not a C99 math function"
        )
    used = {str(s) for e in f for s in e.free_symbols}

    def pairs(symbols: tuple[sp.Symbol, ...]) -> tuple[tuple[str, str], ...]:
        return tuple((str(names[s]), s.name) for s in symbols)

    return RhsCode(
        states=pairs(model.x),
        inputs=pairs(model.u),
        params=pairs(model.p),
        per_trajectory=per_trajectory,
        temporaries=temporaries,
        outputs=outputs,
        uses_time="t" in used,
        used=frozenset(used),
        used_by_terms=frozenset(str(s) for e in lift.table for s in e.free_symbols),
        functions=functions,
        operations=int(sp.count_ops([e for _, e in replacements] + list(reduced))),
    )
