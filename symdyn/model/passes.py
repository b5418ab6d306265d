"""The expression passes of the one lowering: one rule each, applied once per model.

:func:`symdyn.model.lowering.lower` applies them, in this order, to every expression of a model
it prepares (:func:`prepare` runs passes 1 to 4, :class:`ParameterTerms` pass 5; the lowering's
blocks then run ``sympy.cse``, pass 6):

1. safe identifiers (:func:`safe_names`): a state, input or parameter whose name a backend
   already uses (NumPy's and ``math``'s names, Python's builtins and keywords, the names the
   generated code binds: ``x``, ``u``, ``p``, ``dt``, ...) gets ``_`` appended until it is free;
2. constant folding: every numeric subexpression (``sqrt(2)/2``, ``sin(1/10)``, ``pi``) and
   every non-integer rational outside an exponent becomes the double nearest to its value
   (30-digit evalf), so no constant is computed at run time and ``x/3`` means one rounding;
3. integral floats exact: ``-1.0`` -> ``-1``, so ``(Iy - Iz)/Ix = -1.0`` gives ``-r``, and
   ``x**2.0`` is a product like ``x**2``;
4. trigonometry in ``sin`` and ``cos``: ``tan(a)`` -> ``sin(a)/cos(a)``, ``sec(a)`` ->
   ``1/cos(a)``, ``csc(a)`` -> ``1/sin(a)``, ``cot(a)`` -> ``cos(a)/sin(a)``, always: the
   quadrotor's Euler rates then share one ``sin`` and one ``cos`` per angle with its rotation
   matrix, and every target makes the same calls;
5. parameter terms: subexpressions of the parameters alone (``1/m``, ``g*m``, ``v/L``) are
   lifted out as ``q0, q1, ...``; a backend with fixed parameters computes them once, the batch
   kernel once per trajectory;
6. common subexpressions (``sympy.cse``) become temporaries ``w0, w1, ...``.
"""

from __future__ import annotations

import builtins
import keyword
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

if TYPE_CHECKING:  # the model imports the lowering, which imports this module
    from .model import Model

__all__ = [
    "RESERVED_NAMES", "TIME", "FreeSymbols", "ParameterTerms", "bottom_up", "collect_coefficients",
    "free_prefix", "jacobian_entries", "prepare", "safe_names",
]  # fmt: skip

#: The time symbol of every model (the same symbol as ``symdyn.model.model.TIME``).
TIME = sp.Symbol("t")

#: Names the generated code binds itself or looks up: a model quantity of such a name is
#: renamed (``e`` -> ``e_``, a state ``x`` -> ``x_``); the maths is unchanged.
RESERVED_NAMES = frozenset(
    set(dir(np)) | set(dir(math)) | set(dir(builtins)) | set(keyword.kwlist)
    | {"numpy", "math", "functools", "builtins", "t", "x", "u", "p", "q", "w", "dt", "dx", "A",
       "B", "shape", "out", "DEFAULT_P", "STATES", "INPUTS", "PARAMS", "SingularityError", "f",
       "jacobians", "rk4_step", "check_singularities"}
    | {f"k{i}" for i in range(1, 17)}
)  # fmt: skip


def _fold(expr: sp.Basic, memo: dict[sp.Basic, sp.Basic]) -> sp.Basic:
    """Passes 2 and 3 on one expression (memoised over shared subexpressions)."""
    done = memo.get(expr)
    if done is not None:
        return done
    if isinstance(expr, sp.Float):
        out: sp.Basic = sp.Integer(int(expr)) if float(expr).is_integer() else expr
    elif expr.is_Integer or not isinstance(expr, sp.Expr):
        out = expr
    elif expr.is_number and expr.is_real is True:
        value = float(expr.evalf(30))
        out = sp.Integer(int(value)) if value.is_integer() else sp.Float(value)
    elif expr.is_Atom:
        out = expr
    elif isinstance(expr, sp.Pow) and expr.exp.is_Rational:
        # an exact exponent stays exact: x**(1/2) is sqrt(x), x**(-1/2) its reciprocal
        out = sp.Pow(_fold(expr.base, memo), expr.exp)
    else:
        out = expr.func(*(_fold(a, memo) for a in expr.args))
    memo[expr] = out
    return out


_TRIG = {
    sp.tan: lambda a: sp.sin(a) / sp.cos(a),
    sp.sec: lambda a: 1 / sp.cos(a),
    sp.csc: lambda a: 1 / sp.sin(a),
    sp.cot: lambda a: sp.cos(a) / sp.sin(a),
}


def prepare(exprs: Iterable[sp.Expr], rename: Mapping[sp.Symbol, sp.Symbol]) -> list[sp.Expr]:
    """Passes 1 to 4 of the module docstring on ``exprs``: names, constants, trigonometry.

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> prepare([sp.tan(x) + sp.sqrt(2) * x / 2], {})
    [0.707106781186548*x + sin(x)/cos(x)]
    """
    memo: dict[sp.Basic, sp.Basic] = {}
    renamed: dict[sp.Basic, sp.Basic] = {}
    trig: dict[sp.Basic, sp.Basic] = {}
    out = []
    for e in exprs:
        e = bottom_up(sp.sympify(e), lambda a: rename.get(a, a), renamed)
        e = _fold(e, memo)
        out.append(bottom_up(e, lambda a: _TRIG[type(a)](a.args[0]) if type(a) in _TRIG
                             else a, trig))  # fmt: skip
    return out


def bottom_up(
    expr: sp.Basic, post: Callable[[sp.Basic], sp.Basic], memo: dict[sp.Basic, sp.Basic]
) -> sp.Basic:
    """``expr`` rebuilt from its leaves with ``post`` applied to each rebuilt node, as
    ``xreplace`` and ``replace`` do, but once per distinct subexpression (``memo``): those
    walk a shared subexpression again wherever it occurs.

    Examples
    --------
    >>> x, y = sp.symbols("x y")
    >>> bottom_up(sp.sin(x) + x, lambda a: y if a == x else a, {})
    y + sin(y)
    """
    done = memo.get(expr)
    if done is None:
        args = tuple(bottom_up(a, post, memo) for a in expr.args)
        node = expr.func(*args) if any(a is not b for a, b in zip(args, expr.args)) else expr
        done = post(node)
        memo[expr] = done
    return done


def collect_coefficients(expr: sp.Expr, params: frozenset[sp.Symbol]) -> sp.Expr:
    """Pass 5a: the terms of a sum grouped by what is not a coefficient (a number or an
    expression of the parameters alone): ``Iy*q*r - Iz*q*r`` -> ``(Iy - Iz)*q*r``.

    A coefficient times a sum whose every term has a coefficient of its own (``(-D*vx -
    w0)/m``) is distributed first, so the outer one joins them (``(-D/m)*vx + (-1/m)*w0``):
    no multiplication is added, and pass 5 lifts each coefficient as one parameter term.
    """
    memo: dict[sp.Basic, sp.Expr] = {}
    free = FreeSymbols()

    def is_coefficient(e: sp.Basic) -> bool:
        symbols = free(e)
        return not symbols or symbols <= params  # a number has none

    def split(term: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
        factors = sp.Mul.make_args(term)
        coefficient = [a for a in factors if is_coefficient(a)]
        return sp.Mul(*coefficient), sp.Mul(*[a for a in factors if not is_coefficient(a)])

    def group(terms: tuple[sp.Expr, ...]) -> sp.Expr:
        groups: dict[sp.Expr, list[sp.Expr]] = {}
        for term in terms:
            coefficient, rest = split(term)
            groups.setdefault(rest, []).append(coefficient)
        return sp.Add(*[sp.Add(*c) * rest for rest, c in groups.items()])

    def walk(e: sp.Expr) -> sp.Expr:
        if e.is_Atom or not isinstance(e, sp.Expr):
            return e
        done = memo.get(e)
        if done is not None:
            return done
        args = [walk(a) for a in e.args]
        if isinstance(e, sp.Add):
            out = group(tuple(args))
        elif isinstance(e, sp.Mul):
            coefficient = [a for a in args if is_coefficient(a)]
            rest = [a for a in args if not is_coefficient(a)]
            if (coefficient and len(rest) == 1 and isinstance(rest[0], sp.Add)
                    and all(split(t)[0] != 1 for t in rest[0].args)):  # fmt: skip
                c = sp.Mul(*coefficient)
                out = group(tuple(c * t for t in rest[0].args))
            else:
                out = e.func(*args)
        else:
            out = e.func(*args)
        memo[e] = out
        return out

    return walk(expr)


class FreeSymbols:
    """``e.free_symbols`` (the symbols, for the expressions the passes meet), remembered per
    subexpression: sympy computes them afresh on each call, and a shared subexpression (a
    filter's covariance entry in every row) is asked about many times."""

    def __init__(self) -> None:
        self.known: dict[sp.Basic, frozenset[sp.Basic]] = {}

    def __call__(self, e: sp.Basic) -> frozenset[sp.Basic]:
        found = self.known.get(e)
        if found is None:
            if e.is_Symbol:
                found = frozenset((e,))
            else:
                found = frozenset().union(*(self(a) for a in e.args))
            self.known[e] = found
        return found


class ParameterTerms:
    """Pass 5: lifts subexpressions of the parameters alone out of expressions, numbering them."""

    def __init__(self, params: Iterable[sp.Symbol], prefix: str) -> None:
        self.params = frozenset(params)
        self.prefix = prefix
        self.table: dict[sp.Expr, sp.Symbol] = {}
        # a shared subexpression (a filter's covariance entry) is met many times: its answer
        # and its symbols are kept
        self.memo: dict[sp.Basic, sp.Expr] = {}
        self._free = FreeSymbols()

    def _only_params(self, e: sp.Basic) -> bool:
        free = self._free(e)
        return bool(free) and free <= self.params

    def _lift(self, e: sp.Expr) -> sp.Expr:
        if e.is_Atom:
            return e
        if e not in self.table:
            self.table[e] = sp.Symbol(f"{self.prefix}{len(self.table)}")
        return self.table[e]

    @staticmethod
    def _worth_lifting(func: type, fixed: list[sp.Expr]) -> bool:
        # A lone parameter is read anyway, and -p costs no more than p: lift the rest
        if not any(a.free_symbols for a in fixed):
            return False
        if len(fixed) == 1:
            return not fixed[0].is_Atom
        if func is sp.Mul and len(fixed) == 2 and sp.S.NegativeOne in fixed:
            return not next(a for a in fixed if a != -1).is_Atom  # -1/m is worth a term
        return True

    def __call__(self, e: sp.Expr) -> sp.Expr:
        if e.is_Atom:
            return e
        if e not in self.memo:
            self.memo[e] = self._terms(e)
        return self.memo[e]

    def _terms(self, e: sp.Expr) -> sp.Expr:
        if self._only_params(e):
            return self._lift(e)
        if isinstance(e, (sp.Add, sp.Mul)):
            # a product m*g*x lifts m*g; a sum of parameters inside a larger sum lifts too
            fixed = [a for a in e.args if not self._free(a) or self._only_params(a)]
            rest = [self(a) for a in e.args if self._free(a) and not self._only_params(a)]
            if self._worth_lifting(e.func, fixed):
                fixed = [self._lift(e.func(*fixed))]
            return e.func(*fixed, *rest)
        return e.func(*(self(a) for a in e.args))


def jacobian_entries(exprs: Sequence[sp.Expr], wrt: Sequence[sp.Symbol]) -> list[sp.Expr]:
    """``d exprs / d wrt``, row-major: the entries of sympy's ``Matrix(exprs).jacobian(wrt)``,
    the same expressions, with each row's free symbols found once (sympy's ``diff`` walks
    the whole expression for every symbol, even one it does not contain: for a closed loop
    of a hundred states that is most of the work)."""
    out: list[sp.Expr] = []
    for expr in exprs:
        expr = sp.sympify(expr)
        present = expr.free_symbols
        out += [expr.diff(w) if w in present else sp.S.Zero for w in wrt]
    return out


def free_prefix(base: str, names: set[str]) -> str:
    """``base``, with ``_`` appended until no name is ``<prefix><digits>``."""
    prefix = base
    while any(n.startswith(prefix) and n[len(prefix) :].isdigit() for n in names):
        prefix += "_"
    return prefix


def safe_names(model: Model) -> dict[sp.Symbol, sp.Symbol]:
    """Pass 1: the model's symbols -> symbols whose names no backend binds or looks up.

    Examples
    --------
    >>> from symdyn import load_model
    >>> names = safe_names(load_model("bicycle"))
    >>> [str(names[s]) for s in load_model("bicycle").x]
    ['x_', 'y', 'theta']
    """
    taken = set(RESERVED_NAMES) | {s.name for s in (*model.x, *model.u, *model.p)}
    out = {TIME: TIME}
    for s in (*model.x, *model.u, *model.p):
        name = s.name
        if name in RESERVED_NAMES:
            while name in taken:
                name += "_"
            taken.add(name)
        out[s] = sp.Symbol(name)
    return out
