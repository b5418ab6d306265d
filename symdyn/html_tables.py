"""HTML tables for rich display in Jupyter (``_repr_html_`` of models and results).

Every text cell goes through :func:`html.escape` (names, units and descriptions may hold
``<``, ``>`` or ``&``); numbers are written by :func:`format_number` with a fixed number of
significant digits (``%.6g`` by default), so the HTML depends on the values only, never on the
machine's float printing. A cell that is already HTML is wrapped in :class:`Html` and passes
through unescaped.
"""

from __future__ import annotations

import html
import math
import numbers
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import sympy as sp

__all__ = ["Html", "format_number", "html_block", "html_cell", "html_matrix", "html_table"]


class Html(str):
    """A string that is already HTML: :func:`html_cell` leaves it unescaped.

    Examples
    --------
    >>> html_cell(Html("<b>x</b>")), html_cell("<b>x</b>")
    ('<b>x</b>', '&lt;b&gt;x&lt;/b&gt;')
    """

    __slots__ = ()


def format_number(value: float, digits: int = 6) -> str:
    """A number with ``digits`` significant digits (``%.{digits}g``), ``"0"`` for zero.

    Parameters
    ----------
    value : float
        The number; ``nan`` and infinities are written ``nan``, ``inf`` and ``-inf``.
    digits : int, default 6
        Significant digits, at least 1.

    Returns
    -------
    str
        The text, the same on every machine for the same float.

    Examples
    --------
    >>> format_number(1 / 3), format_number(-0.0), format_number(2.5e-7), format_number(1e6, 3)
    ('0.333333', '0', '2.5e-07', '1e+06')
    """
    if digits < 1:
        raise ValueError(f"digits must be at least 1, got {digits}")
    number = float(value)
    if math.isnan(number):
        return "nan"
    if math.isinf(number):
        return "inf" if number > 0 else "-inf"
    return "0" if number == 0 else f"{number:.{digits}g}"


def html_cell(value: Any, digits: int = 6) -> str:
    """The HTML text of one table cell.

    Parameters
    ----------
    value : Any
        ``None`` (an empty cell), :class:`Html` (as is), a ``bool`` or an integer (``str``), a
        real number (:func:`format_number`), a sympy expression (a number when it is one, its
        ``str`` otherwise), anything else (its ``str``); all but :class:`Html` escaped.
    digits : int, default 6
        Significant digits of real numbers.

    Returns
    -------
    str
        Escaped text, safe inside a ``<td>``.

    Examples
    --------
    >>> html_cell(0.1 + 0.2), html_cell(3), html_cell("m/s^2 <wet>"), html_cell(None)
    ('0.3', '3', 'm/s^2 &lt;wet&gt;', '')
    """
    if value is None:
        return ""
    if isinstance(value, Html):
        return str(value)
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return format_number(float(value), digits)
    if isinstance(value, sp.Basic):
        if value.is_number and value.is_real:
            return format_number(float(value), digits)
        return html.escape(str(value))
    return html.escape(str(value))


def _row(tag: str, cells: Iterable[str], label: str | None = None) -> str:
    head = f"<th>{label}</th>" if label is not None else ""
    return "<tr>" + head + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>"


def _caption(caption: str | None) -> str:
    return "" if caption is None else f"<caption>{html_cell(caption)}</caption>"


def html_table(
    headers: Sequence[str],
    rows: Iterable[Sequence[Any]],
    *,
    caption: str | None = None,
    digits: int = 6,
) -> str:
    """An HTML ``<table>``: a header row, then one row per entry of ``rows``.

    Parameters
    ----------
    headers : sequence of str
        The column titles (escaped).
    rows : iterable of sequences
        The rows, each as long as ``headers``; cells are rendered by :func:`html_cell`.
    caption : str, optional
        A ``<caption>`` (escaped).
    digits : int, default 6
        Significant digits of real numbers.

    Returns
    -------
    str
        The table, one line.

    Raises
    ------
    ValueError
        When a row's length differs from the number of headers.

    Examples
    --------
    >>> html_table(["name", "unit"], [["h", "m"], ["v", "m/s"]])
    '<table><thead><tr><th>name</th><th>unit</th></tr></thead><tbody><tr><td>h</td><td>m</td></tr><tr><td>v</td><td>m/s</td></tr></tbody></table>'
    """
    head = _row("th", (html_cell(h) for h in headers))
    body = []
    for i, row in enumerate(rows):
        if len(row) != len(headers):
            raise ValueError(f"row {i} has {len(row)} cells, expected {len(headers)} (the headers)")
        body.append(_row("td", (html_cell(v, digits) for v in row)))
    return f"<table>{_caption(caption)}<thead>{head}</thead><tbody>{''.join(body)}</tbody></table>"


def _matrix_rows(matrix: Any) -> list[list[Any]]:
    if isinstance(matrix, sp.MatrixBase | sp.Basic):
        mat = sp.Matrix(matrix)
        return [list(mat.row(i)) for i in range(mat.rows)]
    try:
        arr = np.asarray(matrix, dtype=float)
    except (TypeError, ValueError):  # text or expressions: each cell as html_cell writes it
        arr = np.asarray(matrix, dtype=object)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)  # a vector is a column
    if arr.ndim != 2:
        raise ValueError(f"expected a matrix or a vector, got an array of shape {arr.shape}")
    return arr.tolist()


def html_matrix(
    matrix: Any,
    row_labels: Sequence[str],
    col_labels: Sequence[str],
    digits: int = 6,
    *,
    caption: str | None = None,
) -> str:
    """A matrix as an HTML table with labelled rows and columns.

    Parameters
    ----------
    matrix : array_like or sympy.Matrix, shape (m, n)
        Numeric entries (written with ``digits`` significant digits, :func:`format_number`),
        symbolic ones or text (their ``str``, escaped; any cell :func:`html_cell` takes); a 1-D
        array is one column.
    row_labels : sequence of str, length m
        The row names (escaped), e.g. the state names of ``A``.
    col_labels : sequence of str, length n
        The column names (escaped), e.g. the input names of ``B``.
    digits : int, default 6
        Significant digits of numeric entries.
    caption : str, optional
        A ``<caption>`` (escaped), e.g. ``"A"``.

    Returns
    -------
    str
        The table, one line: a header row of column labels, then one row per matrix row, its
        label in a ``<th>``.

    Raises
    ------
    ValueError
        When the labels do not match the matrix's shape.

    Examples
    --------
    >>> html_matrix([[0.0, 1.0], [-2.0, 1 / 3]], ["x", "v"], ["x", "v"], digits=3)
    '<table><thead><tr><th></th><th>x</th><th>v</th></tr></thead><tbody><tr><th>x</th><td>0</td><td>1</td></tr><tr><th>v</th><td>-2</td><td>0.333</td></tr></tbody></table>'
    """
    rows = _matrix_rows(matrix)
    n_cols = len(rows[0]) if rows else len(col_labels)
    if len(rows) != len(row_labels) or n_cols != len(col_labels):
        raise ValueError(
            f"a {len(rows)}x{n_cols} matrix needs {len(rows)} row labels and {n_cols} column "
            f"labels, got {len(row_labels)} and {len(col_labels)}"
        )
    head = _row("th", (html_cell(c) for c in col_labels), label="")
    body = "".join(
        _row("td", (html_cell(v, digits) for v in row), label=html_cell(r))
        for r, row in zip(row_labels, rows)
    )
    return f"<table>{_caption(caption)}<thead>{head}</thead><tbody>{body}</tbody></table>"


def html_block(title: str, parts: Iterable[str], *, kind: str = "") -> str:
    """A ``<div>`` with a bold title over already rendered HTML parts (tables, paragraphs).

    Parameters
    ----------
    title : str
        The heading (escaped), e.g. ``"Model 'lander'"``.
    parts : iterable of str
        HTML fragments (not escaped: pass the output of :func:`html_table` and the like, or
        text through :func:`html_cell`), joined in order.
    kind : str, optional
        Appended to the div's class, ``symdyn-<kind>``, so a style sheet can tell objects apart.

    Returns
    -------
    str
        The block.

    Examples
    --------
    >>> html_block("Model <m>", ["<p>hi</p>"], kind="model")
    '<div class="symdyn symdyn-model"><strong>Model &lt;m&gt;</strong><p>hi</p></div>'
    """
    cls = "symdyn" + (f" symdyn-{html.escape(kind, quote=True)}" if kind else "")
    return f'<div class="{cls}"><strong>{html_cell(title)}</strong>{"".join(parts)}</div>'
