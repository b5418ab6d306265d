"""A model's rich display in Jupyter: ``Model._repr_html_`` and ``Model._repr_latex_``.

The HTML shows what ``symdyn show`` prints (:mod:`symdyn.model.printing`, whose pieces it
reuses): the name and description, the conventions (folded), tables of the states, inputs (with
bounds) and parameters (with defaults) and their units, the operating points by name, the
parameter constraints, the events, and the equations ``\\dot{x} = f(t, x, u, p)`` as LaTeX
(typeset by the notebook's MathJax). Every name, unit and description is escaped and numbers
have 6 significant digits (:mod:`symdyn.html_tables`). The LaTeX form (for notebooks exported
to PDF) is the equations and the quantities with their units, in one ``aligned`` block.
"""

from __future__ import annotations

import html
import re
from typing import TYPE_CHECKING

import sympy as sp

from ..html_tables import format_number, html_block, html_matrix, html_table
from .printing import EVENT_CROSSINGS, equations_latex

if TYPE_CHECKING:  # the model shows itself with these: an annotation only
    from .model import Model

__all__ = ["latex_unit", "model_html", "model_latex"]

#: Characters with a meaning in LaTeX, as they are written to show themselves in math mode.
_LATEX_SPECIAL = {
    "\\": r"{\backslash}", "{": r"\{", "}": r"\}", "&": r"\&", "%": r"\%", "$": r"\$",
    "#": r"\#", "_": r"\_", "~": r"{\sim}",
}  # fmt: skip

#: Quantities per row of the LaTeX form's "where" lines.
_PER_ROW = 6


def _point_cell(value: sp.Basic, number: float | None) -> str:
    # a plain number as a number; an expression of parameters with its value at the defaults
    if isinstance(value, sp.Number):
        return format_number(float(value))
    return str(value) if number is None else f"{value} = {format_number(number)}"


def _point_numbers(model: Model, name: str) -> list[float | None]:
    try:
        x0, u0 = model.operating_point_values(name)
    except (TypeError, ValueError, ArithmeticError):  # no real value at the defaults (1/(m-1))
        return [None] * (model.n_states + model.n_inputs)
    return [*x0.tolist(), *u0.tolist()]


def _bound(value: float | sp.Expr | None, unbounded: str) -> float | str:
    # a number with 6 significant digits, an expression (pi, m*g) as written
    if value is None:
        return unbounded
    value = sp.sympify(value)
    return float(value) if isinstance(value, sp.Number) else str(value)


def _operating_points(model: Model) -> str:
    if not model.operating_points:
        return "<p>Operating points: none</p>"
    names = [*model.state_names, *model.input_names]
    columns = []
    for op in model.operating_points:
        exact = [*(op.x[n] for n in model.state_names), *(op.u[n] for n in model.input_names)]
        columns.append([_point_cell(e, v) for e, v in zip(exact, _point_numbers(model, op.name))])
    rows = [[c[i] for c in columns] for i in range(len(names))]
    labels = [op.name for op in model.operating_points]
    out = html_matrix(rows, names, labels, caption="Operating points (at the default parameters)")
    described = [(op.name, op.description) for op in model.operating_points if op.description]
    if described:
        out += html_table(["point", "description"], described)
    return out


def _quantities(model: Model) -> list[str]:
    parts = []
    states = [(s.name, s.unit, s.description) for s in model.states]
    parts.append(html_table(["name", "unit", "description"], states, caption="States"))
    if model.inputs:
        inputs = [
            (i.name, i.unit, _bound(i.lower, "-∞"), _bound(i.upper, "∞"), i.description)
            for i in model.inputs
        ]
        header = ["name", "unit", "lower", "upper", "description"]
        parts.append(html_table(header, inputs, caption="Inputs"))
    else:
        parts.append("<p>Inputs: none</p>")
    if model.params:
        params = [
            (p.name, float(p.default), p.unit, "> 0" if p.positive else "", p.description)
            for p in model.params
        ]
        header = ["name", "default", "unit", "constraint", "description"]
        parts.append(html_table(header, params, caption="Parameters"))
    else:
        parts.append("<p>Parameters: none</p>")
    return parts


def _checks(model: Model) -> list[str]:
    parts = []
    if model.constraints:
        conditions = [[str(c)] for c in model.constraints]
        parts.append(html_table(["constraint"], conditions, caption="Parameter constraints"))
    if model.events:
        events = [
            (e.name, f"{e.expr} {EVENT_CROSSINGS[e.direction]}", e.terminal, e.description)
            for e in model.events
        ]
        header = ["event", "when", "terminal", "description"]
        parts.append(html_table(header, events, caption="Events"))
    if model.measurements:
        sensors = [(m.name, str(m.expr), str(m.sigma), m.unit, m.description)
                   for m in model.measurements]  # fmt: skip
        header = ["measurement", "reads", "sigma", "unit", "description"]
        parts.append(html_table(header, sensors, caption="Measurements (noise std sigma)"))
    noise = [(i.name, str(i.psd), i.psd_unit)
             for i in model.inputs if i.psd is not None]  # fmt: skip
    if noise:
        header = ["input", "psd", "unit"]
        parts.append(html_table(header, noise, caption="Process noise (white, on the inputs)"))
    return parts


def model_html(model: Model) -> str:
    r"""A model as HTML for Jupyter (``Model._repr_html_``).

    Parameters
    ----------
    model : Model
        The model to show.

    Returns
    -------
    str
        A ``<div class="symdyn symdyn-model">``: the name, the description, the conventions in
        a ``<details>``, tables of states, inputs and parameters (name, unit, bounds or default,
        description), the operating points (one column each, exact values and their numbers at
        the default parameters), constraints and events, then the equations as
        ``$$\begin{aligned} ... \end{aligned}$$``. Text is escaped; numbers have 6
        significant digits (:func:`symdyn.html_tables.format_number`).

    Examples
    --------
    >>> from symdyn import load_model
    >>> page = model_html(load_model("double_integrator"))
    >>> page.startswith('<div class="symdyn symdyn-model"><strong>Model double_integrator')
    True
    """
    parts = []
    if model.description:
        parts.append(f"<p>{html.escape(model.description)}</p>")
    if model.conventions:
        text = html.escape(model.conventions)
        parts.append(f"<details><summary>Conventions</summary><pre>{text}</pre></details>")
    parts += _quantities(model)
    parts.append(_operating_points(model))
    parts += _checks(model)
    equations = " \\\\ ".join(equations_latex(model))
    math = html.escape(f"$$\\begin{{aligned}} {equations} \\end{{aligned}}$$")
    parts.append(f"<p>Equations:</p><p>{math}</p>")
    return html_block(f"Model {model.name}", parts, kind="model")


def latex_unit(unit: str) -> str:
    r"""A unit written in math mode: ``\mathrm{...}`` with LaTeX's special characters escaped.

    A power (``^2``, ``^-1``) becomes a superscript and a space a thin space.

    Parameters
    ----------
    unit : str
        The unit as a model declares it (``"m/s^2"``, ``"kg m^2"``).

    Returns
    -------
    str
        Math-mode LaTeX; empty for an empty unit.

    Examples
    --------
    >>> print(latex_unit("m/s^2"), latex_unit("kg m^2"), latex_unit("N s/m"), latex_unit("50%"))
    \mathrm{m/s^{2}} \mathrm{kg\,m^{2}} \mathrm{N\,s/m} \mathrm{50\%}
    """
    words = [_latex_word(word) for word in unit.split()]
    return r"\mathrm{" + r"\,".join(words) + "}" if words else ""  # words: thin spaces


def _latex_word(word: str) -> str:
    text = "".join(_LATEX_SPECIAL.get(c, c) for c in word)
    text = re.sub(r"\^(-?\w+)", r"^{\1}", text)  # m^2, s^-1
    return re.sub(r"\^(?!\{)", r"{\\wedge}", text)  # a ^ with nothing to raise


def _where(label: str, items: list[str]) -> list[str]:
    rows = [items[i : i + _PER_ROW] for i in range(0, len(items), _PER_ROW)]
    return [
        rf"&\text{{{label if i == 0 else ''}}}\ " + r",\ ".join(row) for i, row in enumerate(rows)
    ]


def model_latex(model: Model) -> str:
    r"""A model as LaTeX for Jupyter (``Model._repr_latex_``): equations and quantities.

    Parameters
    ----------
    model : Model
        The model to write.

    Returns
    -------
    str
        ``$$\begin{aligned} ... \end{aligned}$$``: the model's name, the rows of
        :func:`symdyn.model.printing.equations_latex`, then the states, inputs and parameters
        (with their default values) and their units (:func:`latex_unit`).

    Examples
    --------
    >>> from symdyn import load_model
    >>> print(model_latex(load_model("double_integrator")))
    $$\begin{aligned}
    &\textbf{Model}\ \mathrm{double\_integrator} \\
    \dot{x} &= v \\
    \dot{v} &= \frac{u}{m} \\
    &\text{states:}\ x\ [\mathrm{m}],\ v\ [\mathrm{m/s}] \\
    &\text{inputs:}\ u\ [\mathrm{N}] \\
    &\text{parameters:}\ m = 1\ [\mathrm{kg}]
    \end{aligned}$$
    """
    names = model.latex_names

    def symbol(name: str) -> str:
        sym = sp.Symbol(name)
        return names.get(sym) or sp.latex(sym)

    def quantity(name: str, unit: str, value: float | None = None) -> str:
        shown = symbol(name) if value is None else f"{symbol(name)} = {_latex_number(value)}"
        return shown + (rf"\ [{latex_unit(unit)}]" if unit else "")

    title = model.name.replace("_", r"\_")
    rows = [rf"&\textbf{{Model}}\ \mathrm{{{title}}}", *equations_latex(model)]
    rows += _where("states:", [quantity(s.name, s.unit) for s in model.states])
    rows += _where("inputs:", [quantity(i.name, i.unit) for i in model.inputs])
    rows += _where("parameters:", [quantity(p.name, p.unit, p.default) for p in model.params])
    return "$$\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}$$"


def _latex_number(value: float) -> str:
    text = format_number(value)
    mantissa, _, exponent = text.partition("e")
    if not exponent:
        return text
    power = f"10^{{{int(exponent)}}}"
    return power if mantissa == "1" else rf"{mantissa} \cdot {power}"
