"""``symdyn cache info`` and ``symdyn cache clear`` on a cache folder of the test's own."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from symdyn.cli import main


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("SYMDYN_CACHE", str(tmp_path))
    folder = tmp_path / "sim-c"
    for key in ("0" * 24, "1" * 24):
        (folder / key).mkdir(parents=True)
        (folder / key / "quadrotor_sim_fast.so").write_bytes(b"\0" * 1000)
    (folder / ".build-x").mkdir()  # another process's build in progress: not counted
    return folder


def test_info_counts_the_libraries(cache: Path) -> None:
    result = CliRunner().invoke(main, ["cache", "info"])
    assert result.exit_code == 0, result.output
    assert f"{cache}: 2 compiled libraries, 0.0 MB" in result.output


def test_clear_removes_them_and_nothing_else(cache: Path) -> None:
    result = CliRunner().invoke(main, ["cache", "clear"])
    assert result.exit_code == 0, result.output
    assert "removed 2 compiled libraries" in result.output
    assert sorted(p.name for p in cache.iterdir()) == [".build-x"]
    again = CliRunner().invoke(main, ["cache", "info"])
    assert "0 compiled libraries" in again.output


def test_an_absent_cache_is_empty(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SYMDYN_CACHE", str(tmp_path / "never"))
    result = CliRunner().invoke(main, ["cache", "info"])
    assert result.exit_code == 0 and "0 compiled libraries" in result.output


def test_info_does_not_load_the_simulator(tmp_path: Path) -> None:
    """``cache info`` reads the folder from ``library_cache``: the C simulator's module (and
    the code generation it renders) is not imported. A fresh interpreter: this one's modules
    depend on which tests ran before."""
    code = (
        "import sys; from click.testing import CliRunner; from symdyn.cli import main; "
        "r = CliRunner().invoke(main, ['cache', 'info']); assert r.exit_code == 0, r.output; "
        "print('symdyn.compiled.simulator' in sys.modules)"
    )
    env = {**os.environ, "SYMDYN_CACHE": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)  # fmt: skip
    assert out.stdout.strip() == "False", out.stderr
