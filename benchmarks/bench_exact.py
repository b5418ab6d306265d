"""Benchmarks: exact exponentials and exact ZOH / FOH, this checkout against another revision.

Issue 14's cases: the exact FOH of the lightly damped oscillator A = [[0, 1], [-4, -1/5]]
(149 s before the spectral closed form), its exact ZOH and e^{At}, and the exact ZOH and FOH
of a 4-state system with two complex pairs (two masses, three springs, light damping). Each
case runs in a fresh child process (sympy's caches start cold, as for a user's first call),
the trees alternating (old, new, old, new, ...) so that the machine's load hits both alike; a
case's time is the best over its rounds. The old tree is ``git archive REV`` unpacked into a
temporary folder (read-only for the repository); a case that runs past ``--timeout`` there is
recorded as a lower bound::

    python benchmarks/bench_exact.py HEAD            # writes results/<date>-exact-<host>.json
    python benchmarks/bench_exact.py HEAD --quick    # one round, 60 s timeout, nothing written
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: One child process runs one case and prints its time in seconds.
CHILD = r"""
import sys, time
import sympy as sp
from symdyn.linear.discretize import discretize_symbolic
from symdyn.linear import expm as expm_module
from symdyn.linear.expm import expm_symbolic

# older revisions guard exact work with a timer (budget=None lifts it); newer ones decide by
# structure, and budget= is deprecated there
no_timer = {} if hasattr(expm_module, "UNSET_BUDGET") else {"budget": None}
R, dt = sp.Rational, sp.Symbol("dt", positive=True)
oscillator = (sp.Matrix([[0, 1], [-4, -R(1, 5)]]), sp.Matrix([0, 1]))
two_mass = (
    sp.Matrix([[0, 0, 1, 0], [0, 0, 0, 1], [-2, 1, -R(1, 10), 0], [1, -2, 0, -R(1, 10)]]),
    sp.Matrix([0, 0, 1, 0]),
)
case = sys.argv[1]
start = time.perf_counter()
if case == "expm_oscillator":
    expm_symbolic(oscillator[0], dt, **no_timer)
else:
    hold, system = case.split("_", 1)
    A, B = {"oscillator": oscillator, "two_mass": two_mass}[system]
    discretize_symbolic(A, B, dt, hold, **no_timer)
print(time.perf_counter() - start)
"""

CASES = ("expm_oscillator", "zoh_oscillator", "foh_oscillator", "zoh_two_mass", "foh_two_mass")


def run_case(tree: Path, case: str, timeout: float) -> tuple[float, bool]:
    """``(seconds, finished)`` of ``case`` in a fresh process importing symdyn from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    start = time.perf_counter()
    try:
        result = subprocess.run(
            [sys.executable, "-c", CHILD, case],
            cwd=tree, env=env, capture_output=True, text=True, check=False, timeout=timeout,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        return time.perf_counter() - start, False
    if result.returncode != 0:
        raise RuntimeError(f"{case} failed in {tree}:\n{result.stderr[-3000:]}")
    return float(result.stdout.strip().splitlines()[-1]), True


def exported(revision: str, folder: Path) -> Path:
    """The files of ``revision`` unpacked into ``folder`` (``git archive``: no git state)."""
    archive = subprocess.run(["git", "archive", revision], cwd=ROOT, check=True,
                             capture_output=True).stdout  # fmt: skip
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="the git revision to compare with (the 'old' tree)")
    parser.add_argument("--rounds", type=int, default=3, help="A/B rounds per case")
    parser.add_argument("--timeout", type=float, default=200.0, help="seconds per old case")
    parser.add_argument("--quick", action="store_true", help="one round, nothing written")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rounds, timeout = (1, 60.0) if args.quick else (args.rounds, args.timeout)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        old = exported(args.revision, Path(tmp) / "old")
        for case in CASES:
            times: dict[str, list[float]] = {"old": [], "new": []}
            finished = True
            for round_ in range(rounds):
                if finished or round_ == 0:  # a case that timed out once is not rerun
                    seconds, finished = run_case(old, case, timeout)
                    times["old"].append(seconds)
                times["new"].append(run_case(ROOT, case, timeout)[0])
            t_old, t_new = min(times["old"]), min(times["new"])
            bound = "" if finished else ">"
            rows.append({"case": case, "old_s": t_old, "old_finished": finished,
                         "new_s": t_new, "speedup": t_old / t_new})  # fmt: skip
            print(f"{case:18s} old {bound}{t_old:8.3f} s  new {t_new:8.3f} s  "
                  f"old/new {bound}{t_old / t_new:7.1f}", flush=True)  # fmt: skip
    if args.quick:
        return
    sys.path.insert(0, str(HERE))
    from _machine import cpu_model

    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    record = {
        "date": time.strftime("%Y-%m-%d"),
        "old": args.revision,
        "new": f"{head} + working tree",
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "load_average": os.getloadavg()},
        "rounds": rounds,
        "timeout_s": timeout,
        "rows": rows,
    }  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{record['date']}-exact-{platform.node() or 'host'}.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(f"written {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")


if __name__ == "__main__":
    main()
