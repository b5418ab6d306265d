"""Benchmark: Monte-Carlo campaigns of the Mars entry model, throughput and bounded memory.

Run from the repository root (after ``pip install -e '.[test]'``)::

    python benchmarks/bench_montecarlo.py            # full sizes (several minutes)
    python benchmarks/bench_montecarlo.py --quick    # small sizes, a smoke run (< 1 min)
    python benchmarks/bench_montecarlo.py --profile  # cProfile of one in-process run
    python benchmarks/bench_montecarlo.py --events   # the event inside the kernel, one process

Every measured run is ``run_campaign(load_model("mars_entry"),
load_spec("models/mars_entry_edl.toml"), n, folder, chunk=4096, backend=..., workers=...,
progress=False)`` in a fresh Python process (this script with ``--child run``), so that the
peak resident memory it reports (``getrusage(RUSAGE_SELF).ru_maxrss``) is that run's alone;
``RUSAGE_CHILDREN`` adds the largest process it waited for (a worker with ``workers=2``; the
C compiler, which builds the kernel, with ``workers=1``).

Cases: the batch kernel (backend ``"c"``) at N = 1e4, 1e5, 1e6 on one process and on two
worker processes, NumPy at N = 1e4 and 1e5. Reported: wall time, samples per second
(``CampaignRun.samples_per_second``, and N over the whole process, imports and model
derivation included), the marginal rate between sizes (the fixed costs, kernel compilation
and worker start-up, cancel out), the peak RSS and its ratio across N (flat if memory is
independent of N), the output folder's bytes per sample, the kernel/NumPy ratio, whether two
workers write the same bits as one, and ``load_campaign`` + ``campaign_summary`` of the
largest folder (the reader, which holds all rows in memory, in its own process).

``--events`` measures, side by side in one process, the chunks of the EDL campaign (chunk
4096, the batch kernel, ``compute_chunk``: sampling and propagation, no files) on today's path
(``KernelEngine(events_in_kernel=False)``: 32-step segments, the event located in NumPy)
and on the kernel that locates the event itself (one call per chunk), checks that both give
every sample the same status, and its time and end state to 1e-9 (``tables_agree``), and
compares the new path's throughput in trajectory steps per second (the steps each sample
needs to its event) with the kernel's own fixed-step throughput (``BatchKernel.run`` of the
same samples for their mean number of steps, the same input mode). The profile: the time
inside the kernel's calls on each path (their ``wall_time``) and the Python around them, and
``speedup_bound``, the old path's time over the least the new one could take (every sample's
steps at the fixed-step throughput, nothing else). Timing: chunk by chunk, the two paths
alternating, each chunk's best of the repeats, summed (the shared VM's speed drifts within
seconds; cases timed apart are not comparable).

Results are written, with the machine they ran on, to
``benchmarks/results/<date>-montecarlo-<host>.json`` (not with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import cpu_model, shown_path  # benchmarks/ is on sys.path when a script runs

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODEL = "mars_entry"
SPEC = ROOT / "models" / "mars_entry_edl.toml"
CHUNK = 4096

#: (backend, n, workers, repeats): the full run and the smoke run.
FULL = [
    ("c", 10_000, 1, 3), ("numpy", 10_000, 1, 2), ("c", 10_000, 2, 2),
    ("c", 100_000, 1, 2), ("numpy", 100_000, 1, 1), ("c", 100_000, 2, 1),
    ("c", 1_000_000, 1, 1), ("c", 1_000_000, 2, 1),
]  # fmt: skip
QUICK = [("c", 2_000, 1, 2), ("numpy", 2_000, 1, 1), ("c", 20_000, 1, 1), ("c", 20_000, 2, 1)]


def _maxrss_bytes(who: int) -> int:
    return resource.getrusage(who).ru_maxrss * 1024  # KiB on Linux


# ----------------------------------------------------------------------------- children
def child_run(args: argparse.Namespace) -> dict:
    """One campaign in this (fresh) process; returns what it measured."""
    started = time.perf_counter()
    from symdyn import load_model
    from symdyn.montecarlo import load_spec, run_campaign

    model = load_model(MODEL)
    spec = load_spec(SPEC)
    setup_s = time.perf_counter() - started
    rss_setup = _maxrss_bytes(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    run = run_campaign(model, spec, args.n, args.dir, chunk=CHUNK, backend=args.backend,
                       workers=args.workers, progress=False)  # fmt: skip
    call_s = time.perf_counter() - t0
    return {
        "n": args.n,
        "backend": run.backend,
        "backend_description": run.backend_description,
        "workers": args.workers,
        "chunk": run.chunk,
        "n_chunks": run.n_chunks,
        "samples_computed": run.samples_computed,
        "setup_s": setup_s,
        "run_s": run.wall_time,
        "call_s": call_s,
        "samples_per_second": run.samples_per_second,
        "n_over_call_s": args.n / call_s,
        "rss_after_setup_bytes": rss_setup,
        "peak_rss_bytes": _maxrss_bytes(resource.RUSAGE_SELF),
        "peak_rss_children_bytes": _maxrss_bytes(resource.RUSAGE_CHILDREN),
    }


def child_read(args: argparse.Namespace) -> dict:
    """load_campaign + campaign_summary of a folder in this (fresh) process."""
    from symdyn.montecarlo import campaign_summary, load_campaign

    rss_setup = _maxrss_bytes(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    data = load_campaign(args.dir)
    t1 = time.perf_counter()
    summary = campaign_summary(data)
    t2 = time.perf_counter()
    return {
        "n": int(len(data.columns["index"])),
        "columns": len(data.columns),
        "table_bytes": int(sum(c.nbytes for c in data.columns.values())),
        "load_s": t1 - t0,
        "summary_s": t2 - t1,
        "n_ok": int(summary.n_ok),
        "rss_after_imports_bytes": rss_setup,
        "peak_rss_bytes": _maxrss_bytes(resource.RUSAGE_SELF),
    }


def spawn_child(kind: str, folder: Path, **options: object) -> dict:
    """Run this script with ``--child kind`` in a new process; its JSON result."""
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as fh:
        result = Path(fh.name)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", kind, "--dir", str(folder),
           "--result", str(result)]  # fmt: skip
    for key, value in options.items():
        cmd += [f"--{key}", str(value)]
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    try:
        subprocess.run(cmd, check=True, cwd=ROOT)
        out = json.loads(result.read_text())
    finally:
        result.unlink(missing_ok=True)
    out["process_s"] = time.perf_counter() - t0
    out["loadavg_1min_before"] = load_before
    out["loadavg_1min_after"] = os.getloadavg()[0]
    return out


# ----------------------------------------------------------------------------- helpers
def machine() -> dict[str, str]:
    import numpy as np

    cpu = cpu_model()
    try:
        import symdyn

        version = symdyn.__version__
    except Exception:  # a description, never fatal
        version = "?"
    try:
        mem = next(line.split(":", 1)[1].strip()
                   for line in Path("/proc/meminfo").read_text().splitlines()
                   if line.startswith("MemTotal"))  # fmt: skip
    except (OSError, StopIteration):
        mem = "?"
    try:  # read-only: which library was measured
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                capture_output=True, text=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True).stdout.split()  # fmt: skip
        if commit and dirty:
            commit += " (modified: " + ", ".join(dirty[1::2]) + ")"
    except OSError:
        commit = "?"
    return {
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "memory": mem,
        "commit": commit or "?",
        "python": platform.python_version(),
        "numpy": np.__version__,
        "symdyn": version,
        "platform": platform.platform(),
        "host": platform.node(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def folder_bytes(folder: Path) -> tuple[int, int]:
    """(apparent size, allocated size) of every file under ``folder``, in bytes."""
    apparent = allocated = 0
    for path in folder.rglob("*"):
        if path.is_file():
            st = path.stat()
            apparent += st.st_size
            allocated += st.st_blocks * 512
    return apparent, allocated


def compare_folders(a: Path, b: Path) -> dict:
    """Chunk by chunk (bounded memory): are two campaigns' tables bit-identical, how far apart."""
    import numpy as np
    import pyarrow.parquet as pq

    files = sorted((a / "chunks").glob("chunk-*.parquet"))
    identical = len(files) == len(list((b / "chunks").glob("chunk-*.parquet")))
    status_equal = True
    max_diff: dict[str, float] = {}
    for fa in files:  # one chunk of each at a time (bounded memory)
        ta, tb = pq.read_table(fa), pq.read_table(b / "chunks" / fa.name)
        for name in ta.column_names:
            x, y = ta.column(name).to_numpy(), tb.column(name).to_numpy()
            identical &= x.dtype == y.dtype and x.tobytes() == y.tobytes()
            if name == "status":
                status_equal &= bool(np.array_equal(x, y))
            elif x.dtype.kind == "f" and name in ("t_end", "h", "V", "gamma", "s"):
                ok = np.isfinite(x) & np.isfinite(y)
                d = float(np.max(np.abs(x[ok] - y[ok]) / np.maximum(1.0, np.abs(x[ok]))))
                max_diff[name] = max(max_diff.get(name, 0.0), d)
    return {"bit_identical": bool(identical), "status_equal": bool(status_equal),
            "max_rel_diff": max_diff}  # fmt: skip


def mib(b: float) -> float:
    return b / 2**20


def run_case(work: Path, backend: str, n: int, workers: int, repeats: int, keep: bool) -> dict:
    """A case's repeats, each in a new process; the best time, the largest peak RSS."""
    runs = []
    folder = work / f"{backend}-{n}-w{workers}"
    for r in range(repeats):
        if folder.exists():
            shutil.rmtree(folder)
        runs.append(spawn_child("run", folder, backend=backend, n=n, workers=workers))
        print(f"  {backend:>5} N={n:>8} workers={workers} repeat {r + 1}/{repeats}: "
              f"{runs[-1]['run_s']:8.2f} s, {runs[-1]['samples_per_second']:8.0f} samples/s, "
              f"peak RSS {mib(runs[-1]['peak_rss_bytes']):6.1f} MiB", flush=True)  # fmt: skip
    best = dict(min(runs, key=lambda row: row["run_s"]))
    best["repeats"] = repeats
    best["peak_rss_bytes_max_over_repeats"] = max(row["peak_rss_bytes"] for row in runs)
    best["peak_rss_children_bytes_max_over_repeats"] = max(
        row["peak_rss_children_bytes"] for row in runs
    )
    best["all_run_s"] = [row["run_s"] for row in runs]
    apparent, allocated = folder_bytes(folder)
    best["folder_bytes"] = apparent
    best["folder_bytes_allocated"] = allocated
    best["folder_bytes_per_sample"] = apparent / n
    best["folder"] = str(folder)
    if not keep:
        shutil.rmtree(folder)
    return best


def derive(rows: list[dict]) -> dict:
    """Ratios: RSS flatness across N, marginal rates, kernel vs NumPy, two workers vs one."""
    by = {(r["backend"], r["n"], r["workers"]): r for r in rows}
    out: dict[str, object] = {"rss_ratio_largest_to_smallest_n": {}, "marginal_samples_per_s": {},
                              "kernel_over_numpy_samples_per_s": {},
                              "two_workers_over_one_samples_per_s": {}}  # fmt: skip
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["backend"], r["workers"]), []).append(r)
    for (backend, workers), group in groups.items():
        group.sort(key=lambda r: r["n"])
        key = f"{backend} workers={workers}"
        lo, hi = group[0], group[-1]
        if hi["n"] > lo["n"]:
            out["rss_ratio_largest_to_smallest_n"][key] = {
                "n": [lo["n"], hi["n"]],
                "runner": hi["peak_rss_bytes_max_over_repeats"]
                / lo["peak_rss_bytes_max_over_repeats"],
                "largest_child": hi["peak_rss_children_bytes_max_over_repeats"]
                / max(1, lo["peak_rss_children_bytes_max_over_repeats"]),
                "runner_growth_mib": mib(hi["peak_rss_bytes_max_over_repeats"]
                                         - lo["peak_rss_bytes_max_over_repeats"]),
            }  # fmt: skip
        for a, b in zip(group, group[1:]):
            out["marginal_samples_per_s"][f"{key} {a['n']}->{b['n']}"] = (b["n"] - a["n"]) / (
                b["run_s"] - a["run_s"]
            )
    for (backend, n, workers), r in by.items():
        if backend == "batch-c" and ("numpy", n, workers) in by:
            out["kernel_over_numpy_samples_per_s"][f"N={n}"] = (
                r["samples_per_second"] / by["numpy", n, workers]["samples_per_second"]
            )
        if backend == "batch-c" and workers == 2 and ("batch-c", n, 1) in by:
            out["two_workers_over_one_samples_per_s"][f"N={n}"] = (
                r["samples_per_second"] / by["batch-c", n, 1]["samples_per_second"]
            )
    margins = out["marginal_samples_per_s"]
    c_key = [k for k in margins if k.startswith("batch-c workers=1")]
    np_key = [k for k in margins if k.startswith("numpy workers=1")]
    if c_key and np_key:
        out["kernel_over_numpy_marginal"] = margins[c_key[0]] / margins[np_key[-1]]
    return out


def print_table(rows: list[dict], reader: dict | None, derived: dict, checks: dict) -> None:
    head = ("| backend | N | workers | run [s] | samples/s | samples/s (process) | "
            "RSS after setup [MiB] | peak RSS runner [MiB] | largest child [MiB] | "
            "bytes/sample |")  # fmt: skip
    print("\n" + head)
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['backend']} | {r['n']:,} | {r['workers']} | {r['run_s']:.2f} | "
              f"{r['samples_per_second']:,.0f} | {r['n'] / r['process_s']:,.0f} | "
              f"{mib(r['rss_after_setup_bytes']):.1f} | "
              f"{mib(r['peak_rss_bytes_max_over_repeats']):.1f} | "
              f"{mib(r['peak_rss_children_bytes_max_over_repeats']):.1f} | "
              f"{r['folder_bytes_per_sample']:.1f} |")  # fmt: skip
    if reader:
        print(f"\nreader (load_campaign + campaign_summary, N = {reader['n']:,}, own process): "
              f"load {reader['load_s']:.2f} s, summary {reader['summary_s']:.2f} s, "
              f"RSS after imports {mib(reader['rss_after_imports_bytes']):.1f} MiB, "
              f"peak {mib(reader['peak_rss_bytes']):.1f} MiB "
              f"(table {mib(reader['table_bytes']):.1f} MiB)")  # fmt: skip
    print("\npeak RSS, largest N over smallest N:")
    for key, v in derived["rss_ratio_largest_to_smallest_n"].items():
        print(
            f"  {key:<20} N {v['n'][0]:,} -> {v['n'][1]:,}: runner x{v['runner']:.3f} "
            f"({v['runner_growth_mib']:+.1f} MiB), largest child x{v['largest_child']:.3f}"
        )
    print("marginal samples/s (fixed costs cancel):")
    for key, v in derived["marginal_samples_per_s"].items():
        print(f"  {key:<36} {v:10,.0f}")
    for key in ("kernel_over_numpy_samples_per_s", "two_workers_over_one_samples_per_s"):
        print(f"{key.replace('_', ' ')}: " + ", ".join(
            f"{k} x{v:.2f}" for k, v in derived[key].items()))  # fmt: skip
    if "kernel_over_numpy_marginal" in derived:
        print(f"kernel over numpy, marginal rates: x{derived['kernel_over_numpy_marginal']:.2f}")
    for key, v in checks.items():
        print(f"check {key}: {v}")


# ----------------------------------------------------------------------------- profile
def profile(n: int) -> None:
    """cProfile of one in-process campaign on the batch kernel (top entries by own time)."""
    import cProfile
    import pstats

    from symdyn import load_model
    from symdyn.montecarlo import load_spec, run_campaign

    model, spec = load_model(MODEL), load_spec(SPEC)
    with tempfile.TemporaryDirectory() as tmp:
        prof = cProfile.Profile()
        prof.enable()
        run = run_campaign(model, spec, n, Path(tmp) / "out", chunk=CHUNK, backend="c",
                           progress=False)  # fmt: skip
        prof.disable()
    print(f"{n} samples in {run.wall_time:.2f} s under cProfile")
    stats = pstats.Stats(prof)
    stats.sort_stats("tottime").print_stats(15)
    stats.sort_stats("cumulative").print_stats(20)


# ----------------------------------------------------------------------------- events
def events(n: int, repeats: int) -> dict:
    """Today's engine, the in-kernel events and the fixed-step kernel, side by side."""
    import numpy as np

    from symdyn import load_model
    from symdyn.montecarlo import load_spec
    from symdyn.montecarlo.chunk import ChunkContext, ChunkTask, bounds_check, compute_chunk
    from symdyn.montecarlo.engines import KernelEngine

    model, spec = load_model(MODEL), load_spec(SPEC)
    params = model.bind()
    x0, u0 = spec.nominal(model, params)
    engines = {"segments": KernelEngine(model, events_in_kernel=False),
               "in_kernel": KernelEngine(model)}  # fmt: skip
    contexts = {k: ChunkContext(model, spec, e, x0, u0, params.array.copy(),
                                bounds_check(model, spec)) for k, e in engines.items()}  # fmt: skip
    starts = range(0, n, CHUNK)
    tasks = [ChunkTask(model.source, {}, spec.to_dict(), "batch-c", i, start,
                       min(n, start + CHUNK)) for i, start in enumerate(starts)]  # fmt: skip
    # the fixed-step kernel on the first chunk's samples, for their mean number of steps
    first = compute_chunk(contexts["in_kernel"], tasks[0])
    X, U, P = (np.tile(v, (len(first["index"]), 1)) for v in (x0, u0, params.array))
    places = {"x0": (X, model.state_names), "inputs": (U, model.input_names),
              "params": (P, model.param_names)}  # fmt: skip
    for target, values in first.items():
        section, _, name = target.partition(".")
        if section in places:
            places[section][0][:, places[section][1].index(name)] = values
    mean_steps = int(round(float(np.mean(first["t_end"] / spec.dt))))
    fixed_run = engines["in_kernel"].kernel.run  # unwrapped: not a campaign's call
    # the time inside the kernel's calls (their wall_time) on each path, for the profile: the
    # segments call kernel.run per 32-step segment, the in-kernel path run_to_event per chunk
    inside = {"segments": 0.0, "in_kernel": 0.0}

    def timed(key: str, call):
        def wrapped(*args, **kwargs):
            result = call(*args, **kwargs)
            inside[key] += result.wall_time
            return result

        return wrapped

    for key, method in (("segments", "run"), ("in_kernel", "run_to_event")):
        target = engines[key].kernel
        setattr(target, method, timed(key, getattr(target, method)))
    kernel_s = dict(inside)
    # chunk by chunk, the paths alternating, the best of `repeats` of each chunk summed: the
    # VM's speed drifts by 2x within seconds (shared cores), so the cases compared are timed
    # next to each other (the fixed-step reference right after the new path's chunk 0)
    per_chunk = {k: [float("inf")] * len(tasks) for k in inside}
    kernel_chunk = {k: [0.0] * len(tasks) for k in inside}
    best = {"chunk0": float("inf"), "fixed0": float("inf")}
    tables: dict[str, list[dict]] = {k: [{}] * len(tasks) for k in inside}
    for _ in range(repeats):
        for i, task in enumerate(tasks):
            for key, ctx in contexts.items():
                inside[key] = 0.0
                t0 = time.perf_counter()
                tables[key][i] = compute_chunk(ctx, task)
                elapsed = time.perf_counter() - t0
                if elapsed < per_chunk[key][i]:  # the kernel's share of the best repeat
                    per_chunk[key][i], kernel_chunk[key][i] = elapsed, inside[key]
            if i:
                continue
            best["chunk0"] = min(best["chunk0"], per_chunk["in_kernel"][0])
            t0 = time.perf_counter()
            fixed_run(X, P, dt=spec.dt, n_steps=mean_steps, feedback=(U, np.zeros((1, 4)),
                      np.zeros(4)), bounds=False, n_threads=1, allow_unstable=True)  # fmt: skip
            best["fixed0"] = min(best["fixed0"], time.perf_counter() - t0)
    for key in inside:
        best[key], kernel_s[key] = sum(per_chunk[key]), sum(kernel_chunk[key])
    old, new = (
        {c: np.concatenate([t[c] for t in tables[k]]) for c in tables[k][0]}
        for k in ("segments", "in_kernel")
    )
    states = list(model.state_names)
    same_nan = all(np.array_equal(np.isnan(old[c]), np.isnan(new[c])) for c in states)
    a, b = np.stack([old[c] for c in states]), np.stack([new[c] for c in states])
    max_rel_x = float(np.nanmax(np.abs(b - a) / np.maximum(np.abs(a), np.finfo(float).tiny)))
    max_t = float(np.nanmax(np.abs(old["t_end"] - new["t_end"])))
    steps0 = float(np.ceil(first["t_end"][first["status"] == 0] / spec.dt).sum())
    # the steps of every sample (to its end), at the fixed-step kernel's rate: the least time
    # the one-call path could take, and so the most it could gain over the segments
    steps_all = float(np.ceil(new["t_end"][np.isfinite(new["t_end"])] / spec.dt).sum())
    least = steps_all / (X.shape[0] * mean_steps / best["fixed0"])
    new_rate = steps0 / best["chunk0"]
    fixed_rate = X.shape[0] * mean_steps / best["fixed0"]
    return {
        "n": n,
        "chunk": CHUNK,
        "repeats": repeats,
        "segments_s": best["segments"],
        "in_kernel_s": best["in_kernel"],
        "speedup_in_kernel_over_segments": best["segments"] / best["in_kernel"],
        "status_equal": bool(np.array_equal(old["status"], new["status"])),
        "max_abs_t_end_diff_s": max_t,
        "max_rel_x_end_diff": max_rel_x,
        # the done-when: every sample's status equal, its time and end state to 1e-9
        "tables_agree": bool(
            np.array_equal(old["status"], new["status"])
            and same_nan
            and max_t <= 1e-9
            and max_rel_x <= 1e-9
        ),  # fmt: skip
        # the profile: the time inside the kernel's calls, and the Python around them
        "segments_kernel_s": kernel_s["segments"],
        "segments_python_s": best["segments"] - kernel_s["segments"],
        "in_kernel_kernel_s": kernel_s["in_kernel"],
        "in_kernel_python_s": best["in_kernel"] - kernel_s["in_kernel"],
        "in_kernel_least_s": least,
        "speedup_bound": best["segments"] / least,
        "chunk0_mean_steps": mean_steps,
        "steps_per_s_in_kernel_whole_chunk": new_rate,
        "steps_per_s_fixed_step_kernel": fixed_rate,
        "in_kernel_over_fixed_step": new_rate / fixed_rate,
        "loadavg_1min": os.getloadavg()[0],
    }


# ----------------------------------------------------------------------------- main
def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes (smoke run)")
    parser.add_argument("--profile", action="store_true",
                        help="cProfile one in-process run of 10^4 samples and stop")  # fmt: skip
    parser.add_argument(
        "--events",
        action="store_true",
        help="the event inside the kernel against today's engine, and stop",
    )
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--child", choices=("run", "read"), help=argparse.SUPPRESS)
    parser.add_argument("--dir", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--result", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--backend", default="c", help=argparse.SUPPRESS)
    parser.add_argument("--n", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--workers", type=int, default=1, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        result = child_run(args) if args.child == "run" else child_read(args)
        args.result.write_text(json.dumps(result))
        return
    if args.profile:
        profile(2_000 if args.quick else 10_000)
        return
    if args.events:
        load = os.getloadavg()[0]
        result = {"machine": machine(), "loadavg_1min_before": load,
                  "events": events(*((8_192, 1) if args.quick else (32_768, 5)))}  # fmt: skip
        text = json.dumps(result, indent=2)
        print(text)
        if not args.quick:
            name = f"{time.strftime('%Y-%m-%d')}-montecarlo-events-{platform.node()}.json"
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / name).write_text(text + "\n")
        return
    cases = QUICK if args.quick else FULL
    n_max = max(n for _, n, _, _ in cases)
    n_min = min(n for _, n, _, _ in cases)
    started = time.perf_counter()
    desc = machine()
    load_start = os.getloadavg()
    print(
        f"machine: {desc['cpu']}, {desc['cores']} cores, Python {desc['python']}, "
        f"NumPy {desc['numpy']}; load average {load_start[0]:.2f}",
        flush=True,
    )
    rows = []
    checks: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="symdyn-bench-mc-") as tmp:
        work = Path(tmp)
        spawn_child("run", work / "warmup", backend="c", n=256, workers=1)  # file caches
        shutil.rmtree(work / "warmup")
        for backend, n, workers, repeats in cases:
            keep = (n == n_max and backend == "c") or (n == n_min and workers == 1)
            rows.append(run_case(work, backend, n, workers, repeats, keep))
        folder = {(r["backend"], r["n"], r["workers"]): Path(r["folder"]) for r in rows}
        reader = spawn_child("read", folder["batch-c", n_max, 1])
        if ("batch-c", n_max, 2) in folder:
            checks[f"two workers vs one, N={n_max:,}"] = compare_folders(
                folder["batch-c", n_max, 1], folder["batch-c", n_max, 2]
            )
        if ("numpy", n_min, 1) in folder:
            checks[f"kernel vs numpy, N={n_min:,}"] = compare_folders(
                folder["batch-c", n_min, 1], folder["numpy", n_min, 1]
            )
    derived = derive(rows)
    load_end = os.getloadavg()
    results = {
        "machine": desc,
        "note": (
            "a shared VM: other work may run at the same time; loadavg_* record the 1-minute "
            "load average around each run (a load above the core count means contention)"
        ),
        "loadavg_start": list(load_start),
        "loadavg_end": list(load_end),
        "model": MODEL,
        "spec": str(SPEC.relative_to(ROOT)),
        "chunk": CHUNK,
        "quick": args.quick,
        "cases": rows,
        "reader": reader,
        "derived": derived,
        "checks": checks,
        "total_s": time.perf_counter() - started,
    }
    print_table(rows, reader, derived, checks)
    print(f"\nload average {load_start[0]:.2f} at the start, {load_end[0]:.2f} at the end; "
          f"{results['total_s']:.0f} s in all")  # fmt: skip
    if not args.quick:
        from symdyn.files import atomic_write

        args.out.mkdir(exist_ok=True)
        stamp = time.strftime("%Y-%m-%d")
        path = args.out / f"{stamp}-montecarlo-{platform.node() or 'machine'}.json"
        atomic_write(path, (json.dumps(results, indent=2) + "\n").encode())
        print(f"written to {shown_path(path)}")


if __name__ == "__main__":
    sys.exit(main())
