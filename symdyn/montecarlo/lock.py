"""The lock of a campaign folder: one writer at a time.

A run holds ``_writer.lock`` in its output folder while it writes (from before the manifest
to its end, also on an error or an interruption): a JSON file created with ``O_EXCL`` naming
its owner (process id, host, the process's start, when the run began). A second writer
(``--force`` or ``--resume`` beside a running campaign) is refused with a
:class:`~symdyn.errors.CampaignLockedError` naming the owner. A lock whose owner is gone
(same host, no live process with that id and start) is stale, as a run killed by SIGKILL
leaves it: the next writer takes it over with a warning. A lock of another host cannot be
checked: it is refused, and the message says which file to delete once that run is over.
Readers (``report``) take no lock.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
import uuid
import warnings
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ..errors import CampaignLockedError

__all__ = ["LOCK", "campaign_lock", "lock_owner", "owner_alive"]

#: The lock file's name in a campaign folder.
LOCK = "_writer.lock"  # a leading _: Parquet readers of the folder skip it


def _process_start(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), else None."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rpartition(")")[2].split()[19]  # field 22: starttime


def _me() -> dict[str, Any]:
    return {"pid": os.getpid(), "host": socket.gethostname(),
            "process_start": _process_start(os.getpid()),
            "started": datetime.now(UTC).isoformat(timespec="seconds")}  # fmt: skip


def lock_owner(out: Path) -> dict[str, Any] | None:
    """The owner recorded in ``out``'s lock file, None if there is none; ``{}`` if it is
    unreadable (a writer that died while creating it)."""
    return _read_owner(Path(out) / LOCK)


def _read_owner(path: Path) -> dict[str, Any] | None:
    try:
        owner = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}
    return owner if isinstance(owner, dict) else {}


def owner_alive(owner: dict[str, Any]) -> bool | None:
    """Whether the owner of a lock still runs: None where it cannot be known (another host)."""
    if owner.get("host") != socket.gethostname():
        return None
    pid = owner.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # it exists, and is another user's
    recorded = owner.get("process_start")
    # a reused process id: another process, started at another time
    return recorded is None or _process_start(pid) in (None, recorded)


def _describe(owner: dict[str, Any]) -> str:
    return (f"process {owner.get('pid', '?')} on {owner.get('host', '?')}, running since "
            f"{owner.get('started', '?')}")  # fmt: skip


def _create(path: Path, me: dict[str, Any]) -> bool:
    """Create the lock file with O_EXCL; False if one exists."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(me, fh)
        fh.flush()
        os.fsync(fh.fileno())
    return True


def _age(path: Path) -> float:
    try:
        return time.time() - path.stat().st_mtime
    except OSError:
        return 0.0


def _take_over(path: Path, owner: dict[str, Any]) -> None:
    """Remove a stale lock, unless another writer replaced it meanwhile."""
    aside = path.with_name(f".{LOCK}.{uuid.uuid4().hex}.stale")
    try:
        os.rename(path, aside)  # atomic: of two writers taking over, one moves it
    except FileNotFoundError:
        return
    if owner and _read_owner(aside) != owner:
        # a fresh lock of a third writer was moved: put it back (link fails if one exists)
        with contextlib.suppress(OSError):
            os.link(aside, path)
    aside.unlink(missing_ok=True)


def _acquire(out: Path) -> dict[str, Any]:
    path = Path(out) / LOCK
    me = _me()
    for _ in range(50):  # another writer may take over or release between our steps
        if _create(path, me):
            return me
        owner = lock_owner(out)
        if owner is None:
            continue
        if not owner and _age(path) < 2.0:  # a writer between creating it and filling it
            time.sleep(0.05)
            continue
        alive = owner_alive(owner) if owner else False
        if alive is None:
            raise CampaignLockedError(
                f"{out} is being written by {_describe(owner)} (its lock {path}); wait for that "
                f"run to end, or, if it has ended, delete {path}"
            )
        if alive:
            raise CampaignLockedError(
                f"{out} is being written by {_describe(owner)} (its lock {path}): a second "
                "writer would corrupt it; wait for that run to end (or stop it), or write "
                "another --out folder"
            )
        warnings.warn(
            f"{path} was left by {_describe(owner)}, which no longer runs: taking it over",
            stacklevel=3,
        )
        _take_over(path, owner)
    raise CampaignLockedError(f"cannot take the lock {path}: other writers keep changing it")


def _release(out: Path, me: dict[str, Any]) -> None:
    # only our own lock (a stale one taken over by someone else is theirs now)
    if lock_owner(out) == me:
        try:
            (Path(out) / LOCK).unlink()
        except OSError as exc:
            warnings.warn(f"cannot remove the lock {Path(out) / LOCK}: {exc}", stacklevel=3)


@contextlib.contextmanager
def campaign_lock(out: Path) -> Iterator[dict[str, Any]]:
    """Hold ``out``'s lock for the ``with`` block (the folder must exist); yields the owner
    record written into it.

    Raises
    ------
    CampaignLockedError
        Another live process (or one of another host) holds it.
    """
    me = _acquire(out)
    try:
        yield me
    finally:
        _release(out, me)
