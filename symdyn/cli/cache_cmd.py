"""``symdyn cache``: the compiled C simulators kept on disk, shown or removed."""

from __future__ import annotations

import shutil
from pathlib import Path

import click

__all__ = ["cache"]


def _folder() -> Path:
    from ..compiled.library_cache import default_cache

    return default_cache()


def _entries(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    return sorted(d for d in folder.iterdir() if d.is_dir() and not d.name.startswith("."))


def _size(folder: Path) -> int:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file())


@click.group("cache")
def cache() -> None:
    """The compiled C simulators kept on disk: show them or remove them.

    simulate --backend c compiles each model (and input law) once and keeps the library in
    $SYMDYN_CACHE, else $XDG_CACHE_HOME/symdyn or ~/.cache/symdyn. The least recently used
    beyond the newest 64 are removed automatically; removing more only costs a compilation
    the next time.
    """


@cache.command("info")
def info() -> None:
    """Print the cache folder, its number of libraries and their size."""
    folder = _folder()
    entries = _entries(folder)
    size = sum(_size(d) for d in entries)
    click.echo(f"{folder}: {len(entries)} compiled libraries, {size / 1e6:.1f} MB")


@cache.command("clear")
def clear() -> None:
    """Remove every compiled library of the cache (each is compiled again when next used)."""
    folder = _folder()
    entries = _entries(folder)
    for d in entries:
        shutil.rmtree(d)
    click.echo(f"removed {len(entries)} compiled libraries from {folder}")
