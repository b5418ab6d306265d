"""The ``python`` target: a pure NumPy module per model, ``<model>.py``.

The module defines ``f(t, x, u, p)``, ``jacobians(t, x, u, p) -> (A, B)`` and
``rk4_step(t, x, u, dt, p)``, with ``STATES``, ``INPUTS``, ``PARAMS`` and ``DEFAULT_P``. The
parameters stay a runtime argument (``p[..., j]``), every function broadcasts over leading
batch dimensions, and the module imports nothing but NumPy, so it can be copied into a
project that has no symdyn or sympy.

The expressions are the model's one lowering (:func:`symdyn.model.lowering.lower`), the same
the NumPy backend and the batch kernel print; the printer (:class:`NumPyModulePrinter`, the
printer core's NumPy printer) turns each parameter term and common subexpression into a line
of code; the template ``templates/model.py.j2`` lays out the module. Imports are absolute:
``symdyn.codegen.targets`` is a namespace package, and pytest's doctest collection imports this
folder as a top-level module.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from symdyn.codegen.render import render
from symdyn.codegen.target import CodeTarget, GeneratedFile
from symdyn.errors import UnsupportedExpressionError
from symdyn.model.code_printer import NumPyArrayPrinter
from symdyn.model.lowering import Block, Lowered, lower
from symdyn.model.model import Model
from symdyn.model.params import BoundParams
from symdyn.simulation.integrators import RK4
from symdyn.simulation.integrators.tableau import ButcherTableau

__all__ = ["TARGET", "NumPyModulePrinter", "UnsupportedExpressionError", "build"]

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: Modules the generated code may import: NumPy, and ``functools`` for the
#: ``functools.reduce(numpy.maximum, ...)`` of ``Max``/``Min``. Not ``math``: sympy prints
#: ``gamma`` or ``erf`` as ``math.gamma``, which takes no arrays.
ALLOWED_MODULES = frozenset({"numpy", "functools"})


class NumPyModulePrinter(NumPyArrayPrinter):
    """The printer core's NumPy printer (:mod:`symdyn.model.code_printer`), as the target uses it.

    Floats read back exactly, small integer powers are products, and names are the lowering's
    safe identifiers: the generated module computes what the NumPy backend computes.
    """


@dataclass(frozen=True)
class _Block:
    """The code of one function body: unpacked arguments, CSE temporaries and outputs."""

    unpack: list[tuple[str, str]]  # (local name, "x[..., i]")
    temporaries: list[tuple[str, str]]  # (name, expression)
    outputs: list[tuple[str, str]]  # (index text, expression), zero entries left out
    operations: int


class _Printer:
    """Prints the blocks of one lowering with one :class:`NumPyModulePrinter`, tracking imports."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.lowered: Lowered = lower(model)
        low = self.lowered
        self.sources = {
            **{s: f"x[..., {i}]" for i, s in enumerate(low.x)},
            **{s: f"u[..., {j}]" for j, s in enumerate(low.u)},
            **{s: f"p[..., {k}]" for k, s in enumerate(low.p)},
        }
        self.printer = NumPyModulePrinter()

    def expression(self, expr: sp.Expr) -> str:
        try:
            return self.printer.expression(expr)
        except PrintMethodNotImplementedError as exc:
            reason = str(exc).splitlines()[0]
            names = sorted({type(fn).__name__ for fn in expr.atoms(sp.Function)})
            shown = ", ".join(n for n in names if reason.endswith(f": {n}")) or reason
            raise UnsupportedExpressionError(
                f"model {self.model.name!r}: the python target cannot print {shown}: NumPy has "
                "no such function"
            ) from None

    def block(self, block: Block, index: Sequence[str]) -> _Block:
        """The code of the non-zero outputs of ``block``, ``index[k]`` the text of output k."""
        kept = [k for k, e in enumerate(block.outputs) if e != 0]
        terms, temporaries = block.needed(kept)
        lines = [*terms, *temporaries]
        used = set().union(
            *(e.free_symbols for _, e in lines), *(block.outputs[k].free_symbols for k in kept)
        )
        out = _Block(
            unpack=[(str(s), src) for s, src in self.sources.items() if s in used],
            temporaries=[(str(s), self.expression(e)) for s, e in lines],
            outputs=[(index[k], self.expression(block.outputs[k])) for k in kept],
            operations=int(sp.count_ops([e for _, e in lines] + [block.outputs[k] for k in kept])),
        )
        self._check_printed()
        return out

    def _check_printed(self) -> None:
        unsupported: set[Any] = getattr(self.printer, "_not_supported", set())
        if unsupported:
            shown = ", ".join(sorted(map(str, unsupported)))
            raise UnsupportedExpressionError(
                f"model {self.model.name!r}: the python target cannot print {shown} with NumPy"
            )
        foreign = {
            f"{module}.{name}"
            for module, names in self.printer.module_imports.items()
            if module.split(".")[0] not in ALLOWED_MODULES
            for name in names
        }
        if foreign:
            raise UnsupportedExpressionError(
                f"model {self.model.name!r}: the python target cannot print "
                f"{', '.join(sorted(foreign))} (only NumPy's array functions can be used)"
            )

    @property
    def imports(self) -> list[str]:
        return sorted({name.split(".")[0] for name in self.printer.module_imports} | {"numpy"})


def _singular_checks(printer: _Printer, model: Model) -> tuple[_Block, dict[str, tuple[str, str]]]:
    """The guard expressions and, by output index, ``(tolerance, message)`` as Python text."""
    k = len(model.singularities)
    block = printer.block(printer.lowered.guards, [str(i) for i in range(k)]) if k else (
        _Block([], [], [], 0))  # fmt: skip
    checks = {
        str(k): (repr(float(s.tolerance)), repr(f"{s.description} (|{s.expr}| < {s.tolerance:g})"))
        for k, s in enumerate(model.singularities)
    }
    return block, checks


def _step_lines(tableau: ButcherTableau) -> list[str]:
    """The body of the generated step: :func:`symdyn.simulation.integrators.explicit_step` as text.

    Stage ``i`` is ``k<i+1> = f(t + c_i * dt, x + a_ij * dt * k<j+1> + ..., u, p)`` and the
    step ``x + dt * (b_0 * k1 + ...)``, the zero coefficients left out and no factor 1
    written. The coefficients are printed as exact fractions (``1/6 * k1``): Python parses
    ``1/6 * dt * k1`` as ``((1/6) * dt) * k1`` and divides integers correctly rounded, so the
    arithmetic is explicit_step's with ``float(a_ij)``, operation for operation.
    """

    def times(coefficient: sp.Rational, factor: str) -> tuple[str, str]:
        sign = "-" if coefficient < 0 else "+"
        size = abs(coefficient)
        return sign, factor if size == 1 else f"{size} * {factor}"

    def total(first: str, terms: list[tuple[str, str]]) -> str:
        text = first
        for sign, term in terms:
            text = (f"-{term}" if sign == "-" else term) if not text else f"{text} {sign} {term}"
        return text

    lines = []
    for i, stage in enumerate(tableau.explicit_stages):
        t_i = total("t", [times(stage.c, "dt")] if stage.c != 0 else [])
        x_i = total("x", [times(a_ij, f"dt * k{j + 1}") for j, a_ij in stage.terms])
        lines.append(f"k{i + 1} = f({t_i}, {x_i}, u, p)")
    slope = total("", [times(b_i, f"k{i + 1}") for i, b_i in tableau.weights])
    lines.append(f"return x + dt * ({slope})" if len(tableau.weights) > 1 else
                 f"return x + dt * {slope}")  # fmt: skip
    return lines


def _docstring_text(text: str) -> str:
    # The module docstring is raw and triple-quoted: only a triple quote could end it early.
    return text.replace(3 * '"', 3 * "'")


def build(
    model: Model, params: BoundParams | Mapping[str, float] | None, header: list[str]
) -> list[GeneratedFile]:
    """The NumPy module of ``model``: ``<model>.py``.

    ``params`` become ``DEFAULT_P`` (the defaults when None); ``p`` stays a runtime argument.

    Raises
    ------
    UndeclaredSymbolError
        If an expression holds a symbol that is not a state, input, parameter or ``t``.
    UnsupportedExpressionError
        If an expression needs a function NumPy does not have.
    """
    bound = model.bind(params)  # bound by render_files: not checked again
    values = bound.values
    n, m = model.n_states, model.n_inputs
    printer = _Printer(model)
    rhs = printer.block(printer.lowered.f, [f"{i}" for i in range(n)])
    index = [f"A[..., {i}, {j}]" for i in range(n) for j in range(n)]
    index += [f"B[..., {i}, {j}]" for i in range(n) for j in range(m)]
    jac = printer.block(printer.lowered.jacobians, index)
    singular, checks = _singular_checks(printer, model)
    # the docstring's example point: the first operating point (x = 0 may be singular, as the
    # V = 0 of mars_entry is), at these parameters
    x_ex, u_ex = np.zeros(n), np.zeros(m)
    if model.operating_points:
        x_ex, u_ex = model.operating_point_values(model.operating_points[0].name, bound)
    text = render(
        TEMPLATES,
        "model.py.j2",
        model=model,
        n=n,
        m=m,
        states=model.states,
        inputs=model.inputs,
        params=model.params,
        names={
            "states": repr(model.state_names),
            "inputs": repr(model.input_names),
            "params": repr(model.param_names),
        },
        defaults=[repr(float(values[name])) for name in model.param_names],
        conventions=_docstring_text(model.conventions.strip()).splitlines(),
        doc=_docstring_text,
        imports=printer.imports,
        rhs=rhs,
        jac=jac,
        singular=singular,
        checks=checks,
        example_x=", ".join(repr(float(v)) for v in x_ex),
        example_u=", ".join(repr(float(v)) for v in u_ex),
        rk4=RK4,
        step=_step_lines(RK4),
    )
    return [GeneratedFile(f"{model.name}.py", text)]


TARGET = CodeTarget(
    name="python",
    templates=TEMPLATES,
    build=build,
    comment={".py": "#"},
    description="a pure NumPy module: f, jacobians, rk4_step with p as a runtime argument",
)
