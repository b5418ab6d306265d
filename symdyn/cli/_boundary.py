"""The ``symdyn`` command line's one error boundary: what each failure looks like to a user.

Every command runs inside :class:`SymdynGroup`'s boundary, which turns an exception into one
paragraph on stderr and an exit code, never a traceback:

=============================================  ====  =========================================
what failed                                    exit  message
=============================================  ====  =========================================
symdyn's own input errors (:class:`SymdynError`  2   ``Error: <the error's message>`` under the
anywhere; ``ValueError`` where a command reads       command's usage line (click's usage error)
user input, :func:`input_error`); a complex
value where a real one was needed
the system: ``OSError`` (disk full, read-only,  1    ``error: <path>: <reason>; <what to do>``
permission, missing file)
a damaged data file (``BadZipFile``, or a       1    ``error: a data file could not be read...``
``KeyError``/``ValueError``/``EOFError`` raised
while a file is parsed)
``MemoryError``                                 1    ``error: out of memory (<size asked>)...``
Ctrl-C (``KeyboardInterrupt``)                  130  ``error: interrupted`` (a campaign's own
                                                     message, with its resume hint)
anything else: a bug in symdyn                  1    ``error: ... run with --debug for the
                                                     traceback, and please report it``
=============================================  ====  =========================================

``symdyn --debug COMMAND`` (or ``SYMDYN_DEBUG=1``) lets every exception through, so Python
prints its traceback. Warnings raised by a command are printed as ``warning: <message>``
(each distinct one once) after it ends.
"""

from __future__ import annotations

import errno
import functools
import os
import re
import warnings
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from ..errors import CampaignInterrupted, SymdynError

__all__ = [
    "DEBUG_ENV",
    "CommandError",
    "Interrupted",
    "SymdynGroup",
    "debug_option",
    "debugging",
    "echo_warnings",
    "input_error",
    "translate",
    "usage_errors",
]

#: The environment variable that, set to 1, does what ``symdyn --debug`` does.
DEBUG_ENV = "SYMDYN_DEBUG"

_DEBUG_KEY = "symdyn.debug"  # in the root context's meta (shared by every sub-context)
_GUARDED = "__symdyn_guarded__"

# the file parsers whose KeyError / ValueError / EOFError means "this file is damaged", not a
# bug: the zip, JSON, pickle and gzip readers, and NumPy's .npy/.npz readers
_READERS = re.compile(
    r"/(zipfile(/\w+)?|json/\w+|pickle|gzip|numpy/lib/(_npyio_impl|npyio|_format_impl|format))\.py$"
)

# what to do about the OSErrors a user meets
_OS_HINTS = {
    errno.ENOSPC: "the disk is full: free some space or write to another folder",
    errno.EDQUOT: "the disk quota is exhausted: free some space or write to another folder",
    errno.EROFS: "the file system is read-only: write to another folder",
    errno.EACCES: "permission denied: choose a path you may write (or read), or change its "
    "permissions",
    errno.EPERM: "not permitted: choose another path, or change its permissions",
    errno.ENOENT: "check the path",
    errno.EMFILE: "too many open files: raise the limit (ulimit -n) or use fewer --workers",
}

# how to make each command's problem smaller
_MEMORY_HINTS = {
    "simulate": "a shorter --t-final or a larger --dt takes fewer steps",
    "compare": "a shorter --t-final or larger --dt values take fewer steps",
    "montecarlo": "a smaller --chunk (samples held in memory at once) or a smaller --n",
}


class CommandError(click.ClickException):
    """A failure that is neither a usage error nor shown by click: ``error: ...``, exit 1."""

    def show(self, file: Any = None) -> None:
        """Print ``error: <message>`` on stderr (click's own errors say ``Error:``)."""
        click.echo(f"error: {self.format_message()}", err=True, file=file)


class Interrupted(CommandError):
    """The command was interrupted (Ctrl-C): exit 130, as a shell reports SIGINT."""

    exit_code = 130


def debugging() -> bool:
    """Whether ``--debug`` (or ``SYMDYN_DEBUG=1``) asks for tracebacks instead of messages."""
    ctx = click.get_current_context(silent=True)
    if ctx is not None and ctx.find_root().meta.get(_DEBUG_KEY):
        return True
    return os.environ.get(DEBUG_ENV, "").strip().lower() in ("1", "true", "yes", "on")


def _raised_in_reader(exc: BaseException) -> bool:
    """Whether ``exc`` was raised inside a file parser (its innermost frame is one)."""
    tb = exc.__traceback__
    if tb is None:
        return False
    while tb.tb_next is not None:
        tb = tb.tb_next
    return bool(_READERS.search(Path(tb.tb_frame.f_code.co_filename).as_posix()))


def _is_damaged_data(exc: BaseException) -> bool:
    if isinstance(exc, zipfile.BadZipFile):
        return True
    return isinstance(exc, (KeyError, ValueError, EOFError)) and _raised_in_reader(exc)


def _is_complex(exc: BaseException) -> bool:
    # numpy's and Python's refusals to make a float of a complex number
    return isinstance(exc, (TypeError, ValueError)) and bool(
        re.search(r"\bcomplex\b", str(exc), re.IGNORECASE)
    )


def _describe(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _os_message(exc: OSError) -> str:
    reason = exc.strerror or str(exc) or type(exc).__name__
    names = [str(n) for n in (exc.filename, exc.filename2) if n is not None]
    where = " -> ".join(n for n in names if n not in reason)
    hint = _OS_HINTS.get(exc.errno or 0, "")
    text = f"{where}: {reason}" if where else reason
    return f"{text}; {hint}" if hint else text


def _memory_message(exc: MemoryError, command: str | None) -> str:
    asked = str(exc).strip()
    asked = f" ({asked[0].lower()}{asked[1:]})" if asked else ""
    hint = _MEMORY_HINTS.get(command or "", "make the problem smaller")
    return f"out of memory{asked}; {hint}"


def input_error(exc: Exception) -> click.ClickException:
    """The error a user is shown for ``exc``, raised while a command handled user input.

    ``SymdynError`` and ``ValueError`` are usage errors (exit 2), except a ``ValueError``
    raised by a file parser: a damaged file (exit 1). Anything else as :func:`translate`.
    """
    if isinstance(exc, (SymdynError, ValueError)) and not _is_damaged_data(exc):
        return click.UsageError(str(exc))
    return translate(exc) or CommandError(_describe(exc))


def translate(exc: BaseException, command: str | None = None) -> click.ClickException | None:
    """The click exception a user is shown for ``exc``; None to let ``exc`` through as is.

    None for click's own exceptions, ``SystemExit``, and a broken pipe (which click handles).
    ``command`` (the command's name) picks the hint of a ``MemoryError``.
    """
    if isinstance(exc, (click.ClickException, click.exceptions.Exit, click.Abort, SystemExit)):
        return None
    if isinstance(exc, CampaignInterrupted):
        return Interrupted(str(exc))
    if isinstance(exc, KeyboardInterrupt):
        return Interrupted("interrupted")
    if not isinstance(exc, Exception):
        return None  # GeneratorExit and the like: not the user's business
    if isinstance(exc, SymdynError):
        return click.UsageError(str(exc))
    if isinstance(exc, MemoryError):
        return CommandError(_memory_message(exc, command))
    if _is_damaged_data(exc):
        return CommandError(
            f"a data file could not be read ({_describe(exc)}): it is damaged, or not one "
            "that symdyn wrote; write it again (a campaign: run it again with --resume)"
        )
    if isinstance(exc, OSError):
        return None if exc.errno == errno.EPIPE else CommandError(_os_message(exc))
    if _is_complex(exc):
        return click.UsageError(
            f"a value is complex where a real number is needed ({_describe(exc)}); check the "
            "expressions given (a log or a square root of a negative number)"
        )
    return CommandError(
        f"symdyn failed unexpectedly ({_describe(exc)}); this is a bug in symdyn: run again "
        "as 'symdyn --debug ...' for the traceback, and please report it"
    )


def echo_warnings(caught: list[warnings.WarningMessage]) -> None:
    """Print each distinct warning once, as ``warning: <message>`` on stderr."""
    seen: set[tuple[type[Warning], str]] = set()
    for w in caught:
        key = (w.category, str(w.message))
        if key not in seen:
            seen.add(key)
            click.echo(f"warning: {w.message}", err=True)


@contextmanager
def usage_errors() -> Iterator[None]:
    """The block where a command handles user input: its errors are usage errors (exit 2).

    ``SymdynError`` and ``ValueError`` raised in the block become usage errors
    (:func:`input_error`; a damaged file's is not one); with ``--debug`` they are let through.
    Warnings raised in the block are printed on stderr after it, each distinct one once.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        except (SymdynError, ValueError) as exc:
            if debugging():
                raise
            raise input_error(exc) from None
        finally:
            echo_warnings(caught)


@contextmanager
def _boundary(command: str | None) -> Iterator[None]:
    """Translate what escapes the block (:func:`translate`); print its warnings after it."""
    with warnings.catch_warnings(record=True) as caught:
        try:
            yield
        except BaseException as exc:
            error = None if debugging() else translate(exc, command)
            if error is None:
                raise
            raise error from exc
        finally:
            echo_warnings(caught)


def _guard(command: click.Command) -> None:
    """Run ``command``'s callback (and its sub-commands', for a group) inside the boundary.

    Inside the callback, a usage error gets the command's context from click, so it is
    shown under the command's own usage line.
    """
    callback = command.callback
    if callback is not None and not getattr(callback, _GUARDED, False):

        @functools.wraps(callback)
        def guarded(*args: Any, **kwargs: Any) -> Any:
            with _boundary(command.name):
                return callback(*args, **kwargs)

        setattr(guarded, _GUARDED, True)
        command.callback = guarded
    if isinstance(command, click.Group):
        for sub in command.commands.values():
            _guard(sub)


class SymdynGroup(click.Group):
    """The ``symdyn`` group: every command it holds runs inside the one error boundary.

    Commands added to it (and to the groups added to it) run their callbacks inside the
    boundary; :meth:`invoke` holds a second one around the whole call, for what fails
    outside a callback (parsing, a sub-command added later).
    """

    def add_command(self, cmd: click.Command, name: str | None = None) -> None:
        """Add ``cmd`` (see :meth:`click.Group.add_command`), its callback guarded."""
        _guard(cmd)
        super().add_command(cmd, name)

    def invoke(self, ctx: click.Context) -> Any:
        """Run the command line, its failures translated (:func:`translate`)."""
        ctx.meta[_DEBUG_KEY] = bool(ctx.params.get("debug"))
        try:
            return super().invoke(ctx)
        except BaseException as exc:
            error = None if debugging() else translate(exc, ctx.invoked_subcommand)
            if error is None:
                raise
            raise error from exc


def debug_option() -> Callable[..., Any]:
    """``--debug`` of the group (or ``SYMDYN_DEBUG=1``): tracebacks instead of messages."""
    return click.option(
        "--debug",
        is_flag=True,
        envvar=DEBUG_ENV,
        help=f"Show the traceback of a failure instead of a one-line message (or set "
        f"{DEBUG_ENV}=1).",
    )
