"""Benchmarks: symdyn's generated code against its peers, side by side in one process.

Run from the repository root (after ``pip install -e '.[test]'``)::

    python benchmarks/bench_quadrotor.py            # full sizes, writes benchmarks/results/
    python benchmarks/bench_quadrotor.py --quick    # small sizes, a smoke run

Cases (12-state quadrotor at hover with a small thrust perturbation, RK4, dt = 1 ms):

1. one trajectory of 1000 steps: symdyn's generated C (CasADi CodeGenerator, mapaccum)
   against a hand-written C RK4 loop (``reference/quadrotor_rk4.c``, the practical limit),
   CasADi ``integrator('rk')``, CasADi ``mapaccum`` interpreted, a NumPy Python loop
   (``symdyn.simulate``), and scipy ``solve_ivp`` (RK45 at rtol 1e-8);
2. a batch of 10,000 trajectories x 1000 steps: symdyn's batch kernel against a hand-written
   structure-of-arrays SIMD C kernel (the practical limit), CasADi's generated C under
   ``.map(N, 'thread', 2)``, and NumPy vectorised over the batch;
3. derivation + generation + compilation time for each built-in model.

Every time is the best of a few repeats; ratios are against the first row of each case. The
results are written, with the machine they ran on, to ``benchmarks/results/``.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np
from _machine import cpu_model, shown_path  # benchmarks/ is on sys.path when a script runs
from scipy.integrate import solve_ivp

import symdyn
from symdyn.codegen.targets import batch_c
from symdyn.compiled.compile import find_compiler
from symdyn.files import atomic_write
from symdyn.numeric.casadi import casadi_rhs

HERE = Path(__file__).resolve().parent
REFERENCE = HERE / "reference" / "quadrotor_rk4.c"
#: Flags of the hand-written reference: exactly symdyn's fast batch build (vector sin/cos,
#: OpenMP, the CPU's x86-64 level), so the comparison is of the code, not of the flags.
REFERENCE_FLAGS = list(batch_c.fast_flags())


def best_of(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def machine() -> dict[str, str]:
    cpu = cpu_model()
    cc = find_compiler()
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    return {
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "casadi": ca.__version__,
        "compiler": version.splitlines()[0] if version else cc,
        "platform": platform.platform(),
    }


def load_reference(workdir: Path) -> ctypes.CDLL:
    so = workdir / "quadrotor_reference.so"
    subprocess.run([find_compiler(), "-shared", "-fPIC", *REFERENCE_FLAGS, str(REFERENCE),
                    "-o", str(so), "-lm"], check=True)  # fmt: skip
    lib = ctypes.CDLL(str(so))
    dp = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    lib.quad_rk4_trajectory.argtypes = [dp, dp, dp, ctypes.c_double, ctypes.c_int64]
    lib.quad_rk4_batch_soa.argtypes = [ctypes.c_int64, dp, dp, dp, ctypes.c_double,
                                       ctypes.c_int64, ctypes.c_int]  # fmt: skip
    return lib


def case_single(model, lib, steps: int, dt: float, repeats: int) -> list[dict]:
    p = np.array(list(model.defaults.values()))
    x0, u0 = model.operating_point_values("hover")
    u = u0 * np.array([1.001, 0.999, 1.0005, 0.9995])
    x0 = x0 + np.r_[np.zeros(6), 0.01, -0.01, 0.0, 0.0, 0.0, 0.0]
    rows = []

    def hand() -> np.ndarray:
        x = x0.copy()
        lib.quad_rk4_trajectory(x, u, p, dt, steps)
        return x

    reference = hand()
    rows.append(("hand-written C RK4 loop", best_of(hand, repeats), reference))
    rows.extend(_sim_c_rows(model, x0, u, steps, dt, repeats))

    try:
        from symdyn.compiled.casadi_c import CompiledModel

        compiled = CompiledModel.build(model)
        U = np.tile(u[:, None], (1, steps))

        def generated() -> np.ndarray:
            return compiled.trajectory(x0, U, p, dt=dt)[:, -1]

        rows.insert(0, ("symdyn generated C (CasADi codegen, mapaccum)",
                        best_of(generated, repeats), generated()))  # fmt: skip
    except Exception as exc:  # report, don't hide: the row says why it is missing
        rows.insert(0, (f"symdyn generated C: unavailable ({exc})", float("nan"), None))

    try:
        from symdyn.compiled.batch import BatchKernel

        kernel = BatchKernel.build(model)
        X1 = x0[None, :]
        table = np.tile(u, (steps, 1))

        def batch_one() -> np.ndarray:
            return kernel.run(X1, p[None, :], dt=dt, n_steps=steps, u_table=table, bounds=False,
                              n_threads=1).final[0]  # fmt: skip

        rows.insert(1, ("symdyn batch kernel, N = 1 (sympy -> C, CSE)",
                        best_of(batch_one, repeats), batch_one()))  # fmt: skip
    except Exception as exc:
        rows.insert(1, (f"symdyn batch kernel N = 1: unavailable ({exc})", float("nan"), None))

    f = casadi_rhs(model, params="symbolic")
    xs, us, ps = ca.SX.sym("x", 12), ca.SX.sym("u", 4), ca.SX.sym("p", len(p))
    dae = {"x": xs, "p": ca.vertcat(us, ps), "ode": f(0, xs, us, ps)}
    integ = ca.integrator("F", "rk", dae, 0.0, steps * dt, {"number_of_finite_elements": steps})
    rows.append(("CasADi integrator('rk')",
                 best_of(lambda: integ(x0=x0, p=np.r_[u, p]), repeats),
                 integ(x0=x0, p=np.r_[u, p])["xf"].full().ravel()))  # fmt: skip

    h = ca.SX.sym("dt")
    k1 = f(0, xs, us, ps)
    k2 = f(0, xs + h / 2 * k1, us, ps)
    k3 = f(0, xs + h / 2 * k2, us, ps)
    k4 = f(0, xs + h * k3, us, ps)
    step = ca.Function("step", [xs, us, ps, h], [xs + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    acc = step.mapaccum("acc", steps, [0], [0])
    U = np.tile(u[:, None], (1, steps))
    P = np.tile(p[:, None], (1, steps))
    H = np.full((1, steps), dt)
    rows.append(("CasADi mapaccum (interpreted)", best_of(lambda: acc(x0, U, P, H), repeats),
                 acc(x0, U, P, H).full()[:, -1]))  # fmt: skip

    def numpy_loop() -> np.ndarray:
        return symdyn.simulate(model, x0, u, t_final=steps * dt, dt=dt, method="rk4").x_final

    rows.append(("NumPy Python loop (symdyn.simulate rk4)", best_of(numpy_loop, 1),
                 numpy_loop()))  # fmt: skip

    rhs = symdyn.numpy_rhs(model)
    sol = lambda: solve_ivp(lambda t, x: rhs(t, x, u), (0, steps * dt), x0, rtol=1e-8)  # noqa: E731
    rows.append(("scipy solve_ivp (RK45, rtol 1e-8)", best_of(sol, 1), sol().y[:, -1]))
    return _table(rows, reference)


def _sim_c_rows(model, x0, u, steps: int, dt: float, repeats: int) -> list[tuple]:
    """symdyn's single-trajectory C simulator: the whole simulate() call (cached build) and
    its C loop alone (CSimResult.wall_time: the ctypes call, no Python around it)."""
    try:
        from symdyn.compiled.simulator import simulator_for

        def whole() -> np.ndarray:
            return symdyn.simulate(model, x0, u, t_final=steps * dt, dt=dt, method="rk4",
                                   backend="c").x_final  # fmt: skip

        result = whole()  # builds (or loads from the cache) once, outside the timing
        sim = simulator_for(model)
        table = np.ascontiguousarray(u, dtype=float)
        p = np.array(list(model.defaults.values()))

        def loop() -> float:
            return sim.call("rk4", x0, dt, steps, p, table=table, strides=(0, 0),
                            feedback=None, bounds=(None, None), every=1).wall_time  # fmt: skip

        def implicit() -> np.ndarray:
            return symdyn.simulate(model, x0, u, t_final=steps * dt, dt=dt,
                                   method="backward-euler", backend="c").x_final  # fmt: skip

        implicit()  # the same library: backward Euler is in every simulator
        loop_s = min(loop() for _ in range(max(repeats, 20)))
        many = max(repeats, 20)
        return [("symdyn simulate(backend='c'), whole call (sim-c, cached build)",
                 best_of(whole, many), result),
                ("symdyn sim-c C loop alone (ctypes call)", loop_s, result),
                ("symdyn simulate(backend='c', backward-euler), whole call (not RK4)",
                 best_of(implicit, many), None)]  # fmt: skip
    except Exception as exc:  # report, don't hide: the row says why it is missing
        return [(f"symdyn simulate(backend='c'): unavailable ({exc})", float("nan"), None)]


def case_batch(model, lib, n: int, steps: int, dt: float, repeats: int) -> list[dict]:
    rng = np.random.default_rng(1)
    p0 = np.array(list(model.defaults.values()))
    # disperse mass, arm, torque coefficient and drag; scale the inertia tensor as a whole so
    # that it stays physical (the default is the flat-plate limit Ix + Iy = Iz)
    P = np.tile(p0, (n, 1))
    for j in (0, 2, 3, 7):
        P[:, j] *= 1 + 0.02 * rng.standard_normal(n)
    P[:, 4:7] *= (1 + 0.02 * rng.standard_normal(n))[:, None]
    x0h, u0 = model.operating_point_values("hover")
    X0 = np.tile(x0h, (n, 1))
    X0[:, 6:8] += 0.01 * rng.standard_normal((n, 2))
    U = np.tile(u0, (n, 1))
    rows = []

    def hand() -> np.ndarray:
        x = np.ascontiguousarray(X0.T)
        lib.quad_rk4_batch_soa(n, x, np.ascontiguousarray(U.T), np.ascontiguousarray(P.T), dt,
                               steps, 2)  # fmt: skip
        return x.T

    reference = hand()
    rows.append(("hand-written SoA SIMD C kernel (2 threads)", best_of(hand, repeats), reference))
    try:
        from symdyn.compiled.batch import BatchKernel

        kernel = BatchKernel.build(model)
        table = np.tile(u0, (steps, 1))

        def batch() -> np.ndarray:
            return kernel.run(X0, P, dt=dt, n_steps=steps, u_table=table, bounds=False,
                              n_threads=2).final  # fmt: skip

        rows.insert(0, ("symdyn batch kernel (2 threads)", best_of(batch, repeats), batch()))
    except Exception as exc:
        rows.insert(0, (f"symdyn batch kernel: unavailable ({exc})", float("nan"), None))
    try:
        from symdyn.compiled.casadi_c import CompiledModel

        compiled = CompiledModel.build(model)
        mapped = compiled.functions["trajectory"].map(n, "thread", 2)
        U_shared = np.tile(u0[:, None], (1, steps))  # an input of the unmapped size repeats

        def casadi_map() -> np.ndarray:
            out = mapped(X0.T, U_shared, P.T, dt).full()  # (12, steps * n), blocks per run
            return out.reshape(12, n, steps)[:, :, -1].T

        rows.append(("CasADi generated C under .map(N, 'thread', 2)", best_of(casadi_map, 1),
                     casadi_map()))  # fmt: skip
    except Exception as exc:
        rows.append((f"CasADi .map: unavailable ({exc})", float("nan"), None))

    small = min(n, 10_000)

    def numpy_batch() -> np.ndarray:
        return symdyn.simulate(model, X0[:small], U[0], t_final=steps * dt, dt=dt,
                               method="rk4").x_final  # fmt: skip

    rows.append((f"NumPy vectorised over the batch (N={small})", best_of(numpy_batch, 1),
                 None))  # fmt: skip
    return _table(rows, reference)


def _table(rows, reference) -> list[dict]:
    base = rows[0][1]
    out = []
    for name, seconds, result in rows:
        error = None
        if result is not None and reference is not None:
            error = float(np.max(np.abs(np.asarray(result) - reference)))
        out.append({"case": name, "seconds": seconds, "ratio_to_first": seconds / base,
                    "max_abs_diff_to_reference": error})  # fmt: skip
    return out


def case_generation() -> list[dict]:
    from symdyn.codegen import render_files
    from symdyn.compiled import compile_shared

    rows = []
    for info in symdyn.list_models():
        start = time.perf_counter()
        model = symdyn.load_model(info.name)
        derived = time.perf_counter()
        files = render_files(model, "c")
        generated = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            paths = []
            for f in files:
                (Path(tmp) / f.name).write_text(f.text)
                if f.name.endswith(".c"):
                    paths.append(Path(tmp) / f.name)
            compile_shared(paths, Path(tmp) / "model.so")
        done = time.perf_counter()
        rows.append({"case": info.name, "derive_s": derived - start,
                     "generate_s": generated - derived, "compile_s": done - generated,
                     "total_s": done - start})  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes (smoke run)")
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument(
        "--single",
        action="store_true",
        help="only the one-trajectory case (the C simulator's overhead)",
    )
    args = parser.parse_args()
    if args.single:
        return _single_only(args)
    model = symdyn.load_model("quadrotor")
    steps, dt = 1000, 1e-3
    n = 1000 if args.quick else 10_000
    repeats = 2 if args.quick else 5
    with tempfile.TemporaryDirectory() as tmp:
        lib = load_reference(Path(tmp))
        results = {
            "machine": machine(),
            "single": case_single(model, lib, steps, dt, repeats),
            "batch": case_batch(model, lib, n, steps, dt, repeats),
            "generation": case_generation(),
            "sizes": {"steps": steps, "dt": dt, "batch": n},
        }
    for key in ("single", "batch"):
        print(f"\n{key}:")
        for row in results[key]:
            diff = row["max_abs_diff_to_reference"]
            print(
                f"  {row['case']:<55} {1e3 * row['seconds']:10.2f} ms  "
                f"x{row['ratio_to_first']:8.2f}  diff {diff if diff is None else f'{diff:.1e}'}"
            )
    print("\ngeneration (derive + generate + compile):")
    for row in results["generation"]:
        print(f"  {row['case']:<25} {row['total_s']:.2f} s")
    if not args.quick:
        args.out.mkdir(exist_ok=True)
        stamp = time.strftime("%Y-%m-%d")
        path = args.out / f"{stamp}-{platform.node() or 'machine'}.json"
        atomic_write(path, (json.dumps(results, indent=2) + "\n").encode())
        print(f"\nwritten to {shown_path(path)}")


def _single_only(args: argparse.Namespace) -> None:
    """The one-trajectory case alone, written to ``<date>-single-<machine>.json``."""
    model = symdyn.load_model("quadrotor")
    with tempfile.TemporaryDirectory() as tmp:
        lib = load_reference(Path(tmp))
        single = case_single(model, lib, 1000, 1e-3, 2 if args.quick else 5)
    for row in single:
        diff = row["max_abs_diff_to_reference"]
        print(
            f"  {row['case']:<68} {1e3 * row['seconds']:9.3f} ms  "
            f"x{row['ratio_to_first']:8.2f}  diff {diff if diff is None else f'{diff:.1e}'}"
        )
    hand = next(r["seconds"] for r in single if r["case"].startswith("hand-written"))
    for row in single:
        if row["case"].startswith("symdyn s"):
            print(f"  {row['case'][:60]:<60} / hand C = {row['seconds'] / hand:.2f}")
    if not args.quick:
        args.out.mkdir(exist_ok=True)
        path = args.out / f"{time.strftime('%Y-%m-%d')}-single-{platform.node() or 'machine'}.json"
        results = {"machine": machine(), "single": single, "sizes": {"steps": 1000, "dt": 1e-3}}
        atomic_write(path, (json.dumps(results, indent=2) + "\n").encode())
        print(f"\nwritten to {shown_path(path)}")


if __name__ == "__main__":
    sys.exit(main())
