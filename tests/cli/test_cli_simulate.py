"""``symdyn simulate`` through click's CliRunner.

References, per test: the Python API (:func:`symdyn.simulate`, which the CLI must reproduce
bit for bit), scipy's DOP853 at rtol 1e-12 on the nonlinear equations written out here by
hand, closed forms (the double integrator under a constant force, free fall, the exact
discrete maps of forward and backward Euler computed with NumPy), and the CLI's documented
usage errors (exit 2 with a message that says what is wrong).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

from symdyn import load_model, simulate
from symdyn.cli import main
from symdyn.cli.simulate_cmd import simulate_command
from symdyn.simulation.trajectory import Trajectory

BICYCLE = ("bicycle", "--x0", "y=1", "--x0", "theta=0.1", "--t-final", "10", "--dt", "0.1")
DOUBLE_INTEGRATOR = ("double_integrator", "--x0", "v=1", "--u", "u=1", "--t-final", "1",
                     "--dt", "0.1")  # fmt: skip
FALLING = ("quadrotor", "--u", "T1=-1", "--u", "T2=-1", "--u", "T3=-1", "--u", "T4=-1",
           "--t-final", "1", "--dt", "0.01")  # fmt: skip
SUMMARY_KEYS = [
    "model",
    "method",
    "dt",
    "t_final",
    "steps",
    "states",
    "x_final",
    "u_saturated",
    "t_end",
    "notes",
]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

STIFF_MODEL = '''\
"""Stiff decay x' = -k x (one fast mode, lambda = -k)."""

import sympy as sp

from symdyn import Model, Parameter, State


def build():
    x, k = sp.symbols("x k")
    return Model("stiff_decay", [State("x", "m")], [], [Parameter("k", 1000.0, positive=True)],
                 [-k * x])
'''


def run(*args: str):
    return CliRunner().invoke(main, ["simulate", *args])


def run_json(*args: str) -> dict:
    result = run(*args, "--format", "json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def cli_methods() -> list[str]:
    (option,) = [p for p in simulate_command.params if p.name == "method"]
    return list(option.type.choices)


def bicycle_rhs(delta):
    # lecture 2, v = L = 1: x' = v cos(theta), y' = v sin(theta), theta' = v tan(delta) / L
    def rhs(t, s):
        _, y, theta = s
        d = delta(t, s)
        return [math.cos(theta), math.sin(theta), math.tan(d)]

    return rhs


def dop853(rhs, x0, t_final):
    sol = solve_ivp(rhs, (0.0, t_final), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success
    return sol.y[:, -1]


# ---------------------------------------------------------------------- the lecture's bicycle


def test_bicycle_json_matches_python_api_and_dop853():
    data = run_json(*BICYCLE, "--u", "delta=0.1*sin(0.5*t)", "--method", "rk4")
    assert list(data) == SUMMARY_KEYS
    assert data["model"] == "bicycle" and data["method"] == "rk4"
    assert data["dt"] == 0.1 and data["t_final"] == 10.0
    assert data["steps"] == 100
    assert data["states"] == ["x", "y", "theta"]
    assert data["u_saturated"] == 0
    # reference 1: the Python API on the same scenario, exactly
    traj = simulate(load_model("bicycle"), {"y": 1.0, "theta": 0.1},
                    {"delta": "0.1*sin(0.5*t)"}, t_final=10.0, dt=0.1, method="rk4")  # fmt: skip
    assert data["x_final"] == traj.x_final.tolist()
    # reference 2: DOP853 on the nonlinear bicycle (RK4 at dt 0.1 is ~1e-8 accurate here)
    exact = dop853(bicycle_rhs(lambda t, s: 0.1 * math.sin(0.5 * t)), [0.0, 1.0, 0.1], 10.0)
    np.testing.assert_allclose(data["x_final"], exact, rtol=0, atol=1e-7)


def test_bicycle_closed_loop_law_steers_back_to_the_line():
    data = run_json(*BICYCLE, "--u", "delta=-0.5*y")
    y_final = data["x_final"][1]
    assert abs(y_final) < 1.0  # |y0| = 1
    traj = simulate(load_model("bicycle"), {"y": 1.0, "theta": 0.1}, {"delta": "-0.5*y"},
                    t_final=10.0, dt=0.1)  # fmt: skip
    assert data["x_final"] == traj.x_final.tolist()
    # the closed loop x' = f(x, -0.5 y), integrated independently
    exact = dop853(bicycle_rhs(lambda t, s: -0.5 * s[1]), [0.0, 1.0, 0.1], 10.0)
    np.testing.assert_allclose(data["x_final"], exact, rtol=0, atol=1e-6)


# ---------------------------------------------------------------- every method, double integrator


def _euler_map(dt: float, steps: int, backward: bool) -> np.ndarray:
    # x' = A x + B u, m = 1, u = 1: forward Euler x+ = (I + A dt) x + B dt u; backward Euler
    # x+ = (I - A dt)^-1 (x + B dt u)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([0.0, 1.0])
    x = np.array([0.0, 1.0])
    step = np.linalg.inv(np.eye(2) - A * dt) if backward else np.eye(2) + A * dt
    # affine map as a matrix power on (x, 1)
    M = np.zeros((3, 3))
    if backward:
        M[:2, :2], M[:2, 2] = step, step @ (B * dt)
    else:
        M[:2, :2], M[:2, 2] = step, B * dt
    M[2, 2] = 1.0
    return (np.linalg.matrix_power(M, steps) @ np.append(x, 1.0))[:2]


def test_cli_method_list_is_the_documented_one():
    assert cli_methods() == ["euler", "rk2", "rk4", "backward-euler", "casadi-rk", "cvodes",
                             "idas", "collocation"]  # fmt: skip


@pytest.mark.parametrize("method", cli_methods())
def test_every_method_on_the_double_integrator(method):
    data = run_json(*DOUBLE_INTEGRATOR, "--method", method)
    assert data["method"] == method and data["steps"] == 10
    exact = [1.5, 2.0]  # x = v0 t + t^2 / 2, v = v0 + t at t = 1 (m = 1, u = 1)
    if method == "euler":
        expected, tol = _euler_map(0.1, 10, backward=False), 1e-12
        np.testing.assert_allclose(expected, [1.45, 2.0], atol=1e-12)  # sum of v_k dt
    elif method == "backward-euler":
        expected, tol = _euler_map(0.1, 10, backward=True), 1e-12
        np.testing.assert_allclose(expected, [1.55, 2.0], atol=1e-12)
    elif method in ("rk2", "rk4", "casadi-rk"):
        expected, tol = exact, 1e-12  # exact for a constant force
    else:
        expected, tol = exact, 1e-9
    np.testing.assert_allclose(data["x_final"], expected, rtol=0, atol=tol)


# ---------------------------------------------------------------------- quadrotor and saturation


def test_quadrotor_stays_at_hover():
    data = run_json("quadrotor", "--at", "hover", "--t-final", "1", "--dt", "0.01")
    assert data["steps"] == 100
    np.testing.assert_allclose(data["x_final"], np.zeros(12), rtol=0, atol=1e-12)
    assert data["u_saturated"] == 0


def test_negative_thrust_is_saturated_to_free_fall():
    # no drag: z = g t^2 / 2, vz = g t (NED, z down); RK4 is exact on a quadratic
    data = run_json(*FALLING, "--param", "D=0", "--method", "rk4")
    assert data["u_saturated"] == data["steps"] + 1 == 101
    states = data["states"]
    x = dict(zip(states, data["x_final"]))
    assert x["z"] == pytest.approx(9.81 / 2, abs=1e-9)
    assert x["vz"] == pytest.approx(9.81, abs=1e-9)
    others = [v for k, v in x.items() if k not in ("z", "vz")]
    np.testing.assert_allclose(others, 0.0, atol=1e-12)


def test_saturation_is_reported_once_naming_the_inputs():
    """The API's SaturationWarning is the report: on stderr, once, not a second own line."""
    result = run(*FALLING)
    assert result.exit_code == 0, result.output
    assert result.output.count("101 of 101 grid times") == 1  # stdout and stderr together
    assert "101 of 101 grid times" in result.stderr and "(T1, T2, T3, T4)" in result.stderr
    assert "saturated" not in result.stdout and "clipped" not in result.stdout


def test_free_fall_with_the_default_linear_drag():
    # m vz' = m g - D vz from rest: vz = (m g / D)(1 - e^(-D t / m)),
    # z = (m g / D)(t - (m / D)(1 - e^(-D t / m)))
    data = run_json(*FALLING)
    x = dict(zip(data["states"], data["x_final"]))
    m, g, D, t = 1.0, 9.81, 0.1, 1.0
    decay = 1.0 - math.exp(-D * t / m)
    assert x["vz"] == pytest.approx(m * g / D * decay, abs=1e-9)
    assert x["z"] == pytest.approx(m * g / D * (t - m / D * decay), abs=1e-9)
    assert data["u_saturated"] == 101


# ---------------------------------------------------------------------- files


def test_out_csv_npz_and_plot(tmp_path):
    scenario = (*BICYCLE, "--u", "delta=0.1*sin(0.5*t)")
    x_final = run_json(*scenario)["x_final"]
    csv, npz, png = tmp_path / "traj.csv", tmp_path / "traj.npz", tmp_path / "traj.png"
    for extra in (("--out", str(csv)), ("--out", str(npz)), ("--plot", str(png))):
        result = run(*scenario, *extra)
        assert result.exit_code == 0, result.output
    header = csv.read_text(encoding="utf-8").splitlines()[0]
    assert header == "t [s],x [m],y [m],theta [rad],delta [rad]"
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert table.shape == (101, 5)
    np.testing.assert_array_equal(table[:, 0], np.arange(101) * 0.1)
    assert table[-1, 1:4].tolist() == x_final  # 17 significant digits: exact
    traj = Trajectory.from_npz(npz)
    assert traj.x_final.tolist() == x_final
    assert traj.state_names == ("x", "y", "theta") and traj.method == "rk4"
    assert png.read_bytes()[:8] == PNG_SIGNATURE


def test_out_creates_its_missing_folder(tmp_path):
    # --out's one rule: a path that is created when missing (here the file's folders)
    target = tmp_path / "runs" / "today" / "traj.csv"
    result = run(*DOUBLE_INTEGRATOR, "--out", str(target))
    assert result.exit_code == 0, result.output
    assert target.read_text(encoding="utf-8").startswith("t [s],")


@pytest.mark.parametrize("target", ["adir.csv", "adir.npz"])
def test_unwritable_out_exits_2_and_writes_nothing(tmp_path, target):
    # a path that is a directory
    (tmp_path / "adir.csv").mkdir()
    (tmp_path / "adir.npz").mkdir()
    before = sorted(tmp_path.rglob("*"))
    result = run(*DOUBLE_INTEGRATOR, "--out", str(tmp_path / target))
    assert result.exit_code == 2, result.output
    assert "cannot write" in result.output
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize(("option", "name"), [("--out", "traj.csv"), ("--plot", "traj.png")])
def test_output_under_a_regular_file_exits_2(tmp_path, option, name):
    # symdyn simulate double_integrator ... --out FILE/traj.csv: expected exit 2, got 1
    (tmp_path / "afile").write_text("", encoding="utf-8")
    result = run(*DOUBLE_INTEGRATOR, option, str(tmp_path / "afile" / name))
    assert result.exit_code == 2, result.output
    assert "cannot write" in result.output


def test_out_with_an_unknown_suffix_exits_2(tmp_path):
    path = tmp_path / "x.txt"
    result = run(*DOUBLE_INTEGRATOR, "--out", str(path))
    assert result.exit_code == 2, result.output
    assert ".csv, .npz, .parquet or .nc" in result.output
    assert not path.exists()


# ---------------------------------------------------------------------- usage errors


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["bicycle", "--t-final", "1", "--dt", "0"], "dt must be a finite number > 0"),
        (["bicycle", "--t-final", "1", "--dt", "-0.1"], "dt must be a finite number > 0"),
        (["bicycle", "--t-final", "1", "--dt", "0.3"], "whole number of steps"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--x0", "y=nan"], "must be finite"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--x0", "y=inf"], "must be finite"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--method", "rk45"],
         "'rk45' is not one of"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--x0", "alpha=1"], "no state 'alpha'"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--u", "w=1"], "no input 'w'"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--u", "delta=0.1*"], "not valid syntax"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--u", "delta"],
         "--u expects NAME=VALUE, got 'delta'"),
        (["bicycle", "--t-final", "1", "--dt", "0.1", "--u", "delta=0.1*w"],
         "not declared: w"),
        (["quadrotor", "--x0", "theta=1.5707963267948966", "--t-final", "1", "--dt", "0.1"],
         "gimbal lock"),
    ],
)  # fmt: skip
def test_usage_errors_exit_2(args, message):
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert message in result.output


def test_unsafe_input_law_is_refused_and_never_run(tmp_path, monkeypatch):
    # an isolated working directory (click's isolated_filesystem is deprecated in click 8.5)
    monkeypatch.chdir(tmp_path)
    result = run("bicycle", "--t-final", "1", "--dt", "0.1",
                 "--u", "delta=__import__('os').system('touch CANARY')")  # fmt: skip
    assert result.exit_code == 2, result.output
    assert "only functions called by plain name" in result.output
    assert not (tmp_path / "CANARY").exists()
    assert list(tmp_path.iterdir()) == []


def test_stiff_model_explicit_diverges_implicit_decays(tmp_path):
    model_file = tmp_path / "stiff_decay.py"
    model_file.write_text(STIFF_MODEL, encoding="utf-8")
    scenario = (str(model_file), "--x0", "x=1", "--t-final", "1", "--dt", "0.01")
    # forward Euler: |1 - k dt| = 9 > 1, the stability limit is dt < 2 / k = 0.002
    result = run(*scenario, "--method", "euler")
    assert result.exit_code == 2, result.output
    assert "stability limit" in result.output and "backward-euler" in result.output
    assert "0.002" in result.output
    # backward Euler: x_K = (1 + k dt)^-K, stable for every dt
    data = run_json(*scenario, "--method", "backward-euler")
    (x_final,) = data["x_final"]
    assert 0.0 < x_final < 1.0
    assert x_final == pytest.approx(11.0**-100, rel=1e-9)


# ---------------------------------------------------------------------- compare's options

COMPARE = ("double_integrator", "--x0", "v=1", "--u", "u=1", "--t-final", "1",
           "--dt", "0.1", "--dt", "0.05")  # fmt: skip


def compare_rows(result) -> list[tuple[str, float, float]]:
    """(method, dt, max error) of each row: the table without its wall times."""
    assert result.exit_code == 0, result.output
    return [(r["method"], r["dt"], r["max_error"]) for r in json.loads(result.stdout)["rows"]]


def test_compare_takes_method_repeatedly_and_methods_as_a_deprecated_alias():
    def compare_cli(*args: str):
        return CliRunner().invoke(main, ["compare", *COMPARE, *args, "--format", "json"])

    new = compare_cli("--method", "rk4", "--method", "euler")
    old = compare_cli("--methods", "rk4,euler")
    assert compare_rows(new) == compare_rows(old)
    assert [(m, dt) for m, dt, _ in compare_rows(new)] == [
        (m, dt) for dt in (0.1, 0.05) for m in ("rk4", "euler", "analytic")
    ]  # the methods in the order given, per --dt in the order given; analytic: a linear model
    assert "--methods A,B is deprecated: use --method A --method B" in old.stderr
    assert "deprecated" not in new.stderr
    both = compare_cli("--method", "rk4", "--methods", "euler")
    assert both.exit_code == 2 and "not both" in both.output
    unknown = compare_cli("--method", "rk45")
    assert unknown.exit_code == 2 and "'rk45' is not one of" in unknown.output


def test_compare_without_method_runs_the_default_list():
    from symdyn.simulation.compare import DEFAULT_METHODS

    rows = compare_rows(CliRunner().invoke(main, ["compare", *COMPARE, "--format", "json"]))
    assert [m for m, dt, _ in rows if dt == 0.1] == [*DEFAULT_METHODS, "analytic"]


def test_plot_folders_are_created_like_out_s(tmp_path):
    # one rule for output files: a missing folder is created (simulate and compare)
    png = tmp_path / "figures" / "new" / "traj.png"
    result = run(*DOUBLE_INTEGRATOR, "--plot", str(png))
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    paths = tmp_path / "cmp" / "trajectories.svg", tmp_path / "cmp" / "errors" / "error.pdf"
    result = CliRunner().invoke(main, ["compare", *COMPARE, "--method", "rk4", "--plot",
                                       str(paths[0]), "--plot-error", str(paths[1])])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert paths[0].read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert paths[1].read_bytes()[:5] == b"%PDF-"


@pytest.mark.parametrize("option", ["--plot", "--plot-error"])
def test_compare_plot_under_a_file_or_with_another_suffix_exits_2(tmp_path, option):
    (tmp_path / "afile").write_text("", encoding="utf-8")
    for path, message in ((tmp_path / "afile" / "p.png", "cannot write"),
                          (tmp_path / "new" / "p.jpg", ".png, .pdf or .svg")):  # fmt: skip
        result = CliRunner().invoke(main, ["compare", *COMPARE, "--method", "rk4", option,
                                           str(path)])  # fmt: skip
        assert result.exit_code == 2, result.output
        assert message in result.output and option in result.output
    assert not (tmp_path / "new").exists()  # refused before anything was created


def test_an_unwritable_output_folder_exits_2_before_the_run(tmp_path, monkeypatch):
    # Tests may run as root, for whom a read-only folder is writable: os.access decides.
    import os
    from pathlib import Path

    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: real(p, mode) and not (Path(p) == locked and mode & os.W_OK)
    )
    for option, name in (("--plot", "traj.png"), ("--out", "traj.csv")):
        result = run(*DOUBLE_INTEGRATOR, option, str(locked / name))
        assert result.exit_code == 2, result.output
        assert f"output folder {locked} is not writable" in result.output
    assert list(locked.iterdir()) == []


def test_backend_c_writes_the_trajectory_of_the_numpy_path(tmp_path, monkeypatch):
    """--backend c: the same trajectory file as NumPy, to 1e-12 relative (the C loop sums in
    the order of the NumPy stepper; what differs is rounding in the fast build, a few ulp a
    step, over 200 steps). The reference is the NumPy backend run through the same command."""
    from symdyn.compiled import has_compiler

    if not has_compiler():
        pytest.skip("no C compiler")
    monkeypatch.setenv("SYMDYN_CACHE", str(tmp_path / "cache"))  # not the user's cache
    files = {}
    for backend in ("numpy", "c"):
        files[backend] = tmp_path / f"{backend}.npz"
        out = str(files[backend])
        result = run("quadrotor", "--at", "hover", "--x0", "phi=0.1", "--t-final", "0.2",
                     "--dt", "0.001", "--backend", backend, "--out", out)  # fmt: skip
        assert result.exit_code == 0, result.output
    a, b = (Trajectory.from_npz(files[k]) for k in ("numpy", "c"))
    np.testing.assert_array_equal(a.t, b.t)
    # per state, floored by the largest state: a state that is 0 in exact arithmetic (the
    # rates p, q, r at hover) holds rounding of the others' size, not relative noise of its own
    scale = np.maximum(np.max(np.abs(a.x), axis=0), np.max(np.abs(a.x)))
    assert np.max(np.abs(a.x - b.x) / scale) <= 1e-12


def test_backend_c_refuses_a_method_it_does_not_run_with_exit_2(tmp_path, monkeypatch):
    """An expression law runs in C (issue 14); a CasADi method does not: exit 2, no trace."""
    from symdyn.compiled import has_compiler

    if not has_compiler():
        pytest.skip("no C compiler")
    monkeypatch.setenv("SYMDYN_CACHE", str(tmp_path / "cache"))
    result = run("quadrotor", "--at", "hover", "--t-final", "0.01", "--dt", "0.001",
                 "--backend", "c", "--u", "T1=0.1*y")  # fmt: skip
    assert result.exit_code == 0, result.output
    result = run("quadrotor", "--at", "hover", "--t-final", "0.01", "--dt", "0.001",
                 "--backend", "c", "--method", "cvodes")  # fmt: skip
    assert result.exit_code == 2
    assert "backend 'c' runs the methods" in result.output and "Traceback" not in result.output
