"""``symdyn models``: the built-in models and their one-line descriptions."""

from __future__ import annotations

import json

import click

from ..model.registry import list_models
from ._common import format_option

__all__ = ["models"]


@click.command("models")
@format_option("text", "json", aliases={"table": "text"},
               extra="An aligned table, or a JSON list of {name, description}.")  # fmt: skip
def models(fmt: str) -> None:
    """List the built-in models."""
    infos = list_models()
    if fmt == "json":
        rows = [{"name": info.name, "description": info.description} for info in infos]
        click.echo(json.dumps(rows, indent=2))
        return
    width = max((len(info.name) for info in infos), default=0)
    for info in infos:
        click.echo(f"{info.name.ljust(width)}  {info.description}".rstrip())
