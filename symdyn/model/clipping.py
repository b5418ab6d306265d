"""``Min`` and ``Max`` that stay cheap to rebuild, for saturations inside large expressions.

sympy's :class:`~sympy.Min` and :class:`~sympy.Max` look for arguments that dominate one
another every time they are built: ``Max(a, -1)`` asks whether ``a + 1`` has a sign, which
for a law of many terms (a guidance law with polynomial references, a filter's gain) costs
tens of milliseconds. Every pass over an expression rebuilds its nodes, so a closed-loop
model's lowering and Jacobians spent minutes there. This module's :class:`Min` and
:class:`Max` are the same functions, under the same names (so every printer, NumPy, C and
CasADi, writes them as sympy's; the derivative is the same ``Heaviside`` of the difference),
that only fold numbers and do not ask whether their arguments are real: ``Max(a, -1)``
stays as it is whatever ``a`` is.
:func:`quick_clipping` turns an expression's sympy ``Min``/``Max`` into them.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

import sympy as sp
from sympy.core.operations import ShortCircuit

__all__ = ["Max", "Min", "quick_clipping"]


class _NumbersOnly:
    """The evaluation of a Min/Max that compares only numbers (sympy ``Number`` arguments)."""

    @classmethod
    def _new_args_filter(cls, arg_sequence: Iterable[sp.Expr]) -> Iterator[sp.Expr]:
        # sympy's, less its question whether each argument is real (an assumption query over
        # the whole argument): a model's expressions are
        for arg in arg_sequence:
            if not isinstance(arg, sp.Expr) or (arg.is_number and not arg.is_comparable):
                raise ValueError(f"the argument {arg} is not comparable")
            if arg == cls.zero:  # type: ignore[attr-defined]
                raise ShortCircuit(arg)
            if arg == cls.identity:  # type: ignore[attr-defined]
                continue
            if arg.func == cls:
                yield from arg.args
            else:
                yield arg

    @classmethod
    def _collapse_arguments(cls, args: Iterable[sp.Expr], **assumptions: Any) -> Iterable[Any]:
        return args

    @classmethod
    def _find_localzeros(cls, values: Iterable[sp.Expr], **options: Any) -> set[sp.Expr]:
        values = set(values)
        numbers = [v for v in values if v.is_Number]
        if len(numbers) > 1:
            values -= set(numbers)
            values.add(min(numbers) if issubclass(cls, sp.Min) else max(numbers))
        return values


class Min(_NumbersOnly, sp.Min):  # type: ignore[misc]
    """``Min`` that folds numbers only (see the module docstring).

    Examples
    --------
    >>> y = sp.Symbol("y", positive=True)
    >>> Min(y + 1, 0, 2), sp.Min(y + 1, 0, 2)
    (Min(0, y + 1), 0)
    """


class Max(_NumbersOnly, sp.Max):  # type: ignore[misc]
    """``Max`` that folds numbers only (see the module docstring)."""


def quick_clipping(expr: sp.Expr) -> sp.Expr:
    """``expr`` with every sympy ``Min`` and ``Max`` as this module's :class:`Min` and
    :class:`Max`.

    Examples
    --------
    >>> x = sp.Symbol("x")
    >>> clipped = quick_clipping(sp.Min(sp.Max(x, -1), 1))
    >>> type(clipped) is Min, any(type(a) is Max for a in clipped.args)
    (True, True)
    """
    kinds: dict[type, type] = {sp.Min: Min, sp.Max: Max}
    memo: dict[sp.Basic, sp.Basic] = {}

    def convert(e: sp.Basic) -> sp.Basic:  # bottom up, so sympy's Min never sees a new arg
        if not e.args:
            return e
        if e not in memo:
            args = [convert(a) for a in e.args]
            kind = kinds.get(type(e))
            if kind is not None:
                memo[e] = kind(*args)
            else:
                memo[e] = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
        return memo[e]

    return convert(expr)
