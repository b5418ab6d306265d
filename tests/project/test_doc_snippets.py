"""The documentation's Python snippets run as written (the narrative pages and the how-tos).

Each page's ```python blocks run in order, in one namespace, in a fresh interpreter and an
empty folder, so a snippet that needs a name a previous page made, or a file the page does
not write, fails here. A ```toml block whose first line is ``# NAME.toml: ...`` is the file
the page's text tells the reader to save: it is written as ``NAME.toml`` first. The snippets
run with ``__name__`` not ``"__main__"``, so a block guarded for scripts (the Dask example)
is shown but not run: it starts processes. The tutorial has its own test
(tests/project/test_tutorial.py); the console blocks are the CLI's, tested by tests/cli.

Reference: the pages themselves; each page's own printed comments state what it shows.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted([*DOCS.glob("*.md"), *(DOCS / "howto").glob("*.md")])
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)
SAVED = re.compile(r"#\s*([\w.-]+\.toml):")

RUNNER = """
import sys
import matplotlib
matplotlib.use("Agg")
namespace = {"__name__": "__docs__"}
for number, source in enumerate(sys.argv[2:], 1):
    exec(compile(source, f"{sys.argv[1]}, python block {number}", "exec"), namespace)
"""


def blocks(page: Path) -> list[tuple[str, str]]:
    """The fenced blocks of a page: (language, text)."""
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(page.read_text(encoding="utf-8"))]


def test_the_pages_have_snippets_to_run():
    with_python = [p.name for p in PAGES if any(lang == "python" for lang, _ in blocks(p))]
    assert {"getting-started.md", "export-results.md", "kalman.md"} <= set(with_python)


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_python_blocks_run(page: Path, tmp_path: Path):
    found = blocks(page)
    for lang, text in found:
        saved = SAVED.match(text.splitlines()[0]) if lang == "toml" and text else None
        if saved:
            (tmp_path / saved.group(1)).write_text(text, encoding="utf-8")
    sources = [text for lang, text in found if lang == "python"]
    if not sources:
        pytest.skip("no python blocks")
    env = {**os.environ, "MPLBACKEND": "Agg", "CI": "1"}  # headless, no progress bars
    result = subprocess.run(
        [sys.executable, "-c", RUNNER, page.name, *sources],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip
    assert result.returncode == 0, f"{page.name}:\n{result.stderr[-4000:]}"
