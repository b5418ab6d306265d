"""Printing a result object in the ``--format`` asked for (no formatting of numbers here)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import click

__all__ = ["echo_formatted"]


def echo_formatted(
    result: Any,
    fmt: str,
    symbol_names: Mapping[Any, str] | None = None,
    *,
    allow_nan: bool = False,
) -> None:
    """Print a result object in one of :data:`symdyn.cli._common.FORMATS`.

    ``text``: ``result.to_text()``; ``json``: ``json.dumps(result.to_dict(), indent=2)``;
    ``latex``: ``result.to_latex(symbol_names)``; ``csv``: ``result.to_csv()`` (which ends in
    a newline already). The objects render themselves; a command only picks the format.

    Parameters
    ----------
    result : object
        A ``Linearization``, ``Discretization``, ``Trajectory``, report, ...: anything with
        the methods the format needs.
    fmt : str
        The ``--format`` value.
    symbol_names : mapping of sympy.Symbol to str, optional
        LaTeX names of the symbols in symbolic entries (``Model.latex_names``).
    allow_nan : bool
        Passed to :func:`json.dumps` (the objects write ``None`` for NaN themselves).
    """
    if fmt == "json":
        click.echo(json.dumps(result.to_dict(), indent=2, allow_nan=allow_nan))
    elif fmt == "latex":
        click.echo(result.to_latex(symbol_names))
    elif fmt == "csv":
        click.echo(result.to_csv(), nl=False)
    else:
        click.echo(result.to_text())
