"""The ``symdyn`` group's commands, each imported from its module when it is first used.

``symdyn --help`` lists every command and ``symdyn show quadrotor`` runs one: neither should
pay for the modules of the others (sympy, scipy, CasADi, Jinja, matplotlib). A
:class:`LazyGroup` holds, per command, where it is (:class:`LazyCommand`: module and
attribute) and the one line ``--help`` lists it with; :class:`LazyCommands`, its ``commands``
mapping, imports a command's module the first time the command itself is looked up. Its names
(listing, completion, a close match for a typo) cost no import; code that walks every command
(``group.commands.items()``) imports them all, as it must.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping, MutableMapping
from typing import Any, NamedTuple

import click

from ._boundary import SymdynGroup

__all__ = ["LazyCommand", "LazyCommands", "LazyGroup", "version_option"]


class LazyCommand(NamedTuple):
    """Where a command is and how ``--help`` lists it, without importing it.

    ``summary`` is the first paragraph of the command's help (its docstring), from which click
    makes the listed line (:meth:`short_help`); tests/project/test_startup.py checks that it
    is.
    """

    module: str
    attribute: str
    summary: str

    def short_help(self, name: str, limit: int) -> str:
        """The line ``--help`` lists the command with: click's rule on ``summary``."""
        return click.Command(name, help=self.summary).get_short_help_str(limit)


class LazyCommands(MutableMapping[str, click.Command]):
    """A group's commands by name: the loaded ones, and the lazy ones, imported on lookup.

    Loading a command adds it to ``group`` through :meth:`click.Group.add_command`, so that
    whatever the group does to a command it holds (symdyn's error boundary) happens to it.
    """

    def __init__(self, group: click.Group, lazy: Mapping[str, LazyCommand]) -> None:
        self._group = group
        self._lazy = dict(lazy)
        self._loaded: dict[str, click.Command] = {}

    def __getitem__(self, name: str) -> click.Command:
        spec = self._lazy.pop(name, None)
        if spec is not None:
            module = importlib.import_module(spec.module, __package__)
            self._group.add_command(getattr(module, spec.attribute), name)
        return self._loaded[name]

    def __setitem__(self, name: str, command: click.Command) -> None:
        self._lazy.pop(name, None)  # a command added by hand replaces a lazy one
        self._loaded[name] = command

    def __delitem__(self, name: str) -> None:
        if self._lazy.pop(name, None) is None:
            del self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter([*self._loaded, *self._lazy])

    def __len__(self) -> int:
        return len(self._loaded) + len(self._lazy)

    def __contains__(self, name: object) -> bool:
        return name in self._loaded or name in self._lazy

    def short_help(self, name: str, limit: int) -> str | None:
        """The line ``--help`` lists ``name`` with (``None``: hidden), importing nothing."""
        spec = self._lazy.get(name)
        if spec is not None:
            return spec.short_help(name, limit)
        command = self._loaded[name]
        return None if command.hidden else command.get_short_help_str(limit)


class LazyGroup(SymdynGroup):
    """A :class:`SymdynGroup` whose commands ``lazy`` are imported on first use.

    Parameters
    ----------
    lazy : mapping of str to LazyCommand
        Command name -> where the command is (module relative to :mod:`symdyn.cli`).
    """

    def __init__(self, *args: Any, lazy: Mapping[str, LazyCommand], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.commands: LazyCommands = LazyCommands(self, lazy)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """click's list of commands, each line from its summary: listing imports nothing."""
        names = self.list_commands(ctx)
        if not names:
            return
        limit = formatter.width - 6 - max(map(len, names))
        lines = [(name, self.commands.short_help(name, limit)) for name in names]
        rows = [(name, line) for name, line in lines if line is not None]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


def _print_version(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    if not value or ctx.resilient_parsing:
        return
    from .._version import __version__  # importlib.metadata: only when asked

    click.echo(f"symdyn, version {__version__}")
    ctx.exit()


def version_option() -> Any:
    """``-V/--version``: click's version option, the version read only when it is asked for."""
    return click.option("-V", "--version", is_flag=True, expose_value=False, is_eager=True,
                        callback=_print_version, help="Show the version and exit.")  # fmt: skip
