"""The ``python`` target: a pure NumPy module per model, ``<model>.py``.

The module defines ``f(t, x, u, p)``, ``jacobians(t, x, u, p) -> (A, B)`` and
``rk4_step(t, x, u, dt, p)``, with ``STATES``, ``INPUTS``, ``PARAMS`` and ``DEFAULT_P``. The
parameters stay a runtime argument (``p[..., j]``), every function broadcasts over leading
batch dimensions, and the module imports nothing but NumPy, so it can be copied into a
project that has no symdyn or sympy.

The printer (:class:`NumPyModulePrinter`, sympy's NumPy printer with round-tripping floats)
turns each common subexpression into a line of code; the template ``templates/model.py.j2``
lays out the module. Imports are absolute: ``symdyn.codegen.targets`` is a namespace
package, and pytest's doctest collection imports this folder as a top-level module.
"""

from __future__ import annotations

import keyword
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.printing.codeprinter import PrintMethodNotImplementedError
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE

from symdyn.codegen.render import render
from symdyn.codegen.target import CodeTarget, GeneratedFile
from symdyn.errors import UndeclaredSymbolError, UnsupportedExpressionError
from symdyn.model.model import TIME, Model
from symdyn.simulation.integrators import RK4
from symdyn.simulation.integrators.tableau import ButcherTableau

__all__ = ["TARGET", "NumPyModulePrinter", "UnsupportedExpressionError", "build"]

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: Modules the generated code may import: NumPy, and ``functools`` for the
#: ``functools.reduce(numpy.maximum, ...)`` of ``Max``/``Min``. Not ``math``: sympy prints
#: ``gamma`` or ``erf`` as ``math.gamma``, which takes no arrays.
ALLOWED_MODULES = frozenset({"numpy", "functools"})

# Names the template itself binds inside the generated functions; a model quantity of the
# same name is renamed (``x`` -> ``x_``) so the generated code never shadows them.
_TEMPLATE_NAMES = frozenset(
    {"t", "x", "u", "p", "dt", "dx", "A", "B", "shape", "numpy", "functools", "math",
     "DEFAULT_P", "STATES", "INPUTS", "PARAMS", "SingularityError", "f", "jacobians",
     "rk4_step", "check_singularities"} | {f"k{i + 1}" for i in range(RK4.stages)}
)  # fmt: skip


class NumPyModulePrinter(NumPyPrinter):
    """sympy's NumPy printer, with floats printed so that they read back exactly.

    sympy prints a 53-bit Float with 15 significant digits (``1/3 -> 0.333333333333333``);
    ``repr`` of the double is the shortest string that round-trips.
    """

    def _print_Float(self, expr: sp.Float) -> str:
        value = float(expr)
        return repr(value) if math.isfinite(value) else super()._print_Float(expr)


@dataclass(frozen=True)
class _Block:
    """The code of one function body: unpacked arguments, CSE temporaries and outputs."""

    unpack: list[tuple[str, str]]  # (local name, "x[..., i]")
    temporaries: list[tuple[str, str]]  # (name, expression)
    outputs: list[tuple[str, str]]  # (index text, expression), zero entries left out
    operations: int


def _local_names(model: Model) -> dict[sp.Symbol, sp.Symbol]:
    """Symbol -> symbol of a valid local name that no template name or keyword shadows."""
    taken = set(_TEMPLATE_NAMES) | {s.name for s in model.namespace.values()}
    out: dict[sp.Symbol, sp.Symbol] = {}
    for s in (*model.x, *model.u, *model.p):
        name = s.name
        if name in _TEMPLATE_NAMES or keyword.iskeyword(name):
            while name in taken or keyword.iskeyword(name):
                name += "_"
            taken.add(name)
        out[s] = sp.Symbol(name)
    return out


def _temporary_prefix(names: set[str]) -> str:
    prefix = "c"
    while any(n.startswith(prefix) and n[len(prefix) :].isdigit() for n in names):
        prefix += "_"
    return prefix


class _Printer:
    """Prints blocks of expressions with one :class:`NumPyModulePrinter`, tracking imports."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.rename = _local_names(model)
        self.sources = {
            **{s: f"x[..., {i}]" for i, s in enumerate(model.x)},
            **{s: f"u[..., {j}]" for j, s in enumerate(model.u)},
            **{s: f"p[..., {k}]" for k, s in enumerate(model.p)},
        }
        self.prefix = _temporary_prefix({s.name for s in self.rename.values()})
        self.printer = NumPyModulePrinter({"fully_qualified_modules": True, "strict": True})

    def expression(self, expr: sp.Expr) -> str:
        try:
            # A reciprocal alone on a line reads better as 1/m than as sympy's m**(-1.0).
            if isinstance(expr, sp.Pow) and expr.exp == -1:
                return "1/" + self.printer.parenthesize(expr.base, PRECEDENCE["Mul"], strict=True)
            return self.printer.doprint(expr)
        except PrintMethodNotImplementedError as exc:
            reason = str(exc).splitlines()[0]
            names = sorted({type(fn).__name__ for fn in expr.atoms(sp.Function)})
            shown = ", ".join(n for n in names if reason.endswith(f": {n}")) or reason
            raise UnsupportedExpressionError(
                f"model {self.model.name!r}: the python target cannot print {shown}: NumPy has "
                "no such function"
            ) from None

    def block(self, entries: Sequence[tuple[str, sp.Expr]]) -> _Block:
        """CSE over the non-zero ``entries`` (index text, expression) and their code."""
        allowed = set(self.sources) | {TIME}
        exprs = [sp.sympify(e) for _, e in entries]
        for e in exprs:
            extra = e.free_symbols - allowed
            if extra:
                raise UndeclaredSymbolError(
                    f"model {self.model.name!r}: symbols {', '.join(sorted(map(str, extra)))} "
                    "are not states, inputs, parameters or t; substitute them before "
                    "generating code"
                )
        kept = [(i, e) for (i, _), e in zip(entries, exprs) if e != 0]
        renamed = [e.xreplace(self.rename) for _, e in kept]
        temporaries, reduced = sp.cse(renamed, symbols=sp.numbered_symbols(self.prefix))
        used = set().union(
            *(e.free_symbols for _, e in temporaries), *(e.free_symbols for e in reduced)
        )
        unpack = [(self.rename[s].name, self.sources[s]) for s in self.sources
                  if self.rename[s] in used]  # fmt: skip
        block = _Block(
            unpack=unpack,
            temporaries=[(str(s), self.expression(e)) for s, e in temporaries],
            outputs=[(i, self.expression(e)) for (i, _), e in zip(kept, reduced)],
            operations=int(sp.count_ops([e for _, e in temporaries] + list(reduced))),
        )
        self._check_printed()
        return block

    def _check_printed(self) -> None:
        unsupported = getattr(self.printer, "_not_supported", set())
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
    entries = [(str(k), s.expr) for k, s in enumerate(model.singularities)]
    block = printer.block(entries) if entries else _Block([], [], [], 0)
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
    model: Model, params: Mapping[str, float] | None, header: list[str]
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
    values = dict(params) if params is not None else model.defaults
    n, m = model.n_states, model.n_inputs
    f = sp.Matrix(model.f)
    A = f.jacobian(list(model.x))
    B = f.jacobian(list(model.u)) if m else sp.zeros(n, 0)
    printer = _Printer(model)
    rhs = printer.block([(f"{i}", f[i]) for i in range(n)])
    jac_A = [(f"A[..., {i}, {j}]", A[i, j]) for i in range(n) for j in range(n)]
    jac_B = [(f"B[..., {i}, {j}]", B[i, j]) for i in range(n) for j in range(m)]
    jac = printer.block(jac_A + jac_B)
    singular, checks = _singular_checks(printer, model)
    # the docstring's example point: the first operating point (x = 0 may be singular, as the
    # V = 0 of mars_entry is), at these parameters
    x_ex, u_ex = np.zeros(n), np.zeros(m)
    if model.operating_points:
        x_ex, u_ex = model.operating_point_values(model.operating_points[0].name, values)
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
