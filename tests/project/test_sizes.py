"""No module over 500 lines, no function over 80 lines of code (issue 12, "Done when").

An AST walk over every module of ``symdyn``. A module's size is its line count, docstrings and
comments included (what a reader scrolls through). A function's size is counted from its first
statement after the docstring to its last line (``end_lineno``), so comments and blank lines
inside the body count and the signature and docstring do not; a nested function or class counts
in its parent too, as a reader of the parent reads it. Methods are functions.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "symdyn"

#: The most lines a module may have (the issue's "~500").
MAX_MODULE_LINES = 500
#: The most lines of code a function may have.
MAX_FUNCTION_LINES = 80

#: Modules exempt from both limits, each with why (none today). An entry is a decision to
#: record, not a way to make the test pass: say why the module cannot be split.
ALLOWANCES: dict[str, str] = {}


def module_paths() -> list[Path]:
    """Every ``.py`` file of the package, sorted."""
    return sorted(PACKAGE.rglob("*.py"))


def _name(path: Path) -> str:
    return path.relative_to(PACKAGE.parent).as_posix()


def _functions(tree: ast.AST) -> Iterator[ast.FunctionDef | ast.AsyncFunctionDef]:
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


def _has_docstring(body: list[ast.stmt]) -> bool:
    first = body[0]
    return (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    )


def code_lines(function: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from the first statement after the docstring to the function's last line."""
    body = function.body[1:] if _has_docstring(function.body) else function.body
    if not body:  # a docstring and nothing else (an abstract method, a protocol)
        return 0
    assert function.end_lineno is not None
    return function.end_lineno - body[0].lineno + 1


def oversized(path: Path, name: str) -> list[str]:
    """What in the module at ``path`` (shown as ``name``) is over the limits, one line each."""
    text = path.read_text(encoding="utf-8")
    found = []
    lines = len(text.splitlines())
    if lines > MAX_MODULE_LINES:
        found.append(f"{name}: {lines} lines (at most {MAX_MODULE_LINES})")
    for function in _functions(ast.parse(text, str(path))):
        size = code_lines(function)
        if size > MAX_FUNCTION_LINES:
            found.append(
                f"{name}:{function.lineno} {function.name}: {size} lines of code "
                f"(at most {MAX_FUNCTION_LINES})"
            )
    return found


def test_the_allowances_name_existing_modules():
    missing = sorted(name for name in ALLOWANCES if not (PACKAGE.parent / name).is_file())
    assert not missing, f"allowances for modules that do not exist (remove them): {missing}"


def test_no_module_or_function_is_too_long():
    found = [
        line
        for path in module_paths()
        if _name(path) not in ALLOWANCES
        for line in oversized(path, _name(path))
    ]
    assert not found, (
        "split these into cohesive modules / smaller functions (STYLE.md: one file per "
        "concept):\n  " + "\n  ".join(found)
    )


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ('def f():\n    """Doc.\n\n    More.\n    """\n    a = 1\n\n    return a\n', 3),
        ("def f():\n    a = 1\n    return a\n", 2),
        ('def f():\n    """Only a docstring."""\n', 0),
        ("def f():\n    def g():\n        return 1\n    return g\n", 3),
        ("class C:\n    def m(self):\n        a = 1\n        # why\n        return a\n", 3),
    ],
)
def test_code_lines_counts_from_the_first_statement_after_the_docstring(source, expected):
    function = next(_functions(ast.parse(source)))
    assert code_lines(function) == expected


def test_the_walk_reports_a_long_module_and_a_long_function(tmp_path):
    path = tmp_path / "long.py"
    body = "".join(f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES + 1))
    path.write_text("def f():\n" + body, encoding="utf-8")
    assert oversized(path, "long.py") == [
        f"long.py:1 f: {MAX_FUNCTION_LINES + 1} lines of code (at most {MAX_FUNCTION_LINES})"
    ]
    path.write_text("x = 1\n" * (MAX_MODULE_LINES + 1), encoding="utf-8")
    assert oversized(path, "long.py") == [
        f"long.py: {MAX_MODULE_LINES + 1} lines (at most {MAX_MODULE_LINES})"
    ]
    path.write_text("x = 1\n" * MAX_MODULE_LINES, encoding="utf-8")
    assert oversized(path, "long.py") == []
