"""The command-line vocabulary: each shared flag's spellings, metavar and meaning, declared once.

Every command builds its shared options from this table (the factories of
:mod:`symdyn.cli._common`), ``symdyn --help`` prints it (:func:`vocabulary_text`) and the
README's "Command-line vocabulary" section is :func:`vocabulary_markdown`;
tests/cli/test_cli_vocabulary.py walks every command's parameters against it.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

__all__ = ["FORMATS", "VOCABULARY", "Flag", "flag_help", "vocabulary_markdown", "vocabulary_text"]

#: The output formats a command may offer (each offers the subset it can print).
FORMATS = ("text", "json", "latex", "csv")


@dataclass(frozen=True)
class Flag:
    """One word of the command-line vocabulary: its spellings, its metavar, its meaning.

    A flag whose meaning ends in "Repeatable." repeats in every command; one given once
    elsewhere repeats only in the commands ``repeatable_in`` names (its meaning says which).
    An on/off flag names its off spelling in ``negation`` (``--no-progress``).
    """

    names: tuple[str, ...]
    metavar: str | None
    meaning: str
    repeatable_in: tuple[str, ...] = ()
    negation: str | None = None

    def repeatable(self, command: str) -> bool:
        """Whether the flag may be given more than once in ``command`` (e.g. ``"compare"``)."""
        return self.meaning.endswith("Repeatable.") or command in self.repeatable_in

    @property
    def usage(self) -> str:
        spellings = (*self.names, self.negation) if self.negation else self.names
        return "/".join(spellings) + (f" {self.metavar}" if self.metavar else "")


VOCABULARY: tuple[Flag, ...] = (
    Flag(("--at",), "NAME",
         "A named operating point of the model (e.g. hover): the values of the states and "
         "inputs not given."),
    Flag(("--x0",), "NAME=VALUE",
         "A state's value (the initial state where the command simulates); states not given "
         "take --at's values, or 0. Repeatable."),
    Flag(("--u",), "NAME=VALUE",
         "An input's value: a number, or where the command simulates a law in t, the states "
         "and the parameters; inputs not given take --at's values, or 0. Repeatable."),
    Flag(("--param",), "NAME=VALUE",
         "A parameter's value; the others keep the model's defaults. Repeatable."),
    Flag(("-o", "--option"), "KEY=VALUE",
         "A build option of the model (VALUE read as JSON when it parses, else as text). "
         "Repeatable."),
    Flag(("--dt",), "DT",
         "A time step in seconds (> 0); where the command simulates, it must divide "
         "--t-final. Given once, except in compare, which takes several (repeatable).",
         repeatable_in=("compare",)),
    Flag(("--method",), "NAME",
         "A method by name: the integrator where the command simulates, the "
         "discretisation in discretize. Given once, except in compare, which takes several "
         "(repeatable).",
         repeatable_in=("compare",)),
    Flag(("--format",), "FORMAT",
         "What is printed: " + ", ".join(FORMATS[:-1]) + " or " + FORMATS[-1]
         + "; each command offers those it can print."),
    Flag(("--out",), "PATH",
         "Where the results are written; created when missing (a folder, or a file's "
         "folder)."),
    Flag(("--plot",), "PATH",
         "Where a figure is written, a .png, .pdf or .svg file; its folder is created when "
         "missing (as --out's)."),
    Flag(("--force",), None,
         "Replace an existing output: without it an existing output file is refused; in an "
         "output folder (generate, pipeline, montecarlo run) only what symdyn wrote there, "
         "never another file."),
    Flag(("--progress",), None,
         "Show a progress bar (default: on a terminal or in Jupyter only, never under CI).",
         negation="--no-progress"),
)  # fmt: skip
"""What each shared flag means, in every command (``symdyn --help``, the README's table)."""

_BY_NAME = {flag.names[-1]: flag for flag in VOCABULARY}


def vocabulary_text(width: int = 78) -> str:
    """The vocabulary as ``symdyn --help`` shows it (a click ``\\b`` block, pre-wrapped)."""
    column = max(len(flag.usage) for flag in VOCABULARY) + 4
    lines = ["Command-line vocabulary: each shared flag means the same in every command.", "",
             "\b"]  # fmt: skip
    for flag in VOCABULARY:
        wrapped = textwrap.wrap(flag.meaning, width - column)
        lines.append(f"  {flag.usage.ljust(column - 2)}{wrapped[0]}")
        lines += [" " * column + more for more in wrapped[1:]]
    return "\n".join(lines)


def vocabulary_markdown() -> str:
    """The vocabulary as the README's table (tests/cli/test_cli_vocabulary.py keeps them equal)."""
    rows = ["| flag | meaning |", "|---|---|"]
    rows += [f"| `{flag.usage}` | {flag.meaning} |" for flag in VOCABULARY]
    return "\n".join(rows) + "\n"


def flag_help(name: str, extra: str = "") -> str:
    """The help of the option ``name`` (e.g. ``"--dt"``): its meaning, then ``extra``, the
    command's own sentence."""
    meaning = _BY_NAME[name].meaning
    return f"{meaning} {extra}" if extra else meaning
