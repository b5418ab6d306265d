"""Simulation through the whole chain: model -> backend -> input law -> integrator -> Trajectory.

References: closed-form solutions of the forced double integrator (x'' = sin(3 t) / m and
x'' = F / m), scipy's DOP853 at rtol = atol = 1e-12 for the nonlinear models, and the
hand-written RK4 itself for CasADi's 'rk' (the same method, so the same numbers).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from symdyn import (
    ClosedLoop,
    DivergenceError,
    GimbalLockError,
    LinearFeedback,
    MissingJacobianError,
    Model,
    ModelError,
    Parameter,
    Sampled,
    SaturationWarning,
    State,
    TimeStepError,
    UnknownMethodError,
    linearize,
    load_model,
    lqr,
    simulate,
)
from symdyn.errors import UnstableStepError
from symdyn.numeric.numpy import numpy_rhs
from symdyn.simulation.inputs import as_input

ORDERS = {"euler": 1, "backward-euler": 1, "rk2": 2, "rk4": 4}
SLOPE_TOL = {"euler": 0.15, "backward-euler": 0.15, "rk2": 0.15, "rk4": 0.2}


def forced_double_integrator_exact(t, x0=0.2, v0=-0.5, m=1.0):
    """x'' = sin(3 t) / m: v = v0 + (1 - cos 3t) / (3 m),
    x = x0 + v0 t + t / (3 m) - sin 3t / (9 m)."""
    v = v0 + (1 - np.cos(3 * t)) / (3 * m)
    x = x0 + v0 * t + t / (3 * m) - np.sin(3 * t) / (9 * m)
    return np.array([x, v])


def fitted_order(errors, steps):
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


@pytest.mark.parametrize("method", list(ORDERS))
def test_convergence_order_on_a_forced_problem(method):
    model = load_model("double_integrator")
    steps = [0.2 / 2**k for k in range(5)]
    errors = []
    for dt in steps:
        traj = simulate(model, {"x": 0.2, "v": -0.5}, {"u": "sin(3*t)"}, t_final=2.0, dt=dt,
                        method=method)  # fmt: skip
        errors.append(np.max(np.abs(traj.x_final - forced_double_integrator_exact(2.0))))
    slope = fitted_order(errors, steps)
    assert abs(slope - ORDERS[method]) <= SLOPE_TOL[method], (method, slope, errors)


def test_an_rk4_that_holds_u_at_t_k_fails_the_order_test():
    """The input held at t_k over each step (what an RK4 evaluating u only at t_k computes)
    is first order, so the RK4 order test must reject it."""
    model = load_model("double_integrator")
    steps = [0.2 / 2**k for k in range(5)]
    errors = []
    for dt in steps:
        grid = np.arange(0.0, 2.0 + dt / 2, dt)
        held = Sampled(grid, np.sin(3 * grid)[:, None], hold="zoh")
        traj = simulate(model, {"x": 0.2, "v": -0.5}, held, t_final=2.0, dt=dt, method="rk4")
        errors.append(np.max(np.abs(traj.x_final - forced_double_integrator_exact(2.0))))
    assert fitted_order(errors, steps) < 4 - SLOPE_TOL["rk4"]


@pytest.mark.parametrize("method", ["euler", "rk2", "rk4", "backward-euler"])
def test_convergence_order_on_the_nonlinear_bicycle(method):
    """Reference: DOP853 at rtol 1e-12 of the lecture's scenario."""
    bike = load_model("bicycle")
    x0 = {"y": 1.0, "theta": 0.1}
    law = {"delta": "0.1*sin(0.5*t)"}
    f = numpy_rhs(bike)
    u = as_input(bike, law)
    ref = solve_ivp(lambda t, x: f(t, x, u(t, x)), (0, 5), [0.0, 1.0, 0.1], method="DOP853",
                    rtol=1e-13, atol=1e-13).y[:, -1]  # fmt: skip
    steps = [0.5 / 2**k for k in range(4)]
    errors = [
        np.max(np.abs(simulate(bike, x0, law, t_final=5.0, dt=dt, method=method).x_final - ref))
        for dt in steps
    ]
    assert abs(fitted_order(errors, steps) - ORDERS[method]) <= SLOPE_TOL[method]


@pytest.mark.parametrize("method", ["rk2", "rk4", "casadi-rk"])
def test_runge_kutta_is_exact_for_a_constant_force(method):
    """x'' = F / m: x = x0 + v0 t + F t^2 / (2 m), which RK2 and RK4 integrate exactly."""
    model = load_model("double_integrator")
    dt, t_final, F, m = 1 / 64, 3.0, 0.75, 2.0
    traj = simulate(model, {"x": 0.5, "v": -1.0}, [F], t_final=t_final, dt=dt, method=method,
                    params={"m": m})  # fmt: skip
    exact_x = 0.5 - 1.0 * traj.t + F * traj.t**2 / (2 * m)
    np.testing.assert_allclose(traj.state("x"), exact_x, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(traj.state("v"), -1.0 + F * traj.t / m, rtol=1e-14, atol=1e-14)


def test_hand_written_rk4_and_casadi_rk_agree_on_the_same_grid():
    bike = load_model("bicycle")
    scenario = dict(x0={"y": 1.0, "theta": 0.1}, u={"delta": "0.1*sin(0.5*t)"}, t_final=10.0,
                    dt=0.1)  # fmt: skip
    ours = simulate(bike, method="rk4", **scenario)
    theirs = simulate(bike, method="casadi-rk", **scenario)
    np.testing.assert_allclose(ours.x, theirs.x, rtol=0, atol=1e-12)
    assert theirs.n_evals == ours.n_evals == 400


def test_rk4_and_casadi_rk_agree_in_closed_loop_on_the_quadrotor():
    """LQR at hover from a displaced, rolled start: a closed loop through u = u0 - K (x - x0)."""
    quad = load_model("quadrotor")
    lin = linearize(quad, "hover")
    K, _, _ = lqr(lin, np.eye(12), np.eye(4))
    law = LinearFeedback(lin.u0, K, lin.x0)
    x0 = {"x": 0.5, "y": -0.3, "phi": 0.2, "theta": -0.1, "r": 0.3}
    ours = simulate(quad, x0, law, t_final=6.0, dt=0.01, method="rk4")
    theirs = simulate(quad, x0, law, t_final=6.0, dt=0.01, method="casadi-rk")
    np.testing.assert_allclose(ours.x, theirs.x, rtol=0, atol=1e-12)
    assert np.max(np.abs(ours.x_final)) < 0.05 * 0.5  # the loop brings it back


def test_cvodes_at_tight_tolerance_agrees_with_dop853():
    bike = load_model("bicycle")
    law = {"delta": "0.1*sin(0.5*t)"}
    traj = simulate(bike, {"y": 1.0, "theta": 0.1}, law, t_final=10.0, dt=0.1, method="cvodes",
                    tolerance=1e-12)  # fmt: skip
    f = numpy_rhs(bike)
    u = as_input(bike, law)
    ref = solve_ivp(lambda t, x: f(t, x, u(t, x)), (0, 10), [0.0, 1.0, 0.1], method="DOP853",
                    t_eval=traj.t, rtol=1e-12, atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(traj.x, ref.y.T, rtol=0, atol=1e-9)
    for method in ("idas", "collocation"):
        other = simulate(bike, {"y": 1.0, "theta": 0.1}, law, t_final=10.0, dt=0.1,
                         method=method, tolerance=1e-12)  # fmt: skip
        np.testing.assert_allclose(other.x, ref.y.T, rtol=0, atol=1e-8)


@pytest.mark.parametrize("method", ["rk4", "backward-euler", "casadi-rk"])
def test_a_batch_equals_the_runs_one_by_one(method):
    bike = load_model("bicycle")
    starts = np.array([[0.0, 1.0, 0.1], [0.0, -1.0, 0.0], [1.0, 0.5, -0.2]])
    law = {"delta": "0.1*sin(0.5*t) - 0.2*y"}
    batch = simulate(bike, starts, law, t_final=2.0, dt=0.05, method=method)
    assert batch.x.shape == (41, 3, 3) and batch.is_batch
    for i, row in enumerate(starts):
        single = simulate(bike, row, law, t_final=2.0, dt=0.05, method=method)
        np.testing.assert_allclose(batch.x[:, i, :], single.x, rtol=0, atol=1e-15)


def test_one_sided_thrust_saturates_and_is_reported():
    """A large LQR correction asks for negative thrust; the rotors can only pull up."""
    quad = load_model("quadrotor")
    lin = linearize(quad, "hover")
    K, _, _ = lqr(lin, np.eye(12), np.eye(4))
    law = LinearFeedback(lin.u0, K, lin.x0)
    x0 = {"z": -3.0, "phi": 0.5}
    with pytest.warns(SaturationWarning):
        clipped = simulate(quad, x0, law, t_final=2.0, dt=0.01)
    assert clipped.u.min() >= 0.0
    assert clipped.u_saturated > 0 and clipped.saturated.any()
    free = simulate(quad, x0, law, t_final=2.0, dt=0.01, saturate=False)
    assert free.u.min() < 0.0  # the linear law alone would push down
    assert not np.allclose(free.x, clipped.x)


def test_saturation_warns_once_saying_how_often_which_inputs_and_where_to_look():
    """A high-gain LQR law asks the rotors for negative thrust (T >= 0) for a good part of the
    run; the API says so once per call, as the CLI does."""
    quad = load_model("quadrotor")
    lin = linearize(quad, "hover")
    K, _, _ = lqr(lin, 1e3 * np.eye(12), np.eye(4))
    law = LinearFeedback(lin.u0, K, lin.x0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traj = simulate(quad, {"z": -3.0, "phi": 0.5}, law, t_final=0.5, dt=0.001)
    saturation = [w for w in caught if issubclass(w.category, SaturationWarning)]
    assert len(saturation) == 1 and issubclass(SaturationWarning, UserWarning)
    message = str(saturation[0].message)
    assert traj.u_saturated > 100  # the scenario does saturate
    assert f"{traj.u_saturated} of {traj.t.size} grid times" in message
    clipped = [n for n, hit in zip(quad.input_names, traj.saturated.any(axis=0)) if hit]
    assert f"({', '.join(clipped)})" in message and "u_saturated" in message
    assert saturation[0].filename == __file__  # points at the caller


def test_an_unsaturated_run_does_not_warn():
    quad = load_model("quadrotor")
    lin = linearize(quad, "hover")
    K, _, _ = lqr(lin, np.eye(12), np.eye(4))
    with warnings.catch_warnings():
        warnings.simplefilter("error", SaturationWarning)
        traj = simulate(quad, {"z": -0.01}, LinearFeedback(lin.u0, K, lin.x0), t_final=1.0,
                        dt=0.01)  # fmt: skip
    assert traj.u_saturated == 0


def test_a_saturated_batch_warns_once_counting_runs():
    """Free fall under negative thrust commands: every grid time of every run is clipped."""
    quad = load_model("quadrotor")
    starts = np.zeros((3, 12))
    with pytest.warns(SaturationWarning, match="in 3 of 3 runs") as caught:
        simulate(quad, starts, [-1.0] * 4, t_final=0.1, dt=0.01)
    assert len([w for w in caught if w.category is SaturationWarning]) == 1


def test_post_step_hook_wraps_the_heading():
    bike = load_model("bicycle")

    def wrap(t, x):
        x = x.copy()
        x[..., 2] = (x[..., 2] + math.pi) % (2 * math.pi) - math.pi
        return x

    traj = simulate(bike, None, {"delta": 0.5}, t_final=20.0, dt=0.05, post_step=wrap)
    assert np.all(np.abs(traj.state("theta")) <= math.pi)
    unwrapped = simulate(bike, None, {"delta": 0.5}, t_final=20.0, dt=0.05)
    assert unwrapped.state("theta").max() > 2 * math.pi


def test_backward_euler_in_closed_loop_needs_the_laws_jacobian():
    model = load_model("double_integrator")
    ok = simulate(model, {"x": 1.0}, LinearFeedback([0.0], [[1.0, 1.5]], [0.0, 0.0]),
                  t_final=5.0, dt=0.1, method="backward-euler")  # fmt: skip
    assert abs(ok.x_final[0]) < 0.1
    opaque = ClosedLoop(lambda t, x: -x[..., :1], 1)
    with pytest.raises((MissingJacobianError, ModelError), match="jacobian"):
        simulate(model, {"x": 1.0}, opaque, t_final=1.0, dt=0.1, method="backward-euler")


def stiff_model() -> Model:
    import sympy as sp

    x, k = sp.symbols("x k")
    return Model("stiff", [State("x")], [], [Parameter("k", 1000.0, positive=True)], [-k * x])


def test_explicit_instability_is_refused_before_running_or_stopped_when_allowed():
    # reference: |1 - k dt| = 9 for k = 1000, dt = 0.01; Euler's limit is dt < 2 / k = 0.002
    with pytest.raises(UnstableStepError, match="exceeds the stability limit of euler") as info:
        simulate(stiff_model(), {"x": 1.0}, None, t_final=1.0, dt=0.01, method="euler")
    assert isinstance(info.value, TimeStepError)
    assert "backward-euler" in str(info.value) and "allow_unstable" in str(info.value)
    assert info.value.dt_max == pytest.approx(0.002, rel=1e-12) and info.value.method == "euler"
    # allowed: 9^k passes 1e8 times the initial scale 1 at step 9 (9^9 = 3.9e8), t = 0.09
    with pytest.raises(DivergenceError, match="exceeds the stability limit of euler") as info:
        simulate(stiff_model(), {"x": 1.0}, None, t_final=1.0, dt=0.01, method="euler",
                 allow_unstable=True)  # fmt: skip
    assert info.value.stability_limit == pytest.approx(2) and info.value.t == pytest.approx(0.09)
    decayed = simulate(stiff_model(), {"x": 1.0}, None, t_final=1.0, dt=0.01,
                       method="backward-euler")  # fmt: skip
    assert decayed.x_final[0] == pytest.approx(11.0**-100, rel=1e-10)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (dict(dt=0.0), TimeStepError, "finite number > 0"),
        (dict(dt=-0.1), TimeStepError, "finite number > 0"),
        (dict(dt=math.nan), TimeStepError, "finite number > 0"),
        (dict(dt=0.3), TimeStepError, "whole number of steps"),
        (dict(method="rk45"), UnknownMethodError, "rk4"),
    ],
)
def test_bad_simulation_requests(kwargs, error, match):
    spec = dict(t_final=1.0, dt=0.1, method="rk4") | kwargs
    with pytest.raises(error, match=match):
        simulate(load_model("double_integrator"), None, [0.0], **spec)


def test_bad_initial_states_and_singularities():
    model = load_model("quadrotor")
    with pytest.raises(ValueError, match="not finite"):
        simulate(model, {"x": math.nan}, None, at="hover", t_final=1.0, dt=0.1)
    with pytest.raises(ModelError, match="no state 'alpha'"):
        simulate(model, {"alpha": 1.0}, None, at="hover", t_final=1.0, dt=0.1)
    with pytest.raises(GimbalLockError):
        simulate(model, {"theta": math.pi / 2}, None, at="hover", t_final=1.0, dt=0.1)


# ---------------------------------------------------------------------------- terminal events


def test_simulate_stops_at_the_deploy_event_like_dop853():
    """mars_entry from the entry interface to h = h_deploy: RK4 at dt = 0.1 s with the
    Hermite-located crossing against solve_ivp's DOP853 event (rtol 1e-12)."""
    from symdyn import EventError  # noqa: F401  (exported)

    model = load_model("mars_entry")
    traj = simulate(model, at="entry", t_final=600.0, dt=0.1, event="deploy")
    x0, u0 = model.operating_point_values("entry")
    params = model.param_values()

    def deploy(t, x):
        return x[0] - params["h_deploy"]

    deploy.terminal, deploy.direction = True, -1
    sol = solve_ivp(lambda t, x: model.evaluate(x, u0, params), (0.0, 600.0), x0,
                    method="DOP853", rtol=1e-12, atol=1e-9, events=deploy)  # fmt: skip
    t_ref, x_ref = sol.t_events[0][0], sol.y_events[0][0]
    assert traj.t[-1] == pytest.approx(t_ref, abs=2e-9)  # RK4 + Hermite: ~2e-10 s measured
    np.testing.assert_allclose(traj.x_final, x_ref, rtol=1e-10, atol=1e-6)
    assert traj.t[-2] < traj.t[-1] <= traj.t[-2] + 0.1
    assert traj.notes == (f"event 'deploy' at t = {traj.t[-1]:.9g} (terminal; the last point)",)
    # up to the last step, the same bits as a run without the event
    plain = simulate(model, at="entry", t_final=traj.t[-2], dt=0.1)
    assert np.array_equal(plain.x, traj.x[:-1])


def test_simulate_event_not_reached_and_bad_events():
    from symdyn import EventError

    model = load_model("mars_entry")
    short = simulate(model, at="entry", t_final=10.0, dt=0.1, event="deploy")
    assert short.t[-1] == 10.0 and short.notes == ("event 'deploy' did not happen before t_final",)
    with pytest.raises(EventError, match="no event 'landing'.*deploy"):
        simulate(model, at="entry", t_final=1.0, dt=0.1, event="landing")
    with pytest.raises(EventError, match="already at or past event 'deploy'"):
        simulate(model, {"h": 5e3, "V": 400.0}, [0.0], t_final=1.0, dt=0.1, event="deploy")
    with pytest.raises(EventError, match="single trajectory"):
        x0, _ = model.operating_point_values("entry")
        simulate(model, np.stack([x0, x0]), [1.0], t_final=1.0, dt=0.1, event="deploy")
    with pytest.raises(EventError, match="CasADi"):
        simulate(model, at="entry", t_final=1.0, dt=0.1, event="deploy", method="cvodes")
    with pytest.raises(EventError, match="declares no events"):
        simulate(load_model("double_integrator"), {"v": 1.0}, [0.0], t_final=1.0, dt=0.1,
                 event="deploy")  # fmt: skip
