"""Benchmark: the extended Kalman filter in generated C against the interpreted filters.

Run from the repository root (after ``pip install -e '.[test]'``)::

    python benchmarks/bench_filter.py           # 1000 steps per model, best of 5
    python benchmarks/bench_filter.py --quick   # 200 steps, best of 2, nothing written

For each of bicycle (3 states, 2 readings), mars_entry (4 states, 2 readings) and the
quadrotor (12 states, 9 readings), the same readings (the truth by RK4, the sensors' sigma,
seeded) are filtered side by side in one process, the cases alternating in each round:

- ``symdyn.ExtendedKalmanFilter.run`` (NumPy and scipy, the exact Jacobians through the
  model's lowering, Van Loan by symdyn's expm): the reference of the ratios;
- ``CompiledEKF.run`` (the ``ekf-c`` target, the whole loop in C), fast and strict builds;
- ``CompiledEKF.predict`` and ``update`` called from a Python loop (one ctypes call each:
  what a closed loop that steps the filter from Python pays);
- filterpy's ``ExtendedKalmanFilter`` (if installed), wired as its users wire it: each step
  its ``F`` and ``Q`` from symdyn's Jacobian and ``discretize_noise``, ``predict_x`` by
  symdyn's RK4, ``update`` with symdyn's ``h`` and ``H``. Its update is the short form
  ``(I - K H) P (I - K H)^T + K R K^T`` as well, so its estimates agree to rounding.

Each case's time is the best of the rounds; ``diff`` is the largest difference of its
updated states from the reference run's. Results are written, with the machine they ran on,
to ``benchmarks/results/<date>-filter-vm.json`` (``--out`` to choose the folder).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import ROOT, cpu_model, shown_path  # noqa: E402


def _case(name: str, steps: int) -> tuple[Any, tuple[Any, ...]]:
    """The filter of a model and the arguments of its run (x0, P0, z, u)."""
    import symdyn

    model = symdyn.load_model(name)
    if name == "quadrotor":
        ekf = symdyn.ExtendedKalmanFilter(model, 0.02, 1e-4 * np.eye(4),
                                          noise_inputs=model.input_names)  # fmt: skip
        x0, u = model.operating_point_values("hover")
        P0 = np.diag([0.5] * 3 + [0.1] * 3 + [1e-3] * 6)
        start = x0
    elif name == "bicycle":
        ekf = symdyn.ExtendedKalmanFilter(model, 0.05, [[0.01]], noise_inputs=["delta"])
        x0, u = model.operating_point_values("straight")
        P0, start = np.diag([1.0, 1.0, 0.01]), x0 + [0.5, -0.5, 0.05]
    else:
        ekf = symdyn.ExtendedKalmanFilter(model, 1.0, [[1e-4]], noise_inputs=["sigma"])
        x0, u = model.operating_point_values("entry")
        P0 = np.diag([500.0**2, 10.0**2, 1e-4, 1000.0**2])
        start = x0 + [300.0, 5.0, 0.005, -800.0]
    rhs, rk4 = symdyn.numpy_rhs(model), symdyn.get_stepper("rk4")
    p = model.bind().array
    sigmas = np.sqrt(np.diag(ekf.R))
    rng = np.random.default_rng(2026)
    x, zs = np.array(start, dtype=float), []
    for k in range(steps):
        x = rk4.step(lambda t, xi: rhs(t, xi, u), k * ekf.dt, x, ekf.dt)[0]
        h, _ = ekf.sensors.evaluate((k + 1) * ekf.dt, x, u, p)
        zs.append(h + sigmas * rng.normal(size=len(sigmas)))
    return ekf, (x0, P0, np.array(zs), np.tile(u, (steps, 1)))


def _stepped(compiled: Any, x0: Any, P0: Any, z: Any, u: Any) -> np.ndarray:
    """The compiled filter stepped from Python: predict and update, one call each."""
    from symdyn import Estimate

    est, out = Estimate(np.asarray(x0, dtype=float), np.asarray(P0, dtype=float)), []
    dt = compiled.ekf.dt
    for k in range(len(z)):
        prior = compiled.predict(est, u[k], k * dt)
        est, _ = compiled.update(prior, z[k], u[k], (k + 1) * dt, step=k)
        out.append(est.x)
    return np.array(out)


def _filterpy(ekf: Any, x0: Any, P0: Any, z: Any, u: Any) -> np.ndarray | None:
    """filterpy's EKF wired with symdyn's model (see the module docstring); None without it."""
    try:
        from filterpy.kalman import ExtendedKalmanFilter as FilterpyEKF
    except ImportError:
        return None
    import symdyn

    model, n, m = ekf.model, ekf.model.n_states, len(ekf.sensors.names)
    rhs, rk4 = symdyn.numpy_rhs(model), symdyn.get_stepper("rk4")
    p = model.bind().array
    columns = [model.input_names.index(name) for name in ekf.noise_inputs]
    f = FilterpyEKF(n, m)
    f.x, f.P, f.R = np.array(x0, dtype=float), np.array(P0, dtype=float), np.array(ekf.R)
    out = []
    for k in range(len(z)):
        t, uk = k * ekf.dt, u[k]
        A, B = rhs.jacobian_x(t, f.x, uk), rhs.jacobian_u(t, f.x, uk)
        f.F, f.Q = symdyn.discretize_noise(A, B[:, columns], ekf.Qc, ekf.dt)
        x_next = rk4.step(lambda ti, xi: rhs(ti, xi, uk), t, f.x, ekf.dt)[0]  # noqa: B023
        f.predict()  # P = F P F^T + Q (and x = F x, replaced next by the model's RK4)
        f.x = x_next
        t1 = (k + 1) * ekf.dt
        f.update(z[k], lambda x: ekf.sensors.evaluate(t1, x, uk, p)[1],  # noqa: B023
                 lambda x: ekf.sensors.evaluate(t1, x, uk, p)[0])  # noqa: B023  # fmt: skip
        out.append(f.x.copy())
    return np.array(out)


def _best(cases: dict[str, Callable[[], np.ndarray | None]], rounds: int) -> dict[str, Any]:
    """Each case's best time over the rounds (cases alternating) and its last result."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    results: dict[str, Any] = {}
    for _ in range(rounds):
        for name, run in cases.items():
            start = time.perf_counter()
            results[name] = run()
            times[name].append(time.perf_counter() - start)
    return {name: (min(times[name]), results[name]) for name in cases}


def _model(name: str, steps: int, rounds: int) -> list[dict[str, Any]]:
    from symdyn.compiled.ekf import CompiledEKF

    ekf, args = _case(name, steps)
    fast, strict = CompiledEKF.build(ekf, fast=True), CompiledEKF.build(ekf, fast=False)
    cases: dict[str, Callable[[], np.ndarray | None]] = {
        "symdyn ExtendedKalmanFilter (NumPy, scipy)": lambda: ekf.run(*args).x_post,
        "CompiledEKF.run, fast build (the loop in C)": lambda: fast.run(*args).x_post,
        "CompiledEKF.run, strict build": lambda: strict.run(*args).x_post,
        "CompiledEKF predict + update from a Python loop": lambda: _stepped(fast, *args),
        "filterpy ExtendedKalmanFilter, symdyn's f, F, Q, h, H": lambda: _filterpy(ekf, *args),
    }
    best = _best(cases, rounds)
    reference_time, reference = best["symdyn ExtendedKalmanFilter (NumPy, scipy)"]
    rows = []
    for case, (seconds, result) in best.items():
        if result is None:
            continue
        rows.append({"case": case, "ms": 1e3 * seconds,
                     "us_per_step": 1e6 * seconds / steps,
                     "speedup": reference_time / seconds,
                     "diff": float(np.max(np.abs(result - reference)))})  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 steps, 2 rounds, no file")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    steps, rounds = (200, 2) if args.quick else (1000, 5)
    import casadi
    import scipy

    from symdyn.compiled import find_compiler

    result: dict[str, Any] = {
        "date": date.today().isoformat(), "machine": cpu_model(),
        "python": platform.python_version(), "numpy": np.__version__,
        "scipy": scipy.__version__, "casadi": casadi.__version__,
        "compiler": find_compiler(), "steps": steps, "rounds": rounds, "models": {},
    }  # fmt: skip
    for name in ("bicycle", "mars_entry", "quadrotor"):
        rows = _model(name, steps, rounds)
        result["models"][name] = rows
        print(f"\n{name}, {steps} steps, best of {rounds}")
        for row in rows:
            print(f"  {row['case']:<56} {row['ms']:9.2f} ms {row['us_per_step']:9.1f} us/step "
                  f"{row['speedup']:8.1f}x  diff {row['diff']:.1e}")  # fmt: skip
    if args.quick:
        return
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{result['date']}-filter-vm.json"
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {shown_path(path)}")


if __name__ == "__main__":
    main()
