"""``symdyn show MODEL``: a model's quantities and equations as text, LaTeX or JSON."""

from __future__ import annotations

import json
from typing import Any

import click

from ..errors import ModelError, UnknownModelError
from ..printing import model_to_dict, model_to_latex, model_to_text
from ..registry import load_model

__all__ = ["parse_options", "show"]


def _value(text: str) -> Any:
    # JSON covers numbers, lists, null and booleans; anything else (layout=x) is a plain word.
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_options(
    ctx: click.Context, param: click.Parameter, items: tuple[str, ...]
) -> dict[str, Any]:
    """Build options from repeated ``KEY=VALUE`` strings (a click callback).

    Raises
    ------
    click.BadParameter
        For an item without ``=``, an empty key, or a key given twice.
    """
    options: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise click.BadParameter(f"{item!r} is not of the form KEY=VALUE", ctx, param)
        if key in options:
            raise click.BadParameter(f"option {key!r} is given twice", ctx, param)
        options[key] = _value(value)
    return options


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
    try:
        model = load_model(model_name, **options)
    except UnknownModelError as exc:
        raise click.BadParameter(str(exc), param_hint="MODEL") from None
    except (ModelError, ValueError) as exc:
        raise click.UsageError(f"cannot build {model_name!r}: {exc}") from None
    if fmt == "json":
        click.echo(json.dumps(model_to_dict(model), indent=2, allow_nan=False))
    elif fmt == "latex":
        click.echo(model_to_latex(model), nl=False)
    else:
        click.echo(model_to_text(model), nl=False)
