"""Close-match suggestions for unknown names: "did you mean 'quadrotor'?".

One rule for every "unknown X" error in symdyn (models, operating points, events, states,
inputs, parameters, methods, targets, spec keys, ...), so that a typo is answered with what
was meant, the same way everywhere.

The rule: :func:`difflib.get_close_matches` with :data:`CUTOFF` (0.6, difflib's own default:
a similarity ratio of at least 0.6, i.e. roughly one typo in a five-letter name) and at most
:data:`MAX_SUGGESTIONS` (3) matches, best first. Matching ignores case, and a name that
differs from a choice only in case is suggested first (``'Quadrotor'`` -> ``'quadrotor'``).
A name with no close match gets no suggestion (the callers list the valid names instead).

This module imports nothing from symdyn, so that :mod:`symdyn.errors` can use it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["CUTOFF", "MAX_SUGGESTIONS", "close_matches", "did_you_mean", "unknown", "with_hint"]

#: The least :class:`difflib.SequenceMatcher` ratio of a suggestion (difflib's default).
CUTOFF = 0.6

#: The most suggestions one name gets.
MAX_SUGGESTIONS = 3

#: Up to this many valid names, :func:`unknown` lists them all (sorted).
_LIST_AT_MOST = 12


def close_matches(name: str, choices: Iterable[str]) -> list[str]:
    """The choices close to ``name``, best first (at most :data:`MAX_SUGGESTIONS`).

    Parameters
    ----------
    name : str
        The name that was given and is not one of ``choices``.
    choices : iterable of str
        The valid names.

    Returns
    -------
    list of str
        Choices whose similarity to ``name`` (ignoring case) is at least :data:`CUTOFF`,
        a choice equal to ``name`` but for case first; empty if none is close.

    Examples
    --------
    >>> close_matches("quadrotr", ["quadrotor", "pendulum", "reentry"])
    ['quadrotor']
    >>> close_matches("xyz", ["quadrotor", "pendulum"])
    []
    """
    name = str(name)
    by_folded: dict[str, str] = {}
    for choice in choices:
        by_folded.setdefault(str(choice).casefold(), str(choice))
    folded = name.casefold()
    found = difflib.get_close_matches(folded, list(by_folded), n=MAX_SUGGESTIONS, cutoff=CUTOFF)
    if folded in by_folded and folded not in found:  # only the case differs: always close
        found = [folded, *found][:MAX_SUGGESTIONS]
    return [by_folded[f] for f in found if by_folded[f] != name]


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """The suggestion for ``name``: ``"did you mean 'a'?"``, or ``""`` when none is close.

    Parameters
    ----------
    name : str
        The unknown name.
    choices : iterable of str
        The valid names.

    Returns
    -------
    str
        ``"did you mean 'a'?"``, ``"did you mean 'a' or 'b'?"``,
        ``"did you mean 'a', 'b' or 'c'?"``, or ``""``.

    Examples
    --------
    >>> did_you_mean("quadrotr", ["quadrotor", "pendulum"])
    "did you mean 'quadrotor'?"
    >>> did_you_mean("rk", ["rk2", "rk4", "euler"])
    "did you mean 'rk4' or 'rk2'?"
    >>> did_you_mean("xyz", ["quadrotor"])
    ''
    """
    found = [repr(c) for c in close_matches(name, choices)]
    if not found:
        return ""
    listed = found[0] if len(found) == 1 else f"{', '.join(found[:-1])} or {found[-1]}"
    return f"did you mean {listed}?"


def with_hint(message: str, names: str | Iterable[str], choices: Iterable[str]) -> str:
    """``message`` with the suggestion for each unknown name appended (``"...; did you mean"``).

    Parameters
    ----------
    message : str
        The error message as it is (it says what is unknown and, usually, what is valid).
    names : str or iterable of str
        The unknown name, or several.
    choices : iterable of str
        The valid names.

    Returns
    -------
    str
        ``message`` unchanged when no name has a close match; else ``message`` followed by
        ``"; did you mean 'a'?"`` (one name) or ``"; did you mean 'a' for 'x', 'b' for 'y'?"``
        (several, each with its best match).

    Examples
    --------
    >>> with_hint("unknown target 'pyton'; targets are c, python", "pyton", ["c", "python"])
    "unknown target 'pyton'; targets are c, python; did you mean 'python'?"
    >>> with_hint("no parameters 'mm', 'gg'", ["mm", "gg"], ["m", "g", "l"])
    "no parameters 'mm', 'gg'; did you mean 'm' for 'mm', 'g' for 'gg'?"
    """
    choices = [str(c) for c in choices]
    given = [names] if isinstance(names, str) else [str(n) for n in names]
    if len(given) == 1:
        tail = did_you_mean(given[0], choices)
    else:
        pairs = [(close_matches(n, choices), n) for n in given]
        each = [f"{found[0]!r} for {n!r}" for found, n in pairs if found]
        tail = f"did you mean {', '.join(each)}?" if each else ""
    return f"{message}; {tail}" if tail else message


def unknown(kind: str, name: str, choices: Iterable[str]) -> str:
    """The whole message for an unknown ``kind`` named ``name``, with suggestion and list.

    Parameters
    ----------
    kind : str
        What ``name`` should have named (``"model"``, ``"integration method"``, ...).
    name : str
        The unknown name.
    choices : iterable of str
        The valid names; listed (sorted) when there are at most 12.

    Returns
    -------
    str
        ``"unknown <kind> '<name>'; did you mean 'a'? valid are: a, b"`` (each part only
        when it has something to say).

    Examples
    --------
    >>> unknown("backend", "numpi", ["numpy", "c"])
    "unknown backend 'numpi'; did you mean 'numpy'? valid are: c, numpy"
    >>> unknown("backend", "x", [])
    "unknown backend 'x'; there are none"
    """
    choices = [str(c) for c in choices]
    head = f"unknown {kind} {name!r}"
    if not choices:
        return f"{head}; there are none"
    listed = f"valid are: {', '.join(sorted(choices))}" if len(choices) <= _LIST_AT_MOST else ""
    rest = " ".join(p for p in (did_you_mean(name, choices), listed) if p)
    return f"{head}; {rest}" if rest else head
