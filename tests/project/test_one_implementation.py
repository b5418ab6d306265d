"""One of each: symdyn checks output folders in one place and parses NAME=VALUE in one place.

A scan of the package's source: ``os.access`` / ``W_OK`` only in :mod:`symdyn.files`
(:func:`~symdyn.files.writable_folder`), and splitting text at ``=`` (``.partition("=")``,
``.split("=", 1)`` and their right-hand twins) only in :mod:`symdyn.cli._common`
(:func:`~symdyn.cli._common.key_values`).
"""

from __future__ import annotations

import ast
from collections.abc import Callable
from pathlib import Path

import pytest

import symdyn

PACKAGE = Path(symdyn.__file__).parent
FOLDER_CHECK = PACKAGE / "files.py"
PARSER = PACKAGE / "cli" / "_common.py"


def _sources() -> list[tuple[Path, ast.Module]]:
    return [(path, ast.parse(path.read_text(encoding="utf-8"))) for path in PACKAGE.rglob("*.py")]


def _where(path: Path, node: ast.AST) -> str:
    return f"{path.relative_to(PACKAGE.parent)}:{getattr(node, 'lineno', '?')}"


def _access_checks(tree: ast.Module) -> list[ast.AST]:
    found: list[ast.AST] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in ("access", "W_OK"):
            found.append(node)
        elif isinstance(node, ast.Name) and node.id == "W_OK":  # from os import W_OK
            found.append(node)
        elif isinstance(node, ast.ImportFrom) and node.module == "os":
            found += [node for alias in node.names if alias.name in ("access", "W_OK")]
    return found


def _splits_at_equals(tree: ast.Module) -> list[ast.AST]:
    found: list[ast.AST] = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
            continue
        first = node.args[0] if node.args else None
        at_equals = isinstance(first, ast.Constant) and first.value == "="
        if at_equals and node.func.attr in ("partition", "rpartition", "split", "rsplit"):
            found.append(node)
    return found


def test_the_scans_find_what_they_look_for() -> None:
    # guards against a scan that finds nothing anywhere
    assert _access_checks(ast.parse(FOLDER_CHECK.read_text(encoding="utf-8")))
    assert _splits_at_equals(ast.parse(PARSER.read_text(encoding="utf-8")))
    sample = ast.parse('import os\nos.access(p, os.W_OK)\nk, _, v = s.partition("=")\n'
                       'a, b = s.split("=", 1)\nfrom os import W_OK\n')  # fmt: skip
    assert len(_access_checks(sample)) == 3 and len(_splits_at_equals(sample)) == 2


@pytest.mark.parametrize(
    ("scan", "home", "use"),
    [
        (_access_checks, FOLDER_CHECK,
         "symdyn.files.writable_folder / writable_file (the CLI: symdyn.cli._common."
         "output_folder / output_file), not os.access"),
        (_splits_at_equals, PARSER,
         "symdyn.cli._common.key_values(converter) for NAME=VALUE options, not a split at '='"),
    ],
    ids=["writable-folder-check", "key-value-parser"],
)  # fmt: skip
def test_one_implementation(
    scan: Callable[[ast.Module], list[ast.AST]], home: Path, use: str
) -> None:
    copies = [
        _where(path, node) for path, tree in _sources() if path != home for node in scan(tree)
    ]
    assert copies == [], f"use {use}: {copies}"
