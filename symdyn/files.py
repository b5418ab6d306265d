"""Atomic file writes with the modes of normal files: how symdyn writes every output file.

Every file is written under a temporary name in its target folder and renamed into place
(:func:`os.replace`, atomic on POSIX and Windows), so a failed write leaves the old file, or
none, and no temporary. :func:`tempfile.mkstemp` creates the temporary with mode 0600; before
the rename it gets the mode a plain ``open(path, "w")`` would give, ``0o666 & ~umask``
(0644 under umask 022, 0664 under 002), or, when it replaces a file, that file's mode. The
data are flushed to disk (``fsync``) before the rename, so a crash never leaves an empty file
under the final name. The owner and group of a replaced file are not kept: the new file is
the writer's.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shlex
import stat
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING

import numpy as np

from .errors import OutputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "Content", "atomic_write", "atomic_write_all", "current_umask", "inside", "new_file_mode",
    "save_figure", "writable_file", "writable_folder", "write_npz",
]  # fmt: skip

#: What to write: the bytes, or a function writing them to a binary file object.
Content = bytes | Callable[[IO[bytes]], object]

#: The date of every member of an NPZ file symdyn writes: the zip format's earliest, so that
#: the same arrays give the same bytes (numpy.savez stamps each member with the current time).
NPZ_DATE = (1980, 1, 1, 0, 0, 0)

# Linux >= 4.7 states the umask here; reading it changes nothing (see current_umask)
_PROC_STATUS: str | os.PathLike[str] = "/proc/self/status"


def current_umask() -> int:
    """The process's umask, e.g. ``0o022``.

    Read from ``/proc/self/status`` where the system has it. Elsewhere :func:`os.umask`, which
    can only set it, sets it and sets it back at once: a file another thread creates in that
    instant gets the mode of umask 022.

    Examples
    --------
    >>> import os
    >>> old = os.umask(0o002)
    >>> oct(current_umask())
    '0o2'
    >>> _ = os.umask(old)
    """
    with contextlib.suppress(OSError, ValueError):
        with open(_PROC_STATUS, encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode(path: str | os.PathLike[str]) -> int:
    """The mode a file written at ``path`` gets: the existing file's, else ``0o666 & ~umask``."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        return 0o666 & ~current_umask()


def _refuse(code: int, message: str, path: Path) -> OutputError:
    error = OutputError(message)
    error.errno, error.filename = code, str(path)
    return error


def inside(folder: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """``folder / path``, checked to stay inside ``folder``: symdyn's one check of that.

    Both are resolved (``..`` removed, symbolic links followed, also where they point to
    files or folders that do not exist yet), so neither a name holding ``..`` or ``/`` nor a
    link inside the folder pointing out of it reaches a file elsewhere. Every writer that
    composes a path from a name under an output folder passes it through here.

    Parameters
    ----------
    folder : str or os.PathLike
        The output folder.
    path : str or os.PathLike
        The file or folder to write, relative to ``folder`` (or absolute).

    Returns
    -------
    pathlib.Path
        ``Path(folder) / path``, as composed (not resolved).

    Raises
    ------
    OutputError
        With ``errno`` ``EACCES`` and ``filename`` the path, when it resolves outside
        ``folder`` (or to ``folder`` itself).

    Examples
    --------
    >>> inside("out", "model/f.py")
    PosixPath('out/model/f.py')
    >>> inside("out", "../x/escaped.py")
    Traceback (most recent call last):
    ...
    symdyn.errors.OutputError: out/../x/escaped.py resolves to ... outside the output folder ...
    """
    base = Path(folder)
    target = base / path
    root, resolved = base.resolve(), target.resolve()
    if resolved == root or not resolved.is_relative_to(root):
        raise _refuse(
            errno.EACCES,
            f"{target} resolves to {resolved}, outside the output folder {root}: symdyn writes "
            "only inside its output folder; use a name without '..' or '/', and no symbolic "
            "link pointing out of the folder",
            target,
        )
    return target


def writable_folder(
    path: str | os.PathLike[str], *, create: bool, check_access: bool = True
) -> Path:
    """``path`` as a folder that output can be written into: symdyn's one check of that.

    Parameters
    ----------
    path : str or os.PathLike
    create : bool
        Create the folder (and its parents) if it is missing; otherwise a missing folder is
        an error saying to create it.
    check_access : bool
        Require write (and search) permission (:func:`os.access`), as for writing; False
        where the folder is only read (``symdyn generate --check``) or the write itself
        reports a refusal.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    OutputError
        With ``errno`` ``ENOENT`` (missing), ``ENOTDIR`` (not a folder), ``EACCES`` (not
        writable) or that of the failed ``mkdir``, and ``filename`` the path.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as base:
    ...     made = writable_folder(Path(base) / "a" / "b", create=True)
    ...     made.is_dir()
    True
    """
    folder = Path(path)
    if not folder.exists() and create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            code = exc.errno or errno.EACCES
            why = exc.strerror or str(exc)
            raise _refuse(
                code, f"cannot write to the output folder {folder}: {why}", folder
            ) from None
    if not folder.exists():
        raise _refuse(
            errno.ENOENT,
            f"output folder {folder} does not exist; create it first "
            f"(mkdir -p {shlex.quote(str(folder))})",
            folder,
        )
    if not folder.is_dir():
        raise _refuse(errno.ENOTDIR, f"{folder} exists and is not a folder", folder)
    if check_access and not os.access(folder, os.W_OK | os.X_OK):
        raise _refuse(errno.EACCES, f"output folder {folder} is not writable", folder)
    return folder


def writable_file(path: str | os.PathLike[str], *, check_access: bool = True) -> Path:
    """``path`` as a file that can be written: not a folder, in an existing writable folder.

    The folder is checked by :func:`writable_folder` (never created); errors are
    :class:`~symdyn.errors.OutputError` whose message starts ``cannot write PATH:`` and whose
    ``filename`` is ``path`` (``errno`` ``EISDIR`` where ``path`` is a folder).
    """
    target = Path(path)
    if target.is_dir():
        raise _refuse(errno.EISDIR, f"cannot write {target}: it is a folder", target)
    try:
        writable_folder(target.parent, create=False, check_access=check_access)
    except OutputError as exc:
        raise _refuse(exc.errno or errno.EACCES, f"cannot write {target}: {exc}", target) from None
    return target


# the built-in OSError of each refusal, for the writers that have always raised those
_BUILT_IN = {
    errno.ENOENT: FileNotFoundError, errno.ENOTDIR: NotADirectoryError,
    errno.EISDIR: IsADirectoryError, errno.EACCES: PermissionError,
}  # fmt: skip


def _check_target(target: Path) -> None:
    try:
        writable_file(target, check_access=False)  # a refused mkstemp names the folder
    except OutputError as exc:
        kind = _BUILT_IN.get(exc.errno or 0, OSError)
        raise kind(exc.errno, str(exc), str(target)) from None


def _stage(target: Path, content: Content) -> str:
    """Write ``content`` to a temporary file beside ``target`` with ``target``'s mode."""
    _check_target(target)
    folder = target.parent
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise _named(exc, f"cannot write in {str(folder)!r}", target) from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            if isinstance(content, bytes):
                fh.write(content)
            else:
                content(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, new_file_mode(target))
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None:  # a full disk names no file
            raise _named(exc, f"cannot write {target}", target) from exc
        raise
    return tmp


def _named(exc: OSError, what: str, target: Path) -> OSError:
    """``exc`` again, its message ``what: <reason>`` and its ``filename`` ``target``."""
    reason = exc.strerror or str(exc)
    try:
        return type(exc)(exc.errno, f"{what}: {reason}", str(target))
    except TypeError:  # an OSError subclass with another signature
        return OSError(exc.errno, f"{what}: {reason}", str(target))


def atomic_write_all(
    files: Sequence[tuple[str | os.PathLike[str], Content]],
) -> list[Path]:
    """Write several files, all or none: each is staged, then all are renamed into place.

    Parameters
    ----------
    files : sequence of (path, content)
        Each target path, and its bytes or a function writing them to a binary file object.

    Returns
    -------
    list of pathlib.Path
        The files written, in order.

    Raises
    ------
    OSError
        A folder is missing or not writable, a path is a directory, or a write fails: then
        no target is touched. Should a rename fail (rare: every file is written by then), the
        files renamed before it stay. No temporary file is left either way.
    """
    staged: list[tuple[str, Path]] = []
    try:
        for path, content in files:
            target = Path(path)
            staged.append((_stage(target, content), target))
        for tmp, target in staged:
            try:
                os.replace(tmp, target)
            except OSError as exc:
                raise _named(exc, f"cannot write {target}", target) from exc
    finally:
        for tmp, _ in staged:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
    return [target for _, target in staged]


def atomic_write(path: str | os.PathLike[str], content: Content) -> Path:
    """Write one file atomically, with the mode of a normal file (or the replaced file's).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist.
    content : bytes or callable
        The bytes, or a function writing them to the binary file object it is given.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    OSError
        As :func:`atomic_write_all`; an error raised by ``content`` propagates, leaving the old
        file.

    Examples
    --------
    >>> import json, tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = atomic_write(Path(folder) / "x.json", json.dumps({"a": 1}).encode())
    ...     path.read_text()
    '{"a": 1}'
    """
    return atomic_write_all([(path, content)])[0]


def save_figure(
    figure: Figure,
    path: str | os.PathLike[str],
    *,
    dpi: float | None = None,
    tight: bool = False,
) -> Path:
    """Write a matplotlib figure atomically, in the format of the path's extension.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
    path : str or os.PathLike
        ``.png``, ``.pdf``, ``.svg`` or another extension matplotlib knows.
    dpi : float, optional
        Resolution of raster formats; ``savefig.dpi`` of matplotlib's rcParams when omitted.
    tight : bool
        Crop to the drawn content (``bbox_inches="tight"``).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fmt = Path(path).suffix.lower().lstrip(".")
    bbox = "tight" if tight else None
    return atomic_write(path, lambda fh: figure.savefig(fh, format=fmt, dpi=dpi, bbox_inches=bbox))


def write_npz(handle: IO[bytes], arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``handle`` as an uncompressed NPZ file that :func:`numpy.load` reads.

    The same arrays give the same bytes: unlike :func:`numpy.savez`, no member carries the
    time it was written (each is dated :data:`NPZ_DATE`). Nothing is pickled.

    Examples
    --------
    >>> import io
    >>> first, second = io.BytesIO(), io.BytesIO()
    >>> write_npz(first, {"x": np.arange(3.0)}); write_npz(second, {"x": np.arange(3.0)})
    >>> _ = first.seek(0)
    >>> first.getvalue() == second.getvalue(), np.load(first)["x"].tolist()
    (True, [0.0, 1.0, 2.0])
    """
    import zipfile

    with zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=NPZ_DATE)
            info.external_attr = 0o644 << 16  # as numpy's members: a plain file
            with zf.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
