"""Noise processes in campaigns (``[noise]``): their statistics, reproducibility and engines.

References:
- the processes' closed forms (symdyn.montecarlo.noise): the variance of white noise held over
  a step (psd / dt), of the stationary Gauss-Markov process (sigma^2, autocovariance
  sigma^2 exp(-|t - s| / tau)) and of the random walk (sigma^2 + psd t); the sample variance of
  n = 10**5 zero-mean draws, n s^2 / var, is chi-square with n degrees of freedom, and must
  lie in its central 99.9 % interval (scipy.stats.chi2);
- the double integrator under white acceleration noise held over each step, which RK4
  integrates exactly: v(T) = dt sum d_k and x(T) = dt^2 sum d_k (N - k - 1/2), so
  var v(T) = psd T and var x(T) = psd dt^3 sum_j (j + 1/2)^2, j < N;
- the NumPy engine against the C batch kernel (1e-12: the same noise bits, the same sums, FMA
  contraction aside) and each engine against itself in other chunkings and workers (bit for
  bit: a sample's noise is a function of (seed, source, sample, step) alone).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.stats

import symdyn
from symdyn.compiled import has_compiler
from symdyn.errors import DispersionError
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.chunk import ChunkContext
from symdyn.montecarlo.engines import NumpyEngine, select_engine
from symdyn.montecarlo.noise import NoiseSource, NoiseSpec

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

SOURCES = {
    "white": {"input": "u", "process": "white", "psd": 0.5},
    "gm": {"input": "u", "process": "gauss-markov", "sigma": 0.3, "tau": 0.5},
    "rw": {"input": "u", "process": "random-walk", "psd": 0.2, "sigma": 0.1},
    "bias": {"input": "u", "process": "bias", "sigma": 0.05},
}


def _draws(model):
    """The fastest engine's draws: the same bits in every engine (tests/compiled)."""
    return select_engine(model, "auto")


def _chi2_ok(values, variance):
    n = values.size
    lo, hi = scipy.stats.chi2.ppf([0.0005, 0.9995], n)
    return lo <= np.sum(values**2) / variance <= hi


def test_process_variances_match_theory_at_three_times():
    di = symdyn.load_model("double_integrator")
    dt, steps, n = 0.1, 30, 10**5
    engine = _draws(di)
    for name, entry in SOURCES.items():
        spec = NoiseSpec.from_dict({name: entry})
        d = spec.offsets(engine, 2026, np.arange(n), steps, dt, di)[:, :, 0]  # (n, steps)
        source = spec.sources[0]
        for k in (1, 10, 29):
            assert _chi2_ok(d[:, k], float(source.variance(k, dt))), (name, k)
        if name == "gm":  # autocovariance sigma^2 phi^lag, its sd sigma^2 sqrt((1 + rho^2)/n)
            for lag in (1, 5):
                rho = np.exp(-lag * dt / 0.5)
                cov = np.mean(d[:, 10] * d[:, 10 + lag])
                assert abs(cov - 0.09 * rho) < 4 * 0.09 * np.sqrt((1 + rho**2) / n)
        if name == "bias":
            assert np.array_equal(d[:, 0], d[:, -1])


def test_adding_a_source_leaves_the_others_draws_unchanged():
    quad = symdyn.load_model("quadrotor")
    engine = NumpyEngine(quad)
    one = NoiseSpec.from_dict({"a": {"input": "T1", "process": "white", "psd": 1.0}})
    two = NoiseSpec.from_dict({"b": {"input": "T2", "process": "bias", "sigma": 1.0},
                               "a": {"input": "T1", "process": "white", "psd": 1.0}})  # fmt: skip
    d1 = one.offsets(engine, 7, np.arange(5, 25), 8, 0.01, quad)
    d2 = two.offsets(engine, 7, np.arange(5, 25), 8, 0.01, quad)
    assert np.array_equal(d1[..., 0], d2[..., 0])
    assert np.any(d2[..., 1] != 0) and not np.any(d1[..., 1])
    assert d1.shape == (20, 8, 4) and d1.base is not None  # a view of the kernel's layout


def _white_spec(seed=3):
    return {"seed": seed, "simulation": {"dt": 0.02, "t_final": 1.0},
            "x0": {"x": 0.0, "v": 0.0}, "inputs": {"u": 0.0},
            "noise": {"acc": SOURCES["white"]}}  # fmt: skip


def test_double_integrator_under_white_noise_matches_the_closed_form(tmp_path):
    di = symdyn.load_model("double_integrator")
    n, dt, N = 10**4, 0.02, 50
    run_campaign(di, load_spec(_white_spec()), n, tmp_path / "w", progress=False)
    table = load_campaign(tmp_path / "w").columns
    assert np.all(table["status"] == 2) and not table["clipped"].any()
    j = np.arange(N) + 0.5
    assert _chi2_ok(table["v"], 0.5 * N * dt)
    assert _chi2_ok(table["x"], 0.5 * dt**3 * np.sum(j**2))


def test_a_sample_is_the_same_in_any_chunking_and_workers(tmp_path):
    di = symdyn.load_model("double_integrator")
    spec = load_spec(_white_spec())
    tables = []
    for name, kw in (("a", {"chunk": 64}), ("b", {"chunk": 100, "workers": 2})):
        run_campaign(di, spec, 300, tmp_path / name, progress=False, **kw)
        tables.append(load_campaign(tmp_path / name).columns)
    for key in ("x", "v", "t_end"):
        assert np.array_equal(tables[0][key], tables[1][key])


def _ends(model, spec, engine, n):
    from symdyn.montecarlo.chunk import ChunkTask, compute_chunk

    ctx = ChunkContext.build(model, spec, engine, model.bind())
    return compute_chunk(ctx, ChunkTask(None, {}, spec.to_dict(), engine.name, 0, 0, n))


@needs_cc
def test_engines_agree_under_noise_and_feedback():
    quad = symdyn.load_model("quadrotor")
    spec = load_spec({
        "seed": 9, "simulation": {"dt": 0.01, "t_final": 2.0, "start": "hover"},
        "x0": {"x": {"dist": "normal", "mean": 0.0, "std": 0.3}},
        "control": {"at": "hover", "lqr": {"Q": [1.0] * 12, "R": [1.0] * 4},
                    "commands": ["T1", "T2", "T3", "T4"]},
        "noise": {f"n{i}": {"input": f"T{i}", "process": "gauss-markov", "sigma": 0.2,
                            "tau": 0.3} for i in range(1, 5)},
    })  # fmt: skip
    c = _ends(quad, spec, select_engine(quad, "c"), 96)
    py = _ends(quad, spec, select_engine(quad, "numpy"), 96)
    for name in quad.state_names:  # closed loop, |x| < 1: absolute 1e-12
        assert np.max(np.abs(c[name] - py[name])) < 1e-12
    assert np.array_equal(c["clipped"], py["clipped"])


@needs_cc
def test_events_under_noise_agree_in_kernel_and_in_segments():
    mars = symdyn.load_model("mars_entry")
    spec = load_spec({"seed": 4, "simulation": {"dt": 0.5, "t_final": 600.0, "event": "deploy"},
                      "noise": {"bank": {"input": "sigma", "process": "gauss-markov",
                                         "sigma": 0.1, "tau": 20.0}}})  # fmt: skip
    kernel = _ends(mars, spec, select_engine(mars, "c"), 64)
    numpy = _ends(mars, spec, select_engine(mars, "numpy"), 64)
    assert np.array_equal(kernel["status"], numpy["status"]) and np.all(kernel["status"] == 0)
    # the same crossing on the same interpolant: 1e-9 s (as without noise, test_events_in_kernel)
    assert np.max(np.abs(kernel["t_end"] - numpy["t_end"])) < 1e-9
    quiet = _ends(mars, load_spec({**spec.to_dict(), "noise": None}), select_engine(mars, "c"), 64)
    assert np.ptp(kernel["t_end"]) > 0 and np.ptp(quiet["t_end"]) == 0  # the noise moved them


def test_noise_is_left_out_of_the_lqr_design_unless_commanded():
    from symdyn.montecarlo import ControlSpec

    craft = symdyn.load_model("point_mass_spacecraft")
    base = {"at": "hover", "lqr": {"Q": [1.0] * 6, "R": [1.0] * 6}}
    law, _ = ControlSpec.from_dict(base).law(craft, None, ("f_xp",))
    assert not law.K[0].any() and law.K[1:].any()
    lin = symdyn.linearize(craft, "hover")
    sub = lin.B[:, 1:]  # the LQR of the five commanded thrusters (python-control's solve)
    K5 = symdyn.lqr(
        dataclasses.replace(lin, B=sub, input_names=lin.input_names[1:], u0=np.asarray(lin.u0)[1:]),
        np.eye(6),
        np.eye(5),
    )[0]
    assert np.allclose(law.K[1:], K5, rtol=1e-12, atol=1e-12)  # the same solve: rounding only
    every = [f"f_{a}{s}" for a in "xyz" for s in "pm"]
    full, _ = ControlSpec.from_dict({**base, "commands": every}).law(craft, None, ("f_xp",))
    K, _, _ = symdyn.lqr(lin, np.eye(6), np.eye(6))
    assert np.allclose(full.K, K, rtol=1e-12, atol=1e-12)
    with pytest.raises(DispersionError, match="none is left to command"):
        ControlSpec.from_dict(base).law(craft, None, tuple(every))
    with pytest.raises(DispersionError, match="no input 'T9'"):
        ControlSpec.from_dict({**base, "commands": ["T9"]}).law(craft)


@pytest.mark.parametrize("entry, match", [
    ({"input": "u", "process": "pink", "psd": 1.0}, "process must be one of"),
    ({"input": "u", "process": "white"}, "needs psd"),
    ({"input": "u", "process": "white", "psd": 1.0, "tau": 2.0}, "takes psd, not tau"),
    ({"input": "u", "process": "gauss-markov", "sigma": -1.0, "tau": 1.0}, "sigma must be"),
    ({"input": "u", "process": "bias", "sigma": float("nan")}, "sigma must be"),
    ({"input": "u", "process": "white", "psd": 1.0, "mean": 2.0}, "mean"),
    ({"input": "w", "process": "white", "psd": 1.0}, "has no input 'w'"),
    ({"input": "u", "process": "gauss-markov", "sigma": 1.0}, "needs tau .* or length"),
    ({"input": "u", "process": "gauss-markov", "sigma": 1.0, "tau": 1.0, "length": 2.0,
      "along": "x"}, "needs tau .* or length"),
    ({"input": "u", "process": "gauss-markov", "sigma": 1.0, "length": 2.0}, "go together"),
    ({"input": "u", "process": "gauss-markov", "sigma": 1.0, "length": 2.0, "along": "h"},
     "along must name a state"),
    ({"input": "u", "process": "white", "psd": 1.0, "length": 2.0, "along": "x"}, "not length"),
])  # fmt: skip
def test_bad_noise_is_refused_before_any_work(entry, match):
    spec = {**_white_spec(), "noise": {"src": entry}}
    with pytest.raises(DispersionError, match=match):
        load_spec(spec).validate(symdyn.load_model("double_integrator"))


def test_noise_round_trips_through_the_spec_file_structure():
    spec = load_spec({**_white_spec(), "noise": SOURCES})
    assert load_spec(spec.to_dict()) == spec
    assert spec.noise is not None and spec.noise.inputs == ("u",)
    assert NoiseSource("a", "u", "bias", sigma=0.0).variance(3, 0.1) == 0.0


@needs_cc
def test_a_density_perturbation_in_time_moves_the_deployment():
    """mars_entry(density_input=True): k_atm multiplies the density (held at 1.1 it is the
    parameter k_rho = 1.1, exactly: the same equations), and a Gauss-Markov perturbation of
    it (10 %, 30 s) spreads the deployment, the same in the kernel and in segments."""
    import sympy as sp

    base = symdyn.load_model("mars_entry")
    entry = symdyn.load_model("mars_entry", density_input=True)
    k_rho = base.symbol("k_rho")
    held = entry.f.xreplace({entry.symbol("k_atm"): sp.Rational(11, 10)})
    assert sp.simplify(held - base.f.xreplace({k_rho: k_rho * sp.Rational(11, 10)})) == sp.zeros(
        4, 1
    )
    spec = load_spec({"seed": 8, "simulation": {"dt": 0.5, "t_final": 600.0, "event": "deploy"},
                      "noise": {"density": {"input": "k_atm", "process": "gauss-markov",
                                            "sigma": 0.1, "tau": 30.0}}})  # fmt: skip
    kernel = _ends(entry, spec, select_engine(entry, "c"), 64)
    numpy = _ends(entry, spec, select_engine(entry, "numpy"), 64)
    assert np.all(kernel["status"] == 0) and np.array_equal(kernel["status"], numpy["status"])
    assert np.max(np.abs(kernel["t_end"] - numpy["t_end"])) < 1e-9
    assert np.ptp(kernel["s"]) > 1e3  # metres of downrange spread from the density alone


def _mover():
    """x' = v (v constant, 2 m/s), y' = w: a disturbance w correlated over the distance x is
    a Gauss-Markov process in time with tau = length / v, which y integrates."""
    import sympy as sp

    from symdyn import Input, Model, OperatingPoint, State

    v, w = sp.symbols("v w")
    return Model("mover", (State("x", "m"), State("v", "m/s"), State("y", "m")),
                 (Input("w", "m/s"),), (), sp.Matrix([v, 0, w]),
                 operating_points=(OperatingPoint("go", x={"x": 0.0, "v": 2.0, "y": 0.0},
                                                  u={"w": 0.0}),))  # fmt: skip


def _along_x(seed=3):
    return {"seed": seed, "simulation": {"dt": 0.01, "t_final": 2.0, "start": "go"},
            "noise": {"gust": {"input": "w", "process": "gauss-markov", "sigma": 0.5,
                               "length": 1.0, "along": "x"}}}  # fmt: skip


@needs_cc
def test_a_process_over_a_distance_is_the_gauss_markov_of_its_time_constant(tmp_path):
    """sigma 0.5 over 1 m of x at 2 m/s: tau = 0.5 s. 2*10^4 samples at t = 2 s: the
    process's variance is sigma^2 and its integral y has the integrated OU variance
    2 sigma^2 tau^2 (T/tau - 1 + exp(-T/tau)), each within its 99.9 % chi-square interval.
    (RK4 with the white input held biases the stationary variance by (r dt / L)^2 / 12 =
    3e-5, far inside the interval's 3 %.) The engines agree to 1e-12."""
    from symdyn.montecarlo.closed_loop import closed_loop

    model, spec = _mover(), load_spec(_along_x())
    closed, closed_spec = closed_loop(model, spec)
    assert closed.state_names == ("x", "v", "y", "gust_gm")
    assert [s.name for s in closed_spec.noise.sources] == ["gust_w"]
    n, sigma, tau, T = 20_000, 0.5, 0.5, 2.0
    run_campaign(model, spec, n, tmp_path / "mover", progress=False)
    table = load_campaign(tmp_path / "mover").columns
    assert _chi2_ok(np.asarray(table["gust_gm"]), sigma**2)
    integrated = 2 * sigma**2 * tau**2 * (T / tau - 1 + np.exp(-T / tau))
    assert _chi2_ok(np.asarray(table["y"]), integrated)  # y has mean 0: w's mean is 0
    kernel = _ends(closed, closed_spec, select_engine(closed, "c"), 64)
    numpy = _ends(closed, closed_spec, NumpyEngine(closed), 64)
    assert np.max(np.abs(kernel["y"] - numpy["y"])) < 1e-12


def test_lincov_of_a_process_over_a_distance_is_its_closed_form():
    """LinCov runs the same closed loop: the process's variance is sigma^2 (1 - (r dt /
    L)^2 / 12) (the held white input's bias, r dt / L = 0.02) to 1e-6 (the next term is
    (r dt / L)^4), and its integral's is the OU closed form to 1e-4 (y's own step error)."""
    from symdyn.montecarlo import lincov

    result = lincov(_mover(), load_spec(_along_x()))
    variance = dict(zip(result.state_names, result.std[-1] ** 2))
    sigma, tau, T, a_dt = 0.5, 0.5, 2.0, 0.02
    assert variance["gust_gm"] == pytest.approx(sigma**2 * (1 - a_dt**2 / 12), rel=1e-6)
    integrated = 2 * sigma**2 * tau**2 * (T / tau - 1 + np.exp(-T / tau))
    assert variance["y"] == pytest.approx(integrated, rel=1e-4)


def test_a_process_over_a_distance_drives_no_command():
    spec = {**_along_x(), "control": {"law": {"w": "-y"}}}
    from symdyn.montecarlo.closed_loop import closed_loop

    with pytest.raises(DispersionError, match="not a command"):
        closed_loop(_mover(), load_spec(spec))
    with pytest.raises(DispersionError, match="runs as a state"):
        load_spec(_along_x()).noise.sources[0].recursion(0.01)
