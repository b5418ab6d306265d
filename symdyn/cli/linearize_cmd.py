"""``symdyn linearize MODEL``: A, B and the offset f0 at an operating point."""

from __future__ import annotations

from typing import Any

import click

from ._common import format_option, linearization, load, point_options, usage_errors
from ._output import echo_formatted

__all__ = ["linearize_command"]


@click.command("linearize")
@click.argument("model_name", metavar="MODEL")
@point_options
@click.option("--symbolic", is_flag=True,
              help="A(x0, u0, p) in closed form instead of numbers; with no --at, --x0 or "
                   "--u, at the general point A(x, u, p).")  # fmt: skip
@format_option("text", "latex", "json", "csv",
               extra="Labelled tables, LaTeX bmatrix, JSON, or CSV blocks (states: x0, f0; "
                     "inputs: u0; A; B) with row and column names.")  # fmt: skip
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
    echo_formatted(lin, fmt, model.latex_names)
