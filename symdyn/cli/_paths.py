"""The output options of the ``symdyn`` commands, and their one check before any work.

Every file a command writes is named by ``--out`` or ``--plot`` (or ``--plot-error``) and
checked here before anything is computed: its suffix, its folder (created when missing, the
``--out`` rule; a folder in the way, a file where the folder should be, or an unwritable
folder is refused) and, for an existing file, ``--force``. Every refusal is a usage error
(exit 2) naming the option and the path. The writes themselves are atomic
(:mod:`symdyn.files`): a replaced file is the old one or the new one, never half of each.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..errors import OutputError
from ..files import writable_file, writable_folder
from ._vocabulary import flag_help

__all__ = [
    "FIGURE_SUFFIXES",
    "TRAJECTORY_PACKAGES",
    "TRAJECTORY_SUFFIXES",
    "figure_file",
    "figure_suffix",
    "force_option",
    "out_option",
    "output_file",
    "output_folder",
    "plot_option",
    "trajectory_packages",
    "trajectory_suffix",
]

#: The figure formats of ``--plot`` (matplotlib writes them all without extra packages).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")

#: The trajectory formats of ``simulate --out``: CSV and NPZ (always), Parquet and netCDF
#: (the ``data`` extra, :data:`TRAJECTORY_PACKAGES`).
TRAJECTORY_SUFFIXES = (".csv", ".npz", ".parquet", ".nc")

#: The optional packages a trajectory format needs (``pip install 'symdyn[data]'``); the
#: netCDF file is written through scipy, a dependency, unless netCDF4 or h5netcdf is there.
TRAJECTORY_PACKAGES: dict[str, tuple[str, ...]] = {
    ".parquet": ("pandas", "pyarrow"),
    ".nc": ("xarray",),
}


def output_folder(
    path: Path, *, create: bool = False, writable: bool = True, hint: str = "'--out'"
) -> Path:
    """:func:`symdyn.files.writable_folder` for an option: its refusal is a usage error (exit 2).

    ``writable=False`` asks only that the folder exist (``generate --check`` reads it).
    """
    try:
        return writable_folder(path, create=create, check_access=writable)
    except OutputError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None


def output_file(
    path: Path, *, create: bool = False, hint: str | None = None, force: bool | None = None
) -> Path:
    """:func:`symdyn.files.writable_file` for an option: its refusal is a usage error (exit 2).

    ``create=True`` first creates the file's folder when it is missing (the ``--out`` rule,
    that of every output file: ``--out`` and ``--plot``). A folder in the way, a file where
    the folder should be, or a folder without write permission is refused before any work.
    ``force=False`` also refuses an existing file (``--force`` replaces it); ``None`` leaves
    that to the writer.
    """
    if create and not path.is_dir():
        try:
            writable_folder(path.parent, create=True, check_access=False)
        except OutputError as exc:
            raise click.BadParameter(f"cannot write {path}: {exc}", param_hint=hint) from None
    try:
        writable_file(path)
    except OutputError as exc:
        raise click.BadParameter(str(exc), param_hint=hint) from None
    if force is False and (path.exists() or path.is_symlink()):
        raise click.BadParameter(
            f"{path} exists: give --force to overwrite it (or another path)", param_hint=hint
        )
    return path


def _suffix(path: Path | None, suffixes: tuple[str, ...], what: str, hint: str) -> None:
    if path is not None and path.suffix.lower() not in suffixes:
        listed = f"{', '.join(suffixes[:-1])} or {suffixes[-1]}"
        raise click.BadParameter(f"{path}: {what} must end in {listed}", param_hint=hint)


def figure_suffix(path: Path | None, hint: str = "'--plot'") -> None:
    """Refuse a figure path whose extension is not one of :data:`FIGURE_SUFFIXES` (exit 2);
    nothing is written or created (check it before the work, :func:`figure_file` after)."""
    _suffix(path, FIGURE_SUFFIXES, "a figure", hint)


def trajectory_suffix(path: Path | None, hint: str = "'--out'") -> None:
    """Refuse a trajectory path whose extension is not one of :data:`TRAJECTORY_SUFFIXES`."""
    _suffix(path, TRAJECTORY_SUFFIXES, hint.strip("'"), hint)


def trajectory_packages(path: Path | None, hint: str = "'--out'") -> None:
    """Refuse (exit 2) a trajectory format whose packages (:data:`TRAJECTORY_PACKAGES`) are
    not installed, naming the extra that installs them; nothing is imported or written, so
    check it before the work.

    Examples
    --------
    >>> trajectory_packages(Path("run.csv")), trajectory_packages(None)
    (None, None)
    """
    if path is None:
        return
    missing = [m for m in TRAJECTORY_PACKAGES.get(path.suffix.lower(), ()) if not _importable(m)]
    if missing:
        raise click.BadParameter(
            f"{path}: a {path.suffix.lower()} trajectory needs {' and '.join(missing)}, not "
            "installed: pip install 'symdyn[data]' (or write a .csv or .npz file)",
            param_hint=hint,
        )


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None  # None too where blocked in sys.modules
    except ValueError:  # already imported, without a spec (a stand-in): there
        return True
    except ImportError:  # a parent package that fails to import
        return False


def figure_file(path: Path | None, hint: str = "'--plot'", *, force: bool | None = None) -> None:
    """Check a figure path: its extension (:func:`figure_suffix`), then :func:`output_file`
    with ``create=True`` (a missing folder is created; a folder in the way, a file where the
    folder should be, or an unwritable folder is a usage error) and ``force``."""
    if path is not None:
        figure_suffix(path, hint)
        output_file(path, create=True, hint=hint, force=force)


def out_option(dest: str = "out", *, required: bool = False, extra: str = "") -> Callable[..., Any]:
    """``--out PATH``: created when missing (check it with :func:`output_folder` with
    ``create=True``, or :func:`output_file` with ``create=True``)."""
    return click.option("--out", dest, metavar="PATH", required=required,
                        type=click.Path(readable=False, path_type=Path),
                        help=flag_help("--out", extra))  # fmt: skip


def plot_option(dest: str = "plot", *, check: bool = False, extra: str = "") -> Callable[..., Any]:
    """``--plot PATH``: a figure file, checked by :func:`figure_file` (which creates its folder
    when missing, the ``--out`` rule): by the command, or with ``check`` as it is parsed
    (then the command checks ``--force`` for an existing file itself)."""

    def checked(ctx: click.Context, param: click.Parameter, value: Path | None) -> Path | None:
        figure_file(value, hint=f"'{param.opts[-1]}'")
        return value

    return click.option("--plot", dest, metavar="PATH", default=None,
                        type=click.Path(readable=False, path_type=Path),
                        callback=checked if check else None,
                        help=flag_help("--plot", extra))  # fmt: skip


def force_option(extra: str = "") -> Callable[..., Any]:
    """``--force``: replace symdyn's own outputs, never anything else."""
    return click.option("--force", is_flag=True, help=flag_help("--force", extra))
