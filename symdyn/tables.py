"""Rendering named matrices and vectors (A, B, Ad, Bd, x0, ...) as text, LaTeX, JSON and CSV.

Numeric entries are floats (``repr`` precision in JSON and CSV, so they read back exactly;
``%.6g`` in text tables); symbolic entries are sympy expressions, written with ``str`` (JSON,
text, CSV) or ``sympy.latex``. The result objects (``Linearization``, ``Discretization``, ...)
render themselves with these (``to_text``, ``to_latex``, ``to_dict``, ``to_csv``).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import sympy as sp

__all__ = [
    "aligned_rows",
    "array_json",
    "columns",
    "csv_blocks",
    "matrix_csv",
    "matrix_json",
    "matrix_latex",
    "matrix_text",
    "scalar_json",
    "vector_json",
]


def _is_symbolic(m: Any) -> bool:
    return isinstance(m, sp.MatrixBase | sp.Basic)


def _rows(m: Any) -> list[list[Any]]:
    if _is_symbolic(m):
        mat = sp.Matrix(m)
        return [list(mat.row(i)) for i in range(mat.rows)]
    arr = np.atleast_2d(np.asarray(m, dtype=float))
    return arr.tolist()


def _json_entry(value: Any) -> float | str | None:
    if isinstance(value, sp.Basic):
        if value.is_number and value.is_real:
            return float(value)
        return str(value)
    out = float(value)
    return out if math.isfinite(out) else None


def matrix_json(m: Any) -> list[list[float | str | None]]:
    """A matrix as a list of rows: floats when numeric, sympy strings when symbolic."""
    return [[_json_entry(v) for v in row] for row in _rows(m)]


def vector_json(v: Any) -> list[float | str | None]:
    """A vector as a flat list: floats when numeric, sympy strings when symbolic."""
    if _is_symbolic(v):
        return [_json_entry(e) for e in sp.Matrix(v)]
    return [_json_entry(e) for e in np.asarray(v, dtype=float).reshape(-1)]


def _text_entry(value: Any) -> str:
    if isinstance(value, sp.Basic) and not value.is_number:
        return str(value)
    number = float(value)
    return "0" if number == 0 else f"{number:.6g}"


def matrix_text(
    name: str, m: Any, row_names: Sequence[str], col_names: Sequence[str], indent: str = "  "
) -> str:
    """A labelled, column-aligned text table of a matrix.

    Examples
    --------
    >>> print(matrix_text("A", [[0.0, 1.0], [0.0, 0.0]], ["x", "v"], ["x", "v"]), end="")
    A:
         x  v
      x  0  1
      v  0  0
    """
    rows = _rows(m)
    cells = [[_text_entry(v) for v in row] for row in rows]
    label_w = max((len(r) for r in row_names), default=0)
    widths = [
        max(len(col_names[j]), *(len(cells[i][j]) for i in range(len(cells))))
        for j in range(len(col_names))
    ]
    lines = [f"{name}:"]
    lines.append(
        (
            indent + " " * label_w + "  " + "  ".join(c.rjust(w) for c, w in zip(col_names, widths))
        ).rstrip()
    )
    for rname, row in zip(row_names, cells):
        lines.append(
            (
                indent
                + rname.ljust(label_w)
                + "  "
                + "  ".join(c.rjust(w) for c, w in zip(row, widths))
            ).rstrip()
        )
    return "\n".join(lines) + "\n"


def _latex_number(v: sp.Basic) -> sp.Basic:
    number = float(v)
    return sp.Integer(int(number)) if number.is_integer() else sp.Float(number, 6)


def matrix_latex(name: str, m: Any, symbol_names: dict | None = None) -> str:
    """``name = \\begin{bmatrix} ... \\end{bmatrix}`` for a numeric or symbolic matrix."""
    if _is_symbolic(m):
        mat = sp.Matrix(m)
    else:
        arr = np.asarray(m, float)
        mat = sp.Matrix(arr.reshape(-1, 1) if arr.ndim == 1 else arr)  # vectors are columns
        mat = mat.applyfunc(_latex_number)
    body = sp.latex(mat, mat_delim="", mat_str="bmatrix", symbol_names=symbol_names or {})
    return f"{name} = {body}"


def columns(*vectors: Any) -> Any:
    """Vectors side by side as the columns of one matrix (sympy when the first is symbolic).

    Examples
    --------
    >>> columns([1.0, 2.0], [3.0, 4.0]).tolist()
    [[1.0, 3.0], [2.0, 4.0]]
    """
    if _is_symbolic(vectors[0]):
        return sp.Matrix.hstack(*(sp.Matrix(v) for v in vectors))
    return np.column_stack([np.asarray(v, float).reshape(-1) for v in vectors])


def scalar_json(value: Any) -> float | str | None:
    """A number as a float (``None`` when not finite), a symbolic expression as its string."""
    return _json_entry(value if isinstance(value, sp.Basic) else float(value))


def array_json(a: Any) -> Any:
    """A numeric array of any shape as nested lists of floats, ``None`` where not finite
    (JSON has no NaN); booleans stay booleans."""
    arr = np.asarray(a)
    if arr.dtype == bool:
        return arr.tolist()
    out = np.asarray(arr, dtype=float).tolist()

    def clean(v: Any) -> Any:
        if isinstance(v, list):
            return [clean(e) for e in v]
        return v if math.isfinite(v) else None

    return clean(out)


def _csv_entry(value: Any) -> str:
    if isinstance(value, sp.Basic):
        return str(value)  # exact: 1/3 stays 1/3
    return repr(float(value))  # the shortest string that reads back as the same float


def matrix_csv(
    name: str, m: Any, row_names: Sequence[str], col_names: Sequence[str]
) -> list[list[str]]:
    """The rows of one CSV block: ``[name, *col_names]``, then ``[row name, *entries]``.

    Numbers are written with ``repr`` (they read back as the same floats), entries of a
    symbolic matrix with ``str`` (exact: ``1/3``, ``v/L``).

    Examples
    --------
    >>> matrix_csv("A", [[0.0, 1.0], [0.0, -0.5]], ["x", "v"], ["x", "v"])
    [['A', 'x', 'v'], ['x', '0.0', '1.0'], ['v', '0.0', '-0.5']]
    """
    rows = _rows(m) if len(row_names) else []
    block = [[name, *col_names]]
    block += [[r, *(_csv_entry(v) for v in row)] for r, row in zip(row_names, rows)]
    return block


def csv_blocks(blocks: Iterable[list[list[str]]]) -> str:
    """CSV text of :func:`matrix_csv` blocks, an empty line between two blocks.

    Read it back with :mod:`csv`: a block starts at its header row (its first cell the
    block's name) and ends at an empty row.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    for i, block in enumerate(blocks):
        if i:
            writer.writerow([])
        writer.writerows(block)
    return buffer.getvalue()


def aligned_rows(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """A text table: ``header``, a rule of dashes, then ``rows``, columns left-aligned.

    Columns are separated by two spaces and trailing blanks are stripped, as every table
    symdyn prints (``symdyn compare``, ``symdyn envelope``) does.
    """
    table = [tuple(header), *(tuple(r) for r in rows)]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return lines
