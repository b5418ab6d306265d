"""Benchmark: the campaign chunk file, Parquet (today's format) against NPZ (the old one).

Run from the repository root (after ``pip install -e '.[test]'``)::

    python benchmarks/bench_storage.py           # chunks of 4096 and 65536 samples
    python benchmarks/bench_storage.py --quick   # 4096 only, fewer repeats

The chunk is a real one: the first ``N`` samples of the EDL campaign
(``models/mars_entry_edl.toml`` on ``mars_entry``, NumPy backend, ``compute_chunk``), 13
columns (index, status, t_end, the 5 end states, 5 dispersed quantities). Side by side in one
process, alternating, best of the repeats: encoding the chunk's bytes
(``symdyn.montecarlo.chunkfile.encode_chunk`` against ``symdyn.files.write_npz``, the old
writer) and reading them back into NumPy columns (``decode_chunk`` against ``numpy.load``),
the file's size, and the time to compute the chunk itself, which the encoding is a fraction
of. Both round trips are checked to give the chunk's values back exactly.

Results are written, with the machine they ran on, to
``benchmarks/results/<date>-storage-vm.json`` (``--out`` to choose the folder).
"""

from __future__ import annotations

import argparse
import io
import json
import platform
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import ROOT, cpu_model, shown_path  # noqa: E402


def _chunk(n: int) -> tuple[dict[str, np.ndarray], float]:
    from symdyn import load_model
    from symdyn.montecarlo import load_spec
    from symdyn.montecarlo.chunk import ChunkContext, ChunkTask, bounds_check, compute_chunk
    from symdyn.montecarlo.engines import NumpyEngine

    model, spec = load_model("mars_entry"), load_spec(ROOT / "models" / "mars_entry_edl.toml")
    params = model.bind()
    engine = NumpyEngine(model)
    ctx = ChunkContext(model, spec, engine, *spec.nominal(model, params), params.array.copy(),
                       bounds_check(model, spec))  # fmt: skip
    task = ChunkTask(model.source, {}, spec.to_dict(), engine.name, 0, 0, n)
    start = time.perf_counter()
    columns = compute_chunk(ctx, task)
    return columns, time.perf_counter() - start


def _npz(columns: dict[str, np.ndarray]) -> bytes:
    from symdyn.files import write_npz

    buffer = io.BytesIO()
    write_npz(buffer, columns)
    return buffer.getvalue()


def _read_npz(data: bytes, names: list[str]) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        return {name: npz[name] for name in names}


def _best(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def measure(n: int, repeats: int) -> dict:
    from symdyn.montecarlo.chunkfile import decode_chunk, encode_chunk

    columns, compute_s = _chunk(n)
    names = list(columns)
    parquet, npz = encode_chunk(columns, "key", 0), _npz(columns)
    for back in (decode_chunk(parquet, names)[1], _read_npz(npz, names)):
        assert all(np.array_equal(back[k], v) and back[k].dtype == v.dtype
                   for k, v in columns.items())  # fmt: skip
    times = {"parquet_write": [], "npz_write": [], "parquet_read": [], "npz_read": []}
    for _ in range(repeats):  # alternating: the shared VM's speed drifts within seconds
        times["parquet_write"].append(_best(lambda: encode_chunk(columns, "key", 0), 3))
        times["npz_write"].append(_best(lambda: _npz(columns), 3))
        times["parquet_read"].append(_best(lambda: decode_chunk(parquet, names), 3))
        times["npz_read"].append(_best(lambda: _read_npz(npz, names), 3))
    best = {k: min(v) for k, v in times.items()}
    return {
        "samples": n, "columns": len(names), "compute_chunk_s": compute_s,
        "bytes": {"parquet": len(parquet), "npz": len(npz), "raw": 8 * n * len(names)},
        "seconds": best,
        "ratios": {"write_parquet_over_npz": best["parquet_write"] / best["npz_write"],
                   "read_parquet_over_npz": best["parquet_read"] / best["npz_read"],
                   "write_parquet_over_compute": best["parquet_write"] / compute_s},
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    import pyarrow

    sizes, repeats = ((4096,), 3) if args.quick else ((4096, 65536), 7)
    cases = [measure(n, repeats) for n in sizes]
    result = {
        "date": date.today().isoformat(), "machine": cpu_model(),
        "python": platform.python_version(),
        "numpy": np.__version__, "pyarrow": pyarrow.__version__, "cases": cases,
    }  # fmt: skip
    for case in cases:
        r, b = case["ratios"], case["bytes"]
        print(f"N = {case['samples']}: Parquet {b['parquet']} B, NPZ {b['npz']} B "
              f"(raw {b['raw']} B); write Parquet/NPZ {r['write_parquet_over_npz']:.2f}x, "
              f"read {r['read_parquet_over_npz']:.2f}x; writing is "
              f"{100 * r['write_parquet_over_compute']:.2f} % of computing the chunk")  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{result['date']}-storage-vm.json"
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {shown_path(path)}")


if __name__ == "__main__":
    main()
