"""Checking a campaign's files: each chunk's SHA-256 and rows, and the manifest's own key.

Every chunk file ``chunks/chunk-NNNNNN.parquet`` has a record beside it,
``chunks/_chunk-NNNNNN.json`` (the leading underscore keeps Parquet readers from taking it for
data), written in the same atomic step and renamed into place after the chunk file (so a chunk
is finished once its record is there)::

    {"chunk": 3, "start": 12, "stop": 16, "rows": 4, "bytes": 2718, "sha256": "9f2c...",
     "campaign": "<the manifest's key>"}

The manifest holds a ``key``: the SHA-256 of what fixes the campaign's numbers and its cut
(model, spec, backend, ``n``, ``chunk``, ``n_chunks``, columns, status codes). A reader
(:func:`symdyn.montecarlo.storage.load_campaign`) checks the manifest against its key and
``n_chunks`` against ``ceil(n / chunk)`` (:func:`check_manifest`), and every chunk against
its record and the manifest (:func:`verify_chunk`): its bytes' SHA-256 and size, its columns,
its rows and the sample numbers it holds. Anything that does not match is a
:class:`~symdyn.errors.CampaignDataError` naming the file and what is wrong; a resumed run
(:func:`symdyn.montecarlo.runner.run_campaign` with ``resume=True``) removes such a chunk and
computes it again, to the same bits.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CampaignDataError
from .chunkfile import PARQUET, ChunkDecodeError, ChunkFormat

__all__ = [
    "KEY_FIELDS", "RESUME_HINT", "campaign_key", "check_manifest", "chunk_bounds",
    "chunk_record", "record_bytes", "verify_chunk",
]  # fmt: skip

#: The manifest entries its ``key`` covers: what a hand edit must not change unnoticed.
KEY_FIELDS = ("model", "spec", "backend", "n", "chunk", "n_chunks", "columns", "status")

#: What every message about a damaged chunk ends with.
RESUME_HINT = "run `symdyn montecarlo run ... --resume` to recompute it"


def _canonical(value: Any) -> str:
    # through JSON once (as the manifest is written, default=str), then sorted: the same text
    # for the manifest in memory and the manifest read back
    return json.dumps(json.loads(json.dumps(value, default=str)), sort_keys=True)


def campaign_key(manifest: Mapping[str, Any]) -> str:
    """The SHA-256 (hex) of the manifest's :data:`KEY_FIELDS`."""
    core = {name: manifest.get(name) for name in KEY_FIELDS}
    return hashlib.sha256(_canonical(core).encode("utf-8")).hexdigest()


def _positive_int(manifest: Mapping[str, Any], name: str, path: Path) -> int:
    value = manifest.get(name)
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise CampaignDataError(
            f"{path}: {name} is {value!r}, not an integer >= 1 (the manifest was edited or "
            "damaged); run the campaign again with --force",
            str(path),
        )
    return value


def check_manifest(manifest: Mapping[str, Any], path: Path) -> tuple[int, int, int]:
    """``(n, chunk, n_chunks)`` of a manifest, checked: ``n_chunks = ceil(n / chunk)`` and the
    manifest's ``key`` equal to :func:`campaign_key` of it.

    Raises
    ------
    CampaignDataError
        Naming the manifest's file and what does not match (a hand edit of ``n``, ``chunk``
        or ``n_chunks`` makes a partial campaign look complete otherwise).
    """
    n, chunk = _positive_int(manifest, "n", path), _positive_int(manifest, "chunk", path)
    n_chunks = _positive_int(manifest, "n_chunks", path)
    if n_chunks != -(-n // chunk):
        raise CampaignDataError(
            f"{path}: n_chunks is {n_chunks}, but n = {n} in chunks of {chunk} makes "
            f"{-(-n // chunk)}: the manifest was edited or damaged; restore it, or run the "
            "campaign again with --force",
            str(path),
        )
    if manifest.get("key") != campaign_key(manifest):
        raise CampaignDataError(
            f"{path}: its entries ({', '.join(KEY_FIELDS)}) do not match its key: the manifest "
            "was edited or damaged after the run started; restore it, or run the campaign "
            "again with --force",
            str(path),
        )
    return n, chunk, n_chunks


def chunk_bounds(n: int, chunk: int, i: int) -> tuple[int, int]:
    """The samples ``start .. stop-1`` of chunk ``i``."""
    return i * chunk, min(n, (i + 1) * chunk)


def chunk_record(i: int, data: bytes, index: np.ndarray, key: str) -> dict[str, Any]:
    """The record of chunk ``i`` whose file holds ``data`` and the sample numbers ``index``."""
    start = int(index[0]) if index.size else 0
    return {"chunk": i, "start": start, "stop": start + int(index.size), "rows": int(index.size),
            "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest(),
            "campaign": key}  # fmt: skip


def record_bytes(record: Mapping[str, Any]) -> bytes:
    """The record as the file's bytes (JSON)."""
    return (json.dumps(dict(record), indent=1) + "\n").encode("utf-8")


def _damaged(path: Path, problem: str) -> CampaignDataError:
    return CampaignDataError(f"{path} is damaged: {problem}; {RESUME_HINT}", str(path))


def _record(text: bytes | None, path: Path) -> dict[str, Any]:
    if text is None:
        raise _damaged(path, "it has no checksum record (.json beside it), so it cannot be "
                             "verified")  # fmt: skip
    try:
        record = json.loads(text.decode("utf-8"))
        if not isinstance(record, dict):
            raise ValueError("not a JSON object")
        for name in ("chunk", "start", "stop", "rows", "bytes"):
            int(record[name])
        str(record["sha256"])
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise _damaged(path, f"its checksum record is unreadable ({exc})") from None
    return record


def verify_chunk(
    i: int,
    data: bytes,
    record_text: bytes | None,
    manifest: Mapping[str, Any],
    path: Path,
    known: Mapping[str, int] | None = None,
    fmt: ChunkFormat = PARQUET,
) -> dict[str, np.ndarray]:
    """Chunk ``i``'s columns, from its file's bytes ``data``, checked against its record and the
    manifest (already checked by :func:`check_manifest`).

    Parameters
    ----------
    i : int
    data : bytes
        The chunk file's bytes.
    record_text : bytes or None
        Its record file's bytes (None: there is none).
    manifest : mapping
    path : pathlib.Path
        The chunk file, for the messages.
    known : mapping of str to int, optional
        Other chunks' recorded SHA-256 -> chunk number, to name the chunk a copy came from.
    fmt : ChunkFormat, optional
        The file format (default Parquet; an older campaign's NPZ to convert it).

    Raises
    ------
    CampaignDataError
        Naming ``path`` and what is wrong: empty, truncated or altered (size or checksum),
        not a Parquet file, a copy of another chunk, another campaign's, wrong columns or rows.
    """
    record = _record(record_text, path)
    n, chunk = int(manifest["n"]), int(manifest["chunk"])
    start, stop = chunk_bounds(n, chunk, i)
    if record.get("campaign") != manifest.get("key"):
        raise _damaged(path, "its record belongs to another campaign (another manifest key)")
    if int(record["chunk"]) != i:
        raise _damaged(path, f"its record is that of chunk {record['chunk']} (a copied file)")
    if not data:
        raise _damaged(path, "it is empty (0 bytes)")
    if not data.startswith(fmt.magic):
        raise _damaged(path, f"it is not a {fmt.name} file (it does not start with {fmt.magic!r})")
    sha = hashlib.sha256(data).hexdigest()
    if sha != record["sha256"]:
        source = (known or {}).get(sha)
        if source is not None and source != i:
            raise _damaged(path, f"it is a copy of chunk {source} (the same bytes)")
        size = f"{len(data)} bytes, {int(record['bytes'])} written"
        what = "truncated" if len(data) < int(record["bytes"]) else "altered"
        raise _damaged(path, f"its SHA-256 differs from the one recorded ({what}: {size})")
    if (int(record["start"]), int(record["stop"]), int(record["rows"])) != (
        start, stop, stop - start
    ):  # fmt: skip
        raise _damaged(path, f"it holds samples {record['start']} .. {int(record['stop']) - 1}"
                             f", not {start} .. {stop - 1}")  # fmt: skip
    return _columns(data, path, [c["name"] for c in manifest["columns"]], start, stop, fmt)


def _columns(
    data: bytes, path: Path, names: Sequence[str], start: int, stop: int, fmt: ChunkFormat
) -> dict[str, np.ndarray]:
    rows = stop - start
    try:
        found, columns = fmt.decode(data, names)
    except ChunkDecodeError as exc:
        raise _damaged(path, str(exc)) from None
    if sorted(found) != sorted(names):
        raise _damaged(path, f"it has columns {sorted(found)}, the manifest {sorted(names)}")
    for name, column in columns.items():
        if column.shape != (rows,):
            raise _damaged(path, f"column {name!r} has shape {column.shape}, not ({rows},)")
    if not np.array_equal(columns["index"], np.arange(start, stop)):
        raise _damaged(path, f"its index column is not the samples {start} .. {stop - 1}")
    return columns
