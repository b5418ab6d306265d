"""Packaging: the wheel and the sdist carry the typing marker and the licence (issue 15, item 6).

Both are built from this checkout by hatchling itself (about a second each), and their
contents are read back with the standard library's own readers (``zipfile``, ``tarfile``,
``email``), never from the configuration that should have produced them.

Reference: the built archives; PEP 561 (``py.typed``), PEP 639 (``License-Expression``,
``License-File``, licence files under ``.dist-info/licenses/``).
"""

from __future__ import annotations

import email
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from email.message import Message
from pathlib import Path

import pytest

pytest.importorskip("hatchling")
from packaging.requirements import Requirement  # noqa: E402 - hatchling's own dependency

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> zipfile.ZipFile:
    """The wheel that ``pip install .`` would install, built from this checkout."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    (path,) = out.glob("symdyn-*.whl")
    return zipfile.ZipFile(path)


@pytest.fixture(scope="module")
def sdist(tmp_path_factory: pytest.TempPathFactory) -> tarfile.TarFile:
    out = tmp_path_factory.mktemp("sdist")
    subprocess.run(
        [sys.executable, "-m", "hatchling", "build", "-t", "sdist", "-d", str(out)],
        cwd=ROOT, check=True, capture_output=True, text=True,
    )  # fmt: skip
    (path,) = out.glob("symdyn-*.tar.gz")
    return tarfile.open(path)


def _metadata(wheel: zipfile.ZipFile) -> Message:
    (name,) = [n for n in wheel.namelist() if n.endswith(".dist-info/METADATA")]
    return email.message_from_bytes(wheel.read(name))


def test_the_wheel_marks_the_package_typed(wheel):
    """PEP 561: the marker sits in the package itself, so type checkers read the annotations."""
    names = wheel.namelist()
    assert "symdyn/py.typed" in names
    assert "Typing :: Typed" in _metadata(wheel).get_all("Classifier")


def test_the_wheel_carries_the_licence_text(wheel):
    """PEP 639: the file under .dist-info/licenses/, named by License-File; the SPDX id."""
    (licence,) = [n for n in wheel.namelist() if n.endswith(".dist-info/licenses/LICENSE")]
    text = wheel.read(licence).decode()
    assert text == (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n\nCopyright (c) 2026 symdyn developers\n")
    assert 'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND' in text
    meta = _metadata(wheel)
    assert meta["License-Expression"] == "MIT"
    assert meta.get_all("License-File") == ["LICENSE"]
    # PEP 639 supersedes the licence classifiers by the expression: not both
    assert not [c for c in meta.get_all("Classifier") if c.startswith("License ::")]


def test_the_wheel_offers_the_documented_extras(wheel):
    """Each extra of pyproject.toml is in the metadata, with the packages it names."""
    meta = _metadata(wheel)
    extras = set(meta.get_all("Provides-Extra"))
    assert {"data", "dist", "docs", "notebooks", "test"} <= extras
    requires = [Requirement(r) for r in meta.get_all("Requires-Dist")]

    def of(extra: str) -> set[str]:
        return {
            r.name.lower() for r in requires
            if r.marker is not None and r.marker.evaluate({"extra": extra})
        }  # fmt: skip

    assert of("notebooks") == {"jupytext", "ipykernel", "nbclient", "nbformat", "ipywidgets",
                               "pandas"}  # fmt: skip
    assert of("data") == {"pandas", "xarray"}
    assert of("docs") == {"sphinx", "numpydoc", "sphinx-click", "myst-nb", "furo", "jupytext",
                          "ipykernel", "sphinx-mathjax-offline", "pandas"}  # fmt: skip
    # the test extra holds what the suite imports: the other extras' packages and mypy
    everything = of("notebooks") | of("data") | of("dist") | of("docs") | {"mypy", "pytest"}
    assert everything <= of("test")
    # the campaign store writes Parquet: pyarrow is a dependency, not an extra
    assert "pyarrow" in {r.name.lower() for r in requires if r.marker is None}


def test_the_declared_python_versions_match_the_classifiers(wheel):
    meta = _metadata(wheel)
    versions = {
        c.rsplit(" ", 1)[-1] for c in meta.get_all("Classifier")
        if c.startswith("Programming Language :: Python :: 3.")
    }  # fmt: skip
    assert meta["Requires-Python"] == ">=3.11"
    assert min(versions, key=lambda v: tuple(map(int, v.split(".")))) == "3.11"
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert declared["requires-python"] == meta["Requires-Python"]


def test_the_sdist_carries_the_licence_and_the_marker(sdist):
    names = sdist.getnames()
    assert "symdyn-0.1.0/LICENSE" in names
    assert "symdyn-0.1.0/symdyn/py.typed" in names
    # the tests read the documentation (the tutorial's cells, the site's build): it is there,
    # without what a build leaves behind
    assert "symdyn-0.1.0/docs/conf.py" in names
    assert "symdyn-0.1.0/docs/tutorial/own-vehicle.md" in names
    assert not [n for n in names if "/_build/" in n or "/generated/" in n and "/docs/" in n]
