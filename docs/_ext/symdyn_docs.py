"""The documentation site's own Sphinx extension (docs/conf.py loads it).

- Before autosummary writes its stubs, the jupytext sources notebooks/*.py are copied into
  docs/notebooks/generated/ (git-ignored), where myst-nb reads and executes them; copies and
  API stubs whose source is gone are removed, so a stale file never reaches the build.
- docs/api/index.md must list every name of ``symdyn.__all__`` (``__version__`` apart) exactly
  once in its autosummary tables: a missing, unknown or repeated name is a build warning, which
  ``-W`` makes an error.
- The ``symdyn-vocabulary`` directive renders the shared-flag table from
  :func:`symdyn.cli._vocabulary.vocabulary_markdown`, the source of the README's table and of
  ``symdyn --help``'s epilog (one source, never a copy). It is parsed as MyST markdown, so it
  belongs in a ``.md`` page.
- sphinx-click prints ``symdyn``'s epilog (the same vocabulary as plain text): on the CLI page
  it is replaced by a pointer to the table.
- Readability of the pages: the CLI page's sections titled by the whole command path
  (``symdyn montecarlo run``), dataclass signatures that parse (``<factory>`` defaults), no
  "Bases: object" line, and a sidebar that does not list every API page.
- A re-exported data name (``symdyn.TIME``) takes its documentation from the ``#:`` comment
  in the module that defines it, not from its value's class.
"""

from __future__ import annotations

import filecmp
import re
import shutil
from collections import Counter
from pathlib import Path
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
NOTEBOOKS = ROOT / "notebooks"
NOTEBOOK_COPIES = DOCS / "notebooks" / "generated"
API_INDEX = DOCS / "api" / "index.md"
API_STUBS = DOCS / "api" / "generated"

#: Names of ``symdyn.__all__`` that get no API page (the version string).
NOT_DOCUMENTED = frozenset({"__version__"})

#: An ``.. autosummary::`` directive and its indented body (in the page's eval-rst blocks:
#: autosummary finds the stubs to write by this reST spelling, not by MyST's).
_AUTOSUMMARY = re.compile(r"^\.\. autosummary::\n((?:[ \t]+\S.*\n|[ \t]*\n)*)", re.M)


def documented_names() -> set[str]:
    """The names of ``symdyn.__all__`` that must have an API page."""
    import symdyn

    return set(symdyn.__all__) - NOT_DOCUMENTED


def api_index_entries(text: str) -> list[str]:
    """The entries of every autosummary table of docs/api/index.md, in order (options apart).

    Top-level names and stage modules alike are listed relative to ``symdyn``
    (``simulate``, ``montecarlo``).
    """
    entries = []
    for block in _AUTOSUMMARY.findall(text):
        for line in block.splitlines():
            entry = line.strip()
            if entry and not entry.startswith(":"):
                entries.append(entry.removeprefix("~"))
    return entries


def check_api_index(entries: list[str]) -> None:
    """Warn about each name of ``symdyn.__all__`` missing from, unknown to or repeated on the
    API index."""
    import symdyn

    listed = [entry for entry in entries if entry not in symdyn._SUBMODULES]
    wanted = documented_names()
    for name in sorted(wanted - set(listed)):
        logger.warning("docs/api/index.md: symdyn.%s (in symdyn.__all__) is in no group", name)
    for name in sorted(set(listed) - wanted):
        logger.warning("docs/api/index.md: %s is not in symdyn.__all__", name)
    for name, count in sorted(Counter(entries).items()):
        if count > 1:
            logger.warning("docs/api/index.md: %s is listed %d times", name, count)


def expected_stubs(entries: list[str]) -> set[str]:
    """The stub files autosummary writes for the API index: ``symdyn.NAME.rst`` for each
    top-level name, and each stage module's page and those of its ``__all__``."""
    import importlib

    import symdyn

    stubs = {f"symdyn.{name}.rst" for name in documented_names()}
    for entry in (entry for entry in entries if entry in symdyn._SUBMODULES):
        module_name = f"symdyn.{entry}"
        module = importlib.import_module(module_name)
        stubs.add(f"{module_name}.rst")
        stubs.update(f"{module_name}.{name}.rst" for name in getattr(module, "__all__", ()))
    return stubs


def copy_notebooks() -> None:
    """Mirror notebooks/[0-9]*.py into docs/notebooks/generated/ (changed files only)."""
    NOTEBOOK_COPIES.mkdir(parents=True, exist_ok=True)
    sources = {path.name: path for path in NOTEBOOKS.glob("[0-9]*.py")}
    for copy in NOTEBOOK_COPIES.iterdir():
        if copy.name not in sources:
            if copy.is_dir():
                shutil.rmtree(copy)
            else:
                copy.unlink()
    for name, source in sources.items():
        copy = NOTEBOOK_COPIES / name
        if not copy.exists() or not filecmp.cmp(source, copy, shallow=False):
            shutil.copyfile(source, copy)


def remove_stale_stubs(entries: list[str]) -> None:
    """Delete the API stubs of names that left the index or ``__all__`` (autosummary only
    adds), so that no orphan page of a removed name reaches the build."""
    if not API_STUBS.is_dir():
        return
    wanted = expected_stubs(entries)
    for stub in API_STUBS.glob("*.rst"):
        if stub.name not in wanted:
            stub.unlink()


def prepare_sources(app: Sphinx) -> None:
    """builder-inited, before autosummary's own handler: copies, stale stubs, the API check."""
    copy_notebooks()
    entries = api_index_entries(API_INDEX.read_text(encoding="utf-8"))
    remove_stale_stubs(entries)
    check_api_index(entries)


class VocabularyTable(SphinxDirective):
    """``symdyn-vocabulary``: the shared-flag table of the command line, from its one source."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from symdyn.cli._vocabulary import vocabulary_markdown

        container = nodes.container(classes=["symdyn-vocabulary"])
        lines = StringList(vocabulary_markdown().splitlines(), source="vocabulary_markdown()")
        self.state.nested_parse(lines, self.content_offset, container)
        return [container]


def replace_main_epilog(app: Sphinx, ctx: Any, lines: list[str]) -> None:
    """sphinx-click-process-epilog: ``symdyn``'s epilog points to the table instead."""
    if ctx.parent is None and lines:
        lines[:] = [
            "Each shared flag means the same in every command: see the "
            ":ref:`vocabulary table <cli-vocabulary>`.",
            "",
        ]


def command_paths() -> dict[str, str]:
    """``{section id: "symdyn montecarlo run"}`` for every command, as sphinx-click makes the
    ids (from the command path)."""
    import click

    from symdyn.cli import main

    paths = {nodes.make_id("symdyn"): "symdyn"}

    def walk(group: click.Group, path: str) -> None:
        for name, command in group.commands.items():
            paths[nodes.make_id(f"{path} {name}")] = f"{path} {name}"
            if isinstance(command, click.Group):
                walk(command, f"{path} {name}")

    walk(main, "symdyn")
    return paths


def full_command_titles(app: Sphinx, doctree: nodes.document) -> None:
    """doctree-read of the CLI page: a command's section is titled by its whole path
    (``symdyn cache clear``, not ``clear``), so the nesting reads at a glance."""
    if app.env.docname != "cli":
        return
    paths = command_paths()
    for section in doctree.findall(nodes.section):
        path = next((paths[i] for i in section["ids"] if i in paths), None)
        if path is not None and isinstance(section[0], nodes.title):
            section[0].children = [nodes.Text(path)]


def data_docstring(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """autodoc-process-docstring: a re-exported data name (``symdyn.TIME``,
    ``symdyn.montecarlo.STATUS``) documented by the ``#:`` comment of the module under its
    package that defines it, not by the docstring of its value's class."""
    package, _, short = name.rpartition(".")
    if what != "data" or not package.startswith("symdyn"):
        return
    import sys

    from sphinx.errors import PycodeError
    from sphinx.pycode import ModuleAnalyzer

    for module_name, module in sorted(sys.modules.items()):
        if module_name != package and not module_name.startswith(package + "."):
            continue
        if getattr(module, short, None) is not obj:
            continue
        try:
            comment = ModuleAnalyzer.for_module(module_name).find_attr_docs().get(("", short))
        except PycodeError:
            continue
        if comment:
            lines[:] = list(comment)
            return


def read_py_percent(text: str) -> Any:
    """A jupytext ``py:percent`` source as a notebook (docs/conf.py's ``nb_custom_formats``).

    The language is set as a kernel would report it, so the code cells are highlighted as
    Python also when the build does not execute them (``-D nb_execution_mode=off``).
    """
    import jupytext

    notebook = jupytext.reads(text, fmt="py:percent")
    notebook.metadata.setdefault("language_info", {"name": "python", "pygments_lexer": "ipython3"})
    return notebook


def readable_signature(
    app: Sphinx,
    what: str,
    name: str,
    obj: Any,
    options: Any,
    signature: str | None,
    return_annotation: str | None,
) -> tuple[str | None, str | None] | None:
    """autodoc-process-signature: a dataclass field's ``default_factory`` default reads
    ``<factory>``, which is no Python; as ``...`` the signature parses, so it is laid out one
    parameter a line with short, linked type names instead of one unparsed run of text."""
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None


def drop_object_base(app: Sphinx, doctree: nodes.document) -> None:
    """doctree-read: no "Bases: object" line (it says nothing); other bases stay."""
    for paragraph in list(doctree.findall(nodes.paragraph)):
        if paragraph.astext() == "Bases: object":
            paragraph.parent.remove(paragraph)


def fold_api_navigation(
    app: Sphinx, pagename: str, templatename: str, context: dict[str, Any], doctree: Any
) -> None:
    """html-page-context, after furo's: the sidebar shows "API reference" as one entry, not
    the ~180 pages of names under it (its page has the grouped tables)."""
    tree = context.get("furo_navigation_tree")
    if not tree:
        return
    from bs4 import BeautifulSoup

    href = "#" if pagename == "api/index" else app.builder.get_relative_uri(pagename, "api/index")
    soup = BeautifulSoup(tree, "html.parser")
    for link in soup.select("li.toctree-l1 > a.reference"):
        item = link.parent
        if link.get("href") == href and item is not None:
            for child in item.find_all(["ul", "input", "label"], recursive=False):
                child.decompose()
            classes = item.get_attribute_list("class")
            item["class"] = " ".join(c for c in classes if c and c != "has-children")
    context["furo_navigation_tree"] = str(soup)


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the hooks and the directive."""
    app.connect("builder-inited", prepare_sources, priority=100)  # autosummary's runs at 500
    app.connect("sphinx-click-process-epilog", replace_main_epilog)
    app.connect("autodoc-process-docstring", data_docstring, priority=100)  # before numpydoc
    app.connect("autodoc-process-signature", readable_signature)
    app.connect("doctree-read", drop_object_base)
    app.connect("doctree-read", full_command_titles)
    app.connect("html-page-context", fold_api_navigation, priority=900)  # furo's runs at 500
    app.add_directive("symdyn-vocabulary", VocabularyTable)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
