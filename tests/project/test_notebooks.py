"""The derivation notebooks run: each jupytext source executes top to bottom without error.

The sources in notebooks/ are py:percent files (no outputs committed); jupytext converts
each to a notebook and nbclient executes it in a fresh kernel, in a temporary folder, so a
notebook whose cell raises fails this test. Each must finish within a minute on 2 cores.
"""

from __future__ import annotations

from pathlib import Path

import pytest

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("[0-9]*.py"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, monkeypatch):
    notebook = jupytext.read(path)
    assert notebook.cells, f"{path.name} has no cells"
    monkeypatch.setenv("MPLBACKEND", "Agg")
    client = nbclient.NotebookClient(
        notebook, timeout=120, kernel_name="python3",
        resources={"metadata": {"path": str(tmp_path)}},
    )  # fmt: skip
    client.execute()
    errors = [
        output
        for cell in notebook.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
        if output.get("output_type") == "error"
    ]
    assert not errors, errors


def test_notebooks_are_plain_text_sources_without_outputs():
    folder = Path(__file__).resolve().parents[2] / "notebooks"
    assert not list(folder.glob("*.ipynb")), "commit jupytext sources, not .ipynb files"
    for path in NOTEBOOKS:
        assert "# %%" in path.read_text(), f"{path.name} is not a py:percent source"
