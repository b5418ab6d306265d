"""The guided Mars entry (models/mars_entry_{dispersed,guided,guided_nav}.toml).

References: the nominal entry, simulated again and fitted again by
:func:`symdyn.montecarlo.fit_reference` (the guidance law's profiles must be that nominal's);
the open-loop campaign (the guided footprint must be tighter, by an F test); the specs
themselves (the three must disperse the same things, so that they compare).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy import stats

import symdyn
from symdyn.compiled import has_compiler
from symdyn.model.expressions import parse_expression
from symdyn.montecarlo import fit_reference, load_campaign, load_spec, run_campaign

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

SPECS = ("mars_entry_dispersed", "mars_entry_guided", "mars_entry_guided_nav")
#: The profiles' fit, as the guided spec's comment says it was made.
LOWER, UPPER, DEGREE = 400.0, 5400.0, 8


@pytest.fixture(scope="module")
def model():
    return symdyn.load_model("mars_entry", density_input=True, wind_input=True)


def _plain(spec):
    """What disperses the vehicle and its air (a reading's noise is the filter's)."""
    d = spec.to_dict()
    d["noise"] = {k: v for k, v in d["noise"].items() if "reading" not in v}
    return {k: d.get(k) for k in ("seed", "simulation", "params", "noise", "report")}


def test_the_three_specs_disperse_the_same_things(model):
    open_loop, guided, nav = (load_spec(name) for name in SPECS)
    assert _plain(open_loop) == {**_plain(guided), "report": _plain(open_loop)["report"]}
    assert {**_plain(nav), "report": None} == {**_plain(guided), "report": None}
    x0 = nav.to_dict()["x0"]
    assert {k: v for k, v in x0.items() if not k.endswith("_err")} == guided.to_dict()["x0"]
    assert guided.control == nav.control and open_loop.control is None
    for spec in (open_loop, guided, nav):
        spec.validate(model)


def test_the_law_s_references_are_the_nominal_entry_s(model):
    """Simulated again (RK4, 0.1 s, no wind, model atmosphere, 60 deg) and fitted again, each
    profile equals the spec's to 1e-6 of its range: the nominal's rounding (1e-16 relative)
    goes through a well-conditioned least-squares fit, while a profile of another nominal
    (a changed model or spec) moves by more than the fit's own residual (0.2 m/s to 200 m,
    within 0.2 % of each profile's range)."""
    traj = symdyn.simulate(model, at="entry", u={"sigma": math.pi / 3, "k_atm": 1.0, "w_d": 0.0},
                           t_final=600.0, dt=0.1, event="deploy")  # fmt: skip
    h, V, gamma, s = traj.x.T
    define = load_spec("mars_entry_guided").control.define
    V_sym = sp.Symbol("V")
    z = parse_expression(define["z"], {"V_hat": V_sym})
    grid = np.linspace(LOWER, UPPER, 200)
    for name, y in (("s_ref", s), ("h_ref", h), ("hdot_ref", V * np.sin(gamma))):
        text, residual = fit_reference(V, y, lower=LOWER, upper=UPPER, degree=DEGREE)
        ours, refit = (sp.lambdify(V_sym, parse_expression(t, {"z": z}))(grid)
                       for t in (define[name], text))  # fmt: skip
        assert np.max(np.abs(ours - refit)) < 1e-6 * np.ptp(y[(V >= LOWER) & (V <= UPPER)])
        assert residual < 2e-3 * np.ptp(y)  # it follows the nominal to 0.2 % of its range


@needs_cc
def test_the_guided_footprint_is_tighter_than_the_open_loop_one(model, tmp_path):
    """200 samples each: the downrange variance at deployment falls by more than the F
    distribution's 99.9 % bound allows by chance (the measured ratio is about 18)."""
    spread = {}
    for name in SPECS[:2]:
        run_campaign(model, load_spec(name), 200, tmp_path / name, progress=False)
        table = load_campaign(tmp_path / name).columns
        assert np.all(table["status"] == 0)  # every sample deploys
        spread[name] = np.var(table["s"], ddof=1)
    ratio = spread["mars_entry_dispersed"] / spread["mars_entry_guided"]
    assert ratio > stats.f.ppf(0.999, 199, 199)


def _shrunk(spec_name: str, k: float) -> dict:
    """The spec with every dispersion and noise sigma scaled by ``k`` about its centre."""
    d = load_spec(spec_name).to_dict()
    for section in ("x0", "params"):
        for entry in d[section].values():
            if entry["dist"] == "uniform":
                mid, half = (entry["low"] + entry["high"]) / 2, (entry["high"] - entry["low"]) / 2
                entry["low"], entry["high"] = mid - k * half, mid + k * half
            else:
                entry["std"] *= k
                if entry["dist"] == "truncnorm":
                    for end in ("low", "high"):
                        entry[end] = entry["mean"] + k * (entry[end] - entry["mean"])
    for source in d["noise"].values():
        source["sigma"] *= k
    return d


@needs_cc
def test_lincov_predicts_the_guided_footprint_for_small_dispersions(model, tmp_path):
    """Every dispersion and process at a tenth of the spec's: the (V, s) covariance of 4000
    samples at deployment is LinCov's (the closed loop, the noise and the event's time
    sensitivity), by the likelihood-ratio test of a 2-D normal's covariance (asymptotically
    chi-square with 3 degrees of freedom) at 99 %. Measured at 10^4 samples: 0.87 against
    the bound 11.3, the stds within 0.7 % of LinCov's."""
    from symdyn.montecarlo import lincov
    from symdyn.montecarlo.closed_loop import closed_loop

    spec = load_spec(_shrunk("mars_entry_guided", 0.1))
    n = 4000
    run_campaign(model, spec, n, tmp_path / "small", progress=False)
    table = load_campaign(tmp_path / "small").columns
    closed, closed_spec = closed_loop(model, spec, model.bind())
    predicted = lincov(closed, closed_spec)
    j = [closed.state_names.index(name) for name in ("V", "s")]
    C = predicted.cov[-1][np.ix_(j, j)]
    S = np.cov(np.column_stack([table["V"], table["s"]]).T)
    A = np.linalg.solve(C, S)
    statistic = (n - 1) * (np.trace(A) - np.log(np.linalg.det(A)) - 2)
    assert statistic < stats.chi2.ppf(0.99, 3)
