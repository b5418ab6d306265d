"""One command-line vocabulary (:data:`symdyn.cli._common.VOCABULARY`).

Every command's click parameters (through the groups, recursively) are walked: a flag that
the table names has the table's spellings, metavar and meaning (its help starts with the
meaning; a command may add a sentence) wherever it appears. The table is printed by
``symdyn --help`` and is the README's "Command-line vocabulary" table, word for word.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from symdyn.cli import main
from symdyn.cli._common import FORMATS, VOCABULARY, Flag, vocabulary_markdown

README = Path(__file__).resolve().parents[2] / "README.md"
BY_SPELLING = {name: flag for flag in VOCABULARY for name in flag.names}


def commands(
    group: click.Group = main, path: str = "symdyn"
) -> Iterator[tuple[str, click.Command]]:
    """(``symdyn montecarlo run``, its command) for every command, through nested groups."""
    for name, command in group.commands.items():
        where = f"{path} {name}"
        if isinstance(command, click.Group):
            yield from commands(command, where)
        else:
            yield where, command


def shared_options() -> list[tuple[str, click.Option, Flag]]:
    found = []
    for where, command in commands():
        for param in command.params:
            if not isinstance(param, click.Option) or param.hidden:
                continue
            flags = {BY_SPELLING[o] for o in param.opts + param.secondary_opts if o in BY_SPELLING}
            assert len(flags) <= 1, f"{where}: {param.opts} mixes words of the vocabulary"
            if flags:
                found.append((where, param, flags.pop()))
    return found


SHARED = shared_options()


def test_the_walk_finds_every_command_and_flag() -> None:
    names = {where for where, _ in commands()}
    assert {"symdyn linearize", "symdyn montecarlo run", "symdyn montecarlo report"} <= names
    used = {flag.names for _, _, flag in SHARED}
    assert used == {flag.names for flag in VOCABULARY}, "a word of the table no command uses"


@pytest.mark.parametrize(
    ("where", "param", "flag"), SHARED, ids=[f"{w[7:]} {p.opts[-1]}" for w, p, _ in SHARED]
)
def test_a_shared_flag_means_the_same_everywhere(
    where: str, param: click.Option, flag: Flag
) -> None:
    assert tuple(param.opts) == flag.names, f"{where}: spelled {param.opts}"
    assert (param.help or "").startswith(flag.meaning), f"{where} {flag.names}: {param.help!r}"
    if flag.names == ("--format",):  # a subset of the formats, shown as the choices
        assert isinstance(param.type, click.Choice) and flag.metavar == "FORMAT"
        assert set(param.type.choices) <= set(FORMATS), f"{where}: {param.type.choices}"
        assert param.default == param.type.choices[0]
    elif param.is_flag:
        assert flag.metavar is None
        negations = (flag.negation,) if flag.negation else ()
        assert tuple(param.secondary_opts) == negations, f"{where}: {param.secondary_opts}"
    else:
        assert param.metavar == flag.metavar, f"{where} {flag.names}: {param.metavar!r}"
    repeatable = flag.repeatable(where.removeprefix("symdyn "))
    assert param.multiple == repeatable, f"{where} {flag.names}: multiple={param.multiple}"


def test_a_flag_repeatable_in_some_commands_says_which() -> None:
    # --dt and --method: once in simulate and discretize, several in compare
    used = {(where.removeprefix("symdyn "), flag.names) for where, _, flag in SHARED}
    for flag in VOCABULARY:
        assert not (flag.repeatable_in and flag.meaning.endswith("Repeatable.")), flag.names
        for command in flag.repeatable_in:
            assert f"except in {command}, which takes several (repeatable)" in flag.meaning
            assert (command, flag.names) in used, f"no {command} {flag.names[-1]}"
    by_name = {flag.names[-1]: flag for flag in VOCABULARY}
    assert by_name["--dt"].repeatable_in == by_name["--method"].repeatable_in == ("compare",)


def test_old_spellings_are_hidden() -> None:
    old = {"--x": "--x0", "--methods": "--method"}
    seen = set()
    for where, command in commands():
        for param in command.params:
            for spelling in set(old) & set(getattr(param, "opts", ())):
                assert param.hidden, f"{where}: {spelling} is a deprecated alias of {old[spelling]}"
                seen.add(spelling)
    assert seen == set(old), "an old spelling no command accepts any more"


def test_symdyn_help_prints_the_table() -> None:
    result = CliRunner().invoke(main, ["--help"])
    assert result.exit_code == 0
    text = " ".join(result.output.split())
    for flag in VOCABULARY:
        assert f"{flag.usage} {flag.meaning}" in text


def test_the_readme_table_is_the_vocabulary() -> None:
    readme = README.read_text(encoding="utf-8")
    section = re.search(r"^### Command-line vocabulary\n(.*?)^#", readme, re.M | re.S)
    assert section, "README.md has no 'Command-line vocabulary' section"
    table = [line for line in section.group(1).splitlines() if line.startswith("|")]
    assert "\n".join(table) + "\n" == vocabulary_markdown(), (
        "README's table differs from symdyn.cli._common.VOCABULARY; paste "
        "symdyn.cli._common.vocabulary_markdown() into it"
    )


PROGRESS_COMMANDS = ("envelope", "generate", "montecarlo run", "compare")


@pytest.mark.parametrize("where", PROGRESS_COMMANDS)
def test_progress_is_the_vocabulary_word_and_decided_by_symdyn_by_default(where: str) -> None:
    (command,) = [c for w, c in commands() if w == f"symdyn {where}"]
    (param,) = [p for p in command.params if "--progress" in getattr(p, "opts", ())]
    assert param.name == "progress" and param.default is None
    assert param.secondary_opts == ["--no-progress"]
    result = CliRunner().invoke(main, [*where.split(), "--help"])
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert "--progress / --no-progress" in text
    assert (
        "Show a progress bar (default: on a terminal or in Jupyter only, never under CI)." in text
    )
