"""Linear covariance analysis (symdyn.montecarlo.lincov) against closed forms and Monte-Carlo.

References:
- a linear closed loop, whose RK4 step is the polynomial R(h A) = I + hA + (hA)^2/2 +
  (hA)^3/6 + (hA)^4/24 exactly: LinCov must be R^N P0 R^N^T (1e-12, rounding over 500 steps);
- the double integrator under a constant dispersed force, which RK4 integrates exactly:
  x(T) = x0 + v0 T + u T^2 / (2 m), so mean and variance of x(T) in closed form;
- central differences of the RK4 step map (the chain rule's derivative, 1e-7: the
  differences' truncation error at a step of 1e-6);
- the Monte-Carlo covariance of the quadrotor's hover campaign at 10^4 samples: for a
  Gaussian end state, (N - 1) v'Sv / v'Pv is chi-square with N - 1 degrees of freedom along
  every direction v; each state's variance and each principal direction the dispersions fill
  must lie inside its 99.9 % interval (Bonferroni over the 14: about 99 % for the whole test;
  seeded, so the same on every machine).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import stats

import symdyn
from symdyn.cli import main
from symdyn.errors import CampaignError
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.lincov import _augmented, _step, lincov

DI = {"seed": 1, "simulation": {"dt": 0.01, "t_final": 5.0, "start": "rest"},
      "x0": {"x": {"dist": "normal", "mean": 0.0, "std": 0.3},
             "v": {"dist": "normal", "mean": 0.0, "std": 0.1}},
      "control": {"at": "rest", "K": [[2.0, 1.5]]}}  # fmt: skip


def test_a_linear_closed_loop_is_its_rk4_polynomial():
    di = symdyn.load_model("double_integrator")  # m = 1: A - B K = [[0, 1], [-2, -1.5]]
    result = lincov(di, load_spec(DI))
    hA = 0.01 * np.array([[0.0, 1.0], [-2.0, -1.5]])
    R = np.eye(2) + hA + hA @ hA / 2 + hA @ hA @ hA / 6 + hA @ hA @ hA @ hA / 24
    RN = np.linalg.matrix_power(R, 500)
    expected = RN @ np.diag([0.09, 0.01]) @ RN.T
    assert np.allclose(result.cov[-1], expected, rtol=1e-12, atol=1e-18)
    assert result.t[-1] == pytest.approx(5.0) and result.cov.shape == (501, 2, 2)
    assert np.array_equal(result.mean, result.nominal)  # symmetric dispersions: no offset


def test_a_dispersed_choice_of_force_moves_the_mean_as_the_closed_form_does():
    di = symdyn.load_model("double_integrator")
    spec = {"seed": 1, "simulation": {"dt": 0.1, "t_final": 2.0, "start": "rest"},
            "inputs": {"u": {"dist": "choice", "values": [0.0, 1.0, 4.0]}}}  # fmt: skip
    result = lincov(di, load_spec(spec))
    mean_u, var_u = 5.0 / 3.0, np.var([0.0, 1.0, 4.0])
    assert result.nominal[-1, 0] == pytest.approx(1.0 * 2.0**2 / 2)  # the median, u = 1
    assert result.mean[-1, 0] == pytest.approx(mean_u * 2.0**2 / 2, rel=1e-12)
    assert result.cov[-1, 0, 0] == pytest.approx(var_u * (2.0**2 / 2) ** 2, rel=1e-12)
    assert result.cov[-1, 1, 1] == pytest.approx(var_u * 2.0**2, rel=1e-12)


def test_the_step_derivative_is_the_step_map_s_by_central_differences():
    quad = symdyn.load_model("quadrotor")
    spec = load_spec("quadrotor_hover_lqr")  # x0 and the mass dispersed, LQR in the loop
    bound = quad.bind()
    law, u0 = spec.control.law(quad, bound)
    aug = _augmented(quad, spec, bound)
    rng = np.random.default_rng(3)
    z = np.concatenate([0.1 * rng.normal(size=12), [1.02]])  # states, then the mass
    _, Phi = _step(aug, law, u0, z, 0.0, 0.01)
    eps, fd = 1e-6, np.empty((13, 13))
    for j in range(13):
        e = np.zeros(13)
        e[j] = eps
        fd[:, j] = (_step(aug, law, u0, z + e, 0.0, 0.01)[0]
                    - _step(aug, law, u0, z - e, 0.0, 0.01)[0]) / (2 * eps)  # fmt: skip
    assert np.allclose(Phi, fd, rtol=1e-7, atol=1e-9)


def test_the_quadrotor_hover_campaign_s_covariance_is_lincov_s(tmp_path):
    quad = symdyn.load_model("quadrotor")
    spec = load_spec("quadrotor_hover_lqr")
    N = 10_000
    run_campaign(quad, spec, N, tmp_path / "hover")
    table = load_campaign(tmp_path / "hover").columns
    X = np.column_stack([table[s] for s in quad.state_names])
    S = np.cov(X.T)
    P = lincov(quad, spec).cov[-1]
    low, high = stats.chi2.ppf([0.0005, 0.9995], N - 1) / (N - 1)
    # every state LinCov sees (yaw and its rate are not dispersed: zero to first order)
    seen = np.diag(P) > 1e-12 * np.diag(P).max()  # what rounding leaves in psi, r: 1e-36
    assert seen.sum() == 10
    ratios = np.diag(S)[seen] / np.diag(P)[seen]
    assert np.all((low < ratios) & (ratios < high)), (ratios, low, high)
    # and the principal directions the dispersions fill: 7 dispersed quantities collapse
    # after 5 s onto 4 directions; the others hold 1e-12 of the variance or less, where the
    # second-order terms LinCov leaves out are as large as it (there the two part)
    values, vectors = np.linalg.eigh(P)
    filled = values > 1e-6 * values.max()
    assert filled.sum() == 4
    for lam, v in zip(values[filled], vectors[:, filled].T):
        assert low < v @ S @ v / lam < high, (lam, v @ S @ v / lam, low, high)


def test_the_edl_footprint_at_deployment_is_lincov_s_for_small_dispersions(tmp_path):
    """The entry spec with its bank angle held (the spec's choice of three is far from
    linear) and L/D and density narrowed: the samples' spread at the parachute deployment,
    and of its time, against LinCov mapped to the event (chi-square, 99.9 % each)."""
    entry = symdyn.load_model("mars_entry")
    d = load_spec("mars_entry_edl").to_dict()
    d["inputs"] = {"sigma": 1.0471975511965976}
    d["params"]["LD"] = {"dist": "normal", "mean": 0.24, "std": 0.005}
    d["params"]["k_rho"] = {"dist": "normal", "mean": 1.0, "std": 0.02}
    spec, N = load_spec(d), 10_000
    run_campaign(entry, spec, N, tmp_path / "edl")
    table = load_campaign(tmp_path / "edl").columns
    result = lincov(entry, spec)
    low, high = stats.chi2.ppf([0.0005, 0.9995], N - 1) / (N - 1)
    for j, name in enumerate(entry.state_names):
        if name == "h":  # at the event h = h_deploy, exactly: no spread in either
            assert result.cov[-1, j, j] < 1e-20 and np.std(table[name]) < 1e-9
            continue
        ratio = np.var(table[name], ddof=1) / result.cov[-1, j, j]
        assert low < ratio < high, (name, ratio, low, high)
    ratio = np.var(table["t_end"], ddof=1) / result.t_std**2
    assert low < ratio < high, ("t_end", ratio)
    assert result.t_event == pytest.approx(np.median(table["t_end"]), abs=0.5)


def test_a_nominal_that_never_meets_its_event_is_refused():
    entry = symdyn.load_model("mars_entry")
    d = load_spec("mars_entry_edl").to_dict()
    d["simulation"]["t_final"] = 50.0  # deployment comes after about 190 s
    with pytest.raises(CampaignError, match="does not meet event 'deploy' before t_final"):
        lincov(entry, load_spec(d))


def test_the_cli_prints_lincov_beside_a_campaign(tmp_path):
    run_campaign(symdyn.load_model("double_integrator"), load_spec(DI), 500, tmp_path / "di")
    spec_file = tmp_path / "di.toml"
    spec_file.write_text(
        'seed = 1\n[simulation]\ndt = 0.01\nt_final = 5.0\nstart = "rest"\n'
        '[x0]\nx = { dist = "normal", mean = 0.0, std = 0.3 }\n'
        'v = { dist = "normal", mean = 0.0, std = 0.1 }\n'
        '[control]\nat = "rest"\nK = [[2.0, 1.5]]\n'
    )  # the spec of DI, as a file
    args = ["montecarlo", "lincov", "double_integrator", "--spec", str(spec_file)]
    out = CliRunner().invoke(main, [*args, "--compare", str(tmp_path / "di"), "--format", "json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.output)
    expected = lincov(symdyn.load_model("double_integrator"), load_spec(DI))
    assert [r["std"] for r in data["states"]] == expected.std[-1].tolist()
    assert data["samples"] == 500 and all("mc_std" in r for r in data["states"])
    figure = tmp_path / "footprint.png"
    drawn = CliRunner().invoke(main, [*args, "--compare", str(tmp_path / "di"), "--plot",
                                      str(figure), "--footprint", "x,v"])  # fmt: skip
    assert drawn.exit_code == 0, drawn.output
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    alone = CliRunner().invoke(main, [*args, "--plot", str(tmp_path / "alone.png")])
    assert alone.exit_code == 2 and "give --compare DIR" in alone.output
    spec_file.write_text(spec_file.read_text().replace("[[2.0, 1.5]]", "[[1.0, 1.0]]"))
    other = CliRunner().invoke(main, [*args, "--compare", str(tmp_path / "di")])
    assert (
        other.exit_code == 2 and "not run with model 'double_integrator' and this" in other.output
    )
    entry = CliRunner().invoke(main, ["montecarlo", "lincov", "mars_entry", "--spec",
                                      "mars_entry_edl", "--format", "json"])  # fmt: skip
    assert entry.exit_code == 0, entry.output
    assert json.loads(entry.output)["event"]["t_std"] > 0
