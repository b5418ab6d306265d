"""The on-disk format of a campaign: a Parquet dataset, one file per chunk, and a manifest.

A campaign folder holds::

    _manifest.json                what was run: model, spec, n, chunk size, backend, columns, key
    _writer.lock                  while a run writes the folder: who (symdyn.montecarlo.lock)
    chunks/chunk-000000.parquet   samples 0 .. chunk-1
    chunks/_chunk-000000.json     its record: rows, sample range, size and SHA-256 of the file
    chunks/chunk-000001.parquet   samples chunk .. 2 chunk-1
    ...

The folder is a Parquet dataset: ``pandas.read_parquet(folder)``, ``polars.read_parquet(
f"{folder}/chunks/*.parquet")``, DuckDB's ``read_parquet('folder/chunks/*.parquet')`` and
``dask.dataframe.read_parquet(folder)`` read the table without symdyn. Every file that is not
data starts with ``_`` (temporary files with ``.``), the prefixes Parquet readers skip. The
rows come in sample order for up to a million chunks (the file names sort as the chunks);
the ``index`` column is the sample number in any case.

Every chunk file is complete or absent: it is written under a temporary name in the same
folder and renamed (:func:`symdyn.files.atomic_write_all`), then its record beside it, so an
interrupted run leaves only whole chunks, and a resumed run computes exactly the missing ones.
The manifest is written once, when the run starts. A reader checks everything
(:mod:`symdyn.montecarlo.integrity`): the manifest against its key, each chunk against its
record; a damaged chunk is an error naming it, which a resumed run repairs.

A chunk file (:mod:`symdyn.montecarlo.chunkfile`) has one column per table column, all of
the chunk's length: ``index`` (int64, the sample numbers), ``status`` (int8, the codes of
:data:`symdyn.montecarlo.propagate.STATUS`), ``t_end`` (s), the end state by state name, and
every dispersed quantity by its target name (``x0.h``, ``params.beta``, ``inputs.sigma``).
The manifest's ``columns`` lists them with units. :func:`load_campaign` reads a folder back
into one table in sample order, every file verified.

A folder written by symdyn before the Parquet format (``manifest.json`` of format
``symdyn-montecarlo/2``, NPZ chunks) is refused by the readers with a message that says how to
convert it: ``symdyn montecarlo convert DIR`` (:func:`symdyn.montecarlo.convert.convert_campaign`).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CampaignDataError, CampaignError
from ..files import atomic_write, atomic_write_all, inside
from ..optional import import_optional
from .chunkfile import SUFFIX, encode_chunk
from .integrity import campaign_key, check_manifest, chunk_record, record_bytes, verify_chunk

__all__ = [
    "FORMAT", "LEGACY_MANIFEST", "MANIFEST", "CampaignData", "chunk_files", "chunk_path",
    "finished_chunks", "legacy_format", "load_campaign", "read_chunk", "read_manifest",
    "record_path", "remove_campaign", "remove_chunk", "remove_temporaries", "verified_chunks",
    "write_chunk", "write_manifest",
]  # fmt: skip

#: The format tag of the manifest; a reader refuses other formats.
FORMAT = "symdyn-montecarlo/3"
#: The manifest's file name (a leading ``_``: Parquet readers skip it).
MANIFEST = "_manifest.json"
#: The manifest of the formats before Parquet (1 and 2: NPZ chunks).
LEGACY_MANIFEST = "manifest.json"
CHUNKS = "chunks"
_CHUNK_FILE = re.compile(r"chunk-(\d{6,})\.parquet")
#: What the temporary files of interrupted chunk and record writes are called.
_TEMPORARIES = (".chunk-*.tmp", "._chunk-*.tmp")


def _chunk_name(i: int) -> str:
    return f"{CHUNKS}/chunk-{i:06d}{SUFFIX}"


def chunk_path(out: Path, i: int) -> Path:
    """The file of chunk ``i``."""
    return Path(out) / _chunk_name(i)


def record_path(out: Path, i: int) -> Path:
    """The record (size, rows, SHA-256) of chunk ``i``, beside its file."""
    return Path(out) / CHUNKS / f"_chunk-{i:06d}.json"


def write_chunk(
    out: Path, i: int, columns: Mapping[str, np.ndarray], key: str | None = None
) -> Path:
    """Write chunk ``i`` and its record atomically; returns its path.

    ``key`` is the manifest's (:func:`~symdyn.montecarlo.integrity.campaign_key`), read from
    the folder's manifest when not given.

    Raises
    ------
    OutputError
        ``chunks/`` is a link pointing out of ``out``.
    OSError
        The write failed (disk full, no permission): neither file is left half-written.
    """
    path = inside(out, _chunk_name(i))
    if key is None:
        key = str(read_manifest(out).get("key", "")) if (Path(out) / MANIFEST).is_file() else ""
    data = encode_chunk(columns, key, i)
    record = chunk_record(i, data, np.asarray(columns["index"]), key)
    # the chunk is renamed into place first, its record second: a chunk is finished once its
    # record is there (a chunk left without one is recomputed by --resume)
    atomic_write_all([(path, data), (inside(out, record_path(Path(""), i)), record_bytes(record))])
    return path


def write_manifest(out: Path, manifest: Mapping[str, Any]) -> None:
    """Write the manifest atomically (JSON, indented), with its ``key``
    (:func:`~symdyn.montecarlo.integrity.campaign_key`)."""
    # default=str: build options such as sympy numbers are recorded as text
    body = {"format": FORMAT, **manifest}
    body["key"] = campaign_key(body)
    text = json.dumps(body, indent=2, default=str) + "\n"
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
        old = legacy_format(out)
        if old == "symdyn-montecarlo/2":
            raise CampaignError(
                f"{out} holds a campaign in symdyn's NPZ format ({old}), which this version "
                f"reads only to convert it: run `symdyn montecarlo convert {out}` (it checks "
                "every chunk and rewrites it as Parquet, the same values), or run the campaign "
                "again with --force"
            ) from None
        if old is not None:
            raise CampaignError(
                f"{Path(out) / LEGACY_MANIFEST} was written by an older symdyn ({old}), "
                "without chunk checksums: run the campaign again with --force (or read its "
                "chunk files with numpy.load)"
            ) from None
        raise CampaignError(f"{out} is not a campaign folder: it has no {MANIFEST}") from None
    except (OSError, ValueError) as exc:  # UnicodeDecodeError and JSONDecodeError included
        raise CampaignError(f"cannot read {path}: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CampaignError(f"{path} is not a {FORMAT} manifest")
    return data


def legacy_format(out: Path) -> str | None:
    """The format of a campaign written before the Parquet format in ``out`` (its
    ``manifest.json``'s ``format``, e.g. ``"symdyn-montecarlo/2"``), None if there is none."""
    with contextlib.suppress(OSError, ValueError):
        data = json.loads((Path(out) / LEGACY_MANIFEST).read_text(encoding="utf-8"))
        if isinstance(data, dict) and str(data.get("format", "")).startswith("symdyn-montecarlo/"):
            return str(data["format"])
    return None


def chunk_files(out: Path) -> dict[int, Path]:
    """Every chunk file in the folder, by number (listed once: no work per chunk of ``n``)."""
    folder = Path(out) / CHUNKS
    found: dict[int, Path] = {}
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        with os.scandir(folder) as entries:
            for entry in entries:
                match = _CHUNK_FILE.fullmatch(entry.name)
                if match:
                    found[int(match.group(1))] = folder / entry.name
    return dict(sorted(found.items()))


def finished_chunks(out: Path, n_chunks: int) -> list[int]:
    """The chunks ``< n_chunks`` whose files exist (only whole chunks: writes are renamed into
    place), unverified: :func:`read_chunk` checks one."""
    return [i for i in chunk_files(out) if i < n_chunks]


def read_chunk(
    out: Path, i: int, manifest: Mapping[str, Any], known: Mapping[str, int] | None = None
) -> dict[str, np.ndarray]:
    """Chunk ``i``'s columns, verified (:func:`~symdyn.montecarlo.integrity.verify_chunk`).

    Raises
    ------
    CampaignDataError
        The chunk is damaged or cannot be read.
    """
    path = chunk_path(out, i)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise CampaignDataError(f"cannot read {path}: {exc.strerror or exc}", str(path)) from None
    try:
        record: bytes | None = record_path(out, i).read_bytes()
    except FileNotFoundError:
        record = None
    except OSError as exc:
        raise CampaignDataError(f"cannot read {record_path(out, i)}: {exc}", str(path)) from None
    return verify_chunk(i, data, record, manifest, path, known)


def _known_checksums(out: Path, done: list[int]) -> dict[str, int]:
    """The recorded SHA-256 of the chunks ``done`` -> their number (to name a copy's source)."""
    known: dict[str, int] = {}
    for i in done:
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError, AttributeError):
            known.setdefault(str(json.loads(record_path(out, i).read_bytes())["sha256"]), i)
    return known


def verified_chunks(
    out: Path, manifest: Mapping[str, Any]
) -> Iterator[tuple[int, CampaignDataError | None]]:
    """Each chunk file of the campaign, with None if it verifies, else the error saying why not."""
    done = finished_chunks(out, int(manifest["n_chunks"]))
    known = _known_checksums(out, done)
    for i in done:
        try:
            read_chunk(out, i, manifest, known)
        except CampaignDataError as exc:
            yield i, exc
        else:
            yield i, None


def remove_chunk(out: Path, i: int) -> None:
    """Remove chunk ``i``'s file and record (a damaged chunk, before it is computed again)."""
    chunk_path(out, i).unlink(missing_ok=True)
    record_path(out, i).unlink(missing_ok=True)


def remove_temporaries(out: Path) -> None:
    """Remove the temporary files of interrupted chunk writes (the writer's job, never a
    reader's: a reader could be looking at a campaign that is still being written)."""
    for pattern in _TEMPORARIES:
        for stray in (Path(out) / CHUNKS).glob(pattern):
            with contextlib.suppress(OSError):  # a read-only folder keeps them; nobody reads them
                stray.unlink(missing_ok=True)


def remove_campaign(out: Path) -> None:
    """Remove a campaign's manifest and chunk files (this format's or an older one's), and
    nothing else of the folder."""
    out = Path(out)
    folder = out / CHUNKS
    if folder.is_dir():
        for f in folder.iterdir():
            if f.name.startswith(("chunk-", ".chunk-", "_chunk-", "._chunk-")):
                f.unlink()
        if not any(folder.iterdir()):
            folder.rmdir()
    (out / MANIFEST).unlink(missing_ok=True)
    if legacy_format(out) is not None:
        (out / LEGACY_MANIFEST).unlink()


@dataclass(frozen=True, eq=False)
class CampaignData:
    """A campaign read back: one table in sample order, and its manifest.

    A table by column, as a DataFrame is: ``data["h"]`` is a column (a :class:`KeyError`
    listing the columns for an unknown name), ``data.keys()`` and ``for name in data`` give
    the column names, ``len(data)`` the number of samples, and :meth:`to_dataframe` a pandas
    DataFrame with the units in ``attrs``.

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

    def keys(self) -> list[str]:
        """The column names, in the table's order (``for name in data`` gives them too)."""
        return list(self.columns)

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        """The number of samples (rows), as ``len`` of a DataFrame."""
        return len(self.columns["index"]) if "index" in self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        """One column, shape (N,), e.g. ``data["h"]`` or ``data["x0.h"]``.

        Raises
        ------
        KeyError
            ``name`` is not a column; the message lists the columns.
        """
        if name not in self.columns:
            raise KeyError(
                f"campaign has no column {name!r}; columns are {', '.join(self.columns)}"
            )
        return self.columns[name]

    def to_dataframe(self) -> Any:
        """The table as a pandas DataFrame (``pip install 'symdyn[data]'``).

        Returns
        -------
        pandas.DataFrame
            One column per campaign column, in order (``index`` and ``status`` included, with
            their dtypes), indexed by the sample number (named ``sample``); ``attrs``:
            ``units`` (column -> unit), ``status_names`` (code -> name), ``model`` (its name)
            and ``complete``.

        Raises
        ------
        ImportError
            pandas is not installed.
        """
        pd = import_optional("pandas")
        index = pd.Index(np.array(self.columns.get("index", ())), name="sample")
        frame = pd.DataFrame({k: np.array(v) for k, v in self.columns.items()}, index=index)
        frame.attrs = {"units": self.units, "status_names": self.status_names,
                       "model": str((self.manifest.get("model") or {}).get("name", "")),
                       "complete": self.complete}  # fmt: skip
        return frame


def load_campaign(out: Path | str, *, allow_partial: bool = False) -> CampaignData:
    """Read a campaign folder into one table, rows in sample order, every file verified.

    Parameters
    ----------
    out : path
    allow_partial : bool
        Read an unfinished campaign's finished chunks instead of refusing it.

    Raises
    ------
    CampaignError
        Not a campaign folder, or a missing chunk (unless ``allow_partial``).
    CampaignDataError
        A manifest edited by hand (``n``, ``chunk``, ``n_chunks`` inconsistent with each
        other or with its key), a chunk file beyond ``n_chunks``, or a damaged chunk
        (:mod:`~symdyn.montecarlo.integrity`), named with what is wrong; ``--resume``
        recomputes a damaged chunk.
    """
    out = Path(out)
    manifest = read_manifest(out)
    n, chunk, n_chunks = check_manifest(manifest, out / MANIFEST)
    files = chunk_files(out)
    beyond = [i for i in files if i >= n_chunks]
    if beyond:
        raise CampaignDataError(
            f"{files[beyond[0]]} lies beyond the campaign's {n_chunks} chunks (n = {n}, chunk "
            f"= {chunk}): the folder mixes two campaigns, or its manifest was edited; remove "
            "the file, or run the campaign again with --force",
            str(files[beyond[0]]),
        )
    done = list(files)
    complete = len(done) == n_chunks
    if not complete and not allow_partial:
        missing = n_chunks - len(done)
        raise CampaignError(
            f"{out}: {missing} of {n_chunks} chunks are missing (an interrupted run): finish it "
            "with `symdyn montecarlo run ... --resume`"
        )
    names = [c["name"] for c in manifest["columns"]]
    rows_of = {i: min(chunk, n - i * chunk) for i in done}
    known = _known_checksums(out, done)
    # one array per column, filled chunk by chunk: the reader holds the table once, plus a chunk
    columns: dict[str, np.ndarray] = {}
    start = 0
    for i in done:
        rows = rows_of[i]
        for name, column in read_chunk(out, i, manifest, known).items():
            if name not in columns:
                columns[name] = np.empty(sum(rows_of.values()), dtype=column.dtype)
            columns[name][start : start + rows] = column
        start += rows
    for name in names:
        columns.setdefault(name, np.empty(0))
    return CampaignData(columns=columns, manifest=manifest, complete=complete)
