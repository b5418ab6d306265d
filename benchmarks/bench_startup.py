"""Benchmarks: how long the ``symdyn`` command takes to start, against ``import numpy``.

Each case is a fresh child process (``python -X importtime`` shows where its time goes; this
script only times it): ``python -c "import numpy"`` is the yardstick every other case is a
ratio of, ``import sympy`` the floor of any command that builds a model, then ``import
symdyn``, ``symdyn --help``, ``--version``, ``models`` and ``show quadrotor`` (run as
``python -m symdyn``, so that another source tree can be timed the same way). The cases
alternate within each round, so that the machine's load hits them alike; a case's time is the
median of its rounds. With ``--revision REV`` the same cases also run on ``REV`` (exported
with ``git archive`` into a temporary folder, imported through ``PYTHONPATH``), side by side
in the same rounds::

    python benchmarks/bench_startup.py                 # writes results/<date>-startup-<host>.json
    python benchmarks/bench_startup.py --revision HEAD # this checkout against the last commit
    python benchmarks/bench_startup.py --quick         # 2 rounds, nothing written

Targets (issue 14): ``--help`` and ``--version`` <= 2x ``import numpy``; ``models`` and
``show quadrotor`` <= 4x.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: (case, the arguments of ``python``), the yardstick first.
CASES = (
    ("import numpy", ["-c", "import numpy"]),
    ("import sympy", ["-c", "import sympy"]),
    ("import symdyn", ["-c", "import symdyn"]),
    ("symdyn --help", ["-m", "symdyn", "--help"]),
    ("symdyn --version", ["-m", "symdyn", "--version"]),
    ("symdyn models", ["-m", "symdyn", "models"]),
    ("symdyn show quadrotor", ["-m", "symdyn", "show", "quadrotor"]),
)

#: The issue's targets, as ratios to ``import numpy``.
TARGETS = {"symdyn --help": 2.0, "symdyn --version": 2.0, "symdyn models": 4.0,
           "symdyn show quadrotor": 4.0}  # fmt: skip


def run_once(args: list[str], tree: Path | None) -> float:
    """Wall time of ``python ARGS`` in a fresh process (symdyn from ``tree`` when given)."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], cwd=tree or ROOT, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - start


def export(revision: str, folder: Path) -> Path:
    """The tree of ``revision`` written into ``folder`` (``git archive``: no git state changed)."""
    archive = subprocess.run(["git", "archive", "--format=tar", revision], cwd=ROOT, check=True,
                             capture_output=True).stdout  # fmt: skip
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def measure(trees: dict[str, Path | None], rounds: int) -> dict[str, dict[str, float]]:
    """Tree -> case -> median seconds over ``rounds`` interleaved rounds."""
    times: dict[str, dict[str, list[float]]] = {t: {c: [] for c, _ in CASES} for t in trees}
    for _ in range(rounds):
        for case, args in CASES:
            for name, tree in trees.items():
                times[name][case].append(run_once(args, tree))
    return {t: {c: statistics.median(v) for c, v in cases.items()} for t, cases in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--revision", help="also time this git revision (the 'old' tree)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds per case (the median)")
    parser.add_argument("--quick", action="store_true", help="2 rounds, nothing written")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rounds = 2 if args.quick else args.rounds
    sys.path.insert(0, str(HERE))
    from _machine import cpu_model, shown_path

    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        trees: dict[str, Path | None] = {"new": None}
        if args.revision:
            trees = {"old": export(args.revision, Path(tmp) / "old"), **trees}
        medians = measure(trees, rounds)
    rows = []
    for case, _ in CASES:
        row: dict[str, object] = {"case": case, "target_x_numpy": TARGETS.get(case)}
        for name in trees:
            seconds = medians[name][case]
            row[f"{name}_s"] = seconds
            row[f"{name}_x_numpy"] = seconds / medians[name]["import numpy"]
        rows.append(row)
        shown = "  ".join(f"{n} {row[f'{n}_s']:6.3f} s = {row[f'{n}_x_numpy']:5.2f}x numpy"
                          for n in trees)  # fmt: skip
        target = f"  (target <= {TARGETS[case]:g}x)" if case in TARGETS else ""
        print(f"{case:24s} {shown}{target}", flush=True)
    if args.quick:
        return
    record = {
        "date": time.strftime("%Y-%m-%d"),
        "old": args.revision,
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(),
                    "load_average_before": load_before, "load_average_after": os.getloadavg()},
        "rounds": rounds,
        "statistic": "median",
        "rows": rows,
    }  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{record['date']}-startup-{platform.node() or 'host'}.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(f"written {shown_path(path)}")


if __name__ == "__main__":
    main()
