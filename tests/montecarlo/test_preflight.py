"""A campaign's dt checked at its nominal sample before any chunk (symdyn.montecarlo.preflight).

References: the shipped mars_entry spec (dt = 0.1 s, RK4 within ~1e-6 s of DOP853 at the
deployment) must pass; the issue's dt = 50 s, which gave V from -448 to 11,346 m/s, must be
refused. The start point alone cannot refuse it (the entry interface's modes are ~2e-3 1/s,
|lambda| dt ~ 0.1): the fast modes are met later, in dense air, on the nominal trajectory.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn import Model, OperatingPoint, State
from symdyn.errors import DivergenceError, TimeStepError, UnstableStepError
from symdyn.montecarlo.preflight import check_campaign_step
from symdyn.montecarlo.spec import load_spec
from symdyn.simulation.integrators import get_stepper
from symdyn.simulation.step_check import check_step


@pytest.fixture(scope="module")
def mars():
    return symdyn.load_model("mars_entry"), load_spec("mars_entry_edl")


def test_the_shipped_mars_entry_step_is_accepted(mars):
    model, spec = mars
    assert spec.dt == 0.1
    assert check_campaign_step(model, spec) is None


def test_fifty_seconds_is_refused_with_the_time_and_a_stable_step(mars):
    model, spec = mars
    x0, u0 = spec.nominal(model)
    f = symdyn.numeric.numpy.numpy_rhs(model)
    # the start point alone passes at dt = 50 (what a start-only check would have said)
    assert check_step(get_stepper("rk4"), f.jacobian_x(0.0, x0, u0), 50.0) is None
    with pytest.raises(UnstableStepError) as info:
        check_campaign_step(model, dataclasses.replace(spec, dt=50.0))
    exc = info.value
    assert isinstance(exc, TimeStepError) and exc.dt == 50.0
    text = str(exc)
    assert "dt = 50 exceeds the stability limit of the campaign's RK4" in text
    assert "of the nominal trajectory" in text and "[simulation] dt" in text
    assert "backward-euler" not in text  # not a campaign's option
    assert 0 < exc.dt_max < 50.0 and exc.eigenvalue.real < 0
    # the advice holds along the trajectory it then gives
    smaller = dataclasses.replace(spec, dt=float(np.floor(exc.dt_max)))
    assert check_campaign_step(model, smaller) is None
    reason = check_campaign_step(model, dataclasses.replace(spec, dt=50.0), allow_unstable=True)
    assert reason is not None and reason in text


def test_physics_that_blows_up_is_not_a_step_size_error():
    # x' = x^2 from the nominal x0 = 1.6 blows up at t = 1/1.6 whatever dt: lambda = 2x > 0
    x = sp.Symbol("x")
    model = Model("blowup", [State("x")], [], [], [x**2],
                  operating_points=[OperatingPoint("start", x={"x": 0.5}, u={})])  # fmt: skip
    spec = load_spec({"seed": 3, "simulation": {"dt": 0.01, "t_final": 1.0},
                      "x0": {"x": {"dist": "uniform", "low": 0.2, "high": 3.0}}})  # fmt: skip
    assert check_campaign_step(model, spec) is None


def test_a_stiff_nominal_is_refused_at_its_start():
    x, k = sp.symbols("x k")
    model = Model(
        "stiff",
        [State("x")],
        [],
        [symdyn.Parameter("k", 1e3, positive=True)],
        [-k * x],
        operating_points=[OperatingPoint("start", x={"x": 1.0}, u={})],
    )
    spec = load_spec({"seed": 1, "simulation": {"dt": 0.01, "t_final": 1.0}})
    with pytest.raises(UnstableStepError, match="at the start point of the nominal sample"):
        check_campaign_step(model, spec)
    assert check_campaign_step(model, spec, model.bind({"k": 10.0})) is None  # bound params


def test_run_campaign_refuses_before_writing_anything(mars, tmp_path):
    # the refusal comes before the folder is touched: nothing is created, no lock is left
    from symdyn.montecarlo import run_campaign

    model, spec = mars
    out = tmp_path / "campaign"
    with pytest.raises(UnstableStepError, match="use dt <"):
        run_campaign(model, dataclasses.replace(spec, dt=50.0), 4, out, backend="numpy")
    assert not out.exists()


def test_the_cli_refuses_with_exit_2_and_no_traceback(tmp_path):
    from click.testing import CliRunner

    from symdyn.cli import main
    from symdyn.model.registry import builtin_models_dir

    shipped = builtin_models_dir() / "mars_entry_edl.toml"
    text = shipped.read_text().replace("dt = 0.1", "dt = 50.0")
    assert "dt = 50.0" in text
    spec = tmp_path / "fast.toml"
    spec.write_text(text)
    out = tmp_path / "campaign"
    args = ["montecarlo", "run", "mars_entry", "--spec", str(spec), "--n", "4", "--out", str(out)]
    result = CliRunner().invoke(main, [*args, "--backend", "numpy"])
    assert result.exit_code == 2, result.output
    assert "exceeds the stability limit" in result.output and "Traceback" not in result.output
    assert not (out / "_manifest.json").exists()


def test_a_nominal_that_blows_up_only_at_this_step_is_refused():
    """x' = 1 - 1e4 x^2 from 0 (a scalar Riccati equation, as a filter's covariance obeys):
    its mode, -2e4 x = -200 at x* = 0.01, is 0 at the start and overshoots within three RK4
    steps of 0.05 s (|lambda| dt = 10), which at dt / 4 it does not: a step-size failure."""
    x = sp.Symbol("x")
    model = Model("riccati", [State("x")], [], [], [1 - 1e4 * x**2],
                  operating_points=[OperatingPoint("start", x={"x": 0.0}, u={})])  # fmt: skip
    spec = load_spec({"seed": 1, "simulation": {"dt": 0.05, "t_final": 1.0}})
    with pytest.raises(DivergenceError, match="diverges at dt = 0.05 but not at dt / 4"):
        check_campaign_step(model, spec)
    fine = load_spec({"seed": 1, "simulation": {"dt": 0.005, "t_final": 1.0}})
    assert check_campaign_step(model, fine) is None
