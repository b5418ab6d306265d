"""Every written path stays inside its output folder: :func:`symdyn.files.inside`.

``inside`` resolves the folder and the path (``..`` and symbolic links), and every writer that
composes a path from a name under a folder goes through it: ``generate``, the pipeline's
compiled library, Monte-Carlo chunks and manifests.
"""

from __future__ import annotations

import errno
import importlib
import os
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from symdyn import Input, Model, Parameter, State
from symdyn.codegen import render_files
from symdyn.codegen.target import GeneratedFile
from symdyn.errors import ModelError, OutputError
from symdyn.files import inside
from symdyn.montecarlo import storage
from symdyn.montecarlo.folder import prepare_folder

# the module (symdyn.codegen.generate is also the name of its function)
generate_module = importlib.import_module("symdyn.codegen.generate")

symlinks = pytest.mark.skipif(not hasattr(os, "symlink") or os.name == "nt",
                              reason="needs symbolic links")  # fmt: skip


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def test_a_path_inside_is_returned_as_composed(tmp_path: Path) -> None:
    assert inside(tmp_path, "model.py") == tmp_path / "model.py"
    assert (
        inside(tmp_path, Path("chunks") / "chunk-000000.npz")
        == tmp_path / "chunks/chunk-000000.npz"
    )
    assert inside(tmp_path, "a/../b.py") == tmp_path / "a/../b.py"  # stays inside: allowed


@pytest.mark.parametrize("name", ["../x.py", "../../../x/escaped.py", "a/../../x", "..", "."])
def test_a_path_escaping_by_dots_is_refused(tmp_path: Path, name: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(OutputError, match="outside the output folder") as info:
        inside(out, name)
    assert info.value.errno == errno.EACCES and info.value.filename == str(out / name)


def test_an_absolute_path_elsewhere_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(OutputError, match="outside the output folder"):
        inside(out, tmp_path / "elsewhere.py")


@symlinks
def test_a_path_escaping_by_a_symlink_is_refused(tmp_path: Path) -> None:
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "chunks").symlink_to(elsewhere, target_is_directory=True)
    (out / "link.py").symlink_to(elsewhere / "not-yet.py")  # a dangling link is followed too
    for name in ("chunks/chunk-000000.npz", "link.py"):
        with pytest.raises(OutputError, match="outside the output folder"):
            inside(out, name)


@symlinks
def test_a_symlinked_output_folder_itself_is_fine(tmp_path: Path) -> None:
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "out").symlink_to(real, target_is_directory=True)
    assert inside(tmp_path / "out", "f.py") == tmp_path / "out" / "f.py"


def _model(name: str = "slider") -> Model:
    x, u = sp.symbols("x u")
    return Model(name, [State("x")], [Input("u")], [Parameter("k", 1.0)], [-x + u])


def test_a_model_whose_name_would_escape_cannot_be_built() -> None:
    with pytest.raises(ModelError, match="model name '../../../x/escaped'"):
        _model("../../../x/escaped")


def test_generate_never_writes_outside_its_folder(tmp_path: Path, monkeypatch) -> None:
    # the name check makes this unreachable from a model; a target's file name could still
    out = tmp_path / "out"
    out.mkdir()
    model = _model()
    real = render_files(model, "python")
    escaping = [GeneratedFile("../escaped.py", real[0].text)]
    monkeypatch.setattr(generate_module, "render_files", lambda *a, **k: escaping)
    before = _files(tmp_path)
    with pytest.raises(OutputError, match="outside the output folder"):
        generate_module.generate(model, "python", out)
    assert _files(tmp_path) == before


def test_generate_writes_inside_its_folder(tmp_path: Path) -> None:
    written = generate_module.generate(_model(), "python", tmp_path)
    assert written and all(p.resolve().is_relative_to(tmp_path.resolve()) for p in written)


@symlinks
def test_campaign_writers_never_write_through_a_link_out(tmp_path: Path) -> None:
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "chunks").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(OutputError, match="outside the output folder"):
        prepare_folder(out, resume=False, force=False)
    with pytest.raises(OutputError, match="outside the output folder"):
        storage.write_chunk(out, 0, {"x": np.zeros(3)})
    assert list(elsewhere.iterdir()) == []


@symlinks
def test_the_manifest_is_never_written_through_a_link_out(tmp_path: Path) -> None:
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / storage.MANIFEST).symlink_to(elsewhere / "manifest.json")
    with pytest.raises(OutputError, match="outside the output folder"):
        storage.write_manifest(out, {"n": 1})
    assert list(elsewhere.iterdir()) == []
