"""Options and error handling shared by the ``symdyn`` commands (no maths here)."""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import click

from ..errors import OutputError, SymdynError, UnknownModelError
from ..files import writable_file, writable_folder
from ..linearize import Linearization, linearize, linearize_symbolic
from ..model import Model
from ..registry import load_model

__all__ = [
    "build_option",
    "key_values",
    "linearization",
    "load",
    "output_file",
    "output_folder",
    "param_option",
    "parse_numbers",
    "parse_options",
    "point_options",
    "usage_errors",
    "with_options",
]

_V = TypeVar("_V")


def key_values(
    convert: Callable[[str], _V],
) -> Callable[[click.Context, click.Parameter, tuple[str, ...]], dict[str, _V]]:
    """The click callback of a repeatable ``NAME=VALUE`` option: symdyn's one such parser.

    Each item is split at its first ``=`` (a value may hold more); the name is stripped and
    must not be empty or given twice; ``convert`` turns the value text into the value, or
    raises ``ValueError`` saying what is wrong with it. A bad item is a usage error (exit 2)
    naming the option, the form it expects (its metavar) and the item, e.g.
    ``--param expects NAME=VALUE, got 'm'``.
    """

    def parse(ctx: click.Context, param: click.Parameter, items: tuple[str, ...]) -> dict[str, _V]:
        option = "/".join(param.opts) or str(param.name)
        form = param.metavar or "NAME=VALUE"
        out: dict[str, _V] = {}
        for item in items:
            name, sep, text = item.partition("=")
            name = name.strip()
            if not sep or not name:
                raise click.UsageError(f"{option} expects {form}, got {item!r}", ctx)
            if name in out:
                raise click.UsageError(f"{option}: {name!r} is given twice", ctx)
            try:
                out[name] = convert(text)
            except ValueError as exc:
                raise click.UsageError(
                    f"{option} expects {form}, got {item!r}: {exc}", ctx
                ) from None
        return out

    return parse


def _json_or_word(text: str) -> Any:
    # JSON covers numbers, lists, null and booleans; anything else (layout=x) is a plain word.
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _finite_number(text: str) -> float:
    try:
        number = float(text)
    except ValueError:
        raise ValueError("VALUE must be a number") from None
    if not math.isfinite(number):
        raise ValueError("VALUE must be finite")
    return number


parse_options = key_values(_json_or_word)
"""Build options from repeated ``KEY=VALUE`` strings (a click callback); VALUE as JSON."""

parse_numbers = key_values(_finite_number)
"""``NAME=VALUE`` pairs with finite numeric values (a click callback)."""


def output_folder(
    path: Path, *, create: bool = False, writable: bool = True, hint: str = "'--out'"
) -> Path:
    """:func:`symdyn.files.writable_folder` for an option: its refusal is a usage error (exit 2).

    ``writable=False`` asks only that the folder exist (``generate --check`` reads it).
    """
    try:
        return writable_folder(path, create=create, check_access=writable)
    except OutputError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None


def output_file(path: Path, *, hint: str | None = None) -> Path:
    """:func:`symdyn.files.writable_file` for an option: its refusal is a usage error (exit 2)."""
    try:
        return writable_file(path, check_access=False)
    except OutputError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None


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
