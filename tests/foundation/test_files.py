"""The modes of the files symdyn writes: a normal file's mode under the umask, and an
overwritten file keeps its own mode (atomic writes must not leave mkstemp's 0600)."""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from symdyn import load_model, simulate
from symdyn.cli import main
from symdyn.codegen import generate
from symdyn.montecarlo.plots import report_figure
from symdyn.montecarlo.storage import MANIFEST, chunk_path, write_chunk, write_manifest

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX file modes")

DOUBLE_INTEGRATOR = load_model("double_integrator")


@contextmanager
def umask(mask: int) -> Iterator[None]:
    old = os.umask(mask)
    try:
        yield
    finally:
        os.umask(old)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _trajectory_csv(folder: Path) -> Path:
    return simulate(DOUBLE_INTEGRATOR, [0.0, 1.0], t_final=0.2, dt=0.1).to_csv(folder / "run.csv")


def _trajectory_npz(folder: Path) -> Path:
    return simulate(DOUBLE_INTEGRATOR, [0.0, 1.0], t_final=0.2, dt=0.1).to_npz(folder / "run.npz")


def _generated(folder: Path) -> Path:
    (path,) = generate(DOUBLE_INTEGRATOR, "python", folder, force=True)
    return path


def _chunk(folder: Path) -> Path:
    chunk_path(folder, 0).parent.mkdir(exist_ok=True)
    return write_chunk(folder, 0, {"index": np.arange(3)})


def _manifest(folder: Path) -> Path:
    write_manifest(folder, {"n": 3})
    return folder / MANIFEST


def _report_png(folder: Path) -> Path:
    return report_figure({"s": np.arange(5.0)}, folder / "report.png", footprint=None)


def _simulate_plot(folder: Path) -> Path:
    path = folder / "states.png"
    args = [
        "simulate",
        "double_integrator",
        "--x0",
        "v=1",
        "--t-final",
        "0.2",
        "--dt",
        "0.1",
        "--plot",
        str(path),
        "--force",
    ]  # fmt: skip  (the test writes it twice)
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    return path


WRITERS: dict[str, Callable[[Path], Path]] = {
    "trajectory csv": _trajectory_csv,
    "trajectory npz": _trajectory_npz,
    "generate": _generated,
    "campaign chunk": _chunk,
    "campaign manifest": _manifest,
    "report png": _report_png,
    "simulate --plot png": _simulate_plot,
}


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077], ids=oct)
@pytest.mark.parametrize("writer", list(WRITERS))
def test_a_new_file_gets_the_mode_of_a_normal_file(writer: str, mask: int, tmp_path: Path) -> None:
    with umask(mask):
        path = WRITERS[writer](tmp_path)
    assert mode(path) == 0o666 & ~mask
    assert [p.name for p in path.parent.glob(".*")] == []


@pytest.mark.parametrize("writer", list(WRITERS))
def test_an_overwritten_file_keeps_its_mode(writer: str, tmp_path: Path) -> None:
    with umask(0o002):
        path = WRITERS[writer](tmp_path)
        path.chmod(0o640)
        assert WRITERS[writer](tmp_path) == path
    assert mode(path) == 0o640


# ----------------------------------------------------------------------------- the helper


@pytest.mark.parametrize("mask", [0o022, 0o002], ids=oct)
def test_the_umask_is_read_without_changing_it(
    mask: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from symdyn import files

    with umask(mask):
        assert files.current_umask() == mask
        monkeypatch.setattr(files, "_PROC_STATUS", tmp_path / "no-proc-here")
        assert files.current_umask() == mask  # the os.umask fallback
        assert os.umask(mask) == mask


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    from symdyn.files import atomic_write

    path = tmp_path / "data.bin"
    path.write_bytes(b"old")

    def broken(fh: object) -> None:
        fh.write(b"partial")  # type: ignore[attr-defined]
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(path, broken)
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.bin"]
    assert atomic_write(path, b"new") == path and path.read_bytes() == b"new"


def test_several_files_are_written_all_or_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from symdyn.files import atomic_write_all

    first, second = tmp_path / "a.txt", tmp_path / "b.txt"
    with umask(0o022):
        assert atomic_write_all([(first, b"a"), (second, b"b")]) == [first, second]
    assert (first.read_bytes(), second.read_bytes()) == (b"a", b"b")
    assert (mode(first), mode(second)) == (0o644, 0o644)

    def broken(fh: object) -> None:
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space left"):
        atomic_write_all([(first, b"A"), (second, broken)])
    assert (first.read_bytes(), second.read_bytes()) == (b"a", b"b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
