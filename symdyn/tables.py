"""Rendering named matrices and vectors (A, B, Ad, Bd, x0, ...) as text, LaTeX and JSON.

Numeric entries are floats (``repr`` precision in JSON, ``%.6g`` in text tables); symbolic
entries are sympy expressions, written with ``str`` (JSON, text) or ``sympy.latex``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import sympy as sp

__all__ = ["matrix_json", "matrix_text", "matrix_latex", "vector_json"]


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
