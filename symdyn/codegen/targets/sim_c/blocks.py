"""Blocks of the lowering the simulator prints besides ``f``: Jacobians and input laws.

:func:`block_code` prints any :class:`~symdyn.model.lowering.Block` of a model's one lowering
for one trajectory with the batch kernel's printer (:class:`~symdyn.codegen.targets.batch_c.
printer.BatchCPrinter`, the C names of :func:`~symdyn.codegen.targets.batch_c.printer.c_names`):
the values it reads, its locals (parameter terms, then common subexpressions) and its outputs.

- :func:`jacobian_code`: ``df/dx`` then ``df/du`` (the lowering's ``jacobians`` block, one CSE
  over both), for backward Euler's Newton matrix ``I - dt (f_x + f_u du/dx)``;
- :func:`law_code`: an :class:`~symdyn.simulation.inputs.Expression` law ``u = law(t, x)`` and
  its exact ``du/dx`` (the derivatives the law itself evaluates), printed through the same
  lowering, so the C evaluates what the NumPy path evaluates.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import sympy as sp

from symdyn.errors import UnsupportedExpressionError
from symdyn.model.lowering import Block, lower
from symdyn.model.model import Model

from ..batch_c.printer import MATH_FUNCTIONS, _printer

__all__ = ["BlockCode", "LawCode", "block_code", "jacobian_code", "law_code"]


@dataclass(frozen=True)
class BlockCode:
    """One block of the lowering as C for one trajectory.

    Attributes
    ----------
    reads : tuple of (C name, array, row)
        The time (array ``"t"``), states (``"x"``), inputs (``"u"``) and parameters (``"p"``)
        the block reads.
    locals : tuple of (C name, C expression)
        Parameter terms, then common subexpressions, in order.
    outputs : tuple of str
        The C expression of each output, flat, row-major.
    """

    reads: tuple[tuple[str, str, int], ...]
    locals: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]

    @property
    def unused(self) -> tuple[str, ...]:
        """The arguments (of ``t, x, u, p``) the block does not read, to mark ``(void)``."""
        used = {array for _, array, _ in self.reads}
        return tuple(a for a in ("t", "x", "u", "p") if a not in used)


@dataclass(frozen=True)
class LawCode:
    """An expression law ``u = law(t, x)`` (parameters are numbers in it) and ``du/dx``."""

    law: BlockCode
    jacobian: BlockCode
    closed_loop: bool


def block_code(model: Model, block: Block) -> BlockCode:
    """``block`` of ``lower(model)`` as C for one trajectory (see the module docstring).

    Raises
    ------
    UnsupportedExpressionError
        A function C99's math library does not have.
    """
    lowered = lower(model)
    print_c, names = _printer(model, "sim-c")

    def c(expr: sp.Expr) -> str:
        text = print_c(expr)
        called = set(_called(text)) - MATH_FUNCTIONS
        if called:
            raise UnsupportedExpressionError(
                f"model {model.name!r}: the sim-c target cannot print "
                f"{', '.join(sorted(called))}: not a C99 math function"
            )
        return text

    local = tuple((str(s), c(e)) for s, e in (*block.terms, *block.temporaries))
    outputs = tuple(c(e) for e in block.outputs)
    read = set().union(*(e.free_symbols for _, e in (*block.terms, *block.temporaries)),
                       *(e.free_symbols for e in block.outputs))  # fmt: skip
    groups = (("t", (lowered.t,)), ("x", lowered.x), ("u", lowered.u), ("p", lowered.p))
    reads = tuple(
        (str(names[s]), array, row)
        for array, symbols in groups
        for row, s in enumerate(symbols)
        if s in read
    )
    return BlockCode(reads, local, outputs)


def _called(text: str) -> list[str]:
    import re

    return re.findall(r"\b([A-Za-z_]\w*)\(", text)


def jacobian_code(model: Model) -> BlockCode:
    """``df/dx`` (n*n, row-major) then ``df/du`` (n*m) as C: the lowering's ``jacobians``."""
    return block_code(model, lower(model).jacobians)


def law_code(model: Model, expressions: Mapping[str, Any]) -> LawCode:
    """The C of an expression law: ``expressions`` maps every input name (in the model's
    order) to a sympy expression of ``t`` and the states (an
    :attr:`Expression.expressions <symdyn.simulation.inputs.Expression.expressions>`)."""
    from symdyn.simulation.inputs.expression import _real_derivative  # the law's own du/dx

    exprs = [sp.sympify(expressions[name]) for name in model.input_names]
    x = list(model.x)
    jac = [d for e in exprs for d in _real_derivative(e, x)]
    lowered = lower(model)
    law = block_code(model, lowered.expression("input law", sp.Matrix(exprs)))
    jacobian = block_code(model, lowered.expression("input law du/dx", sp.Matrix(jac)))
    closed = any(e.free_symbols & set(x) for e in exprs)
    return LawCode(law, jacobian, closed)
