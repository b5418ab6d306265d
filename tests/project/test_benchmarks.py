"""The benchmarks' shared helpers (benchmarks/_machine.py); the benchmarks themselves are too
slow to run here (they build C kernels and time them), so what they share is tested on its own.

Reference: the paths themselves (pathlib).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def machine():
    spec = importlib.util.spec_from_file_location("_machine", ROOT / "benchmarks" / "_machine.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_results_outside_the_repository_are_shown_absolute(machine, tmp_path):
    """`--out DIR` outside the repository used to write the JSON, then crash in relative_to."""
    path = tmp_path / "results" / "run.json"
    assert machine.shown_path(path) == str(path)


def test_paths_inside_the_repository_are_shown_relative_to_it(machine):
    inside = ROOT / "benchmarks" / "results" / "run.json"
    assert machine.shown_path(inside) == str(Path("benchmarks", "results", "run.json"))


def test_a_relative_path_is_shown_as_given(machine):
    assert machine.shown_path(Path("results", "run.json")) == str(Path("results", "run.json"))
