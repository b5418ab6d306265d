"""Startup: ``import symdyn`` and each command import only what they use (issue 14, item 3).

What a command imports is read from ``sys.modules`` in a fresh interpreter, never from a
clock (startup times are measured side by side in benchmarks/bench_startup.py). The lazy
re-exports of the package (PEP 562) and the lazy command table of the command line are checked
against what they stand for: the ``TYPE_CHECKING`` imports static tools read, the objects of
the defining modules, and each command's own help.

Reference: ``sys.modules`` of a child interpreter; each command's own short help
(``click.Command.get_short_help_str``).
"""

from __future__ import annotations

import ast
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import symdyn
from symdyn.cli import COMMANDS, main

ROOT = Path(__file__).resolve().parents[2]

#: The libraries that make a start slow (each costs more than numpy does to import).
HEAVY = ("sympy", "scipy", "casadi", "matplotlib", "control", "jinja2")

_MARK = "MODULES:"


def modules_after(code: str) -> set[str]:
    """The names in ``sys.modules`` after a fresh interpreter runs ``code``."""
    script = f"{code}\nimport json, sys\nprint({_MARK!r} + json.dumps(sorted(sys.modules)))"
    env = {**os.environ, "COLUMNS": "80"}
    env.pop("SYMDYN_DEBUG", None)
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=ROOT
    )
    assert done.returncode == 0, done.stderr
    line = next(line for line in done.stdout.splitlines() if line.startswith(_MARK))
    return set(json.loads(line.removeprefix(_MARK)))


def command_line(*args: str) -> str:
    """Code that runs ``symdyn ARGS`` in-process (``--help`` returns instead of exiting)."""
    return f"from symdyn.cli import main\nmain({list(args)!r}, standalone_mode=False)"


def test_import_symdyn_imports_no_stage_and_no_heavy_library():
    imported = modules_after("import symdyn")
    assert not imported & {*HEAVY, "numpy"}
    assert "symdyn.model.model" not in imported


@pytest.mark.parametrize("args", [["--help"], ["-h"], ["--version"], ["-V"]])
def test_help_and_version_import_no_heavy_library(args):
    imported = modules_after(command_line(*args))
    assert not imported & {*HEAVY, "numpy"}
    assert not {name for name in imported if name.startswith("symdyn.cli.") and "_cmd" in name}


@pytest.mark.parametrize(
    ("args", "needs"),
    [
        (["models"], ()),
        (["models", "--format", "json"], ()),
        (["show", "--help"], ()),
        (["linearize", "--help"], ()),
        (["show", "quadrotor"], ("sympy",)),  # a model is sympy expressions
    ],
)
def test_a_command_imports_only_what_it_uses(args, needs):
    imported = modules_after(command_line(*args))
    assert imported & set(HEAVY) == set(needs)


def test_the_lazy_commands_are_the_commands():
    for name, spec in COMMANDS.items():
        module = importlib.import_module(spec.module, "symdyn.cli")
        assert main.commands[name] is getattr(module, spec.attribute)
        assert main.commands[name].name == name
    assert sorted(main.commands) == sorted(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_listed_summary_is_the_commands_own_help(name):
    """``--help`` lists a command by its summary: the line click makes from its help."""
    command = main.commands[name]
    for limit in (20, 45, 62, 74, 200):  # the truncation point moves with the width
        expected = command.get_short_help_str(limit)
        assert COMMANDS[name].short_help(name, limit) == expected, (
            f"the summary of {name!r} in symdyn/cli/__init__.py (COMMANDS) is not the first "
            f"paragraph of its help: copy it from the command's docstring (limit {limit})"
        )


def _help(first: str = "") -> str:
    """``symdyn --help`` of a fresh interpreter that runs ``first`` before it."""
    code = f"{first}\nfrom symdyn.cli import main\nmain(['--help'], prog_name='symdyn')"
    env = {**os.environ, "COLUMNS": "80"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_help_lists_the_same_lines_without_importing_the_commands():
    """``symdyn --help`` with no command imported equals the help with all of them imported."""
    loaded = _help("from symdyn.cli import main\ndict(main.commands.items())")
    assert "Commands:" in loaded and "simulate" in loaded
    assert _help() == loaded


def test_version_prints_the_installed_version():
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0
    assert result.output == f"symdyn, version {symdyn.__version__}\n"


def test_an_unknown_command_is_suggested_without_importing_them():
    imported_code = (
        "from symdyn.cli import main\n"
        "try:\n    main(['shwo'], standalone_mode=False)\n"
        "except Exception as exc:\n    print(exc)\n"
    )
    imported = modules_after(imported_code)
    assert not imported & set(HEAVY)


# ------------------------------------------------------------------- lazy re-exports


def _type_checking_imports() -> set[tuple[str, str]]:
    """(module, name) of every ``from .module import name as name`` under TYPE_CHECKING."""
    tree = ast.parse(Path(symdyn.__file__).read_text(encoding="utf-8"))
    block = next(
        node
        for node in tree.body
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING"
    )
    pairs = set()
    for node in block.body:
        assert isinstance(node, ast.ImportFrom), ast.dump(node)
        for alias in node.names:
            assert alias.asname == alias.name  # the explicit re-export form
            pairs.add(("." * node.level + (node.module or ""), alias.name))
    return pairs


def test_the_lazy_table_is_what_static_tools_see():
    table = {(module, name) for module, names in symdyn._EXPORTS.items() for name in names}
    assert table == _type_checking_imports()
    assert {name for _, name in table} == set(symdyn.__all__)


def test_every_reexport_is_the_defining_modules_object():
    for module, names in symdyn._EXPORTS.items():
        defining = importlib.import_module(module, "symdyn")
        for name in names:
            assert getattr(symdyn, name) is getattr(defining, name), name


def test_dir_lists_every_public_name_before_its_import():
    assert modules_after("import symdyn\nassert set(symdyn.__all__) <= set(dir(symdyn))")


def test_from_import_and_submodules_resolve_on_first_use():
    code = (
        "import symdyn\n"
        "from symdyn import Model, simulate\n"
        "assert Model is symdyn.model.model.Model and simulate.__module__.startswith('symdyn')\n"
        "assert symdyn.linear.__name__ == 'symdyn.linear'\n"
    )
    assert "symdyn.model.model" in modules_after(code)


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="'symdyn' has no attribute 'no_such_name'"):
        symdyn.no_such_name  # noqa: B018
    assert not hasattr(symdyn, "no_such_name")
