"""The printer core: one rule for how every target writes a lowered expression as code.

The NumPy backend (:mod:`symdyn.numeric.numpy`), the ``python`` target and the ``batch-c``
target print the expressions of one :func:`~symdyn.model.lowering.lower` with printers that
subclass :class:`CorePrinter`, so an expression becomes the same operations, in the same order,
in every language. The shared rules:

- a float prints as ``repr`` of the double, the shortest text that reads back exactly
  (sympy's default, 15 significant digits, does not round-trip: ``1/3 -> 0.333333333333333``);
  a non-integer rational prints as its nearest double, so ``x/3`` and ``(1.0/3.0)*x`` never
  mean two different roundings;
- an integer power ``2 <= |k| <= 4`` is a product in parentheses (``(x*x*x)``,
  ``(1/(y*y))``): exact for ``k = 2`` everywhere, and the same roundings in C and Python for
  the others; ``x**(1/2)`` is ``sqrt(x)``, ``x**(-1/2)`` is ``(1/sqrt(x))``, ``x**-1`` is
  ``(1/x)``; every other power is the target's ``pow`` with the exponent as a double;
- a symbol prints as its name in ``names`` (a target's identifiers, or a number's text), else
  as its own name; a factor whose text is the number 1 or -1 is left out of its product
  (exact: ``x*1.0`` is ``x``, ``x*(-1.0)`` is ``-x``).

:func:`compile_block` prints a lowered block as one Python function (the NumPy backend's code).

What a target adds: the text of ``1`` (C needs ``1.0``), the name of ``sqrt`` and how a
general power is written (:meth:`CorePrinter._power`). :class:`MathPrinter` (Python's ``math``
module, the scalar path) and :class:`NumPyArrayPrinter` (NumPy, the batch path and the
``python`` target) are defined here; the C printer lives with its target.
"""

from __future__ import annotations

import builtins
import functools
import itertools
import linecache
import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import sympy as sp
from sympy.printing.codeprinter import PrintMethodNotImplementedError
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.pycode import PythonCodePrinter

from ..errors import UnsupportedExpressionError

if TYPE_CHECKING:  # the lowering builds blocks and imports this module
    from .lowering import Block

__all__ = [
    "MAX_PRODUCT_POWER", "CorePrinter", "MathPrinter", "Module", "NumPyArrayPrinter",
    "compile_block", "float_text",
]  # fmt: skip

#: Python's ``math`` module (Python floats, libm) or NumPy (arrays).
Module = Literal["math", "numpy"]

#: Integer powers up to this exponent are printed as products (exact for 2, <= 1 ulp beyond).
MAX_PRODUCT_POWER = 4


def float_text(value: float) -> str:
    """The text of a double that reads back exactly, parenthesised when negative.

    Examples
    --------
    >>> float_text(1 / 3), float_text(-2.5)
    ('0.3333333333333333', '(-2.5)')
    """
    number = float(value)
    if not math.isfinite(number):  # Python code only: a parameter term may be inf (1/0)
        return f'float("{number!r}")'
    text = repr(number)
    return f"({text})" if text.startswith("-") else text


class CorePrinter:
    """The rules every symdyn code printer shares (a mixin before a sympy code printer).

    Parameters
    ----------
    names : mapping of sympy.Symbol to str, optional
        The text of each symbol (an identifier, or a number's text); other symbols print as
        their names.
    settings : dict, optional
        The settings of the sympy printer it is mixed into.
    """

    #: The text of the number one in a reciprocal.
    one = "1"
    #: The name of the square root.
    sqrt_name = "sqrt"

    def __init__(
        self, names: Mapping[sp.Symbol, str] | None = None, settings: dict[str, Any] | None = None
    ) -> None:
        super().__init__(dict(settings or {}))  # type: ignore[call-arg]
        self.names = dict(names or {})
        # symbols printed as the number 1 or -1 (a backend's parameter values): a factor of them
        # is left out of a product, which changes no bit (x*1.0 is x, x*(-1.0) is -x exactly)
        self._units = {s: 1 if t == "1.0" else -1 for s, t in self.names.items()
                       if t in ("1.0", "(-1.0)")}  # fmt: skip

    # sympy's printers dispatch to these by the expression's class name
    def _print_Symbol(self, expr: sp.Symbol) -> str:
        text = self.names.get(expr)
        return text if text is not None else super()._print_Symbol(expr)  # type: ignore[misc]

    def _print_Float(self, expr: sp.Float) -> str:
        value = float(expr)
        return repr(value) if math.isfinite(value) else super()._print_Float(expr)  # type: ignore[misc]

    def _print_Rational(self, expr: sp.Rational) -> str:
        if expr.is_Integer:
            return str(int(expr))
        return repr(float(expr))

    def _print_Mul(self, expr: sp.Mul) -> str:
        if self._units:
            sign, kept = 1, []
            for a in expr.args:
                base = a.base if a.is_Pow and a.exp == -1 else a
                if base in self._units:
                    sign *= self._units[base]
                else:
                    kept.append(a)
            if len(kept) < len(expr.args):
                # unevaluated: 2*q*(a + b) without q must stay 2*(a + b), not 2*a + 2*b
                rest = kept[0] if len(kept) == 1 else sp.Mul(*kept, evaluate=False)
                text = self.parenthesize(rest, PRECEDENCE["Mul"])  # type: ignore[attr-defined]
                return text if sign > 0 else f"(-{text})"
        return super()._print_Mul(expr)  # type: ignore[misc]

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and 2 <= abs(int(exponent)) <= MAX_PRODUCT_POWER:
            factor = self.parenthesize(base, PRECEDENCE["Mul"])  # type: ignore[attr-defined]
            product = "*".join([factor] * abs(int(exponent)))
            return f"({product})" if exponent > 0 else f"({self.one}/({product}))"
        if exponent == sp.S.Half:
            return f"{self.sqrt_name}({self._print(base)})"  # type: ignore[attr-defined]
        if exponent == -sp.S.Half:
            return f"({self.one}/{self.sqrt_name}({self._print(base)}))"  # type: ignore[attr-defined]
        if exponent == sp.S.NegativeOne:
            return f"({self.one}/{self.parenthesize(base, PRECEDENCE['Mul'])})"  # type: ignore[attr-defined]
        exponent_text = float_text(float(exponent)) if exponent.is_Rational else None
        return self._power(base, exponent, exponent_text)

    def _power(self, base: sp.Expr, exponent: sp.Expr, exponent_text: str | None) -> str:
        """``base**exponent`` in the target's words (Python's ``**`` here)."""
        b = self.parenthesize(base, PRECEDENCE["Pow"], strict=True)  # type: ignore[attr-defined]
        e = exponent_text or self.parenthesize(exponent, PRECEDENCE["Pow"], strict=True)  # type: ignore[attr-defined]
        return f"{b}**{e}"

    def expression(self, expr: sp.Basic) -> str:
        """``expr`` as code, without the parentheses a power or reciprocal alone would keep."""
        text = self.doprint(expr)  # type: ignore[attr-defined]
        return _strip_outer_parentheses(text)


def _strip_outer_parentheses(text: str) -> str:
    while text.startswith("(") and text.endswith(")"):
        depth = 0
        for k, ch in enumerate(text):
            depth += {"(": 1, ")": -1}.get(ch, 0)
            if depth == 0 and k < len(text) - 1:
                return text  # "(a)*(b)": the first parenthesis closes early
        text = text[1:-1]
    return text


class MathPrinter(CorePrinter, PythonCodePrinter):
    """Python with the ``math`` module: the scalar path (libm, like C)."""

    sqrt_name = "math.sqrt"

    def __init__(self, names: Mapping[sp.Symbol, str] | None = None) -> None:
        super().__init__(names, {"fully_qualified_modules": True, "strict": True})


class NumPyArrayPrinter(CorePrinter, NumPyPrinter):
    """Python with NumPy's array functions: the batch path and the ``python`` target."""

    sqrt_name = "numpy.sqrt"

    def __init__(self, names: Mapping[sp.Symbol, str] | None = None) -> None:
        super().__init__(names, {"fully_qualified_modules": True, "strict": True})


# ---------------------------------------------------------------------------- Python code
_PRINTERS: dict[str, type[CorePrinter]] = {"math": MathPrinter, "numpy": NumPyArrayPrinter}
_NAMESPACE = {"math": math, "numpy": np, "functools": functools, "builtins": builtins}
_SOURCES = itertools.count()


def _print(printer: CorePrinter, expr: sp.Expr, what: str) -> str:
    try:
        return printer.expression(expr)
    except PrintMethodNotImplementedError as exc:
        reason = str(exc).splitlines()[0].rpartition(": ")[2]
        raise UnsupportedExpressionError(
            f"{what}: cannot evaluate {reason} numerically (neither math nor NumPy has it)"
        ) from None


def compile_block(
    block: Block,
    module: Module,
    args: Sequence[sp.Symbol],
    *,
    values: Mapping[sp.Symbol, float] | None = None,
    outputs: Sequence[int] | None = None,
) -> Callable[..., list[Any]]:
    """A Python function of ``args`` returning the list of the block's (selected) outputs.

    Parameters
    ----------
    block : Block
    module : {"math", "numpy"}
        Python's ``math`` (Python floats, libm) or NumPy (arrays).
    args : sequence of sympy.Symbol
        The positional arguments, each one of ``block.args``.
    values : mapping of sympy.Symbol to float, optional
        Numbers for other arguments (the parameters of a backend that fixes them): printed as
        literals, and the parameter terms they give computed once, here, with ``math``.
    outputs : sequence of int, optional
        The outputs to return (default all).

    Returns
    -------
    callable
        With the generated source as its ``source`` attribute.
    """
    outputs = list(range(len(block.outputs))) if outputs is None else list(outputs)
    terms, temporaries = block.needed(outputs)
    names: dict[sp.Symbol, str] = {}
    if values:
        names = {s: float_text(v) for s, v in values.items()}
        if terms:
            numbers = _term_values(block, terms, values)
            names |= {q: float_text(v) for q, v in zip((q for q, _ in terms), numbers)}
            terms = []
    printer = _PRINTERS[module](names)
    what = f"{block.name}"
    lines = [f"def {_identifier(block.name)}({', '.join(str(a) for a in args)}):"]
    lines += [f"    {s} = {_print(printer, e, what)}" for s, e in (*terms, *temporaries)]
    returned = ", ".join(_print(printer, block.outputs[k], what) for k in outputs)
    lines.append(f"    return [{returned}]")
    source = "\n".join(lines) + "\n"
    filename = f"<symdyn lowered {next(_SOURCES)}>"
    namespace: dict[str, Any] = dict(_NAMESPACE)
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - our own printed code
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    fn = namespace[_identifier(block.name)]
    fn.source = source
    return fn


def _term_values(
    block: Block, terms: Sequence[tuple[sp.Symbol, sp.Expr]], values: Mapping[sp.Symbol, float]
) -> list[float]:
    printer = MathPrinter({s: float_text(v) for s, v in values.items()})
    source = "def terms():\n    return [" + ", ".join(
        _print(printer, e, block.name) for _, e in terms
    ) + "]\n"  # fmt: skip
    namespace: dict[str, Any] = dict(_NAMESPACE)
    exec(compile(source, "<symdyn parameter terms>", "exec"), namespace)  # noqa: S102
    try:
        return [float(v) for v in namespace["terms"]()]
    except (ArithmeticError, ValueError):
        # math raises where IEEE arithmetic gives inf or nan (1/0): take NumPy's answer
        with np.errstate(all="ignore"):
            numpy_printer = NumPyArrayPrinter({s: float_text(v) for s, v in values.items()})
            return [float(eval(numpy_printer.expression(e), dict(_NAMESPACE)))  # noqa: S307
                    for _, e in terms]  # fmt: skip


def _identifier(name: str) -> str:
    return "lowered_" + "".join(c if c.isalnum() else "_" for c in name)
