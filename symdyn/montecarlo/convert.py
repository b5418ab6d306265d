"""Converting a campaign folder of symdyn's NPZ format (``symdyn-montecarlo/2``) to Parquet.

Before the Parquet format (:mod:`symdyn.montecarlo.storage`), a campaign folder held
``manifest.json`` and ``chunks/chunk-NNNNNN.npz`` with a record ``chunks/chunk-NNNNNN.json``
(size, rows, SHA-256) beside each. :func:`convert_campaign` checks every chunk against its
record exactly as a reader of that format did (all of them, before anything is written), then
writes each again as a Parquet chunk with the same
columns and values (no arithmetic: the arrays are copied), then the new manifest, and only then
removes the old files, holding the folder's writer lock throughout. An interrupted conversion
is run again: before the new manifest is in place every NPZ file is still there and all are
converted again; after it, only the old files are left to remove.
"""

from __future__ import annotations

import contextlib
import io
import json
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import CampaignDataError, CampaignError
from .chunkfile import SUFFIX, ChunkDecodeError, ChunkFormat
from .integrity import check_manifest, verify_chunk
from .lock import campaign_lock
from .storage import (
    LEGACY_MANIFEST,
    MANIFEST,
    legacy_format,
    read_manifest,
    write_chunk,
    write_manifest,
)

__all__ = ["NPZ", "convert_campaign"]

_OLD = "symdyn-montecarlo/2"


def _decode_npz(data: bytes, names: Sequence[str]) -> tuple[list[str], dict[str, np.ndarray]]:
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return list(npz.files), {name: npz[name] for name in names if name in npz.files}
    except (zipfile.BadZipFile, OSError, ValueError, KeyError, EOFError) as exc:
        raise ChunkDecodeError(f"it is not a readable NPZ (zip) file ({exc})") from None


#: The chunk format of ``symdyn-montecarlo/2``: a NumPy ``.npz`` (a zip) of 1-D arrays.
NPZ = ChunkFormat("NPZ (zip)", b"PK\x03\x04", _decode_npz)


def _old_files(out: Path, i: int) -> tuple[Path, Path]:
    return out / "chunks" / f"chunk-{i:06d}.npz", out / "chunks" / f"chunk-{i:06d}.json"


def _read_old_chunk(out: Path, i: int, manifest: dict[str, object]) -> dict[str, np.ndarray]:
    data_path, record = _old_files(out, i)
    try:
        data = data_path.read_bytes()
    except FileNotFoundError:
        raise CampaignError(
            f"{data_path} is missing: the NPZ campaign is not complete; finish it with the "
            "symdyn version that wrote it (`symdyn montecarlo run ... --resume`) and convert "
            "it then, or run it again with --force"
        ) from None
    text = record.read_bytes() if record.is_file() else None
    return verify_chunk(i, data, text, manifest, data_path, fmt=NPZ)


def convert_campaign(out: Path | str) -> int:
    """Rewrite a ``symdyn-montecarlo/2`` (NPZ) campaign folder in the Parquet format, in place.

    Parameters
    ----------
    out : path
        The campaign folder.

    Returns
    -------
    int
        The number of chunks converted.

    Raises
    ------
    CampaignError
        The folder holds no NPZ campaign (a Parquet one is left as it is: nothing to do is an
        error only where there is no campaign at all), or a chunk is missing.
    CampaignDataError
        A chunk does not match its record (the message names it); nothing is removed.

    Examples
    --------
    From the command line: ``symdyn montecarlo convert runs/edl``.
    """
    out = Path(out)
    if legacy_format(out) != _OLD:
        read_manifest(out)  # no campaign, or format 1: the reader's message; else Parquet
        return 0
    with campaign_lock(out):
        manifest = json.loads((out / LEGACY_MANIFEST).read_text(encoding="utf-8"))
        _, _, n_chunks = check_manifest(manifest, out / LEGACY_MANIFEST)
        if (out / MANIFEST).is_file():  # an interrupted conversion, after its new manifest
            _remove_old(out, n_chunks)
            return 0
        for i in range(n_chunks):  # every chunk checked before anything is written
            _read_old_chunk(out, i, manifest)
        for i in range(n_chunks):
            write_chunk(out, i, _read_old_chunk(out, i, manifest), str(manifest["key"]))
        new = {k: v for k, v in manifest.items() if k not in ("format", "key")}
        new["chunk_files"] = "chunks/chunk-{index:06d}" + SUFFIX
        new["converted_from"] = _OLD
        write_manifest(out, new)
        if read_manifest(out)["key"] != manifest["key"]:  # the key covers the same fields
            raise CampaignDataError(f"{out / MANIFEST}: the converted manifest's key differs",
                                    str(out / MANIFEST))  # fmt: skip
        _remove_old(out, n_chunks)
    return n_chunks


def _remove_old(out: Path, n_chunks: int) -> None:
    """Remove the NPZ chunks, their records and the old manifest (the last: it marks the
    folder as one to convert until everything else is gone)."""
    for i in range(n_chunks):
        for path in _old_files(out, i):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
    (out / LEGACY_MANIFEST).unlink()
