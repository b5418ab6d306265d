"""Progress bars: a widget in Jupyter, a text bar in a terminal, nothing in a pipe or in CI.

:func:`progress_bar` is the one place where symdyn makes a bar (campaigns, code generation,
compilation, ``envelope``, ``compare``). By default (``enabled=None``) a bar is shown only when
somebody is watching (:func:`is_interactive`): in a Jupyter kernel, as tqdm's notebook widget
when ``ipywidgets`` is installed and as tqdm's text bar otherwise; on a terminal, as the text
bar on stderr; never when stderr is a pipe or a file (scripts, pytest) or under CI (the ``CI``
environment variable set, as every CI service does).

This is the choice ``tqdm.auto`` makes, made here so that it is testable and quiet:
``tqdm.auto`` in a kernel without ``ipywidgets`` warns ("IProgress not found") and then
prints the text bar; here the text bar comes without the warning, and ``tqdm.notebook`` is
imported only once ``ipywidgets`` imports. tqdm itself is imported when a bar is made, never at
``import symdyn``.
"""

from __future__ import annotations

import importlib
import os
import sys
import warnings
from collections.abc import Iterable
from typing import Any, TextIO

__all__ = ["in_ci", "in_jupyter", "is_interactive", "progress_bar"]

#: Values of the ``CI`` environment variable that do not mean "running under CI".
_NOT_CI = ("", "0", "false", "no", "off")


def in_jupyter() -> bool:
    """Whether this process is a Jupyter kernel (a notebook, JupyterLab, VS Code, ...).

    True when ``ipykernel`` is imported and IPython's shell has a kernel; IPython is never
    imported by this check (a process that has not loaded it is not a kernel).

    Examples
    --------
    >>> in_jupyter()  # a doctest runs outside any kernel
    False
    """
    if "ipykernel" not in sys.modules:
        return False
    ipython = sys.modules.get("IPython")
    get_ipython = getattr(ipython, "get_ipython", None)
    shell = get_ipython() if callable(get_ipython) else None
    return getattr(shell, "kernel", None) is not None


def in_ci() -> bool:
    """Whether the ``CI`` environment variable says this runs under continuous integration.

    Examples
    --------
    >>> isinstance(in_ci(), bool)  # True on a CI service (``CI=true``), False elsewhere
    True
    """
    return os.environ.get("CI", "").strip().lower() not in _NOT_CI


def is_interactive(file: TextIO | None = None) -> bool:
    """Whether somebody watches: a Jupyter kernel, or ``file`` (default stderr) is a terminal,
    and not under CI (:func:`in_ci`).

    Examples
    --------
    >>> import io
    >>> is_interactive(io.StringIO())  # a buffer is nobody's screen
    False
    """
    if in_ci():
        return False
    if in_jupyter():
        return True
    stream = sys.stderr if file is None else file
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if callable(isatty) else False
    except (OSError, ValueError):  # a closed or detached stream
        return False


def _notebook_bar() -> Any:
    """``tqdm.notebook.tqdm`` when ``ipywidgets`` imports, else None (no warning either way)."""
    with warnings.catch_warnings():  # an optional import's own deprecation noise stays inside
        warnings.simplefilter("ignore")
        try:
            importlib.import_module("ipywidgets")
        except ImportError:
            return None
        from tqdm.notebook import tqdm as notebook_tqdm
    return notebook_tqdm


def progress_bar(
    iterable: Iterable[Any] | None = None,
    *,
    total: float | None = None,
    desc: str | None = None,
    unit: str = "it",
    enabled: bool | None = None,
    delay: float = 0.0,
    initial: float = 0,
    leave: bool = True,
    file: TextIO | None = None,
) -> Any:
    """A tqdm progress bar over ``iterable`` (or one updated by hand up to ``total``).

    Parameters
    ----------
    iterable : iterable, optional
        What to iterate over; without it, call ``update(n)`` on the bar.
    total : float, optional
        The number of steps (default: ``len(iterable)`` where it has one).
    desc : str, optional
        The bar's label, e.g. ``"quadrotor [c]"``.
    unit : str
        What one step is, e.g. ``"sample"``.
    enabled : bool, optional
        True: always a bar; False: never; None (default): only when :func:`is_interactive`.
    delay : float
        Seconds before the bar first shows (a quick task shows none).
    initial : float
        The steps already done (a resumed campaign).
    leave : bool
        Keep the finished bar on screen (False: it is removed when closed).
    file : text stream, optional
        Where the text bar is written; default stderr, and in a Jupyter kernel with
        ``ipywidgets`` the notebook widget instead (an explicit ``file`` always gets text).

    Returns
    -------
    tqdm.tqdm
        A ``tqdm.notebook.tqdm`` widget, a ``tqdm.std.tqdm`` text bar, or a disabled
        ``tqdm.std.tqdm`` that iterates and counts without printing. It is a context manager;
        closing it ends the bar.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> for _ in progress_bar(range(3), desc="models", enabled=True, file=out):
    ...     pass
    >>> "models: 100%" in out.getvalue()
    True
    >>> sum(progress_bar(range(3), enabled=False))  # no bar, the same items
    3
    """
    shown = is_interactive(file) if enabled is None else bool(enabled)
    options = dict(total=total, desc=desc, unit=unit, delay=delay, initial=initial, leave=leave)
    if shown and file is None and in_jupyter():
        widget = _notebook_bar()
        if widget is not None:
            return widget(iterable, disable=False, **options)
    from tqdm.std import tqdm

    stream = sys.stderr if file is None else file
    return tqdm(iterable, disable=not shown, file=stream, dynamic_ncols=True, **options)
