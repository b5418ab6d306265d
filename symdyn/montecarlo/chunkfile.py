"""The bytes of one campaign chunk: a Parquet file, one column per table column.

A chunk is written as a single Parquet file (Apache Arrow's ``pyarrow``), so that the campaign
folder is a Parquet dataset that pandas, polars, DuckDB and Dask read without symdyn. The
writer's options are fixed here, not left to the library's defaults: one row group, zstd
compression at level 3, no dictionary encoding (the columns are mostly distinct floats), column
statistics on, the Arrow schema stored. The same columns therefore give the same bytes with the
same pyarrow, and the values, the only thing the campaign's guarantees are about, are stored
exactly (float64, int64 and int8, no conversion). The file's schema metadata names the campaign
(``symdyn.campaign``: the manifest's key) and the chunk (``symdyn.chunk``).

:func:`encode_chunk` makes the bytes, :func:`decode_chunk` reads them back into NumPy columns;
:mod:`symdyn.montecarlo.integrity` checks them against the chunk's record first.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "MAGIC", "PARQUET", "SUFFIX", "ChunkDecodeError", "ChunkFormat", "decode_chunk", "encode_chunk",
]  # fmt: skip

#: A Parquet file starts and ends with these four bytes.
MAGIC = b"PAR1"
#: The chunk file's suffix.
SUFFIX = ".parquet"

_OPTIONS = {
    "compression": "zstd",
    "compression_level": 3,
    "use_dictionary": False,
    "write_statistics": True,
    "store_schema": True,
}


class ChunkDecodeError(ValueError):
    """The bytes are not a readable Parquet chunk (the reason in the message)."""


def _pyarrow() -> tuple[Any, Any]:
    # a dependency of symdyn, imported when a chunk is written or read (not by `import symdyn`)
    import pyarrow as pa
    import pyarrow.parquet as pq

    return pa, pq


def encode_chunk(columns: Mapping[str, np.ndarray], key: str, i: int) -> bytes:
    """The Parquet bytes of chunk ``i`` of the campaign whose manifest key is ``key``.

    Parameters
    ----------
    columns : mapping of str to ndarray, shape (N,)
        The chunk's columns in the table's order (``index`` first).
    key : str
        The manifest's key, stored in the file's metadata.
    i : int
        The chunk's number, stored in the file's metadata.

    Returns
    -------
    bytes
    """
    pa, pq = _pyarrow()
    arrays = [pa.array(np.ascontiguousarray(v)) for v in columns.values()]
    metadata = {"symdyn.campaign": key, "symdyn.chunk": str(i)}
    table = pa.Table.from_arrays(arrays, names=list(columns), metadata=metadata)
    sink = pa.BufferOutputStream()
    rows = max(1, table.num_rows)
    pq.write_table(table, sink, row_group_size=rows, **_OPTIONS)
    return bytes(sink.getvalue().to_pybytes())


def decode_chunk(data: bytes, names: Sequence[str]) -> tuple[list[str], dict[str, np.ndarray]]:
    """The column names a chunk file holds, and its columns ``names`` as NumPy arrays.

    Parameters
    ----------
    data : bytes
        The chunk file's bytes.
    names : sequence of str
        The columns to return (those of them the file has).

    Returns
    -------
    found : list of str
        Every column name in the file, in its order.
    columns : dict of str to ndarray
        The columns of ``names`` found, each one-dimensional, the file's dtype.

    Raises
    ------
    ChunkDecodeError
        Not a Parquet file, or one that pyarrow cannot read (a column with nulls included:
        a chunk has none).
    """
    if not (data.startswith(MAGIC) and data.endswith(MAGIC)):
        raise ChunkDecodeError("it is not a Parquet file (no PAR1 marks at both ends)")
    pa, pq = _pyarrow()
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise ChunkDecodeError(f"it is not a readable Parquet file ({exc})") from None
    found = list(table.column_names)
    columns: dict[str, np.ndarray] = {}
    for name in names:
        if name not in found:
            continue
        column = table.column(name)
        if column.null_count:
            raise ChunkDecodeError(f"its column {name!r} has {column.null_count} missing values")
        array = column.to_numpy()
        columns[name] = array if array.flags.writeable else array.copy()
    return found, columns


class ChunkFormat(NamedTuple):
    """How a chunk file is recognised and read (this format's, or an older one's to convert)."""

    #: For messages: "it is not a {name} file".
    name: str
    #: The bytes a file of the format starts with.
    magic: bytes
    #: ``decode(data, names) -> (found, columns)``, raising :class:`ChunkDecodeError`.
    decode: Callable[[bytes, Sequence[str]], tuple[list[str], dict[str, np.ndarray]]]


#: The chunk format of ``symdyn-montecarlo/3``.
PARQUET = ChunkFormat("Parquet", MAGIC, decode_chunk)
