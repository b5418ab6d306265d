"""``symdyn linearize MODEL``: A, B and the offset f0 at an operating point."""

from __future__ import annotations

import json
from typing import Any

import click
import numpy as np
import sympy as sp

from ..tables import matrix_latex, matrix_text
from ._common import format_option, linearization, load, point_options, usage_errors

__all__ = ["linearize_command"]


def render_text(lin: Any, what: dict[str, Any]) -> str:
    """The point, then each matrix as a labelled table."""
    lines = [f"{lin.model}: linearised at x0, u0 (x' = f0 + A dx + B du)"]
    if lin.params is not None:
        lines.append("params: " + ", ".join(f"{k}={v:g}" for k, v in lin.params.items()))
    text = "\n".join(lines) + "\n"
    for name, (matrix, rows, cols) in what.items():
        text += matrix_text(name, matrix, rows, cols)
    return text


@click.command("linearize")
@click.argument("model_name", metavar="MODEL")
@point_options
@click.option("--symbolic", is_flag=True,
              help="A(x0, u0, p) in closed form instead of numbers; with no --at, --x0 or "
                   "--u, at the general point A(x, u, p).")  # fmt: skip
@format_option("text", "latex", "json", extra="Labelled tables, LaTeX bmatrix, or JSON.")
def linearize_command(
    model_name: str,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    params: dict[str, float],
    options: dict[str, Any],
    symbolic: bool,
    fmt: str,
) -> None:
    """Linearise MODEL at an operating point (--at NAME and/or --x0, --u values).

    States and inputs not given take --at's values, or 0.

    \b
    symdyn linearize quadrotor --at hover
    symdyn linearize bicycle --x0 theta=0 --u delta=0
    """
    model = load(model_name, options)
    with usage_errors():
        lin = linearization(model, at, x_values, u_values, params, symbolic)
    if fmt == "json":
        click.echo(json.dumps(lin.to_dict(), indent=2, allow_nan=False))
        return
    if fmt == "latex":
        names = model.latex_names
        what = {"x_0": lin.x0, "u_0": lin.u0, "f_0": lin.f0, "A": lin.A, "B": lin.B}
        click.echo(",\\quad\n".join(matrix_latex(k, m, names) for k, m in what.items()))
        return
    what = {
        "states": (_hstack(lin.x0, lin.f0), lin.state_names, ["x0", "f0"]),
        "inputs": (_hstack(lin.u0), lin.input_names, ["u0"]),
        "A": (lin.A, lin.state_names, lin.state_names),
        "B": (lin.B, lin.state_names, lin.input_names),
    }
    click.echo(render_text(lin, what), nl=False)


def _hstack(*vectors: Any) -> Any:
    # vectors side by side as the columns of one table
    if isinstance(vectors[0], sp.MatrixBase):
        return sp.Matrix.hstack(*(sp.Matrix(v) for v in vectors))
    return np.column_stack([np.asarray(v, float).reshape(-1) for v in vectors])
