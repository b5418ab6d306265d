"""Rendering a Model as a JSON-ready dict, as plain text, or as LaTeX.

Expressions are written with sympy's ``str`` (never pretty printing), so every equation can be
copied back into Python and read with ``sympy.sympify(s, locals=dict(model.namespace))``.
Reading with the model's namespace matters: a parameter called ``I`` or ``E`` would otherwise
become the imaginary unit or Euler's number.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import sympy as sp

from .variables import Input, Parameter, State

if TYPE_CHECKING:  # the model shows itself with these (symdyn.model.display): annotations only
    from .model import Model

__all__ = ["EVENT_CROSSINGS", "equations_latex", "model_to_dict", "model_to_latex", "model_to_text"]

_INDENT = "  "
_WIDTH = 96

#: How an event's function crosses zero, by its ``direction``, as the printouts word it.
EVENT_CROSSINGS: dict[int, str] = {-1: "falls through 0", 1: "rises through 0", 0: "crosses 0"}


def _number(value: float) -> float | None:
    # JSON has no infinity or NaN; null reads as "unbounded" for bounds.
    out = float(value)
    return out if math.isfinite(out) else None


def model_to_dict(model: Model) -> dict[str, Any]:
    """A JSON-ready description of a model: names, defaults, operating points and ``f``.

    Parameters
    ----------
    model : Model
        The model to describe.

    Returns
    -------
    dict
        Keys ``name``, ``states``, ``inputs``, ``params`` (name -> default),
        ``operating_points`` (name -> ``{"x": {...}, "u": {...}}``, numbers at the default
        parameter values) and ``f`` (one sympy string per state), then ``description``,
        ``conventions``, ``units``, ``input_bounds`` (input -> ``[lower, upper]``, ``None``
        where unbounded) and ``operating_point_expressions`` (as sympy strings).
    """
    lower, upper = model.input_bounds()
    decls: tuple[State | Input | Parameter, ...] = (*model.states, *model.inputs, *model.params)
    numeric_points = {}
    symbolic_points = {}
    for op in model.operating_points:
        x0, u0 = model.operating_point_values(op.name)
        numeric_points[op.name] = {
            "x": {n: _number(v) for n, v in zip(model.state_names, x0)},
            "u": {n: _number(v) for n, v in zip(model.input_names, u0)},
        }
        symbolic_points[op.name] = {
            "x": {n: str(op.x[n]) for n in model.state_names},
            "u": {n: str(op.u[n]) for n in model.input_names},
        }
    return {
        "name": model.name,
        "states": list(model.state_names),
        "inputs": list(model.input_names),
        "params": model.defaults,
        "operating_points": numeric_points,
        "f": [str(expr) for expr in model.f],
        "description": model.description,
        "conventions": model.conventions,
        "units": {d.name: d.unit for d in decls},
        "input_bounds": {
            n: [_number(lo), _number(hi)] for n, lo, hi in zip(model.input_names, lower, upper)
        },
        "operating_point_expressions": symbolic_points,
        "events": [
            {"name": e.name, "expr": str(e.expr), "direction": e.direction,
             "terminal": e.terminal, "description": e.description}
            for e in model.events
        ],
        "measurements": [
            {"name": m.name, "expr": str(m.expr), "sigma": str(m.sigma), "unit": m.unit,
             "description": m.description}
            for m in model.measurements
        ],
        "process_noise": {i.name: str(i.psd) for i in model.inputs if i.psd is not None},
    }  # fmt: skip


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    widths = [max(len(row[i]) for row in (header, *rows)) for i in range(len(header))]
    rule = ["-" * w for w in widths]
    return [
        (_INDENT + "  ".join(cell.ljust(w) for cell, w in zip(row, widths))).rstrip()
        for row in (header, rule, *rows)
    ]


def _bounds_text(inp: Input) -> str:
    lower = "(-oo" if inp.lower is None else f"[{sp.sympify(inp.lower)}"
    upper = "oo)" if inp.upper is None else f"{sp.sympify(inp.upper)}]"
    return f"{lower}, {upper}"


def _wrapped(label: str, items: Sequence[str]) -> list[str]:
    # Breaks only between items, so that "r = 0" never splits across lines.
    lead = f"{_INDENT * 2}{label}: "
    lines = [lead]
    for i, item in enumerate(items):
        piece = item + ("," if i < len(items) - 1 else "")
        if lines[-1] != lead and len(lines[-1]) + 1 + len(piece) > _WIDTH:
            lines.append(" " * len(lead) + piece)
        else:
            lines[-1] += ("" if lines[-1] == lead else " ") + piece
    return [line.rstrip() for line in lines]


def _section(title: str, body: list[str]) -> list[str]:
    return ["", f"{title}:", *body] if body else ["", f"{title}: none"]


def model_to_text(model: Model) -> str:
    """A plain-text report of a model: tables of its quantities, then its equations.

    Parameters
    ----------
    model : Model
        The model to describe.

    Returns
    -------
    str
        Name, description, build options and conventions; aligned tables of states, inputs
        (with bounds) and parameters (with defaults); operating points, parameter constraints,
        declared singularities, events and one line
        ``d(x)/dt = ...`` per state, in sympy syntax so they can be copied back into Python.
    """
    lines = [model.name, "=" * len(model.name)]
    if model.description:
        lines.append(model.description)
    if model.options:
        lines.append("options: " + ", ".join(f"{k}={v!r}" for k, v in model.options.items()))
    if model.source:
        lines.append(f"source: {model.source}")
    conventions = [_INDENT + line for line in model.conventions.splitlines()]
    lines += _section("Conventions", conventions)
    states = [(s.name, s.unit, s.description) for s in model.states]
    lines += _section("States", _table(("name", "unit", "description"), states))
    inputs = [(i.name, i.unit, _bounds_text(i), i.description) for i in model.inputs]
    header = ("name", "unit", "bounds", "description")
    lines += _section("Inputs", _table(header, inputs) if inputs else [])
    params = [(p.name, repr(float(p.default)), p.unit, p.description) for p in model.params]
    header = ("name", "default", "unit", "description")
    lines += _section("Parameters", _table(header, params) if params else [])
    points = []
    for op in model.operating_points:
        label = f"{op.name}: {op.description}" if op.description else op.name
        points.append(_INDENT + label)
        points += _wrapped("x", [f"{n} = {op.x[n]}" for n in model.state_names])
        points += _wrapped("u", [f"{n} = {op.u[n]}" for n in model.input_names])
    lines += _section("Operating points", points)
    checks = [f"{_INDENT}{c}" for c in model.constraints]
    lines += _section("Parameter constraints", checks)
    singular = [
        f"{_INDENT}|{s.expr}| < {s.tolerance:g}: {s.description}" for s in model.singularities
    ]
    lines += _section("Singularities (evaluation raises)", singular)
    events = [
        f"{_INDENT}{e.name}: {e.expr} {EVENT_CROSSINGS[e.direction]}"
        f"{' (terminal)' if e.terminal else ''}{': ' + e.description if e.description else ''}"
        for e in model.events
    ]
    lines += _section("Events", events)
    sensors = [(m.name, str(m.expr), str(m.sigma), m.unit, m.description)
               for m in model.measurements]  # fmt: skip
    readings: tuple[str, ...] = ("name", "reads", "sigma", "unit", "description")
    lines += _section("Measurements (z = reads + noise of std sigma)",
                      _table(readings, sensors) if sensors else [])  # fmt: skip
    noise = [(i.name, str(i.psd), i.psd_unit)
             for i in model.inputs if i.psd is not None]  # fmt: skip
    lines += _section("Process noise (white, on the inputs)",
                      _table(("input", "psd", "unit"), noise) if noise else [])  # fmt: skip
    lhs = [f"d({name})/dt" for name in model.state_names]
    width = max(map(len, lhs))
    equations = [f"{_INDENT}{left.ljust(width)} = {expr}" for left, expr in zip(lhs, model.f)]
    lines += _section("Equations", equations)
    return "\n".join(lines) + "\n"


def _dot(latex_name: str) -> str:
    # A state already named \dot{x} (a velocity) reads better as \ddot{x} than \dot{\dot{x}}.
    inner = latex_name.removeprefix(r"\dot{").removesuffix("}")
    if latex_name.startswith(r"\dot{") and "{" not in inner and "}" not in inner:
        return rf"\ddot{{{inner}}}"
    return rf"\dot{{{latex_name}}}"


def equations_latex(model: Model) -> list[str]:
    r"""The LaTeX rows ``\dot{x} &= ...`` of a model's equations, one per state.

    Parameters
    ----------
    model : Model
        The model to write.

    Returns
    -------
    list of str
        ``sympy.latex`` of each ``f_i``, with the LaTeX names the model declares
        (``model.latex_names``), aligned at ``&=``; :func:`model_to_latex` joins them.
    """
    names = model.latex_names
    return [
        f"{_dot(names.get(sym) or sp.latex(sym))} &= {sp.latex(expr, symbol_names=names)}"
        for sym, expr in zip(model.x, model.f)
    ]


def model_to_latex(model: Model) -> str:
    r"""The equations of a model as a LaTeX ``align*`` block, ``\dot{x} &= ...`` per state.

    Parameters
    ----------
    model : Model
        The model to write.

    Returns
    -------
    str
        A ``%`` comment line with the model's name, then the ``align*`` environment; symbols
        use the LaTeX names the model declares (``model.latex_names``).
    """
    rows = equations_latex(model)
    comment = f"% {model.name}: {model.description}" if model.description else f"% {model.name}"
    body = " \\\\\n".join(rows)
    return f"{comment}\n\\begin{{align*}}\n{body}\n\\end{{align*}}\n"
