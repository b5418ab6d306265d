"""Rich display in Jupyter of linear results: ``Linearization`` and ``Discretization``.

``_repr_html_`` of both shows the matrices as tables whose rows and columns are named after the
states and inputs (:func:`symdyn.html_tables.html_matrix`: names escaped, numbers with 6
significant digits); a symbolic result adds its LaTeX (``to_latex``), typeset by the
notebook's MathJax. :func:`discretization_repr` is the short ``repr`` of a discretisation: its
method, step, shapes and names rather than two unnamed arrays.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..html_tables import format_number, html_block, html_matrix
from ..tables import columns

if TYPE_CHECKING:  # the results show themselves with these: annotations only
    from .discretization import Discretization
    from .linearize import Linearization

__all__ = ["discretization_html", "discretization_repr", "linearization_html"]


def _scalar(value: Any) -> str:
    """A number with 6 significant digits, an expression as its string."""
    if isinstance(value, sp.Basic) and not value.is_number:
        return str(value)
    return format_number(float(value))


def _math(latex: str) -> str:
    return f"<p>{html.escape(f'$${latex}$$')}</p>"


def _p(text: str) -> str:
    return f"<p>{html.escape(text)}</p>"


def _is_zero_vector(v: Any, symbolic: bool) -> bool:
    if symbolic:
        return all(sp.simplify(e) == 0 for e in sp.Matrix(v))
    return not np.any(np.asarray(v, dtype=float))


def linearization_html(lin: Linearization) -> str:
    r"""A linearisation as HTML for Jupyter (``Linearization._repr_html_``).

    Parameters
    ----------
    lin : Linearization
        Numeric or symbolic.

    Returns
    -------
    str
        A ``<div class="symdyn symdyn-linearization">``: the model, the form
        ``x' = f0 + A (x - x0) + B (u - u0)``, the parameters (numeric results), whether the
        point is an equilibrium (:attr:`Linearization.is_equilibrium`), the point ``x0`` (with
        ``f0`` unless it is exactly zero), ``u0`` and ``t0``, then ``A`` and ``B`` with rows
        and columns named after the states and inputs; a symbolic result adds ``to_latex()``
        in ``$$ ... $$``.

    Examples
    --------
    >>> from symdyn import linearize, load_model
    >>> page = linearization_html(linearize(load_model("double_integrator"), "rest"))
    >>> "<caption>A = df/dx</caption>" in page, "<th>v</th><td>0</td><td>0</td>" in page
    (True, True)
    """
    x, u = lin.state_names, lin.input_names
    kind = "symbolic" if lin.symbolic else "numeric"
    parts = [_p(f"{kind}: x' = f0 + A (x - x0) + B (u - u0), at t0 = {_scalar(lin.t0)}")]
    if lin.params is not None:
        shown = ", ".join(f"{k} = {format_number(v)}" for k, v in lin.params.items())
        parts.append(_p(f"parameters: {shown or 'none'}"))
    moving = not _is_zero_vector(lin.f0, lin.symbolic)  # shown unless exactly zero
    if not lin.is_equilibrium:
        parts.append(_p("not an equilibrium: f0 != 0"))
    else:
        parts.append(_p("an equilibrium: f0 = 0" + (" to rounding" if moving else "")))
    if moving:
        parts.append(html_matrix(columns(lin.x0, lin.f0), x, ["x0", "f0"], caption="states"))
    else:
        parts.append(html_matrix(columns(lin.x0), x, ["x0"], caption="states"))
    if u:
        parts.append(html_matrix(columns(lin.u0), u, ["u0"], caption="inputs"))
    parts.append(html_matrix(lin.A, x, x, caption="A = df/dx"))
    if u:
        parts.append(html_matrix(lin.B, x, u, caption="B = df/du"))
    if lin.symbolic:
        parts.append(_math(lin.to_latex()))
    return html_block(f"Linearization of {lin.model}", parts, kind="linearization")


def _symbolic(d: Discretization) -> bool:
    return isinstance(d.Ad, sp.MatrixBase)


def discretization_html(d: Discretization) -> str:
    r"""A discretisation as HTML for Jupyter (``Discretization._repr_html_``).

    Parameters
    ----------
    d : Discretization
        Numeric or symbolic.

    Returns
    -------
    str
        A ``<div class="symdyn symdyn-discretization">``: the method, ``dt`` and the recursion,
        then ``Ad``, ``Bd`` (``Bd1`` for "foh", the ``offset`` away from an equilibrium) with
        rows and columns named after the states and inputs (:attr:`Discretization.state_names`:
        those of its linearisation, else ``x1..``, ``u1..``); a symbolic result adds
        ``to_latex()`` in ``$$ ... $$``.

    Examples
    --------
    >>> from symdyn import discretize
    >>> page = discretization_html(discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1))
    >>> "<caption>Bd</caption>" in page, "<th>x1</th><td>0.005</td>" in page
    (True, True)
    """
    x, u = d.state_names, d.input_names
    title = f"{d.method} discretisation"
    if d.linearization is not None:
        title += f" of {d.linearization.model}"
    recursion = "x_{k+1} = Ad x_k + Bd u_k" + (" + offset" if d.offset is not None else "")
    kind = "symbolic" if _symbolic(d) else "numeric"
    parts = [_p(f"{kind}, dt = {_scalar(d.dt)}: {recursion}")]
    if d.linearization is not None:
        parts.append(_p("deviations from the linearisation's point x0, u0"))
    else:
        parts.append(_p("states and inputs not named (no linearisation): x1.., u1.."))
    parts.append(html_matrix(d.Ad, x, x, caption="Ad"))
    parts.append(html_matrix(d.Bd, x, u, caption="Bd"))
    if d.Bd1 is not None:
        parts.append(html_matrix(d.Bd1, x, u, caption="Bd1 (foh: xi = x - Bd1 u)"))
    if d.offset is not None:
        parts.append(html_matrix(columns(d.offset), x, ["offset"], caption="offset"))
    if _symbolic(d):
        parts.append(_math(d.to_latex()))
    return html_block(title, parts, kind="discretization")


def _shape(m: Any) -> str:
    rows, cols = m.shape if isinstance(m, sp.MatrixBase) else np.shape(m)
    return f"{rows}x{cols}"


def discretization_repr(d: Discretization) -> str:
    """The short ``repr`` of a discretisation: method, step, shapes, names.

    Parameters
    ----------
    d : Discretization
        Numeric or symbolic.

    Returns
    -------
    str
        ``Discretization('zoh', dt=0.1: Ad 2x2, Bd 2x1)``, with ``Bd1`` and ``offset`` where
        present, ``symbolic`` when the matrices are, and the model and names when the
        discretisation comes from a linearisation.

    Examples
    --------
    >>> from symdyn import discretize
    >>> discretization_repr(discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1))
    "Discretization('zoh', dt=0.1: Ad 2x2, Bd 2x1)"
    """
    dt = str(d.dt) if isinstance(d.dt, sp.Basic) else repr(float(d.dt))
    head = f"{d.method!r}, dt={dt}" + (", symbolic" if _symbolic(d) else "")
    shapes = [f"Ad {_shape(d.Ad)}", f"Bd {_shape(d.Bd)}"]
    if d.Bd1 is not None:
        shapes.append(f"Bd1 {_shape(d.Bd1)}")
    if d.offset is not None:
        shapes.append(f"offset {len(d.offset)}")
    if d.linearization is not None:
        lin = d.linearization
        shapes += [f"model {lin.model!r}", f"states {list(d.state_names)}"]
        shapes.append(f"inputs {list(d.input_names)}")
    return f"Discretization({head}: {', '.join(shapes)})"
