"""Benchmarks: ``symdyn envelope`` (the linearisation-accuracy report), batched against scalar.

Two comparisons, old against new, the two alternating (A B A B ...) so that the machine's load
and drift hit both alike; each time is the best of its rounds and the ratio is new / old::

    python benchmarks/bench_envelope.py ae2abee      # writes results/<date>-envelope-<host>.json
    python benchmarks/bench_envelope.py ae2abee --quick   # one round, nothing written

- **In one process**: ``linearization_accuracy`` of this checkout against the scalar algorithm
  of revision ``REV`` (its ``symdyn/linear/accuracy.py``, loaded from git as a module of this
  checkout's package, so only the algorithm differs), warm (the model derived, the lowering's
  code generated, scipy imported). The reports are compared too: the largest relative
  difference of any number in them.
- **The whole command** ``symdyn envelope MODEL`` in a fresh process, this checkout against a
  git worktree of ``REV`` (start-up, imports and model derivation included, as a user waits
  for it), and the imports alone (``numpy``; ``sympy`` and ``scipy.integrate``, which the
  command needs) for where the time goes.
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import io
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
sys.path.insert(0, str(HERE))

from _machine import cpu_model, shown_path  # noqa: E402

#: (model, operating point) of each case.
CASES = (("bicycle", "straight"), ("quadrotor", "hover"), ("mars_entry", "entry"))
#: One child process runs the whole command once (timed from outside, start-up included).
COMMAND = "import sys; from symdyn.cli import main; main(sys.argv[1:])"
IMPORTS = {"numpy": "import numpy", "sympy + scipy.integrate": "import sympy, scipy.integrate"}


def old_module(revision: str):
    """``symdyn/linear/accuracy.py`` of ``revision`` as a module of this checkout's package."""
    source = subprocess.run(["git", "show", f"{revision}:symdyn/linear/accuracy.py"], cwd=ROOT,
                            check=True, capture_output=True, text=True).stdout  # fmt: skip
    folder = Path(tempfile.mkdtemp())
    path = folder / "old_accuracy.py"
    path.write_text(
        source.replace("from ..", "from symdyn.").replace("from .", "from symdyn.linear.")
    )
    spec = importlib.util.spec_from_file_location("old_accuracy", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: Fields that can be noise (an exact direction's remainder or response gap) and their floors.
FLOORS = {"error_at_reference": "error_noise", "response_error": "response_noise"}


def max_difference(a: str, b: str) -> float:
    """The largest relative difference between the numbers of two reports' CSV (an error is
    taken relative to its noise floor where it is below it)."""
    worst = 0.0
    for row_a, row_b in zip(csv.DictReader(io.StringIO(a)), csv.DictReader(io.StringIO(b))):
        for key, value in row_a.items():
            try:
                x, y = float(value), float(row_b[key])
            except ValueError:
                assert value == row_b[key], (key, value, row_b[key])
                continue
            if x != y:
                floor = float(row_a[FLOORS[key]]) if key in FLOORS else 0.0
                worst = max(worst, abs(x - y) / max(abs(x), abs(y), floor))
    return worst


def in_process(revision: str, rounds: int) -> list[dict]:
    import symdyn
    from symdyn.linear.accuracy import linearization_accuracy

    old = old_module(revision)
    rows = []
    for name, point in CASES:
        model = symdyn.load_model(name)
        reports = {"old": old.linearization_accuracy(model, point),  # warm
                   "new": linearization_accuracy(model, point)}  # fmt: skip
        times: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(rounds):
            for key, fn in (("old", old.linearization_accuracy), ("new", linearization_accuracy)):
                start = time.perf_counter()
                fn(model, point)
                times[key].append(time.perf_counter() - start)
        t_old, t_new = min(times["old"]), min(times["new"])
        diff = max_difference(reports["old"].to_csv(), reports["new"].to_csv())
        rows.append({"case": f"linearization_accuracy {name} {point}", "old_s": t_old,
                     "new_s": t_new, "ratio": t_new / t_old, "max_rel_diff": diff})  # fmt: skip
        print(f"{rows[-1]['case']:44s} old {t_old:7.3f} s  new {t_new:7.3f} s  "
              f"new/old {t_new / t_old:5.2f}  max rel diff {diff:.1e}", flush=True)  # fmt: skip
    return rows


def child(tree: Path, code: str, *args: str) -> float:
    """Wall time of ``python -c code args`` importing symdyn from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-c", code, *args], cwd=tree, env=env,
                            capture_output=True, text=True, check=False)  # fmt: skip
    wall = time.perf_counter() - start
    if result.returncode != 0:
        raise RuntimeError(f"{args} failed in {tree}:\n{result.stderr[-3000:]}")
    return wall


def whole_command(revision: str, rounds: int) -> list[dict]:
    from bench_revisions import worktree

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        old = worktree(revision, Path(tmp) / "old")
        try:
            for label, code in IMPORTS.items():
                best = min(child(ROOT, code) for _ in range(rounds))
                rows.append({"case": f"import {label}", "new_s": best})
                print(f"{rows[-1]['case']:44s} {best:7.3f} s", flush=True)
            for name, _ in CASES:
                times: dict[str, list[float]] = {"old": [], "new": []}
                for _ in range(rounds):
                    times["old"].append(child(old, COMMAND, "envelope", name))
                    times["new"].append(child(ROOT, COMMAND, "envelope", name))
                t_old, t_new = min(times["old"]), min(times["new"])
                rows.append({"case": f"symdyn envelope {name}", "old_s": t_old, "new_s": t_new,
                             "ratio": t_new / t_old})  # fmt: skip
                print(f"{rows[-1]['case']:44s} old {t_old:7.3f} s  new {t_new:7.3f} s  "
                      f"new/old {t_new / t_old:5.2f}", flush=True)  # fmt: skip
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT,
                           check=False)  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="the git revision with the scalar algorithm ('old')")
    parser.add_argument("--rounds", type=int, default=3, help="A/B rounds per case")
    parser.add_argument("--quick", action="store_true", help="one round, nothing written")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    args = parser.parse_args()
    rounds = 1 if args.quick else args.rounds
    load_before = os.getloadavg()
    rows = in_process(args.revision, rounds) + whole_command(args.revision, rounds)
    if args.quick:
        return
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()  # fmt: skip
    status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout  # fmt: skip
    record = {
        "date": time.strftime("%Y-%m-%d"),
        "old": args.revision,
        "new": head + ("+dirty" if status.strip() else ""),
        "machine": {"cpu": cpu_model(), "cores": os.cpu_count(),
                    "python": platform.python_version(),
                    "load_average_start": load_before, "load_average_end": os.getloadavg()},
        "rounds": rounds,
        "rows": rows,
    }  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{record['date']}-envelope-{platform.node() or 'host'}.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(f"written {shown_path(path)}")


if __name__ == "__main__":
    main()
