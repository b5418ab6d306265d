"""Benchmarks: ``expm_numeric``'s accuracy and time against scipy's, side by side.

Accuracy: the normwise relative error (1-norm) against 50-digit ``mpmath.expm`` on the test
set of ``tests/linear/test_expm_numeric.py`` (the classic hard matrices, loaded from that file
so that the benchmark and the tests see the same ones), for ``expm_numeric``,
``scipy.linalg.expm`` and ``scipy.sparse.linalg.expm`` (Al-Mohy and Higham's algorithm in
Python, with their triangular Code Fragment 2.1). Time: the best of repeated calls on
matrices of a few sizes and structures, in one process, with the ratio to
``scipy.linalg.expm``::

    python benchmarks/bench_expm.py           # writes results/<date>-expm-<host>.json
    python benchmarks/bench_expm.py --quick   # fewer repeats, nothing written
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg
import scipy.sparse.linalg

from symdyn.linear.expm import expm_numeric

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
TESTS = ROOT / "tests" / "linear" / "test_expm_numeric.py"


def load_test_set():
    """The test module (its CASES, reference, relative_error and exactly_structured)."""
    sys.path.insert(0, str(ROOT / "tests"))  # the test module imports tests/ helpers
    spec = importlib.util.spec_from_file_location("test_expm_numeric", TESTS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def accuracy_rows(tests) -> list[dict]:
    rows = []
    for name, A in tests.CASES.items():
        E = tests.reference(name)
        errors = {
            label: tests.relative_error(f(A), E)
            for label, f in (
                ("expm_numeric", expm_numeric),
                ("scipy.linalg.expm", scipy.linalg.expm),
                ("scipy.sparse.linalg.expm", scipy.sparse.linalg.expm),
            )
        }
        structure = "exact blocks" if tests.exactly_structured(A) else "general"
        rows.append({"case": name, "structure": structure, **errors})
    return rows


def timing_cases() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(14)
    return {
        "oscillator 2x2": np.array([[0.0, 1.0], [-4.0, -0.2]]),
        "NAG F01ECF 4x4": np.array([[1, 2, 2, 2], [3, 1, 1, 2], [3, 2, 1, 2], [3, 3, 3, 1.0]]),
        "ZOH block 16x16 (12 states, 4 inputs, dt 0.01)": _zoh_block(rng),
        "upper triangular 12x12": np.triu(rng.standard_normal((12, 12))),
        "general 12x12": rng.standard_normal((12, 12)),
        "general 100x100": rng.standard_normal((100, 100)) / 5,
        "upper triangular 200x200": np.triu(rng.standard_normal((200, 200))) / 5,
    }


def _zoh_block(rng: np.random.Generator) -> np.ndarray:
    """The Van Loan matrix [[A, B], [0, 0]] dt of a hover-like 12-state chain of integrators."""
    A = np.zeros((12, 12))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 6:9] = rng.standard_normal((3, 3))
    A[6:9, 9:12] = np.eye(3)
    A[3:6, 3:6] = -0.1 * np.eye(3)
    M = np.zeros((16, 16))
    M[:12, :12], M[:12, 12:] = A, rng.standard_normal((12, 4))
    return M * 0.01


def best_time(f, A: np.ndarray, repeats: int) -> float:
    f(A)
    inner = max(1, int(2e-2 / max(_once(f, A), 1e-7)))
    return min(_once(f, A, inner) for _ in range(repeats)) / inner


def _once(f, A: np.ndarray, inner: int = 1) -> float:
    start = time.perf_counter()
    for _ in range(inner):
        f(A)
    return time.perf_counter() - start


def timing_rows(repeats: int) -> list[dict]:
    rows = []
    for name, A in timing_cases().items():
        ours = best_time(expm_numeric, A, repeats)
        theirs = best_time(scipy.linalg.expm, A, repeats)
        rows.append({"case": name, "expm_numeric_s": ours, "scipy_s": theirs,
                     "ratio": ours / theirs})  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, nothing written")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    sys.path.insert(0, str(HERE))
    from _machine import cpu_model, shown_path

    accuracy = accuracy_rows(load_test_set())
    print("| case | structure | expm_numeric | scipy.linalg.expm | scipy.sparse.linalg.expm |")
    print("|---|---|---:|---:|---:|")
    for r in accuracy:
        print(f"| {r['case']} | {r['structure']} | {r['expm_numeric']:.2e} | "
              f"{r['scipy.linalg.expm']:.2e} | {r['scipy.sparse.linalg.expm']:.2e} |")  # fmt: skip
    timing = timing_rows(3 if args.quick else 7)
    print("\n| case | expm_numeric [us] | scipy.linalg.expm [us] | ratio |")
    print("|---|---:|---:|---:|")
    for r in timing:
        print(f"| {r['case']} | {r['expm_numeric_s'] * 1e6:.1f} | {r['scipy_s'] * 1e6:.1f} | "
              f"{r['ratio']:.2f} |")  # fmt: skip
    if args.quick:
        return
    record = {
        "date": datetime.date.today().isoformat(),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "load": os.getloadavg(),
            "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        },
        "versions": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },  # fmt: skip
        "accuracy": accuracy,
        "timing": timing,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{record['date']}-expm-{platform.node() or 'host'}.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(f"\nwrote {shown_path(path)}")


if __name__ == "__main__":
    main()
