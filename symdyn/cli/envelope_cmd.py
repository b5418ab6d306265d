"""``symdyn envelope MODEL``: how far the linearisation at an operating point can be trusted."""

from __future__ import annotations

from typing import Any

import click

from ..linear.accuracy import linearization_accuracy
from ._common import (
    at_option,
    build_option,
    format_option,
    input_option,
    load,
    param_option,
    point,
    progress_option,
    state_option,
    usage_errors,
)
from ._output import echo_formatted

__all__ = ["envelope_command"]


@click.command("envelope")
@click.argument("model_name", metavar="MODEL")
@at_option(extra="Default: the model's first one.")
@state_option(extra="The point is --at's with these values.")
@input_option(extra="The point is --at's with these values.")
@click.option("--threshold", type=float, default=0.01, show_default=True,
              help="Relative error per component that ends the envelope (0.01 = 1 %).")  # fmt: skip
@param_option()
@build_option()
@format_option("text", "json")
@progress_option(extra="Here: once the search takes over a second.")
def envelope_command(
    model_name: str,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    threshold: float,
    params: dict[str, float],
    options: dict[str, Any],
    fmt: str,
    progress: bool | None,
) -> None:
    """Validity envelope and error scaling of MODEL's linearisation, per direction.

    The linearisation is at --at (default: the model's first operating point) with the
    --x0, --u values; states and inputs not given take --at's values, or 0.

    \b
    symdyn envelope bicycle --at straight
    symdyn envelope bicycle --x0 theta=0.05 --u delta=0.02
    """
    model = load(model_name, options)
    if at is None and model.operating_points:
        at = model.operating_points[0].name
    with usage_errors():
        if at is None:  # no operating point to start from: what is not given is 0
            x_values, u_values = point(model, None, x_values, u_values)
        report = linearization_accuracy(model, at, x=x_values, u=u_values, threshold=threshold,
                                        params=params, progress=progress)  # fmt: skip
    echo_formatted(report, fmt)
