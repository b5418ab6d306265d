"""``symdyn show MODEL``: a model's quantities and equations as text, LaTeX or JSON."""

from __future__ import annotations

import json
from typing import Any

import click

from ..printing import model_to_dict, model_to_latex, model_to_text
from ._common import load, parse_options

__all__ = ["show"]


@click.command("show")
@click.argument("model_name", metavar="MODEL")
@click.option(
    "--format", "fmt", type=click.Choice(["text", "latex", "json"]), default="text",
    show_default=True, help="Plain text, a LaTeX align* block, or JSON.",
)  # fmt: skip
@click.option(
    "-o", "--option", "options", multiple=True, metavar="KEY=VALUE", callback=parse_options,
    help="A build option of the model, e.g. -o layout=x or -o tilt=[0,0.1]; repeatable. "
    "VALUE is read as JSON when it parses, else as a string.",
)  # fmt: skip
def show(model_name: str, fmt: str, options: dict[str, Any]) -> None:
    """Show MODEL (a built-in name or a model file path): quantities and equations."""
    model = load(model_name, options)
    if fmt == "json":
        click.echo(json.dumps(model_to_dict(model), indent=2, allow_nan=False))
    elif fmt == "latex":
        click.echo(model_to_latex(model), nl=False)
    else:
        click.echo(model_to_text(model), nl=False)
