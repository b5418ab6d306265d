"""Options and error handling shared by the ``symdyn`` commands (no maths here)."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import click

from ..errors import SymdynError, UnknownModelError
from ..linearize import Linearization, linearize, linearize_symbolic
from ..model import Model
from ..registry import load_model

__all__ = [
    "build_option",
    "linearization",
    "load",
    "param_option",
    "parse_numbers",
    "parse_options",
    "point_options",
    "usage_errors",
    "with_options",
]


def _value(text: str) -> Any:
    # JSON covers numbers, lists, null and booleans; anything else (layout=x) is a plain word.
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _pairs(
    ctx: click.Context, param: click.Parameter, items: tuple[str, ...]
) -> Iterator[tuple[str, str]]:
    seen: set[str] = set()
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise click.BadParameter(f"{item!r} is not of the form KEY=VALUE", ctx, param)
        if key in seen:
            raise click.BadParameter(f"{key!r} is given twice", ctx, param)
        seen.add(key)
        yield key, value


def parse_options(
    ctx: click.Context, param: click.Parameter, items: tuple[str, ...]
) -> dict[str, Any]:
    """Build options from repeated ``KEY=VALUE`` strings (a click callback); VALUE as JSON."""
    return {key: _value(value) for key, value in _pairs(ctx, param, items)}


def parse_numbers(
    ctx: click.Context, param: click.Parameter, items: tuple[str, ...]
) -> dict[str, float]:
    """``NAME=VALUE`` pairs with finite numeric values (a click callback)."""
    out: dict[str, float] = {}
    for key, value in _pairs(ctx, param, items):
        try:
            number = float(value)
        except ValueError:
            raise click.BadParameter(
                f"{key}={value!r}: VALUE must be a number", ctx, param
            ) from None
        if not math.isfinite(number):
            raise click.BadParameter(f"{key}={value!r}: VALUE must be finite", ctx, param)
        out[key] = number
    return out


def param_option() -> Callable[..., Any]:
    """``--param NAME=VALUE``, repeatable."""
    return click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
                        callback=parse_numbers, help="A parameter value; repeatable.")  # fmt: skip


def build_option() -> Callable[..., Any]:
    """``-o/--option KEY=VALUE``, repeatable: the model's build options."""
    return click.option("-o", "--option", "options", multiple=True, metavar="KEY=VALUE",
                        callback=parse_options,
                        help="A build option of the model; repeatable.")  # fmt: skip


def with_options(*decorators: Callable[..., Any]) -> Callable[..., Any]:
    """Apply click options in the order they are listed (as they show in --help)."""

    def apply(command: Callable[..., Any]) -> Callable[..., Any]:
        for decorate in reversed(decorators):
            command = decorate(command)
        return command

    return apply


point_options = with_options(
    click.option("--at", "at", metavar="NAME", default=None,
                 help="A named operating point of the model (e.g. hover)."),
    click.option("--x", "x_values", multiple=True, metavar="NAME=VALUE",
                 callback=parse_numbers, help="A state value; repeatable."),
    click.option("--u", "u_values", multiple=True, metavar="NAME=VALUE",
                 callback=parse_numbers, help="An input value; repeatable."),
    param_option(),
    build_option(),
)  # fmt: skip
"""The operating-point options: --at, --x, --u, --param, -o/--option."""


def linearization(
    model: Model,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    params: dict[str, float],
    symbolic: bool,
) -> Linearization:
    """The numeric or symbolic linearisation the point options ask for."""
    if symbolic:
        if params:
            raise click.UsageError("--param and --symbolic exclude each other")
        return linearize_symbolic(model, at, x=x_values or None, u=u_values or None)
    return linearize(model, at, x=x_values or None, u=u_values or None, params=params)


def load(model_name: str, options: dict[str, Any]) -> Model:
    """Build a model, turning symdyn's errors into usage errors (exit code 2)."""
    try:
        return load_model(model_name, **options)
    except UnknownModelError as exc:
        raise click.BadParameter(str(exc), param_hint="MODEL") from None
    except (SymdynError, ValueError, TypeError) as exc:
        raise click.UsageError(f"cannot build {model_name!r}: {exc}") from None


@contextmanager
def usage_errors() -> Iterator[None]:
    """Report symdyn's input errors as usage errors (exit 2) and warnings on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        except (SymdynError, ValueError) as exc:
            raise click.UsageError(str(exc)) from None
        finally:
            for w in caught:
                click.echo(f"warning: {w.message}", err=True)
