"""The comparison harness :func:`symdyn.simulation.compare.compare` and ``symdyn compare``.

References, per test: compare() measures every method against scipy's DOP853 at rtol 1e-12;
the ``analytic`` row is the exact LTI solution, so its error bounds the reference's own error;
the expected convergence orders are the methods' textbook orders (euler 1, rk4 4); the
lecture's bicycle figure ("linearised and analytical vs nonlinear and Euler") fixes the
ordering linearisation error >> Euler error >> RK4 error; casadi-rk is CasADi's classical
RK4, the same method as symdyn's rk4, so the two must agree to rounding.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from symdyn import SaturationWarning, load_model
from symdyn.cli import main
from symdyn.simulation.compare import compare

DI_METHODS = ["euler", "rk2", "rk4", "backward-euler", "casadi-rk"]
DI_DTS = [0.1, 0.05]
BIKE_METHODS = ["euler", "rk4", "casadi-rk"]
BIKE_DTS = [0.1, 0.05]
LINEARISED = "linearised at straight"
BIKE_CLI = ("bicycle", "--x0", "y=1", "--x0", "theta=0.1", "--u", "delta=0.1*sin(0.5*t)",
            "--t-final", "10", "--dt", "0.1", "--dt", "0.05")  # fmt: skip


@pytest.fixture(scope="module")
def double_integrator():
    return compare(load_model("double_integrator"), {"v": 1.0}, {"u": "sin(t)"}, t_final=1.0,
                   dt=DI_DTS, methods=DI_METHODS)  # fmt: skip


@pytest.fixture(scope="module")
def bicycle():
    return compare(load_model("bicycle"), {"y": 1.0, "theta": 0.1}, {"delta": "0.1*sin(0.5*t)"},
                   t_final=10.0, dt=BIKE_DTS, methods=BIKE_METHODS,
                   linearized_at="straight")  # fmt: skip


def errors(comparison) -> dict[tuple[str, float], float]:
    return {(r.method, r.dt): r.max_error for r in comparison.rows}


def compare_cli(*args: str):
    return CliRunner().invoke(main, ["compare", *args])


# ---------------------------------------------------------------------- double integrator (LTI)


def test_double_integrator_rows_and_analytic_row(double_integrator):
    err = errors(double_integrator)
    expected = {(m, dt) for dt in DI_DTS for m in [*DI_METHODS, "analytic"]}
    assert set(err) == expected and len(double_integrator.rows) == len(expected)
    for dt in DI_DTS:
        # the exact solution against DOP853: both are right to ~1e-12
        assert err["analytic", dt] < 1e-9
        assert all(0 < err[m, dt] < 1 for m in DI_METHODS)
    assert double_integrator.reference.startswith("scipy DOP853")


@pytest.mark.parametrize(("method", "order"), [("euler", 1), ("rk2", 2), ("rk4", 4),
                                               ("backward-euler", 1)])  # fmt: skip
def test_errors_halve_with_the_expected_order(double_integrator, method, order):
    err = errors(double_integrator)
    ratio = err[method, 0.1] / err[method, 0.05]
    assert 2**order / 1.5 < ratio < 2**order * 1.5, ratio


def test_rk4_and_casadi_rk_are_the_same_method(double_integrator, bicycle):
    for comparison in (double_integrator, bicycle):
        err = errors(comparison)
        for dt in comparison.grids:
            assert abs(err["rk4", dt] - err["casadi-rk", dt]) < 1e-12
            np.testing.assert_allclose(comparison.trajectories["casadi-rk", dt],
                                       comparison.trajectories["rk4", dt], rtol=0,
                                       atol=1e-12)  # fmt: skip


def test_analytic_row_respects_input_saturation():
    # point_mass_spacecraft (LTI, gravity along -z): f_xp >= 0, so f_xp = -sin(t) is clipped
    # to 0 on (0, 1]: the reference (and every method) does not move along x
    model = load_model("point_mass_spacecraft")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        c = compare(model, None, {"f_xp": "-sin(t)"}, t_final=1.0, dt=[0.1, 0.05],
                    methods=["rk4", "euler"])  # fmt: skip
    (saturation,) = [w for w in caught if issubclass(w.category, SaturationWarning)]
    assert "in 4 of the compared runs (rk4 at dt = 0.1, euler" in str(saturation.message)
    along_x = [model.state_names.index(n) for n in ("x", "xdot")]
    np.testing.assert_array_equal(c.references[0.1][:, along_x], 0.0)
    assert errors(c)["rk4", 0.1] < 1e-12
    analytic = [r for r in c.rows if r.method == "analytic"]
    assert all(r.max_error < 1e-9 for r in analytic), analytic


# ---------------------------------------------------------------------- the lecture's bicycle


def test_bicycle_linearisation_error_dominates(bicycle):
    err = errors(bicycle)
    expected = {(m, dt) for dt in BIKE_DTS for m in [*BIKE_METHODS, LINEARISED]}
    assert set(err) == expected
    for dt in BIKE_DTS:
        lin, euler, rk4 = err[LINEARISED, dt], err["euler", dt], err["rk4", dt]
        assert lin > 1e3 * rk4
        assert rk4 < euler < lin
    # the linearisation's error is a model error: it does not shrink with dt
    assert err[LINEARISED, 0.1] == pytest.approx(err[LINEARISED, 0.05], rel=1e-3)


def test_bicycle_plot_trajectories(bicycle):
    import matplotlib.pyplot as plt

    ax = bicycle.plot_trajectories(x_state="x", y_state="y")
    try:
        labels = [line.get_label() for line in ax.get_lines()]
        assert labels == [
            "reference: scipy DOP853 (rtol 1e-12)",
            *(f"{m} (nonlinear)" for m in BIKE_METHODS),
            LINEARISED,
        ]
        assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
        # the largest dt by default: 101 grid points per line
        assert all(len(line.get_xdata()) == 101 for line in ax.get_lines())
    finally:
        plt.close(ax.figure)


def test_bicycle_plot_error_is_log_log(bicycle):
    import matplotlib.pyplot as plt

    ax = bicycle.plot_error()
    try:
        assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
        labels = [line.get_label() for line in ax.get_lines()]
        assert set(BIKE_METHODS) <= set(labels)
        assert ax.get_xlabel() == "dt [s]"
    finally:
        plt.close(ax.figure)


def test_plot_error_with_one_step_size_shows_every_method():
    import matplotlib.pyplot as plt

    c = compare(load_model("double_integrator"), {"v": 1.0}, {"u": "sin(t)"}, t_final=1.0,
                dt=0.1, methods=["euler", "rk4"])  # fmt: skip
    ax = c.plot_error()
    try:
        labels = [line.get_label() for line in ax.get_lines()]
        assert {"euler", "rk4"} <= set(labels), labels
    finally:
        plt.close(ax.figure)


# ---------------------------------------------------------------------- symdyn compare


def test_compare_cli_json_and_plots(tmp_path):
    out, err_png = tmp_path / "out.png", tmp_path / "err.png"
    result = compare_cli(*BIKE_CLI, "--methods", ",".join(BIKE_METHODS), "--linearized-at",
                         "straight", "--plot", str(out), "--plot-x", "x", "--plot-y", "y",
                         "--plot-error", str(err_png), "--format", "json")  # fmt: skip
    assert result.exit_code == 0, result.output
    for png in (out, err_png):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(result.stdout)
    assert data["model"] == "bicycle"
    rows = {(r["method"], r["dt"]): r for r in data["rows"]}
    assert set(rows) == {(m, dt) for dt in BIKE_DTS for m in [*BIKE_METHODS, LINEARISED]}
    assert len(data["rows"]) == len(rows)
    for dt in BIKE_DTS:
        assert rows[LINEARISED, dt]["max_error"] > 1e3 * rows["rk4", dt]["max_error"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--methods", "euler,rk45"], "unknown methods ['rk45']"),
        (["--methods", "rk4", "--plot-x", "alpha"], "'alpha' is not a state of bicycle"),
    ],
)
def test_compare_cli_usage_errors_exit_2(tmp_path, args, message):
    result = compare_cli(*BIKE_CLI, *args, "--plot", str(tmp_path / "p.png"))
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert list(tmp_path.iterdir()) == []


def test_a_nonlinear_model_gets_no_analytic_row_without_a_linearisation_point():
    """The bicycle is nonlinear: its 'analytic' row would really be a linearisation."""
    result = compare(load_model("bicycle"), {"y": 1.0, "theta": 0.1}, {"delta": "0.1*sin(0.5*t)"},
                     t_final=2.0, dt=[0.1], methods=["rk4"])  # fmt: skip
    assert [r.method for r in result.rows] == ["rk4"]
