"""Linear covariance analysis with ``[noise]``: closed forms and the Monte-Carlo it predicts.

References:
- the double integrator under white and Gauss-Markov acceleration noise held over each step,
  which RK4 integrates exactly: v(T) = dt sum_k d_k, so var v(T) = dt^2 sum_jk E[d_j d_k] =
  dt^2 (N psd / dt + sigma^2 sum_jk phi^|j - k|) in closed form (LinCov: 1e-12 relative,
  rounding over 100 steps);
- the campaigns themselves at 10^4 samples: (N - 1) s^2 / P is chi-square with N - 1 degrees
  of freedom for a Gaussian end state; each variance LinCov predicts must hold the samples'
  within its 99.9 % interval (seeded, so the same verdict on every machine).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

import symdyn
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.lincov import lincov

N_STEPS, DT, PSD, SIGMA, TAU = 100, 0.02, 0.5, 0.3, 0.5
DI = {"seed": 3, "simulation": {"dt": DT, "t_final": N_STEPS * DT},
      "x0": {"x": 0.0, "v": {"dist": "normal", "mean": 0.0, "std": 0.1}}, "inputs": {"u": 0.0},
      "noise": {"acc": {"input": "u", "process": "white", "psd": PSD},
                "gust": {"input": "u", "process": "gauss-markov", "sigma": SIGMA,
                         "tau": TAU}}}  # fmt: skip


def test_lincov_of_noise_on_the_double_integrator_is_the_closed_form():
    result = lincov(symdyn.load_model("double_integrator"), load_spec(DI))
    j = np.arange(N_STEPS)
    phi = np.exp(-DT / TAU)
    gust = SIGMA**2 * np.sum(phi ** np.abs(j[:, None] - j[None, :]))
    var_v = 0.1**2 + DT**2 * (N_STEPS * PSD / DT + gust)
    assert abs(result.cov[-1, 1, 1] / var_v - 1) < 1e-12
    assert result.t[-1] == N_STEPS * DT and result.cov[0, 1, 1] == 0.1**2


def _check(table, result, names, state_names):
    n = len(table["status"])
    low, high = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    for name in names:
        k = state_names.index(name)
        ratio = np.var(table[name], ddof=1) / result.cov[-1, k, k]
        assert low < ratio < high, (name, ratio, low, high)


def test_the_noisy_double_integrator_campaign_is_lincov_s(tmp_path):
    di = symdyn.load_model("double_integrator")
    spec = load_spec(DI)
    run_campaign(di, spec, 10_000, tmp_path / "di", progress=False)
    _check(load_campaign(tmp_path / "di").columns, lincov(di, spec), ("x", "v"), di.state_names)


def test_a_hover_under_actuator_noise_is_lincov_s_at_5_s(tmp_path):
    """LQR hover (the built-in spec's weights) with Gauss-Markov noise on every rotor's thrust
    (0.05 N, 0.3 s) and a small start error: a nearly linear closed loop."""
    quad = symdyn.load_model("quadrotor")
    d = load_spec("quadrotor_hover_lqr").to_dict()
    d["x0"] = {"x": {"dist": "normal", "mean": 0.0, "std": 0.05}}
    d["params"] = {}
    d["control"]["commands"] = ["T1", "T2", "T3", "T4"]
    d["noise"] = {f"rotor{i}": {"input": f"T{i}", "process": "gauss-markov", "sigma": 0.05,
                                "tau": 0.3} for i in range(1, 5)}  # fmt: skip
    spec = load_spec(d)
    run_campaign(quad, spec, 10_000, tmp_path / "hover", progress=False)
    table = load_campaign(tmp_path / "hover").columns
    assert np.all(table["status"] == 2) and not table["clipped"].any()
    _check(table, lincov(quad, spec), quad.state_names, quad.state_names)
