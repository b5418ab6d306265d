"""``symdyn envelope MODEL``: how far the linearisation at an operating point can be trusted."""

from __future__ import annotations

import json
from typing import Any

import click

from ..linear.accuracy import linearization_accuracy
from ._common import at_option, build_option, format_option, load, param_option, usage_errors

__all__ = ["envelope_command"]


@click.command("envelope")
@click.argument("model_name", metavar="MODEL")
@at_option(extra="Default: the model's first one.")
@click.option("--threshold", type=float, default=0.01, show_default=True,
              help="Relative error per component that ends the envelope (0.01 = 1 %).")  # fmt: skip
@param_option()
@build_option()
@format_option("text", "json")
def envelope_command(
    model_name: str,
    at: str | None,
    threshold: float,
    params: dict[str, float],
    options: dict[str, Any],
    fmt: str,
) -> None:
    """Validity envelope and error scaling of MODEL's linearisation, per direction."""
    model = load(model_name, options)
    if at is None:
        if not model.operating_points:
            raise click.UsageError(f"model {model.name!r} has no operating points; give --at")
        at = model.operating_points[0].name
    with usage_errors():
        report = linearization_accuracy(model, at, threshold=threshold, params=params)
    if fmt == "json":
        click.echo(json.dumps(report.to_dict(), indent=2, allow_nan=False))
    else:
        click.echo(report.table(), nl=False)
