"""The documentation site builds with no warning and covers the whole API and command line.

One Sphinx build of docs/ (warnings as errors, as the README's build command) into a temporary
folder, with the notebooks not executed (``-D nb_execution_mode=off``: the executed build is
its own CI step), then four checks on the HTML it wrote:

- every name of ``symdyn.__all__`` has its API page, on which autodoc documented it (the
  object's anchor ``id="symdyn.NAME"``); ``__version__``, a string, has none;
- the CLI page has a section for every command that ``symdyn --help`` lists, and for every
  subcommand of a group (``symdyn montecarlo run``), found by the same ``--help`` text;
- the CLI page's vocabulary table has every flag of the vocabulary with its meaning;
- every notebooks/*.py source has its page (copied in at build time, rendered unexecuted).
"""

from __future__ import annotations

import html
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
_EXTENSIONS = ("numpydoc", "sphinx_click", "myst_nb", "furo", "jupytext", "sphinx-mathjax-offline")
for _module in _EXTENSIONS:
    pytest.importorskip(_module)

from click.testing import CliRunner  # noqa: E402

import symdyn  # noqa: E402
from symdyn.cli import main  # noqa: E402
from symdyn.cli._vocabulary import VOCABULARY  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
#: Public names with no API page: the version string.
NO_PAGE = {"__version__"}


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The HTML site, built as the README says, minus the notebooks' execution."""
    out = tmp_path_factory.mktemp("docs")
    command = [
        sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
        "-d", str(out / "doctrees"), "-D", "nb_execution_mode=off",
        str(ROOT / "docs"), str(out / "html"),
    ]  # fmt: skip
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, f"sphinx failed:\n{result.stderr[-6000:]}"
    return out / "html"


#: Sphinx's smart quotes (docs/conf.py keeps "--" as typed) curl the apostrophes of the text.
ASCII_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"'})


def text_of(markup: str) -> str:
    """The text of an HTML fragment: tags removed, whitespace collapsed, quotes straight."""
    text = html.unescape(re.sub(r"<[^>]+>", " ", markup)).translate(ASCII_QUOTES)
    return " ".join(text.split())


def test_every_public_name_has_an_api_page(site: Path) -> None:
    names = sorted(set(symdyn.__all__) - NO_PAGE)
    assert len(names) > 100, "symdyn.__all__ shrank: is this the right package?"
    missing = []
    for name in names:
        page = site / "api" / "generated" / f"symdyn.{name}.html"
        if not page.is_file() or f'id="symdyn.{name}"' not in page.read_text(encoding="utf-8"):
            missing.append(name)
    assert not missing, f"no API page documents symdyn.{missing}"
    index = (site / "api" / "index.html").read_text(encoding="utf-8")
    unlinked = [n for n in names if f'href="generated/symdyn.{n}.html' not in index]
    assert not unlinked, f"the API index links to no page of {unlinked}"


def listed_commands(args: tuple[str, ...] = ()) -> Iterator[tuple[str, ...]]:
    """Every command path (``("montecarlo", "run")``) as ``symdyn ... --help`` lists them."""
    result = CliRunner().invoke(main, [*args, "--help"])
    assert result.exit_code == 0, result.output
    section = result.output.split("\nCommands:\n", 1)
    if len(section) == 1:
        return
    for line in section[1].splitlines():
        if not line.strip():
            break  # the list ends at a blank line (the epilog follows)
        if line.startswith("   "):
            continue  # a wrapped summary
        path = (*args, line.split()[0])
        yield path
        yield from listed_commands(path)


def test_the_cli_page_documents_every_command(site: Path) -> None:
    page = (site / "cli.html").read_text(encoding="utf-8")
    paths = list(listed_commands())
    assert ("simulate",) in paths and ("montecarlo", "run") in paths, paths
    missing = [" ".join(path) for path in paths if f'id="symdyn-{"-".join(path)}"' not in page]
    assert not missing, f"the CLI page has no section for symdyn {missing}"


def test_the_cli_page_has_the_vocabulary_table(site: Path) -> None:
    page = (site / "cli.html").read_text(encoding="utf-8")
    found = re.search(r'<div class="symdyn-vocabulary[^"]*">(.*?)</table>', page, re.S)
    assert found, "the CLI page has no vocabulary table"
    table = text_of(found.group(1))
    for flag in VOCABULARY:
        assert f"{flag.usage} {flag.meaning}" in table, f"{flag.usage}: not in the table"


def test_every_notebook_has_a_page(site: Path) -> None:
    sources = sorted((ROOT / "notebooks").glob("[0-9]*.py"))
    assert sources, "no notebooks/*.py sources"
    pages = site / "notebooks" / "generated"
    missing = [p.name for p in sources if not (pages / f"{p.stem}.html").is_file()]
    assert not missing, f"no page for the notebooks {missing}"
