"""Benchmarks: this checkout against another revision of symdyn, on the interpreted paths.

A restructuring (issue 12's one lowering, bound parameters, shared event driver) must not make
symdyn slower. This script times the paths it touched, through the public API only, for two
source trees: this checkout and a git revision checked out into a temporary worktree. Each
case runs in a fresh child process per tree, the trees alternating (A B A B ...), so that a
machine's drift and load hit both alike; a case's time is the best of its repeats over all
its rounds, and the ratio is new / old (below 1: faster)::

    python benchmarks/bench_revisions.py 41c700e   # writes results/<date>-revisions-<host>.json
    python benchmarks/bench_revisions.py 41c700e --quick  # one round, nothing written

Cases: f at one point (the ``math`` path) and on a batch of 10,000 points, the numeric
Jacobians, ``numpy_rhs`` and ``Model.evaluate`` of the quadrotor; ``simulate`` of the
quadrotor (RK4, 1000 steps, no event) and of the Mars entry to its deployment event;
``linearize`` of the quadrotor at hover; a 2,000-sample Mars entry campaign on the NumPy engine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: One child process runs one case of one tree and prints its best time in seconds.
CHILD = r"""
import sys, time, tempfile
import numpy as np
import symdyn

case, repeats = sys.argv[1], int(sys.argv[2])
quad = symdyn.load_model("quadrotor")
x0, u = quad.operating_point_values("hover")
x = np.asarray(x0, dtype=float) + 0.01
u = np.asarray(u, dtype=float)

def best(fn, inner=1):
    fn()  # warm: code generation and caches are not what is measured
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - start) / inner)
    return min(times)

if case == "f_point":
    rhs = symdyn.numpy_rhs(quad)
    t = best(lambda: rhs(0.0, x, u), 2000)
elif case == "f_batch_10k":
    rhs = symdyn.numpy_rhs(quad)
    X, U = np.tile(x, (10_000, 1)), np.tile(u, (10_000, 1))
    t = best(lambda: rhs(0.0, X, U), 20)
elif case == "jacobian_x_point":
    rhs = symdyn.numpy_rhs(quad)
    t = best(lambda: rhs.jacobian_x(0.0, x, u), 2000)
elif case == "evaluate_point":
    t = best(lambda: quad.evaluate(x, u), 500)
elif case == "numpy_rhs_build":
    t = best(lambda: symdyn.numpy_rhs(symdyn.load_model("quadrotor")), 1)
elif case == "simulate_quadrotor":
    t = best(lambda: symdyn.simulate(quad, at="hover", t_final=1.0, dt=1e-3), 1)
elif case == "simulate_mars_event":
    mars = symdyn.load_model("mars_entry")
    t = best(lambda: symdyn.simulate(mars, at="entry", t_final=400.0, dt=0.1, event="deploy"), 1)
elif case == "linearize_quadrotor":
    t = best(lambda: symdyn.linearize(quad, "hover"), 20)
elif case == "campaign_numpy_2000":
    from symdyn.montecarlo import load_spec, run_campaign
    mars, spec = symdyn.load_model("mars_entry"), load_spec("mars_entry_edl")
    def run():
        with tempfile.TemporaryDirectory() as d:
            run_campaign(mars, spec, 2000, d + "/c", backend="numpy", progress=False)
    t = best(run, 1)
else:
    raise SystemExit(f"unknown case {case}")
print(repr(t))
"""

#: (case, repeats inside one child).
CASES = (
    ("f_point", 5),
    ("f_batch_10k", 5),
    ("jacobian_x_point", 5),
    ("evaluate_point", 5),
    ("numpy_rhs_build", 3),
    ("simulate_quadrotor", 3),
    ("simulate_mars_event", 3),
    ("linearize_quadrotor", 5),
    ("campaign_numpy_2000", 2),
)


def run_case(tree: Path, case: str, repeats: int) -> float:
    """The best time of ``case`` in a fresh process importing symdyn from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1")
    result = subprocess.run(
        [sys.executable, "-c", CHILD, case, str(repeats)],
        cwd=tree, env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    if result.returncode != 0:
        raise RuntimeError(f"{case} failed in {tree}:\n{result.stderr[-3000:]}")
    return float(result.stdout.strip().splitlines()[-1])


def worktree(revision: str, folder: Path) -> Path:
    """``revision`` checked out (detached) into ``folder``."""
    subprocess.run(["git", "worktree", "add", "--detach", "-q", str(folder), revision],
                   cwd=ROOT, check=True)  # fmt: skip
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="the git revision to compare with (the 'old' tree)")
    parser.add_argument("--rounds", type=int, default=3, help="A/B rounds per case")
    parser.add_argument("--quick", action="store_true", help="one round, nothing written")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rounds = 1 if args.quick else args.rounds
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout  # fmt: skip
    dirty = bool(status.strip())
    with tempfile.TemporaryDirectory() as tmp:
        old = worktree(args.revision, Path(tmp) / "old")
        try:
            rows = []
            for case, repeats in CASES:
                times = {"old": [], "new": []}
                for _ in range(rounds):
                    times["old"].append(run_case(old, case, repeats))
                    times["new"].append(run_case(ROOT, case, repeats))
                t_old, t_new = min(times["old"]), min(times["new"])
                rows.append({"case": case, "old_s": t_old, "new_s": t_new,
                             "ratio": t_new / t_old})  # fmt: skip
                print(f"{case:24s} old {t_old * 1e3:10.4f} ms  new {t_new * 1e3:10.4f} ms  "
                      f"new/old {t_new / t_old:5.2f}", flush=True)  # fmt: skip
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT,
                           check=False)  # fmt: skip
    if args.quick:
        return
    sys.path.insert(0, str(HERE))
    from _machine import cpu_model

    record = {
        "date": time.strftime("%Y-%m-%d"),
        "old": args.revision,
        "new": head + ("+dirty" if dirty else ""),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "load_average": os.getloadavg(),
        },  # fmt: skip
        "rounds": rounds,
        "rows": rows,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{record['date']}-revisions-{platform.node() or 'host'}.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(f"written {path}")


if __name__ == "__main__":
    main()
