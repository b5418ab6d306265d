"""Discrete filter updates at the readings' rates: ``[navigation] updates = "discrete"``.

References:
- the Kalman update written out by hand (one scalar reading of a nonlinear range, its
  gradient derived by hand) and numpy's batch update of independent linear readings, which
  sequential scalar updates equal in exact arithmetic;
- central finite differences of the update map against its exact Jacobian;
- the double integrator's covariance against scipy: the discrete Kalman filter with
  ``expm`` for the transition and Van Loan's method for the process noise;
- LinCov against the Monte-Carlo campaign (chi-square intervals, a linear loop);
- the engines against each other (1e-12); the workers against one process, with discrete
  updates, are in test_navigation.py.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from scipy import stats

import symdyn
from symdyn import Event, Input, Measurement, Model, OperatingPoint, State
from symdyn.compiled import has_compiler
from symdyn.errors import DispersionError
from symdyn.montecarlo import lincov, load_campaign, load_spec, run_campaign
from symdyn.montecarlo.chunk import ChunkContext, ChunkTask, compute_chunk
from symdyn.montecarlo.closed_loop import closed_loop
from symdyn.montecarlo.engines import select_engine
from symdyn.montecarlo.filter_updates import filter_updates

needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

RATE, SIGMA, PSD, DT = 10.0, 0.01, 0.5, 0.01  # x_fix: 10 Hz, 1 cm; the force's density
NAV = {
    "seed": 5, "simulation": {"dt": DT, "t_final": 5.0, "start": "rest"},
    "x0": {"x": {"dist": "normal", "mean": 0.0, "std": 0.2},
           "v": {"dist": "normal", "mean": 0.0, "std": 0.1},
           "x_err": {"dist": "normal", "mean": 0.0, "std": 0.5},
           "v_err": {"dist": "normal", "mean": 0.0, "std": 0.3}},
    "control": {"at": "rest", "K": [[2.0, 1.5]], "commands": ["u"]},
    "noise": {"acc": {"input": "u", "process": "white", "psd": PSD}},
    "navigation": {"measurements": ["x_fix"], "rate": RATE, "updates": "discrete"},
}  # fmt: skip

BEACON = 3.0  # m: the range sensor's horizontal distance from the drop line


def _drop() -> Model:
    """A body dropped from 10 m, h' = w, w' = a - 9.81, with an altimeter and a range to a
    beacon 3 m aside (nonlinear), and the event of reaching the ground."""
    h, w, a = sp.symbols("h w a")
    rng = sp.sqrt(h**2 + BEACON**2)
    return Model("drop", (State("h", "m"), State("w", "m/s")),
                 (Input("a", "m/s^2", psd=0.01),), (), sp.Matrix([w, a - 9.81]),
                 operating_points=(OperatingPoint("top", x={"h": 10.0, "w": 0.0},
                                                  u={"a": 9.81}),),
                 events=(Event("ground", h, -1),),
                 measurements=(Measurement("h_fix", h, 0.05, "m"),
                               Measurement("r_fix", rng, 0.05, "m")))  # fmt: skip


DROP = {
    "seed": 3, "simulation": {"dt": 0.01, "t_final": 20.0, "start": "top", "event": "ground"},
    "x0": {"h": {"dist": "normal", "mean": 10.0, "std": 0.3},
           "h_err": {"dist": "normal", "mean": 0.0, "std": 1.0},
           "w_err": {"dist": "normal", "mean": 0.0, "std": 0.2}},
    "control": {"law": {"a": "9.81 - 2*(w_hat + 2)"}},  # a descent at 2 m/s on the estimate
    "navigation": {"measurements": ["h_fix", "r_fix"], "rate": {"h_fix": 10.0, "r_fix": 20.0},
                   "updates": "discrete"},
}  # fmt: skip


@pytest.fixture(scope="module")
def drop():
    model, spec = closed_loop(_drop(), load_spec(DROP))
    return model, spec, filter_updates(model, spec.updates)


def _point(model, rng):
    """A closed-loop state with a positive definite covariance, random inputs, params."""
    x = np.zeros(model.n_states)
    names = model.state_names
    n = sum(name.endswith("_err") for name in names)
    x[:n] = rng.normal(size=n)
    x[n : 2 * n] = 0.3 * rng.normal(size=n)
    A = rng.normal(size=(n, n))
    P = A @ A.T / n + 0.1 * np.eye(n)
    for i in range(n):
        for j in range(i, n):
            x[names.index(f"P_{i}_{j}")] = P[i, j]
    return x, P, n


def test_a_reading_s_update_is_the_kalman_update_written_out(drop):
    """The range r = sqrt(h^2 + b^2) at the estimate, H = [h/r, 0] there (by hand)."""
    model, spec, updates = drop
    assert spec.updates == {"h_fix": 10, "r_fix": 5}
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, P, n = _point(model, rng)
        u = np.zeros(model.n_inputs)
        u[model.input_names.index("v_r_fix")] = v = 0.05 * rng.normal()
        truth, est = x[:n], x[:n] + x[n : 2 * n]
        r_hat = np.hypot(est[0], BEACON)
        H = np.array([est[0] / r_hat, 0.0])
        s = H @ P @ H + 0.05**2
        K = P @ H / s
        innovation = np.hypot(truth[0], BEACON) + v - r_hat
        after = updates.apply(5, x[None], u[None], np.zeros((1, 0)))[0]  # r_fix only at 5
        assert np.allclose(after[n : 2 * n], x[n : 2 * n] + K * innovation, rtol=0, atol=1e-13)
        P_after = P - np.outer(K, K) * s
        assert np.allclose(after[2 * n :], P_after[np.triu_indices(n)], rtol=0, atol=1e-13)
        assert np.array_equal(after[:n], truth)  # the truth does not jump


def test_the_update_s_jacobian_is_its_finite_differences(drop):
    """Central differences of both readings' updates (at step 10): truncation ~h^2 = 1e-12
    times third derivatives of order 1, rounding ~1e-16 / h = 1e-10; 1e-7 leaves room."""
    model, _, updates = drop
    rng = np.random.default_rng(2)
    x, _, _ = _point(model, rng)
    u = 0.05 * rng.normal(size=model.n_inputs)
    p = np.zeros(0)
    _, Jx, Ju, _ = updates.jump(10, x, u, p)
    h = 1e-6
    for J, vector, which in ((Jx, x, "x"), (Ju, u, "u")):
        for j in range(len(vector)):
            hi, lo = vector.copy(), vector.copy()
            hi[j] += h
            lo[j] -= h
            args = {"x": (hi, lo)} if which == "x" else {"u": (hi, lo)}
            X = np.array([args.get("x", (x, x))[0], args.get("x", (x, x))[1]])
            U = np.array([args.get("u", (u, u))[0], args.get("u", (u, u))[1]])
            out = updates.apply(10, X, U, np.zeros((2, 0)))
            assert np.allclose((out[0] - out[1]) / (2 * h), J[:, j], rtol=0, atol=1e-7), (which, j)


def test_sequential_updates_are_the_batch_update_of_independent_readings():
    """The quadrotor's position fixes and gyros at one grid point: sequential scalar updates
    against numpy's batch update, K = P H' (H P H' + R)^-1 (equal in exact arithmetic;
    rounding amplified by cond(H P H' + R) < 1e3 stays below 1e-12)."""
    quad = symdyn.load_model("quadrotor", wind=True)
    model, closed = closed_loop(quad, load_spec("quadrotor_hover_ekf"))
    assert closed.updates == {"x_fix": 10, "y_fix": 10, "z_fix": 10, "p_gyro": 1, "q_gyro": 1,
                              "r_gyro": 1}  # fmt: skip
    updates = filter_updates(model, closed.updates)
    assert updates.due(10) == tuple(range(6)) and updates.due(11) == (3, 4, 5)
    rng = np.random.default_rng(3)
    x, P, n = _point(model, rng)
    u = np.zeros(model.n_inputs)
    names = ["x_fix", "y_fix", "z_fix", "p_gyro", "q_gyro", "r_gyro"]
    v = rng.normal(size=6) * [0.5, 0.5, 0.5, 0.01, 0.01, 0.01]
    for name, value in zip(names, v):
        u[model.input_names.index(f"v_{name}")] = value
    rows = [quad.state_names.index(s) for s in ("x", "y", "z", "p", "q", "r")]
    H = np.eye(n)[rows]
    R = np.diag([0.5, 0.5, 0.5, 0.01, 0.01, 0.01]) ** 2
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    e = x[n : 2 * n]
    p = quad.bind().array
    after = updates.apply(10, x[None], u[None], p[None])[0]
    assert np.allclose(after[n : 2 * n], e + K @ (v - H @ e), rtol=0, atol=1e-12)
    assert np.allclose(after[2 * n : 2 * n + n * (n + 1) // 2],
                       (P - K @ H @ P)[np.triu_indices(n)], rtol=0, atol=1e-12)  # fmt: skip


def _scipy_filter(steps: int) -> np.ndarray:
    """The double integrator's filter covariance after ``steps`` steps: ``expm`` and Van
    Loan's ``Qd``, an update every ``1 / (RATE DT)`` steps (scipy)."""
    F = np.array([[0.0, 1.0], [0.0, 0.0]])
    Qc = np.diag([0.0, PSD])
    M = scipy.linalg.expm(np.block([[-F, Qc], [np.zeros((2, 2)), F.T]]) * DT)
    Ad = M[2:, 2:].T
    Qd = Ad @ M[:2, 2:]
    H, R = np.array([[1.0, 0.0]]), SIGMA**2
    P = np.diag([0.5**2, 0.3**2])
    every = round(1 / (RATE * DT))
    for k in range(1, steps + 1):
        P = Ad @ P @ Ad.T + Qd
        if k % every == 0:
            K = P @ H.T / (H @ P @ H.T + R)
            P = P - K @ H @ P
    return P


def test_the_filter_covariance_is_scipy_s_discrete_kalman_filter():
    """Between updates P' = F P + P F' + Q is a cubic in t (F is nilpotent), which RK4
    integrates exactly: equal to rounding over 500 steps (1e-10 relative)."""
    di = symdyn.load_model("double_integrator")
    spec = load_spec(NAV)
    result = lincov(di, spec)
    names = result.state_names
    columns = [names.index(c) for c in ("P_0_0", "P_0_1", "P_1_1")]
    for k in (1, 9, 10, 11, 255, 500):
        P = _scipy_filter(k)
        assert np.allclose(result.nominal[k, columns], [P[0, 0], P[0, 1], P[1, 1]], rtol=1e-10,
                           atol=0), k  # fmt: skip


def test_the_campaign_s_errors_have_lincov_s_covariance(tmp_path):
    """A linear loop: LinCov is exact, the samples' variance scatters by sqrt(2 / N) (99.9 %
    chi-square intervals at 10^4 samples). The estimation error's is the filter's own P,
    to the difference between the held white force of the truth and the continuous
    density the filter assumes, O(dt / tau) = 1e-2 of it at most, with tau the loop's
    fastest time constant, 1 s."""
    di = symdyn.load_model("double_integrator")
    spec = load_spec(NAV)
    n = 10_000
    run_campaign(di, spec, n, tmp_path / "nav", progress=False)
    table = load_campaign(tmp_path / "nav").columns
    assert np.all(table["status"] == 2)
    result = lincov(di, spec)
    P, names = result.cov[-1], result.state_names
    low, high = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    for column in ("x", "v", "x_err", "v_err"):
        i = names.index(column)
        ratio = np.var(table[column], ddof=1) / P[i, i]
        assert low < ratio < high, (column, ratio)
    for err, cov in (("x_err", "P_0_0"), ("v_err", "P_1_1")):
        i = names.index(err)
        assert abs(P[i, i] / table[cov][0] - 1) < 1e-2, err


def _ends(model, spec, backend, n):
    engine = select_engine(model, backend)
    ctx = ChunkContext.build(model, spec, engine, model.bind())
    return compute_chunk(ctx, ChunkTask(None, {}, spec.to_dict(), engine.name, 0, 0, n))


@needs_cc
def test_the_engines_agree_with_updates_and_an_event(drop):
    """The drop to its event under the law on the estimate: kernel and NumPy to 1e-12."""
    model, spec, _ = drop
    kernel, numpy = _ends(model, spec, "c", 64), _ends(model, spec, "numpy", 64)
    assert np.all(kernel["status"] == 0)
    for name in ("t_end", *model.state_names):
        assert np.max(np.abs(kernel[name] - numpy[name])) < 1e-12, name
    # the filter took its readings: the altitude is known to about the fixes' sigma
    assert np.std(kernel["h_err"]) < 0.05


@pytest.mark.parametrize("change, match", [
    ({"rate": 30.0}, "whole number of steps"),
    ({"rate": 200.0}, "whole number of steps"),
    ({"filter": "steady"}, "runs the EKF"),
    ({"updates": "sometimes"}, "updates must be one of"),
])  # fmt: skip
def test_bad_discrete_navigation_is_refused(change, match):
    with pytest.raises(DispersionError, match=match):
        spec = load_spec({**NAV, "navigation": {**NAV["navigation"], **change}})
        closed_loop(symdyn.load_model("double_integrator"), spec)


@pytest.mark.parametrize("updates, match", [
    ({"x_fix": 10}, "not a closed loop"),
    ({"x_fix": 0}, "whole numbers of steps"),
])  # fmt: skip
def test_updates_on_a_model_without_a_filter_are_refused(updates, match):
    plain = {k: v for k, v in NAV.items() if k != "navigation"}
    plain["x0"] = {k: v for k, v in NAV["x0"].items() if not k.endswith("_err")}
    plain["simulation"] = {**NAV["simulation"], "updates": updates}
    with pytest.raises(DispersionError, match=match):
        load_spec(plain).validate(symdyn.load_model("double_integrator"))


def test_a_drift_on_a_reading_builds_up_the_navigation_error(tmp_path):
    """A random walk on x_fix (an inertial navigation's drift, 1e-4 m^2/s: 2.2 cm at 5 s,
    twice the fix's sigma) that the filter takes for white noise: its P stays at 9.4 mm,
    the error it makes grows to about the drift. LinCov (exact: a linear loop) against
    4000 samples, 99.9 % chi-square intervals."""
    di = symdyn.load_model("double_integrator")
    drift = {"reading": "x_fix", "process": "random-walk", "psd": 1e-4}
    spec = load_spec({**NAV, "noise": {**NAV["noise"], "drift": drift}})
    assert load_spec(spec.to_dict()) == spec
    model, closed = closed_loop(di, spec)
    assert closed.noise.to_dict()["drift"] == drift
    assert [s.input for s in closed.noise.sources] == ["u", "v_x_fix", "v_x_fix"]
    n = 4000
    run_campaign(di, spec, n, tmp_path / "drift", progress=False)
    table = load_campaign(tmp_path / "drift").columns
    result = lincov(di, spec)
    low, high = stats.chi2.ppf([0.0005, 0.9995], n - 1) / (n - 1)
    for column in ("x", "x_err", "v_err"):
        i = result.state_names.index(column)
        ratio = np.var(table[column], ddof=1) / result.cov[-1, i, i]
        assert low < ratio < high, (column, ratio)
    x_err = result.std[-1, result.state_names.index("x_err")]
    assert x_err > 2 * np.sqrt(table["P_0_0"][0])  # the filter does not know of the drift


@pytest.mark.parametrize("source, match", [
    ({"reading": "gps", "process": "bias", "sigma": 1.0}, "no reading 'gps'"),
    ({"reading": "x_fix", "input": "u", "process": "bias", "sigma": 1.0}, "not both"),
])  # fmt: skip
def test_bad_reading_noise_is_refused(source, match):
    with pytest.raises(DispersionError, match=match):
        spec = load_spec({**NAV, "noise": {**NAV["noise"], "bad": source}})
        spec.validate(symdyn.load_model("double_integrator"))


def test_a_reading_s_noise_needs_the_filter_to_take_it():
    plain = {k: v for k, v in NAV.items() if k != "navigation"}
    plain["x0"] = {k: v for k, v in NAV["x0"].items() if not k.endswith("_err")}
    plain["noise"] = {"b": {"reading": "x_fix", "process": "bias", "sigma": 0.1}}
    with pytest.raises(DispersionError, match="not one of \\[navigation\\] measurements"):
        load_spec(plain).validate(symdyn.load_model("double_integrator"))
