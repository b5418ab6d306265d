"""symdyn's one check of an output folder (:func:`symdyn.files.writable_folder`), of an output
file (:func:`symdyn.files.writable_file`), and the errors each caller turns them into."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import click
import pytest

import symdyn.codegen
from symdyn.cli._common import output_file, output_folder
from symdyn.errors import CampaignError, OutputError, SymdynError
from symdyn.files import atomic_write, writable_file, writable_folder
from symdyn.montecarlo import folder
from symdyn.montecarlo.plots import report_figure

as_root = os.name == "posix" and os.geteuid() == 0


def refuse_writes_to(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    # Tests may run as root, for whom a read-only folder is writable: os.access decides.
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: real(p, mode) and not (Path(p) == folder and mode & os.W_OK)
    )


def test_an_existing_writable_folder_is_returned_as_a_path(tmp_path: Path) -> None:
    assert writable_folder(str(tmp_path), create=False) == tmp_path
    assert writable_folder(tmp_path, create=True) == tmp_path


def test_a_missing_folder_says_to_create_it_and_is_not_created(tmp_path: Path) -> None:
    missing = tmp_path / "a" / "b"
    with pytest.raises(OutputError) as info:
        writable_folder(missing, create=False)
    assert str(info.value) == (
        f"output folder {missing} does not exist; create it first (mkdir -p {missing})"
    )
    assert (info.value.errno, info.value.filename) == (errno.ENOENT, str(missing))
    assert not (tmp_path / "a").exists()


def test_create_makes_the_folder_and_its_parents(tmp_path: Path) -> None:
    made = writable_folder(tmp_path / "a" / "b", create=True)
    assert made == tmp_path / "a" / "b" and made.is_dir()
    assert writable_folder(made, create=True) == made  # and leaves an existing one be


@pytest.mark.parametrize("create", [False, True])
def test_a_file_in_the_way(tmp_path: Path, create: bool) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("keep me")
    with pytest.raises(OutputError, match="exists and is not a folder") as info:
        writable_folder(blocker, create=create)
    assert info.value.errno == errno.ENOTDIR
    with pytest.raises(OutputError, match="cannot write to the output folder") as below:
        writable_folder(blocker / "sub", create=True)
    assert below.value.filename == str(blocker / "sub")
    assert blocker.read_text() == "keep me"


def test_an_unwritable_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    refuse_writes_to(monkeypatch, locked)
    for create in (False, True):
        with pytest.raises(OutputError, match=f"output folder {locked} is not writable") as info:
            writable_folder(locked, create=create)
        assert info.value.errno == errno.EACCES
    assert writable_folder(locked, create=False, check_access=False) == locked  # read only


@pytest.mark.skipif(os.name != "posix" or as_root, reason="root may write anywhere")
def test_a_read_only_folder(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    try:
        with pytest.raises(OutputError, match="is not writable"):
            writable_folder(locked, create=False)
        with pytest.raises(OutputError, match="cannot write to the output folder"):
            writable_folder(locked / "sub", create=True)
    finally:
        locked.chmod(0o755)


def test_a_file_target(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert writable_file(tmp_path / "x.csv") == tmp_path / "x.csv"
    with pytest.raises(OutputError, match=f"cannot write {tmp_path}: it is a folder") as info:
        writable_file(tmp_path)
    assert info.value.errno == errno.EISDIR
    missing = tmp_path / "no" / "x.csv"
    with pytest.raises(OutputError, match=rf"cannot write {missing}: output folder .* does not"):
        writable_file(missing)
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="is not a folder") as info:
        writable_file(tmp_path / "file" / "x.csv")
    assert info.value.filename == str(tmp_path / "file" / "x.csv")
    refuse_writes_to(monkeypatch, tmp_path)
    with pytest.raises(OutputError, match="is not writable"):
        writable_file(tmp_path / "x.csv")
    assert writable_file(tmp_path / "x.csv", check_access=False) == tmp_path / "x.csv"


def test_the_error_is_symdyn_s_and_an_os_error() -> None:
    assert issubclass(OutputError, SymdynError) and issubclass(OutputError, OSError)
    assert symdyn.codegen.OutputError is OutputError
    assert str(OutputError("plain message")) == "plain message"


# ------------------------------------------------------------------ what each caller raises


def test_atomic_writes_keep_the_built_in_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist") as missing:
        atomic_write(tmp_path / "no" / "x.txt", b"")
    assert missing.value.filename == str(tmp_path / "no" / "x.txt")
    with pytest.raises(IsADirectoryError):
        atomic_write(tmp_path, b"")
    (tmp_path / "file").write_text("")
    with pytest.raises(NotADirectoryError):
        atomic_write(tmp_path / "file" / "x.txt", b"")


def test_campaigns_raise_campaign_errors(tmp_path: Path) -> None:
    (tmp_path / "a-file").write_text("")
    with pytest.raises(CampaignError, match="exists and is not a folder"):
        folder.prepare_folder(tmp_path / "a-file", resume=False, force=False)
    with pytest.raises(CampaignError, match="cannot write to the output folder"):
        folder.prepare_folder(tmp_path / "a-file" / "out", resume=False, force=False)
    assert folder.prepare_folder(tmp_path / "new" / "out", resume=False, force=False) is False
    assert (tmp_path / "new" / "out" / "chunks").is_dir()
    with pytest.raises(CampaignError, match="does not exist"):
        report_figure({"s": [1.0, 2.0]}, tmp_path / "no" / "r.png", footprint=None)


def test_the_cli_wrappers_give_usage_errors(tmp_path: Path) -> None:
    with pytest.raises(click.BadParameter) as info:
        output_folder(tmp_path / "nope")
    assert info.value.exit_code == 2 and "does not exist; create it first" in info.value.message
    assert "'--out'" in info.value.format_message()
    assert output_folder(tmp_path / "made", create=True).is_dir()
    with pytest.raises(click.BadParameter, match="it is a folder"):
        output_file(tmp_path)
    assert output_file(tmp_path / "x.csv", hint="'--out'") == tmp_path / "x.csv"
