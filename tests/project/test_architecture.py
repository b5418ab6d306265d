"""The import graph of ``symdyn`` has no cycles (issue 12, "one spine").

An AST walk over every module of the package, imports inside functions and classes included
(a function-level import hides a cycle from the interpreter, not from the design), ``if
TYPE_CHECKING:`` blocks excluded (annotations only). Edges:

- ``import a.b.c`` and ``from a.b.c import name``: to the module ``a.b.c``; ``from a.b import
  c`` where ``c`` is a submodule: to ``a.b.c`` only (it runs ``a/b/__init__`` first, as every
  submodule import does; that implicit parent edge is not drawn, or every package re-exporting
  its submodules would be a cycle);
- ``from a.b import name`` where ``name`` is not a submodule: to the package ``a.b`` (its
  ``__init__``); a submodule reaching its own package that way is a cycle exactly when the
  ``__init__`` imports the submodule back, which the strongly connected components find.

Relative imports are resolved against the importing module (a package's ``__init__`` is the
package itself).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "symdyn"


def module_files(root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under the package folder ``root``."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if all(part.isidentifier() for part in parts):
            modules[".".join(parts)] = path
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(node: ast.AST) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import statement under ``node``, at any depth, outside ``if TYPE_CHECKING:``."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child
        elif isinstance(child, ast.If) and _is_type_checking(child.test):
            for other in child.orelse:  # the ``else:`` branch runs
                if isinstance(other, (ast.Import, ast.ImportFrom)):
                    yield other
                yield from _imports(other)
        else:
            yield from _imports(child)


def _absolute(module: str, is_package: bool, level: int, name: str | None) -> str:
    if level == 0:
        return name or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, *([name] if name else [])])


def import_graph(modules: Mapping[str, Path]) -> dict[str, set[str]]:
    """Module -> the modules of ``modules`` it imports (see the module docstring)."""
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for module, path in modules.items():
        is_package = path.name == "__init__.py"
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                source = _absolute(module, is_package, node.level, node.module)
                for alias in node.names:
                    submodule = f"{source}.{alias.name}"
                    targets.append(submodule if submodule in modules else source)
            for target in targets:
                # ``import a.b.c`` of a name that is not a module file: its nearest package
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != module:
                    graph[module].add(target)
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def _describe(component: list[str], graph: Mapping[str, set[str]]) -> str:
    members = set(component)
    edges = [f"    {a} -> {b}" for a in component for b in sorted(graph[a] & members)]
    return f"  {' <-> '.join(component)}\n" + "\n".join(edges)


def test_symdyn_has_no_import_cycles():
    graph = import_graph(module_files(PACKAGE))
    found = cycles(graph)
    assert not found, "import cycles in symdyn:\n" + "\n".join(
        _describe(component, graph) for component in found
    )


#: What a model is made of: these declare, the model (and what is above it) evaluates.
DECLARATIONS = (
    "symdyn.model.constraints", "symdyn.model.events", "symdyn.model.variables",
    "symdyn.physics.eom", "symdyn.physics.rigid_body",
)  # fmt: skip


@pytest.mark.parametrize("name", DECLARATIONS)
def test_declarations_do_not_depend_on_the_model(name):
    """Not even inside a function or through another module (annotations only, if any)."""
    graph = import_graph(module_files(PACKAGE))
    seen, todo = set(), [name]
    while todo:
        for target in graph[todo.pop()] - seen:
            seen.add(target)
            todo.append(target)
    assert "symdyn.model.model" not in seen
    assert "symdyn" not in seen  # the package's __init__ imports the model


#: The stages, lowest first. A module may import its own stage and the stages before it,
#: never one after it. ``foundation`` is the handful of top-level modules every stage uses
#: (errors, validators, files, budgets, tables); ``app`` is what ties the stages together
#: (the package's re-exports, the pipeline, the command line).
STAGES = (
    ("foundation", ("symdyn.errors", "symdyn.checks", "symdyn.files", "symdyn._budget",
                    "symdyn._version", "symdyn.tables", "symdyn.progress", "symdyn.suggest",
                    "symdyn.html_tables", "symdyn.optional")),
    ("model", ("symdyn.model",)),
    ("physics", ("symdyn.physics",)),
    ("numeric", ("symdyn.numeric",)),
    ("linear", ("symdyn.linear",)),
    ("simulation", ("symdyn.simulation",)),
    ("interop", ("symdyn.interop",)),
    ("estimation", ("symdyn.estimation",)),
    ("codegen", ("symdyn.codegen",)),
    ("compiled", ("symdyn.compiled",)),
    ("montecarlo", ("symdyn.montecarlo",)),
    ("app", ("symdyn", "symdyn.__main__", "symdyn.pipeline", "symdyn.cli")),
)  # fmt: skip


def stage_of(module: str) -> int:
    """The rank in :data:`STAGES` of ``module`` (the longest matching prefix)."""
    best, rank = "", None
    for index, (_, prefixes) in enumerate(STAGES):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > len(best):
                best, rank = prefix, index
    if rank is None:
        raise AssertionError(f"{module} belongs to no stage: add it to STAGES")
    return rank


def upward_imports(graph: Mapping[str, set[str]]) -> list[str]:
    """``a -> b`` for every import of a later stage."""
    return sorted(
        f"{a} ({STAGES[stage_of(a)][0]}) -> {b} ({STAGES[stage_of(b)][0]})"
        for a, targets in graph.items()
        for b in targets
        if stage_of(b) > stage_of(a)
    )


def test_every_module_belongs_to_a_stage():
    for module in module_files(PACKAGE):
        stage_of(module)


def test_no_module_imports_a_later_stage():
    found = upward_imports(import_graph(module_files(PACKAGE)))
    assert not found, "imports of a later stage:\n  " + "\n  ".join(found)


def test_the_upward_import_check_catches_one(tmp_path):
    root = (
        _package(
            tmp_path,
            {
                "symdyn/__init__.py": "",
                "symdyn/errors.py": "",
                "symdyn/model/__init__.py": "",
                "symdyn/model/model.py": "def f():\n    from ..linear.linearize import g\n",
                "symdyn/linear/__init__.py": "",
                "symdyn/linear/linearize.py": "from ..model.model import f\n",
            },
        ).parent
        / "symdyn"
    )
    found = upward_imports(import_graph(module_files(root)))
    assert found == ["symdyn.model.model (model) -> symdyn.linear.linearize (linear)"]


def _package(root: Path, files: Mapping[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root / "pkg"


@pytest.mark.parametrize(
    ("files", "expected"),
    [
        pytest.param(  # a function-level import closes the loop
            {
                "pkg/__init__.py": "",
                "pkg/a.py": "from .b import g\n",
                "pkg/b.py": "def g():\n    from pkg.a import f\n",
            },
            [["pkg.a", "pkg.b"]],
            id="function-level",
        ),
        pytest.param(  # a submodule needing its own package, which imports it back
            {
                "pkg/__init__.py": "from .a import f as f\n",
                "pkg/a.py": "def f():\n    from . import helper\n",
            },
            [["pkg", "pkg.a"]],
            id="own-package",
        ),
        pytest.param(  # through a subpackage's __init__ and a relative ``..`` import
            {
                "pkg/__init__.py": "",
                "pkg/sub/__init__.py": "from .x import X as X\n",
                "pkg/sub/x.py": "import pkg.y\n",
                "pkg/y.py": "class Y:\n    def m(self):\n        from .sub import X\n",
            },
            [["pkg.sub", "pkg.sub.x", "pkg.y"]],
            id="subpackage",
        ),
        pytest.param(  # ``from . import submodule`` is an edge to the submodule only
            {
                "pkg/__init__.py": "from .a import f as f\n",
                "pkg/a.py": "from . import _util\n",
                "pkg/_util.py": "",
            },
            [],
            id="submodule-not-package",
        ),
        pytest.param(  # annotations only
            {
                "pkg/__init__.py": "",
                "pkg/a.py": "from .b import g\n",
                "pkg/b.py": (
                    "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import A\n"
                ),
            },
            [],
            id="type-checking",
        ),
    ],
)
def test_detects_cycles_in_a_synthetic_package(tmp_path, files, expected):
    graph = import_graph(module_files(_package(tmp_path, files)))
    assert cycles(graph) == expected


#: Where the tests of each stage live: ``tests/<stage>/``, the app stage split into the command
#: line (``tests/cli/``) and the whole-project checks (``tests/project/``: API, architecture,
#: README, notebooks, portability, sizes, benchmarks).
TEST_FOLDERS = {name: (name,) for name, _ in STAGES if name != "app"} | {"app": ("cli", "project")}


def test_tests_follow_the_layout():
    tests = Path(__file__).resolve().parents[1]
    allowed = {folder for folders in TEST_FOLDERS.values() for folder in folders}
    misplaced = sorted(
        path.relative_to(tests).as_posix()
        for path in tests.rglob("test_*.py")
        if path.relative_to(tests).parts[0] not in allowed
    )
    assert not misplaced, f"test files outside a stage folder {sorted(allowed)}: {misplaced}"
    empty = sorted(f for f in allowed if not any((tests / f).glob("test_*.py")))
    assert not empty, f"stages without tests: {empty}"
