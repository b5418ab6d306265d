"""The on-disk format of a campaign: a JSON manifest and one NPZ file per finished chunk.

A campaign folder holds::

    manifest.json            what was run: model, spec, n, chunk size, backend, columns
    chunks/chunk-000000.npz  samples 0 .. chunk-1
    chunks/chunk-000001.npz  samples chunk .. 2 chunk-1
    ...

Every chunk file is complete or absent: it is written under a temporary name in the same
folder and renamed (:func:`symdyn.files.atomic_write`), so an interrupted run
leaves only whole chunks, and a resumed run computes exactly the missing ones. The manifest is
written once, when the run starts.

A chunk file is a plain NumPy ``.npz`` (``numpy.load(path)``), one 1-D array per column, all
of the chunk's length: ``index`` (int64, the sample numbers), ``status`` (int8, the codes of
:data:`symdyn.montecarlo.propagate.STATUS`), ``t_end`` (s), the end state by state name, and
every dispersed quantity by its target name (``x0.h``, ``params.beta``, ``inputs.sigma``).
The manifest's ``columns`` lists them with units. :func:`load_campaign` reads a folder back
into one table in sample order.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CampaignError
from ..files import atomic_write, inside, write_npz

__all__ = [
    "FORMAT", "CampaignData", "chunk_path", "finished_chunks", "load_campaign", "read_manifest",
    "remove_campaign", "remove_temporaries", "write_chunk", "write_manifest",
]  # fmt: skip

#: The format tag of the manifest; a reader refuses other formats.
FORMAT = "symdyn-montecarlo/1"
MANIFEST = "manifest.json"
CHUNKS = "chunks"


def _chunk_name(i: int) -> str:
    return f"{CHUNKS}/chunk-{i:06d}.npz"


def chunk_path(out: Path, i: int) -> Path:
    """The file of chunk ``i``."""
    return Path(out) / _chunk_name(i)


def write_chunk(out: Path, i: int, columns: Mapping[str, np.ndarray]) -> Path:
    """Write chunk ``i`` atomically; returns its path.

    Raises
    ------
    OutputError
        ``chunks/`` is a link pointing out of ``out``.
    """
    path = inside(out, _chunk_name(i))
    atomic_write(path, lambda fh: write_npz(fh, columns))
    return path


def write_manifest(out: Path, manifest: Mapping[str, Any]) -> None:
    """Write the manifest atomically (JSON, indented)."""
    # default=str: build options such as sympy numbers are recorded as text
    text = json.dumps({"format": FORMAT, **manifest}, indent=2, default=str) + "\n"
    atomic_write(inside(out, MANIFEST), text.encode("utf-8"))


def read_manifest(out: Path) -> dict[str, Any]:
    """The manifest of a campaign folder.

    Raises
    ------
    CampaignError
        No manifest, unreadable JSON, or another format.
    """
    path = Path(out) / MANIFEST
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CampaignError(f"{out} is not a campaign folder: it has no {MANIFEST}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise CampaignError(f"cannot read {path}: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CampaignError(f"{path} is not a {FORMAT} manifest")
    return data


def finished_chunks(out: Path, n_chunks: int) -> list[int]:
    """The chunks whose files exist (only whole chunks: writes are renamed into place)."""
    return [i for i in range(n_chunks) if chunk_path(out, i).is_file()]


def remove_temporaries(out: Path) -> None:
    """Remove the temporary files of interrupted chunk writes (the writer's job, never a
    reader's: a reader could be looking at a campaign that is still being written)."""
    for stray in (Path(out) / CHUNKS).glob(".chunk-*.tmp"):
        stray.unlink(missing_ok=True)


def remove_campaign(out: Path) -> None:
    """Remove a campaign's manifest and chunk files, and nothing else of the folder."""
    out = Path(out)
    folder = out / CHUNKS
    if folder.is_dir():
        for f in folder.iterdir():
            if f.name.startswith(("chunk-", ".chunk-")):
                f.unlink()
        if not any(folder.iterdir()):
            folder.rmdir()
    (out / MANIFEST).unlink(missing_ok=True)


@dataclass(frozen=True, eq=False)
class CampaignData:
    """A campaign read back: one table in sample order, and its manifest.

    Attributes
    ----------
    columns : dict of str to ndarray, shape (N,)
        ``index``, ``status``, ``t_end``, the end states, the dispersed quantities.
    manifest : dict
    complete : bool
        Whether every chunk is there (a partial campaign holds the finished chunks only).
    """

    columns: dict[str, np.ndarray]
    manifest: dict[str, Any]
    complete: bool

    @property
    def status(self) -> np.ndarray:
        """The status codes, int8 (N,)."""
        return self.columns["status"]

    @property
    def status_names(self) -> dict[int, str]:
        """Status code -> name, from the manifest."""
        return {int(k): v for k, v in self.manifest["status"].items()}

    @property
    def units(self) -> dict[str, str]:
        """Column -> unit, from the manifest."""
        return {c["name"]: c.get("unit", "") for c in self.manifest["columns"]}


def load_campaign(out: Path | str, *, allow_partial: bool = False) -> CampaignData:
    """Read a campaign folder into one table, rows in sample order.

    Parameters
    ----------
    out : path
    allow_partial : bool
        Read an unfinished campaign's finished chunks instead of refusing it.

    Raises
    ------
    CampaignError
        Not a campaign folder, a missing chunk (unless ``allow_partial``), or a chunk whose
        columns or rows differ from the manifest.
    """
    out = Path(out)
    manifest = read_manifest(out)
    n_chunks = int(manifest["n_chunks"])
    done = finished_chunks(out, n_chunks)
    complete = len(done) == n_chunks
    if not complete and not allow_partial:
        missing = n_chunks - len(done)
        raise CampaignError(
            f"{out}: {missing} of {n_chunks} chunks are missing (an interrupted run): finish it "
            "with `symdyn montecarlo run ... --resume`"
        )
    names = [c["name"] for c in manifest["columns"]]
    chunk, n = int(manifest["chunk"]), int(manifest["n"])
    rows_of = {i: min(chunk, n - i * chunk) for i in done}
    # one array per column, filled chunk by chunk: the reader holds the table once, plus a chunk
    columns: dict[str, np.ndarray] = {}
    start = 0
    for i in done:
        path = chunk_path(out, i)
        rows = rows_of[i]
        try:
            with np.load(path) as data:
                found = sorted(data.files)
                if found != sorted(names):
                    raise CampaignError(f"{path} has columns {found}, the manifest {names}")
                for name in names:
                    column = data[name]
                    if column.shape != (rows,):
                        raise CampaignError(
                            f"{path}: column {name!r} has shape {column.shape}, not ({rows},)"
                        )
                    if name not in columns:
                        columns[name] = np.empty(sum(rows_of.values()), dtype=column.dtype)
                    columns[name][start : start + rows] = column
        except (OSError, ValueError) as exc:
            raise CampaignError(f"cannot read {path}: {exc}") from None
        start += rows
    for name in names:
        columns.setdefault(name, np.empty(0))
    return CampaignData(columns=columns, manifest=manifest, complete=complete)
