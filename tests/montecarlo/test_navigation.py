"""Navigation and expression laws in the loop: ``[navigation]`` and ``[control] law``.

References:
- the filter's algebraic Riccati equation, solved by scipy (``solve_continuous_are``): the
  EKF's covariance on the double integrator (a linear model: its P is the Riccati ODE's
  solution) must reach it, and the steady filter's gain must be python-control's
  ``lqe`` gain, read back from the closed-loop equations as ``d xh' / d v`` (1e-9: two
  solvers of one equation);
- an expression law equal to a gain: ``u = -2 x - 1.5 v`` against ``[control] K = [[2,
  1.5]]`` (the same closed loop by two routes: 1e-12);
- LinCov of the closed loop (truth, estimate and their difference) against the campaign
  at 10^4 samples: chi-square 99.9 % intervals of each variance (a linear loop: LinCov is
  exact, the samples' variance scatters by sqrt(2 / N));
- the engines against each other (1e-12) and the workers against one process (bit for bit).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from scipy import stats

import symdyn
from symdyn.compiled import has_compiler
from symdyn.errors import DispersionError
from symdyn.montecarlo import lincov, load_campaign, load_spec, run_campaign
from symdyn.montecarlo.chunk import ChunkContext, ChunkTask, compute_chunk
from symdyn.montecarlo.closed_loop import closed_loop
from symdyn.montecarlo.engines import select_engine

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

RATE, SIGMA, PSD = 50.0, 0.01, 0.5  # x_fix's sigma; the acceleration noise's density
NAV = {
    "seed": 11, "simulation": {"dt": 0.01, "t_final": 5.0, "start": "rest"},
    "x0": {"x": {"dist": "normal", "mean": 0.0, "std": 0.2},
           "v": {"dist": "normal", "mean": 0.0, "std": 0.1},
           "x_err": {"dist": "normal", "mean": 0.0, "std": 0.002},
           "v_err": {"dist": "normal", "mean": 0.0, "std": 0.01}},
    "control": {"at": "rest", "K": [[2.0, 1.5]], "commands": ["u"]},
    "noise": {"acc": {"input": "u", "process": "white", "psd": PSD}},
    "navigation": {"measurements": ["x_fix"], "rate": RATE},
}  # fmt: skip


def _riccati():
    """The double integrator's filter: F, H, G Qc G', Rc and the ARE's P (scipy)."""
    F, H = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0]])
    Q = np.diag([0.0, PSD])  # the model's declared psd on u (m = 1), as the filter assumes
    Rc = np.array([[SIGMA**2 / RATE]])
    return F, H, Q, Rc, scipy.linalg.solve_continuous_are(F.T, H.T, Q, Rc)


def test_the_ekf_covariance_reaches_the_riccati_solution():
    di = symdyn.load_model("double_integrator")
    model, spec = closed_loop(di, load_spec(NAV))
    assert model.state_names == ("x", "v", "x_err", "v_err", "P_0_0", "P_0_1", "P_1_1")
    assert [s.name for s in spec.noise.sources] == ["acc", "x_fix_noise"]
    result = symdyn.simulate(model, at="rest", t_final=5.0, dt=0.01, method="rk4")
    P_end = result.x[-1, 4:]
    *_, P = _riccati()
    # the filter's time constants are about 0.03 s and 0.1 s: converged to rounding by 5 s
    assert np.allclose(P_end, [P[0, 0], P[0, 1], P[1, 1]], rtol=1e-9, atol=0)


def test_the_steady_gain_is_python_control_s_lqe():
    di = symdyn.load_model("double_integrator")
    spec = load_spec({**NAV, "navigation": {**NAV["navigation"], "filter": "steady"}})
    model, _ = closed_loop(di, spec)
    assert model.n_states == 4
    v = model.symbol("v_x_fix")
    K = np.array([[float(sp.diff(model.f[i], v))] for i in (2, 3)])  # d xh' / d v
    F, H, Q, Rc, _ = _riccati()
    L, _, _ = control.lqe(F, np.eye(2), H, Q, Rc)
    assert np.allclose(K, L, rtol=1e-9, atol=0)


def _ends(model, spec, backend, n):
    engine = select_engine(model, backend)
    ctx = ChunkContext.build(model, spec, engine, model.bind())
    return compute_chunk(ctx, ChunkTask(None, {}, spec.to_dict(), engine.name, 0, 0, n))


@needs_cc
def test_an_expression_law_is_the_gain_it_writes_out():
    di = symdyn.load_model("double_integrator")
    base = {k: v for k, v in NAV.items() if k not in ("navigation",)}
    base["x0"] = {k: v for k, v in NAV["x0"].items() if not k.endswith("_err")}
    law = {**base, "control": {"law": {"u": "-2*x - 1.5*v"}}}
    gain = load_spec(base)
    model, spec = closed_loop(di, load_spec(law))
    by_law = _ends(model, spec, "c", 200)
    by_gain = _ends(di, gain, "c", 200)
    for name in ("x", "v"):
        assert np.max(np.abs(by_law[name] - by_gain[name])) < 1e-12
    numpy = _ends(model, spec, "numpy", 200)
    for name in ("x", "v"):
        assert np.max(np.abs(numpy[name] - by_law[name])) < 1e-12


def test_definitions_are_the_law_written_out_and_hat_is_the_truth_without_navigation():
    """``define`` names sub-expressions in order (each may use those before it); without
    [navigation] ``<state>_hat`` is the state, so the closed loops are the same equations."""
    di = symdyn.load_model("double_integrator")
    base = {k: v for k, v in NAV.items() if k not in ("navigation",)}
    base["x0"] = {k: v for k, v in NAV["x0"].items() if not k.endswith("_err")}
    plain = load_spec({**base, "control": {"law": {"u": "-2*x - 1.5*v"}}})
    named = load_spec({**base, "control": {"law": {"u": "pd"}, "define": {
        "k": "2", "pd": "-k*x_hat - 1.5*v_hat"}}})  # fmt: skip
    assert load_spec(named.to_dict()) == named
    assert closed_loop(di, named)[0].f == closed_loop(di, plain)[0].f


def _bounded_integrator():
    """x' = u with u in [-0.55, 0.55], and a clock c' = 1 (a model of the test's own: the
    built-in double integrator's input is unbounded, and the kernel's laws do not read t)."""
    from symdyn import Input, Model, OperatingPoint, State

    u = sp.Symbol("u")
    return Model("bounded", (State("x", "m"), State("c", "s")),
                 (Input("u", "m/s", lower=-0.55, upper=0.55),), (), sp.Matrix([u, 1]),
                 operating_points=(OperatingPoint("rest", x={"x": 0.0, "c": 0.0},
                                                  u={"u": 0.0}),))  # fmt: skip


@needs_cc
def test_the_table_counts_the_seconds_each_command_spent_saturated():
    """u = c (the clock) against the bound 0.55 over 2 s: saturated from t = 0.55 on, 1.45 s,
    which the state u_saturated integrates to a step (RK4 on an indicator: within dt =
    0.1 s); u = c - 9 meets the lower bound for the whole run (2 s to rounding). Both
    engines, to 1e-12."""
    model = _bounded_integrator()
    for law, expected in (("c", 1.45), ("c - 9", 2.0)):
        spec = load_spec({"seed": 1, "simulation": {"dt": 0.1, "t_final": 2.0, "start": "rest"},
                          "control": {"law": {"u": law}}})  # fmt: skip
        closed, closed_spec = closed_loop(model, spec)
        assert closed.state_names == ("x", "c", "u_saturated")
        kernel = _ends(closed, closed_spec, "c", 4)
        numpy = _ends(closed, closed_spec, "numpy", 4)
        assert np.all(np.abs(kernel["u_saturated"] - expected) <= 0.1)
        assert np.max(np.abs(kernel["u_saturated"] - numpy["u_saturated"])) < 1e-12
    assert abs(kernel["u_saturated"][0] - 2.0) < 1e-12  # saturated at every stage: exact


def test_the_closed_loop_campaign_is_lincov_s(tmp_path):
    di = symdyn.load_model("double_integrator")
    spec = load_spec(NAV)
    n = 10_000
    run_campaign(di, spec, n, tmp_path / "nav", progress=False)
    table = load_campaign(tmp_path / "nav").columns
    assert np.all(table["status"] == 2)
    result = lincov(di, spec)
    P, names = result.cov[-1], result.state_names
    low, high = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    for s in ("x", "v"):
        i, j = names.index(s), names.index(f"{s}_err")
        for column, var in ((s, P[i, i]), (f"{s}_err", P[j, j])):
            ratio = np.var(table[column], ddof=1) / var
            assert low < ratio < high, (column, ratio)


@pytest.mark.parametrize("updates", ["continuous", "discrete"])
def test_workers_rebuild_the_closed_loop_bit_for_bit(tmp_path, updates):
    """Also with discrete updates (tests/montecarlo/test_filter_updates.py), every other
    step at 50 Hz: the workers rebuild the update maps from the closed-loop spec."""
    di = symdyn.load_model("double_integrator")
    spec = load_spec({**NAV, "navigation": {**NAV["navigation"], "updates": updates}})
    run_campaign(di, spec, 256, tmp_path / "one", progress=False, chunk=64)
    run_campaign(di, spec, 256, tmp_path / "two", progress=False, chunk=64, workers=2)
    one, two = load_campaign(tmp_path / "one").columns, load_campaign(tmp_path / "two").columns
    for name in ("x", "v", "x_err", "v_err", "P_0_0"):
        assert np.array_equal(one[name], two[name])


@pytest.mark.parametrize("change, match", [
    ({"navigation": {"measurements": ["gps"], "rate": 10.0}}, "no measurement 'gps'"),
    ({"navigation": {"measurements": ["x_fix"], "rate": 0.0}}, "x_fix must be a number > 0"),
    ({"navigation": {"measurements": ["x_fix"], "rate": {"y_fix": 5.0}}}, "every reading a rate"),
    ({"navigation": {"measurements": ["x_fix"], "rate": 5.0, "filter": "ukf"}}, "filter must"),
    ({"navigation": {"measurements": []}}, "needs rate"),
    ({"control": {"law": {"u": "-2*x - w"}}}, "law.u"),
    ({"control": {"law": {"u": "-2*u"}}}, "law.u"),
    ({"control": {"law": {"thrust": "-x"}}}, "no input 'thrust'"),
    ({"control": {"law": {"u": "-x"}, "K": [[1.0, 1.0]]}}, "not more than one"),
    ({"control": {"law": {"u": 3}}}, "must be an expression"),
    ({"control": {"at": "rest", "K": [[1.0, 1.0]], "define": {"k": "2"}}}, "give law"),
    ({"control": {"law": {"u": "-k*x"}, "define": {"x": "2"}}}, "define.x: the name is taken"),
    ({"control": {"law": {"u": "-a*x"}, "define": {"a": "b", "b": "2"}}}, "define.a"),
    ({"control": {"law": {"u": "-a*x"}, "define": {"a": 2.0}}}, "define.a must be"),
    ({"control": {"law": {"u": "-a*x"}, "define": {"u": "2"}}}, "define.u: the name is taken"),
])  # fmt: skip
def test_bad_navigation_and_laws_are_refused(change, match):
    with pytest.raises(DispersionError, match=match):
        load_spec({**NAV, **change}).validate(symdyn.load_model("double_integrator"))


def test_a_filter_faster_than_its_readings_is_refused():
    """x_fix (sigma 0.01 m) read at 1 Hz: the steady filter's bandwidth, (psd / Rc)^(1/4)
    sqrt(2) = 6.3 1/s, is above the rate; at 50 Hz, and per reading, it is accepted."""
    di = symdyn.load_model("double_integrator")
    for filt in ("steady", "ekf"):
        slow = {**NAV, "navigation": {"measurements": ["x_fix"], "rate": 1.0, "filter": filt}}
        with pytest.raises(DispersionError, match="faster than its readings come"):
            closed_loop(di, load_spec(slow))
    per_reading = {**NAV, "navigation": {"measurements": ["x_fix"], "rate": {"x_fix": 50.0}}}
    model, spec = closed_loop(di, load_spec(per_reading))
    assert spec.noise.sources[-1].psd == pytest.approx(SIGMA**2 / 50.0, rel=1e-15)


def test_the_built_in_navigation_spec_is_ready_to_run():
    """models/quadrotor_hover_nav.toml on the quadrotor with wind: its closed loop builds and
    its filter is slower than its readings (the step check along its nominal, some minutes
    of NumPy Jacobians of 106 states, is left to the campaign itself)."""
    quad = symdyn.load_model("quadrotor", wind=True)
    model, spec = closed_loop(quad, load_spec("quadrotor_hover_nav"))
    saturated = [f"T{k}_saturated" for k in range(1, 5)]  # the bounded rotor commands
    assert model.n_states == 12 + 12 + 78 + 4 and list(model.state_names[-4:]) == saturated
    assert len(spec.noise.sources) == 3 + 6
    assert set(spec.dispersion.x0) == {"x", "y", "z", "x_err", "y_err", "z_err"}


def test_the_cli_compares_lincov_with_a_closed_loop_campaign(tmp_path):
    """``symdyn montecarlo lincov --compare`` on a campaign run under [navigation]: the
    campaign's manifest holds its closed-loop model and spec, which the command rebuilds."""
    import json

    from click.testing import CliRunner

    from symdyn.cli import main

    spec_file = tmp_path / "nav.toml"
    spec_file.write_text(
        """seed = 11
[simulation]
dt = 0.01
t_final = 5.0
start = "rest"
[x0]
x = { dist = "normal", mean = 0.0, std = 0.2 }
x_err = { dist = "normal", mean = 0.0, std = 0.002 }
[control]
at = "rest"
K = [[2.0, 1.5]]
[noise]
acc = { input = "u", process = "white", psd = 0.5 }
[navigation]
measurements = ["x_fix"]
rate = 50.0
""",
        encoding="utf-8",
    )
    run_campaign(symdyn.load_model("double_integrator"), load_spec(spec_file), 200,
                 tmp_path / "nav", progress=False)  # fmt: skip
    result = CliRunner().invoke(main, ["montecarlo", "lincov", "double_integrator", "--spec",
                                       str(spec_file), "--compare", str(tmp_path / "nav"),
                                       "--format", "json"])  # fmt: skip
    assert result.exit_code == 0, result.output
    rows = {r["state"]: r for r in json.loads(result.output)["states"]}
    assert {"x", "x_err", "P_0_0"} <= set(rows) and rows["x_err"]["mc_std"] > 0
