"""``symdyn trim MODEL``: the inputs (and --free states) that make the state derivatives vanish."""

from __future__ import annotations

from typing import Any

import click

from ._common import format_option, load, point_options, usage_errors
from ._output import echo_formatted

__all__ = ["trim_command"]


@click.command("trim")
@click.argument("model_name", metavar="MODEL")
@point_options
@click.option("--free", "free_states", multiple=True, metavar="NAME",
              help="A state solved for as well as the inputs (e.g. the pitch angle in forward "
                   "flight). Repeatable.")  # fmt: skip
@click.option("--row", "rows", multiple=True, metavar="NAME",
              help="A state whose derivative must vanish; all by default (the bicycle trims "
                   "only its heading: --row theta). Repeatable.")  # fmt: skip
@format_option("text", "json",
               extra="A table of the states and inputs (value, unit, start), or JSON with the "
                     "start of each unknown and the closed form where sympy found "
                     "one.")  # fmt: skip
def trim_command(
    model_name: str,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    params: dict[str, float],
    options: dict[str, Any],
    free_states: tuple[str, ...],
    rows: tuple[str, ...],
    fmt: str,
) -> None:
    """Trim MODEL: the inputs (and --free states) with f = 0, in closed form where possible.

    The other states are held at --at's values and the --x0 values; --x0 and --u values of
    the unknowns are where the search starts. Values nobody gives are 0, and the result says
    so in a note.

    \b
    symdyn trim quadrotor
    symdyn trim quadrotor --at hover --param m=1.5
    symdyn trim bicycle --at straight --row theta --format json
    """
    from ..linear.trim import trim

    model = load(model_name, options)
    with usage_errors():
        result = trim(model, at, x=x_values, u=u_values, free_states=free_states,
                      rows=rows or None, params=params)  # fmt: skip
    echo_formatted(result, fmt)
