"""Campaign samples whose input leaves a bound that moves with a dispersed parameter.

A thruster of thrust ``T_max`` (dispersed) held at a constant command ``u = 1``: the check
before the run sees ``u`` within ``[0, T_max]`` at the default ``T_max = 2``, but every sample
with its own ``T_max < 1`` would be integrated with a thrust its actuator cannot give. Such a
sample is ``rejected`` (status 4, nothing integrated); the reference is the samples' own
``T_max`` column, an exact comparison of two numbers symdyn did not compute from each other.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from symdyn import Input, Model, OperatingPoint, Parameter, State
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.chunk import bounds_check
from symdyn.montecarlo.propagate import STATUS

REJECTED = {name: code for code, name in STATUS.items()}["rejected"]


def _thruster() -> Model:
    v, u, T_max = sp.symbols("v u T_max")
    return Model(
        "thruster", [State("v")], [Input("u", lower=0, upper=T_max)],
        [Parameter("T_max", 2.0, positive=True)], [u],
        operating_points=[OperatingPoint("coast", x={"v": 0.0}, u={"u": 1.0})],
    )  # fmt: skip


def _spec(dispersed: bool):
    params = {"T_max": {"dist": "uniform", "low": 0.5, "high": 3.0}} if dispersed else {}
    return load_spec({"seed": 11, "simulation": {"dt": 0.1, "t_final": 1.0}, "params": params})


def test_samples_beyond_their_own_bound_are_rejected(tmp_path):
    model = _thruster()
    run_campaign(model, _spec(True), 2000, tmp_path / "c", chunk=512, backend="numpy")
    data = load_campaign(tmp_path / "c")
    t_max = data.columns["params.T_max"]
    status = data.columns["status"]
    np.testing.assert_array_equal(status == REJECTED, t_max < 1.0)
    # about (1 - 0.5) / (3 - 0.5) = 20 % of the samples; both outcomes are present
    assert 0.15 < np.mean(status == REJECTED) < 0.25
    kept = status != REJECTED
    # the others ran at u = 1 for 1 s from rest: v = 1 (RK4 is exact on a constant rate)
    np.testing.assert_allclose(data.columns["v"][kept], 1.0, rtol=0, atol=1e-12)


def test_no_moving_bound_costs_nothing():
    assert bounds_check(_thruster(), _spec(False)) is None
