"""``symdyn show MODEL``: a model's quantities and equations as text, LaTeX or JSON."""

from __future__ import annotations

import json
from typing import Any

import click

from ._common import build_option, format_option, load

__all__ = ["show"]


@click.command("show")
@click.argument("model_name", metavar="MODEL")
@format_option("text", "latex", "json", extra="Plain text, a LaTeX align* block, or JSON.")
@build_option()
def show(model_name: str, fmt: str, options: dict[str, Any]) -> None:
    """Show MODEL (a built-in name or a model file path): quantities and equations.

    \b
    symdyn show quadrotor -o layout=x -o tilt=[0,0.1] --format latex
    """
    from ..model.printing import model_to_dict, model_to_latex, model_to_text  # sympy

    model = load(model_name, options)
    if fmt == "json":
        click.echo(json.dumps(model_to_dict(model), indent=2, allow_nan=False))
    elif fmt == "latex":
        click.echo(model_to_latex(model), nl=False)
    else:
        click.echo(model_to_text(model), nl=False)
