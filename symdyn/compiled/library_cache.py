"""Compiled shared libraries of rendered files, optionally in a cache shared by processes.

:func:`compile_library` writes the files into a folder and compiles the library there;
:func:`cached_library` keys a folder on the files, the flags and the compiler, so that the
workers of a Monte-Carlo campaign compile a kernel once between them. A cache keeps at most
:data:`CACHE_ENTRIES` libraries: each use marks its folder as recently used, and installing a new
one removes the least recently used beyond that (:func:`prune`), so that a user who simulates
many input laws (one library each) does not fill the disk. What is removed is only compiled
again when needed: no result depends on what the cache holds.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..files import inside
from ..progress import progress_bar
from .compile import compile_shared, find_compiler

__all__ = ["CACHE_ENTRIES", "cached_library", "compile_library", "default_cache", "library_for",
           "prune"]  # fmt: skip

#: The most libraries a cache folder keeps (about 100 kB each).
CACHE_ENTRIES = 64


def default_cache() -> Path:
    """Where compiled simulators are kept (what ``symdyn cache`` shows).

    Returns
    -------
    Path
        ``$SYMDYN_CACHE``, else ``$XDG_CACHE_HOME/symdyn`` or ``~/.cache/symdyn``, folder
        ``sim-c`` (it may not exist yet).
    """
    root = os.environ.get("SYMDYN_CACHE")
    if not root:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(base, "symdyn")
    return Path(root) / "sim-c"


def compile_library(
    folder: Path, files: Sequence[Any], source_name: str, flags: Sequence[str], fast: bool
) -> Path:
    """Write the rendered files into ``folder`` and compile the library there.

    While the compiler runs (seconds), a one-step bar "compiling <source>" shows where
    somebody watches (:func:`symdyn.progress.progress_bar`), removed when done.
    """
    for f in files:
        inside(folder, f.name).write_text(f.text, encoding="utf-8")
    library = folder / f"{Path(source_name).stem}_{'fast' if fast else 'strict'}.so"
    with progress_bar(total=1, desc=f"compiling {source_name}", unit="library",
                      leave=False) as bar:  # fmt: skip
        compile_shared([folder / source_name], library, flags=list(flags), libraries=("m",),
                       include=(folder,))  # fmt: skip
        bar.update(1)
    return library


def cached_library(
    cache: Path, files: Sequence[Any], source_name: str, flags: Sequence[str], fast: bool
) -> Path:
    """The library of these files and flags in ``cache``, compiled first if it is not there.

    Compiled in a private folder and renamed into place, so that processes building the same
    kernel at once never load a half-written library (the first rename wins).
    """
    compiler = find_compiler()
    stamp = os.stat(compiler).st_mtime_ns if os.path.exists(compiler) else 0
    digest = hashlib.sha256()
    for part in (*(f.name + "\0" + f.text for f in files), *flags, compiler, str(stamp)):
        digest.update(part.encode() + b"\0")
    folder = cache / digest.hexdigest()[:24]
    library = folder / f"{Path(source_name).stem}_{'fast' if fast else 'strict'}.so"
    if library.is_file():
        _mark_used(folder)
        return library
    cache.mkdir(parents=True, exist_ok=True)
    private = Path(tempfile.mkdtemp(prefix=".build-", dir=cache))
    try:
        compile_library(private, files, source_name, flags, fast)
        try:
            os.replace(private, folder)
        except OSError:  # another process got there first: use its library
            if not library.is_file():
                raise
    finally:
        if private.exists():
            shutil.rmtree(private, ignore_errors=True)
    _mark_used(folder)
    prune(cache)
    return library


def library_for(
    cache: Path | str | None, files: Sequence[Any], source_name: str, flags: Sequence[str],
    fast: bool,
) -> Path:  # fmt: skip
    """:func:`cached_library` in ``cache`` (:func:`default_cache` when None), or in a private
    temporary folder of this process when the cache cannot be written."""
    folder = default_cache() if cache is None else Path(cache)
    try:
        return cached_library(folder, files, source_name, flags, fast)
    except OSError:  # an unwritable cache: a private one for this process
        private = Path(tempfile.mkdtemp(prefix="symdyn-build-"))
        return cached_library(private, files, source_name, flags, fast)


def _mark_used(folder: Path) -> None:
    """Set ``folder``'s modification time to now: :func:`prune` keeps the most recent."""
    try:
        os.utime(folder)
    except OSError:  # a read-only cache someone else filled: nothing to mark
        pass


def prune(cache: Path, keep: int = CACHE_ENTRIES) -> list[Path]:
    """Remove the least recently used libraries of ``cache`` beyond the ``keep`` newest.

    Only the cache's own folders (named by their 24-digit key) are touched, never other files.
    A library already loaded by a process stays usable after its folder is removed (POSIX).

    Returns
    -------
    list of Path
        The folders removed.
    """
    try:
        entries = [d for d in cache.iterdir() if _is_entry(d)]
        entries.sort(key=lambda d: (d.stat().st_mtime_ns, d.name), reverse=True)
    except OSError:  # gone or unreadable: nothing to prune
        return []
    removed = entries[keep:]
    for folder in removed:
        shutil.rmtree(folder, ignore_errors=True)
    return removed


def _is_entry(path: Path) -> bool:
    name = path.name
    return len(name) == 24 and all(c in "0123456789abcdef" for c in name) and path.is_dir()
