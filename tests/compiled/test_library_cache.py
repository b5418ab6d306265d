"""The compiled-library cache keeps the most recently used libraries and removes the rest.

The order of use is the folders' modification times, set explicitly here (``os.utime``) so
that nothing in the test depends on the clock.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import pytest

from symdyn.compiled import has_compiler
from symdyn.compiled.library_cache import CACHE_ENTRIES, cached_library, default_cache, prune


def _entry(cache: Path, i: int, used_ns: int) -> Path:
    folder = cache / f"{i:024x}"
    folder.mkdir(parents=True)
    (folder / "lib.so").write_bytes(b"x")
    os.utime(folder, ns=(used_ns, used_ns))
    return folder


def test_prune_keeps_the_most_recently_used(tmp_path: Path) -> None:
    folders = [_entry(tmp_path, i, used_ns=10**18 + i * 10**9) for i in range(6)]
    (tmp_path / "notes.txt").write_text("not ours")
    (tmp_path / ".build-abc").mkdir()  # a build in progress is never removed
    removed = prune(tmp_path, keep=4)
    assert sorted(removed) == folders[:2]  # the two used longest ago
    assert all(f.exists() for f in folders[2:])
    assert (tmp_path / "notes.txt").exists() and (tmp_path / ".build-abc").exists()


def test_prune_of_a_missing_cache_is_a_no_op(tmp_path: Path) -> None:
    assert prune(tmp_path / "absent") == []


def test_the_default_limit_is_generous() -> None:
    # a campaign holds one kernel; a user sweeping laws holds one library per law
    assert CACHE_ENTRIES >= 32


@pytest.mark.skipif(not has_compiler(), reason="no C compiler")
def test_a_hit_marks_the_library_used_and_a_new_build_prunes(tmp_path: Path) -> None:
    source = SimpleNamespace(name="one.c", text="int one(void) { return 1; }\n")
    first = cached_library(tmp_path, [source], "one.c", ["-O0"], fast=False)
    old = 10**18
    os.utime(first.parent, ns=(old, old))
    stale = [_entry(tmp_path, i, used_ns=old + (i + 1) * 10**9) for i in range(3)]
    again = cached_library(tmp_path, [source], "one.c", ["-O0"], fast=False)
    assert again == first and first.parent.stat().st_mtime_ns > old  # marked used
    other = SimpleNamespace(name="one.c", text="int one(void) { return 2; }\n")
    cached_library(tmp_path, [other], "one.c", ["-O0"], fast=False)
    prune(tmp_path, keep=2)  # the two newest: the one just built and the one just used
    assert first.is_file() and not any(f.exists() for f in stale)


def test_default_cache_follows_the_environment(tmp_path: Path, monkeypatch) -> None:
    """``$SYMDYN_CACHE`` first, then ``$XDG_CACHE_HOME/symdyn``, then ``~/.cache/symdyn``;
    the simulator module re-exports the same function."""
    from symdyn.compiled import simulator

    monkeypatch.setenv("SYMDYN_CACHE", str(tmp_path / "own"))
    assert default_cache() == tmp_path / "own" / "sim-c"
    monkeypatch.delenv("SYMDYN_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache() == tmp_path / "xdg" / "symdyn" / "sim-c"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert default_cache() == tmp_path / "home" / ".cache" / "symdyn" / "sim-c"
    assert simulator.default_cache is default_cache
