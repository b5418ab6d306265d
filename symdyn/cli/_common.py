"""Options and error handling shared by the ``symdyn`` commands (no maths here).

The output options and their checks live in :mod:`symdyn.cli._paths`, the error boundary
(and :func:`usage_errors`) in :mod:`symdyn.cli._boundary`; both are re-exported here.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import click
from click.core import ParameterSource

from ..errors import SymdynError, UnknownModelError
from ..model.registry import load_model
from ..suggest import with_hint
from ._boundary import debugging, usage_errors
from ._paths import (
    FIGURE_SUFFIXES,
    figure_file,
    figure_suffix,
    force_option,
    out_option,
    output_file,
    output_folder,
    plot_option,
)
from ._vocabulary import (
    FORMATS,
    VOCABULARY,
    Flag,
    flag_help,
    vocabulary_markdown,
    vocabulary_text,
)

if TYPE_CHECKING:  # the model and the linear stage (sympy, scipy): imported where used
    from ..linear.linearize import Linearization
    from ..model.model import Model

__all__ = [
    "FIGURE_SUFFIXES",
    "FORMATS",
    "VOCABULARY",
    "Choice",
    "Flag",
    "at_option",
    "build_option",
    "deprecated_alias",
    "deprecated_list",
    "dt_option",
    "figure_file",
    "figure_suffix",
    "force_option",
    "format_option",
    "input_option",
    "key_values",
    "linearization",
    "method_option",
    "load",
    "out_option",
    "output_file",
    "output_folder",
    "param_option",
    "parse_laws",
    "parse_numbers",
    "parse_options",
    "plot_option",
    "point",
    "point_options",
    "progress_option",
    "state_option",
    "usage_errors",
    "vocabulary_markdown",
    "vocabulary_text",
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


def _expression_text(text: str) -> str:
    # an input law is parsed once the model is built (symdyn.simulation.inputs.Expression)
    if not text.strip():
        raise ValueError("the expression is empty")
    return text.strip()


parse_laws = key_values(_expression_text)
"""``NAME=LAW`` pairs: a number or an expression of t, the states and the parameters."""


def _warn_deprecated(old: str, new: str) -> None:
    click.echo(f"warning: {old} is deprecated: use {new}", err=True)


def deprecated_alias(
    old: str, new: str, dest: str, callback: Callable[..., dict[str, Any]], metavar: str
) -> Callable[..., Any]:
    """A hidden, repeatable ``NAME=VALUE`` option ``old`` whose items join ``dest`` (the
    option ``new``), with a deprecation warning on stderr; for one release."""
    hidden_dest = f"{dest}__{old.lstrip('-').replace('-', '_')}"

    def parse(ctx: click.Context, param: click.Parameter, items: tuple[str, ...]) -> Any:
        if items:
            _warn_deprecated(old, new)
        return callback(ctx, param, items)

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(command)
        def merged(*args: Any, **kwargs: Any) -> Any:
            extra = kwargs.pop(hidden_dest)
            given = kwargs[dest]
            twice = sorted(set(extra) & set(given))
            if twice:
                raise click.UsageError(f"{new}: {twice[0]!r} is given twice ({old} and {new})")
            kwargs[dest] = {**given, **extra}
            return command(*args, **kwargs)

        return click.option(old, hidden_dest, multiple=True, hidden=True, metavar=metavar,
                            callback=parse)(merged)  # fmt: skip

    return decorate


def at_option(extra: str = "") -> Callable[..., Any]:
    """``--at NAME``: a named operating point."""
    return click.option("--at", "at", metavar="NAME", default=None, help=flag_help("--at", extra))


def state_option(
    dest: str = "x_values", extra: str = "", old: tuple[str, ...] = ()
) -> Callable[..., Any]:
    """``--x0 NAME=VALUE``, repeatable: state values; ``old`` spellings as hidden aliases."""
    option = click.option("--x0", dest, multiple=True, metavar="NAME=VALUE",
                          callback=parse_numbers, help=flag_help("--x0", extra))  # fmt: skip
    aliases = [deprecated_alias(o, "--x0", dest, parse_numbers, "NAME=VALUE") for o in old]
    return with_options(option, *aliases)


def input_option(
    dest: str = "u_values", *, laws: bool = False, extra: str = ""
) -> Callable[..., Any]:
    """``--u NAME=VALUE``, repeatable: input values, numbers, or with ``laws`` input laws
    (a number or an expression, :func:`parse_laws`) where the command simulates."""
    return click.option("--u", dest, multiple=True, metavar="NAME=VALUE",
                        callback=parse_laws if laws else parse_numbers,
                        help=flag_help("--u", extra))  # fmt: skip


def param_option() -> Callable[..., Any]:
    """``--param NAME=VALUE``, repeatable."""
    return click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
                        callback=parse_numbers, help=flag_help("--param", ""))  # fmt: skip


def build_option() -> Callable[..., Any]:
    """``-o/--option KEY=VALUE``, repeatable: the model's build options."""
    return click.option("-o", "--option", "options", multiple=True, metavar="KEY=VALUE",
                        callback=parse_options, help=flag_help("--option", ""))  # fmt: skip


class Choice(click.Choice):
    """click's ``Choice`` whose error for an unknown name adds its close matches."""

    def get_invalid_choice_message(self, value: Any, ctx: click.Context | None) -> str:
        """click's message (``'rk45' is not one of ...``) with ``; did you mean 'rk4'?``."""
        message = super().get_invalid_choice_message(value, ctx)
        hinted = with_hint(message.rstrip("."), str(value), map(str, self.choices))
        return message if hinted == message.rstrip(".") else hinted


class _Formats(Choice):
    """A subset of :data:`FORMATS`; an old spelling (``aliases``) still works, with a warning."""

    def __init__(self, choices: tuple[str, ...], aliases: dict[str, str]) -> None:
        unknown = set(choices) - set(FORMATS)
        if unknown:
            raise ValueError(f"formats {sorted(unknown)} are not in {FORMATS}")
        super().__init__(choices)
        self.aliases = aliases

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str) and value in self.aliases:
            new = self.aliases[value]
            _warn_deprecated(f"--format {value}", f"--format {new}")
            value = new
        return super().convert(value, param, ctx)


def format_option(
    *choices: str, extra: str = "", aliases: dict[str, str] | None = None
) -> Callable[..., Any]:
    """``--format``: the command's subset of :data:`FORMATS`, the first the default."""
    return click.option("--format", "fmt", type=_Formats(choices, aliases or {}),
                        default=choices[0], show_default=True,
                        help=flag_help("--format", extra))  # fmt: skip


def dt_option(
    dest: str = "dt",
    *,
    multiple: bool = False,
    required: bool = False,
    default: float | None = None,
    callback: Callable[..., Any] | None = None,
    extra: str = "",
) -> Callable[..., Any]:
    """``--dt DT``: a time step; ``multiple`` only where the vocabulary says so (compare)."""
    return click.option("--dt", dest, type=float, metavar="DT", multiple=multiple,
                        required=required, default=default, show_default=default is not None,
                        callback=callback, help=flag_help("--dt", extra))  # fmt: skip


def checked_dt(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    """A ``--dt`` callback: the time step checked (> 0, finite) as a usage error; None stays."""
    from ..checks import time_step

    return None if value is None else time_step(value, name="the time step",
                                                error=click.BadParameter)  # fmt: skip


def method_option(
    choices: Sequence[str],
    default: str | tuple[str, ...],
    dest: str = "method",
    *,
    multiple: bool = False,
    extra: str = "",
) -> Callable[..., Any]:
    """``--method NAME``, one of ``choices`` (listed in the help); ``multiple`` where the
    vocabulary says so (compare), its ``default`` then a tuple of names."""
    listed = f"One of: {', '.join(choices)}."
    return click.option("--method", dest, type=Choice(list(choices)), metavar="NAME",
                        multiple=multiple, default=default, show_default=True,
                        help=flag_help("--method", f"{extra} {listed}".strip()))  # fmt: skip


def progress_option(extra: str = "") -> Callable[..., Any]:
    """``--progress/--no-progress``: on, off, or ``None`` (the default: symdyn decides, see
    :func:`symdyn.progress.progress_bar`), passed as the parameter ``progress``."""
    return click.option("--progress/--no-progress", "progress", default=None,
                        help=flag_help("--progress", extra))  # fmt: skip


def deprecated_list(old: str, new: str, dest: str, choices: Sequence[str]) -> Callable[..., Any]:
    """A hidden option ``old A,B`` whose comma-separated items replace those of the repeatable
    option ``new`` (``new A new B``, stored in ``dest``), with a deprecation warning on stderr;
    for one release. Giving both ``old`` and ``new`` is a usage error."""
    hidden_dest = f"{dest}__{old.lstrip('-').replace('-', '_')}"

    def parse(ctx: click.Context, param: click.Parameter, value: str | None) -> tuple[str, ...]:
        if value is None:
            return ()
        _warn_deprecated(f"{old} A,B", f"{new} A {new} B")
        items = tuple(item.strip() for item in value.split(",") if item.strip())
        unknown = [item for item in items if item not in choices]
        if unknown:
            what = f"{new.lstrip('-')}s"  # --method: "unknown methods ['rk45']"
            message = f"unknown {what} {unknown}; choose from {list(choices)}"
            raise click.BadParameter(with_hint(message, unknown, choices), ctx, param)
        if not items:
            raise click.BadParameter(f"give at least one name, e.g. {new} {choices[0]}", ctx, param)
        return items

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(command)
        def merged(*args: Any, **kwargs: Any) -> Any:
            extra = kwargs.pop(hidden_dest)
            if extra:
                source = click.get_current_context().get_parameter_source(dest)
                if source is not ParameterSource.DEFAULT:
                    raise click.UsageError(f"give {new} (repeatable) or {old}, not both")
                kwargs[dest] = extra
            return command(*args, **kwargs)

        return click.option(old, hidden_dest, default=None, hidden=True, metavar="A,B",
                            callback=parse)(merged)  # fmt: skip

    return decorate


def with_options(*decorators: Callable[..., Any]) -> Callable[..., Any]:
    """Apply click options in the order they are listed (as they show in --help)."""

    def apply(command: Callable[..., Any]) -> Callable[..., Any]:
        for decorate in reversed(decorators):
            command = decorate(command)
        return command

    return apply


point_options = with_options(
    at_option(),
    state_option("x_values", old=("--x",)),
    input_option("u_values"),
    param_option(),
    build_option(),
)
"""The operating-point options: --at, --x0 (old spelling --x), --u, --param, -o/--option."""


def point(
    model: Model,
    at: str | None,
    x_values: dict[str, Any],
    u_values: dict[str, Any],
    *,
    exact: bool = False,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Every state's and input's value: those given, else --at's, else 0 (as simulate)."""
    from ..model.operating_point import resolve_point

    return resolve_point(model, at, x_values, u_values, default=0, exact=exact)


def linearization(
    model: Model,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    params: dict[str, float],
    symbolic: bool,
) -> Linearization:
    """The numeric or symbolic linearisation the point options ask for.

    States and inputs not given take --at's values, or 0; only ``--symbolic`` with no point
    at all (no --at, --x0 or --u) linearises at the general point, A(x, u, p).
    """
    from ..linear.linearize import linearize, linearize_symbolic

    if symbolic:
        if params:
            raise click.UsageError("--param and --symbolic exclude each other")
        if at is None and not x_values and not u_values:
            return linearize_symbolic(model)
        xs, us = point(model, at, x_values, u_values, exact=True)
        return linearize_symbolic(model, at, x=xs, u=us)
    xs, us = point(model, at, x_values, u_values)
    return linearize(model, at, x=xs, u=us, params=params)


def load(model_name: str, options: dict[str, Any]) -> Model:
    """Build a model, turning symdyn's errors into usage errors (exit code 2)."""
    try:
        return load_model(model_name, **options)
    except (SymdynError, ValueError, TypeError) as exc:
        if debugging():  # symdyn --debug: the traceback, not the message
            raise
        if isinstance(exc, UnknownModelError):
            raise click.BadParameter(str(exc), param_hint="MODEL") from None
        message = str(exc)  # a model file's own error already names the file
        if model_name not in message:
            message = f"cannot build {model_name!r}: {message}"
        raise click.UsageError(message) from None
