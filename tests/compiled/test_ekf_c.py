"""The ekf-c target compiled (CompiledEKF) against the Python ExtendedKalmanFilter.

References:
- the interpreted filter, symdyn.ExtendedKalmanFilter (NumPy, scipy's Cholesky solve, the
  structured expm of symdyn.linear.expm for Van Loan's exponential): the C computes the same
  quantities by other code (a Taylor series with scaling and squaring, its own Cholesky);
- the double integrator's prediction in closed form, P-[0, 0] = P[0, 0] + 2 dt P[0, 1]
  + dt^2 P[1, 1] + q dt^3 / 3 (Ad = [[1, dt], [0, 1]], Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]);
- the model's own errors (GimbalLockError, the innovation covariance not positive definite,
  overflow) as the Python filter raises them.

Tolerance: AGREE relative to each quantity's largest entry. Both sides round every operation
(unit roundoff 1.1e-16) and differ in the order of their sums, in the exponential's method and
in the Cholesky factor; a stable filter damps what a step adds, so the differences stay at
rounding level (measured worst, strict and fast builds alike: 3.4e-14 over the quadrotor's
1000 steps, 1.7e-13 for mars_entry's NIS, whose states span metres to radians), six times
below AGREE. Before the C balanced Van Loan's matrix its exponential lost digits on
mars_entry (7e-12 after one step against a 50-digit mpmath reference, the Python 4e-14);
balanced, it is at 2e-16 there.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn import Estimate, ExtendedKalmanFilter, Input, Measurement, Model, State
from symdyn.compiled import has_compiler
from symdyn.errors import GimbalLockError, ModelError, NonFiniteError, UnknownMethodError

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

AGREE = 1e-12
FIELDS = ("x_prior", "P_prior", "x_post", "P_post", "residual", "S", "K", "nis")


def _compiled(ekf: ExtendedKalmanFilter, fast: bool = True):
    from symdyn.compiled.ekf import CompiledEKF

    return CompiledEKF.build(ekf, fast=fast)


def _agree(ref, got) -> None:
    for name in FIELDS:
        a, b = np.asarray(getattr(ref, name)), np.asarray(getattr(got, name))
        scale = max(1.0, float(np.max(np.abs(a))))
        assert np.max(np.abs(a - b)) <= AGREE * scale, (name, np.max(np.abs(a - b)), scale)


def _readings(ekf: ExtendedKalmanFilter, x0, inputs, steps: int, seed: int):
    """The truth from ``x0`` by the model's RK4 under ``inputs(k)``, and its readings by the
    filter's sensors with their sigma (seeded): (z (steps, m), u (steps, inputs))."""
    rhs, rk4 = symdyn.numpy_rhs(ekf.model, ekf.params), symdyn.get_stepper("rk4")
    lowered_p = ekf.model.bind(ekf.params).array
    sigmas = np.sqrt(np.diag(ekf.R))
    rng = np.random.default_rng(seed)
    x, zs, us = np.array(x0, dtype=float), [], []
    for k in range(steps):
        uk = inputs(k)
        x = rk4.step(lambda t, xi: rhs(t, xi, uk), k * ekf.dt, x, ekf.dt)[0]  # noqa: B023
        h, _ = ekf.sensors.evaluate((k + 1) * ekf.dt, x, uk, lowered_p)
        zs.append(h + sigmas * rng.normal(size=len(sigmas)))
        us.append(uk)
    return np.array(zs), np.array(us)


@pytest.mark.parametrize("fast", [False, True], ids=["strict", "fast"])
def test_quadrotor_near_hover_agrees_over_1000_steps(fast):
    quad = symdyn.load_model("quadrotor")
    ekf = ExtendedKalmanFilter(quad, 0.02, 1e-4 * np.eye(4), noise_inputs=quad.input_names)
    x0, u = quad.operating_point_values("hover")
    wobble = lambda k: u * (1.0 + 0.01 * np.sin(0.05 * k * np.arange(1, 5)))  # noqa: E731
    zs, us = _readings(ekf, x0, wobble, 1000, seed=7)  # thrusts varied by 1 % about hover
    P0 = np.diag([0.5] * 3 + [0.1] * 3 + [1e-3] * 6)
    ref = ekf.run(x0, P0, zs, us)
    got = _compiled(ekf, fast).run(x0, P0, zs, us)
    _agree(ref, got)
    assert got.x_post.shape == (1000, 12) and np.all(np.isfinite(got.P_post))


def test_bicycle_with_a_constant_G_rk2_substeps_and_one_sensor():
    bike = symdyn.load_model("bicycle")
    G = np.zeros((bike.n_states, 2))
    G[1, 0], G[2, 1] = 1.0, 1.0  # white disturbances on the rates of y and theta
    ekf = ExtendedKalmanFilter(bike, 0.05, [[0.02, 0.005], [0.005, 0.01]], G=G,
                               measurements=["y_fix"], method="rk2", substeps=3,
                               params={"L": 2.5})  # fmt: skip
    compiled = _compiled(ekf)
    x, u = bike.operating_point_values("straight")
    est = Estimate(x + 0.1, np.eye(bike.n_states) * 0.2)
    for k in range(50):  # step by step, as a caller embedding predict and update does
        t = 0.05 * k
        ref_prior, got_prior = ekf.predict(est, u, t), compiled.predict(est, u, t)
        z = [0.01 * k]
        ref = ekf.update(ref_prior, z, u, t + 0.05)
        got = compiled.update(got_prior, z, u, t + 0.05)
        for a, b in ((ref_prior.x, got_prior.x), (ref_prior.P, got_prior.P), (ref[0].x, got[0].x),
                     (ref[0].P, got[0].P), (ref[1].K, got[1].K)):  # fmt: skip
            assert np.max(np.abs(a - b)) <= AGREE * max(1.0, float(np.max(np.abs(a))))
        assert abs(ref[1].nis - got[1].nis) <= AGREE * max(1.0, ref[1].nis)
        est = ref[0]


def test_mars_entry_reads_a_chosen_sensor_with_its_own_parameters():
    entry = symdyn.load_model("mars_entry")
    ekf = ExtendedKalmanFilter(entry, 1.0, [[1e-4]], noise_inputs=["sigma"],
                               measurements=["V_nav", "h_alt"], params={"beta": 150.0})  # fmt: skip
    x, u = entry.operating_point_values("entry")
    P0 = np.diag([500.0**2, 10.0**2, 1e-4, 1000.0**2])
    zs, us = _readings(ekf, x + [300.0, 5.0, 0.005, -800.0], lambda k: u, 60, seed=3)
    _agree(ekf.run(x, P0, zs, us), _compiled(ekf).run(x, P0, zs, us))


def test_double_integrator_prediction_is_the_closed_form():
    di = symdyn.load_model("double_integrator")
    dt, q = 0.1, 0.5
    ekf = ExtendedKalmanFilter(di, dt, [[q]], noise_inputs=["u"])
    P = np.array([[1.0, 0.2], [0.2, 0.5]])
    prior = _compiled(ekf).predict(Estimate(np.array([1.0, 2.0]), P), [0.0])
    expected = P[0, 0] + 2 * dt * P[0, 1] + dt**2 * P[1, 1] + q * dt**3 / 3
    # the series' error bound (< 1e-19 relative) and a few roundings of O(1) sums
    assert prior.P[0, 0] == pytest.approx(expected, rel=1e-14)
    assert prior.x.tolist() == pytest.approx([1.2, 2.0], rel=1e-15)


def test_gimbal_lock_raises_the_model_s_error():
    quad = symdyn.load_model("quadrotor")
    ekf = ExtendedKalmanFilter(quad, 0.02, 1e-4 * np.eye(4), noise_inputs=quad.input_names)
    x, u = quad.operating_point_values("hover")
    x[7] = np.pi / 2  # theta: the 3-2-1 angles' singularity
    est = Estimate(x, np.eye(12) * 1e-3)
    with pytest.raises(GimbalLockError):
        ekf.predict(est, u)
    with pytest.raises(GimbalLockError):
        _compiled(ekf).predict(est, u)


def test_bad_covariances_readings_and_methods_are_refused_as_in_python():
    di = symdyn.load_model("double_integrator")
    ekf = ExtendedKalmanFilter(di, 0.1, [[0.5]], noise_inputs=["u"])
    compiled = _compiled(ekf)
    negative = Estimate(np.zeros(2), -np.eye(2))  # S = -1 + R < 0
    for filt in (ekf, compiled):
        with pytest.raises(ModelError, match="S at step 4 is not positive definite"):
            filt.update(negative, [0.0], [0.0], step=4)
        with pytest.raises(NonFiniteError, match="at step 2 holds NaN"):
            filt.update(Estimate(np.zeros(2), np.eye(2)), [np.nan], [0.0], step=2)
        with pytest.raises(NonFiniteError, match="at step 1 holds NaN"):
            filt.run(np.zeros(2), np.eye(2), [[0.0], [np.inf]], [[0.0], [0.0]])
    implicit = ExtendedKalmanFilter(di, 0.1, [[0.5]], noise_inputs=["u"], method="backward-euler")
    with pytest.raises(UnknownMethodError, match="euler, rk2, rk4, not 'backward-euler'"):
        _compiled(implicit)


def test_an_overflowing_exponential_says_use_a_smaller_dt():
    x, a = sp.symbols("x a")
    growth = Model("growth", [State("x")], [], [symdyn.Parameter("a", 1000.0)], [a * x],
                   measurements=(Measurement("x_fix", x, 1.0),))  # fmt: skip
    ekf = ExtendedKalmanFilter(growth, 1.0, [[1.0]], G=[[1.0]])  # e^1000 > the floats
    est = Estimate(np.ones(1), np.eye(1))
    for filt in (ekf, _compiled(ekf)):
        with pytest.raises(NonFiniteError, match="smaller dt"):
            filt.predict(est)


def test_the_c_refuses_bad_arguments_itself():
    """The generated C checks what an embedding caller passes (SYMDYN_EKF_EINVAL = -1)."""
    di = symdyn.load_model("double_integrator")
    compiled = _compiled(ExtendedKalmanFilter(di, 0.1, [[0.5]], noise_inputs=["u"]))
    lib = ctypes.CDLL(str(compiled.library))
    predict, update = lib.double_integrator_ekf_predict, lib.double_integrator_ekf_update
    x, P, u, p, Qc = np.zeros(2), np.eye(2), np.zeros(1), np.ones(1), np.ones(1)
    inputs, out_x, out_P, bad = np.zeros(1, np.intc), np.empty(2), np.empty(4), np.empty(2)
    ptr = lambda a: ctypes.c_void_p(a.ctypes.data)  # noqa: E731

    def call_predict(dt, method, substeps, nw, noise_index):
        inputs[0] = noise_index
        return predict(ctypes.c_double(0.0), ctypes.c_double(dt), method, substeps, ptr(x),
                       ptr(P), ptr(u), ptr(p), nw, None, ptr(inputs), ptr(Qc), ptr(out_x),
                       ptr(out_P), ptr(bad))  # fmt: skip

    assert call_predict(0.1, 2, 1, 1, 0) == 0
    for args in ((0.0, 2, 1, 1, 0), (-0.1, 2, 1, 1, 0), (np.nan, 2, 1, 1, 0), (0.1, 3, 1, 1, 0),
                 (0.1, 2, 0, 1, 0), (0.1, 2, 1, 4, 0), (0.1, 2, 1, 1, 1)):  # fmt: skip
        assert call_predict(*args) == -1, args
    sensors = np.array([1], np.intc)  # the double integrator has one measurement, index 0
    r, S, K, nis = np.empty(1), np.empty(1), np.empty(2), np.empty(1)
    status = update(ctypes.c_double(0.0), ptr(x), ptr(P), ptr(np.zeros(1)), ptr(u), ptr(p), 1,
                    ptr(sensors), ptr(np.ones(1)), ptr(out_x), ptr(out_P), ptr(r), ptr(S),
                    ptr(K), ptr(nis))  # fmt: skip
    assert status == -1


def test_pipeline_skips_the_filter_of_a_model_without_measurements(tmp_path):
    x, v, u = sp.symbols("x v u")
    slider = Model("slider", [State("x"), State("v")], [Input("u")], [], [v, u],
                   operating_points=(symdyn.OperatingPoint("rest", {"x": 0, "v": 0},
                                                           {"u": 0}),))  # fmt: skip
    from symdyn.pipeline import run_pipeline

    report = run_pipeline(slider, out_dir=tmp_path, compile_c=False)
    skipped = {out.target: out.skipped for out in report.targets}
    assert "declares no measurements" in skipped["ekf-c"]
    assert skipped["sim-c"] is None and not list(tmp_path.glob("*_ekf.*"))
