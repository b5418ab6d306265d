"""The extended and unscented Kalman filters against the linear filter and hand-written ones.

References: on the double integrator (linear, and RK4 integrates its quadratic motion
exactly) the linear :class:`KalmanFilter` of the ZOH discretisation with Van Loan's ``Qd``;
on the bicycle a continuous-discrete EKF written out here with the Jacobian derived by hand
(``A = [[0, 0, -v sin theta], [0, 0, v cos theta], [0, 0, 0]]``), RK4 by hand and SciPy's
``expm`` for the Van Loan matrix: no symdyn code in it.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl

import symdyn
from symdyn.errors import ModelError, NonFiniteError, ShapeError
from symdyn.estimation import Estimate, KalmanFilter
from symdyn.estimation.ekf import ExtendedKalmanFilter
from symdyn.estimation.ukf import UnscentedKalmanFilter

DT = 0.1


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


def test_on_a_linear_model_it_is_the_linear_filter():
    model = symdyn.load_model("double_integrator")
    lin = symdyn.linearize(model, "rest")
    d = symdyn.discretize_linearization(lin, DT)
    Ad, Qd = symdyn.discretize_noise_linearization(lin, [[0.5]], DT, inputs=["u"])
    R = symdyn.measurement_set(model).covariance()
    kf = KalmanFilter(Ad, [[1.0, 0.0]], Qd, R, B=d.Bd)
    ekf = ExtendedKalmanFilter(model, DT, [[0.5]], noise_inputs=["u"])
    rng = np.random.default_rng(11)
    z, u = rng.normal(size=(200, 1)), rng.normal(size=(200, 1))
    linear, extended = kf.run([1.0, 0.0], np.eye(2), z, u), ekf.run([1.0, 0.0], np.eye(2), z, u)
    # 1e-12: the same formulas; the mean differs by RK4's rounding against Ad's, the
    # covariance by expm's against the closed-form Ad, over 200 steps
    for name in ("x_post", "P_post", "K", "nis"):
        assert _rel(getattr(extended, name), getattr(linear, name)) < 1e-12, name


V, L = 1.0, 1.0  # the bicycle's defaults, checked below


def _bicycle_reference(x0, P0, zs, us, qc, R):
    """A continuous-discrete EKF of the kinematic bicycle, steered by angle, by hand."""

    def f(x, delta):
        return np.array([V * np.cos(x[2]), V * np.sin(x[2]), V * np.tan(delta) / L])

    x, P, out = np.array(x0, float), np.array(P0, float), []
    H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for z, (delta,) in zip(zs, us):
        A = np.array([[0, 0, -V * np.sin(x[2])], [0, 0, V * np.cos(x[2])], [0, 0, 0.0]])
        G = np.array([[0.0], [0.0], [V / (L * np.cos(delta) ** 2)]])  # d f / d delta
        k1 = f(x, delta)
        k2 = f(x + DT / 2 * k1, delta)
        k3 = f(x + DT / 2 * k2, delta)
        k4 = f(x + DT * k3, delta)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        M = np.block([[-A, G * qc @ G.T], [np.zeros((3, 3)), A.T]]) * DT
        E = sl.expm(M)
        Ad = E[3:, 3:].T
        P = Ad @ P @ Ad.T + Ad @ E[:3, 3:]
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        x = x + K @ (z - H @ x)
        P = (np.eye(3) - K @ H) @ P
        out.append(x)
    return np.array(out)


def test_on_the_bicycle_it_is_a_hand_written_ekf():
    model = symdyn.load_model("bicycle")
    assert model.defaults == {"v": V, "L": L}
    ekf = ExtendedKalmanFilter(model, DT, [[0.01]], noise_inputs=["delta"])
    R = ekf.sensors.covariance()
    rng = np.random.default_rng(5)
    steps = 100
    us = 0.2 * np.sin(0.05 * np.arange(steps))[:, None]  # a gentle weave
    zs = np.cumsum(rng.normal(scale=0.3, size=(steps, 2)), axis=0)
    run = ekf.run([0.0, 0.0, 0.1], np.diag([1.0, 1.0, 0.1]), zs, us)
    expected = _bicycle_reference([0.0, 0.0, 0.1], np.diag([1.0, 1.0, 0.1]), zs, us, 0.01, R)
    # 1e-10: the same filter in exact arithmetic; SciPy's expm and symdyn's, the Joseph and
    # the standard forms, the lowering and NumPy's trigonometry differ by rounding only
    assert _rel(run.x_post, expected) < 1e-10


def test_bad_filters_and_readings_are_refused():
    model = symdyn.load_model("bicycle")
    with pytest.raises(ModelError, match="noise_inputs .* or G"):  # both ways in
        ExtendedKalmanFilter(model, DT, [[0.01]], noise_inputs=["delta"], G=np.ones((3, 1)))
    with pytest.raises(ShapeError, match="Qc"):  # the declared noise is on delta alone
        ExtendedKalmanFilter(model, DT, np.eye(2))
    with pytest.raises(ModelError, match="no input 'steer'"):
        ExtendedKalmanFilter(model, DT, [[0.01]], noise_inputs=["steer"])
    with pytest.raises(ShapeError, match=r"G must have shape \(3, q\)"):
        ExtendedKalmanFilter(model, DT, [[0.01]], G=np.ones((2, 1)))
    with pytest.raises(ModelError, match="Qc must be positive semidefinite"):
        ExtendedKalmanFilter(model, DT, [[-1.0]], noise_inputs=["delta"])
    with pytest.raises(ModelError, match="no measurement 'z_fix'"):
        ExtendedKalmanFilter(model, DT, [[0.01]], noise_inputs=["delta"], measurements=["z_fix"])
    with pytest.raises(symdyn.TimeStepError):
        ExtendedKalmanFilter(model, 0.0, [[0.01]], noise_inputs=["delta"])
    ekf = ExtendedKalmanFilter(model, DT, [[0.01]], noise_inputs=["delta"])
    est = Estimate(np.zeros(3), np.eye(3))
    with pytest.raises(ShapeError, match="readings x_fix, y_fix"):
        ekf.update(est, [0.0], [0.0])
    with pytest.raises(NonFiniteError, match="at step 4"):
        ekf.update(est, [0.0, np.nan], [0.0], step=4)
    with pytest.raises(ShapeError, match="give u"):
        ekf.predict(est)


# ---------------------------------------------------------------------- unscented


def test_the_unscented_filter_on_a_linear_model_is_the_linear_filter():
    model = symdyn.load_model("double_integrator")
    lin = symdyn.linearize(model, "rest")
    d = symdyn.discretize_linearization(lin, DT)
    Ad, Qd = symdyn.discretize_noise_linearization(lin, [[0.5]], DT, inputs=["u"])
    kf = KalmanFilter(Ad, [[1.0, 0.0]], Qd, symdyn.measurement_set(model).covariance(), B=d.Bd)
    ukf = UnscentedKalmanFilter(model, DT, [[0.5]], noise_inputs=["u"])
    rng = np.random.default_rng(12)
    z, u = rng.normal(size=(100, 1)), rng.normal(size=(100, 1))
    linear, unscented = kf.run([1.0, 0.0], np.eye(2), z, u), ukf.run([1.0, 0.0], np.eye(2), z, u)
    # 1e-12: the unscented transform of a linear map is exact; rounding only
    for name in ("x_post", "P_post", "nis"):
        assert _rel(getattr(unscented, name), getattr(linear, name)) < 1e-12, name


def _bicycle_ukf(x0, P0, zs, us, qc, R, alpha=1.0, beta=2.0, kappa=0.0):
    """A continuous-discrete UKF of the bicycle, by hand (scaled sigma points, RK4, Van Loan's
    Qd at the mean's hand-derived Jacobian through SciPy's expm)."""
    n = 3
    lam = alpha**2 * (n + kappa) - n
    wm = np.array([lam / (n + lam)] + [0.5 / (n + lam)] * (2 * n))
    wc = wm.copy()
    wc[0] += 1 - alpha**2 + beta

    def f(x, delta):
        return np.array([V * np.cos(x[2]), V * np.sin(x[2]), V * np.tan(delta) / L])

    def rk4(x, delta):
        k1 = f(x, delta)
        k2 = f(x + DT / 2 * k1, delta)
        k3 = f(x + DT / 2 * k2, delta)
        k4 = f(x + DT * k3, delta)
        return x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def sigma(x, P):
        C = np.linalg.cholesky((n + lam) * P)
        return np.array([x] + [x + C[:, i] for i in range(n)] + [x - C[:, i] for i in range(n)])

    x, P, out = np.array(x0, float), np.array(P0, float), []
    for z, (delta,) in zip(zs, us):
        A = np.array([[0, 0, -V * np.sin(x[2])], [0, 0, V * np.cos(x[2])], [0, 0, 0.0]])
        G = np.array([[0.0], [0.0], [V / (L * np.cos(delta) ** 2)]])
        E = sl.expm(np.block([[-A, G * qc @ G.T], [np.zeros((3, 3)), A.T]]) * DT)
        Qd = E[3:, 3:].T @ E[:3, 3:]
        X = np.array([rk4(s, delta) for s in sigma(x, P)])
        x = wm @ X
        P = sum(w * np.outer(s - x, s - x) for w, s in zip(wc, X)) + Qd
        X = sigma(x, P)
        Z = X[:, :2]
        zh = wm @ Z
        S = sum(w * np.outer(r - zh, r - zh) for w, r in zip(wc, Z)) + R
        Pxz = sum(w * np.outer(s - x, r - zh) for w, s, r in zip(wc, X, Z))
        K = Pxz @ np.linalg.inv(S)
        x = x + K @ (z - zh)
        P = P - K @ S @ K.T
        out.append(x)
    return np.array(out)


def test_the_unscented_filter_on_the_bicycle_is_a_hand_written_ukf():
    model = symdyn.load_model("bicycle")
    ukf = UnscentedKalmanFilter(model, DT, [[0.01]], noise_inputs=["delta"])
    rng = np.random.default_rng(6)
    steps = 100
    us = 0.2 * np.sin(0.05 * np.arange(steps))[:, None]
    zs = np.cumsum(rng.normal(scale=0.3, size=(steps, 2)), axis=0)
    P0 = np.diag([1.0, 1.0, 0.1])
    run = ukf.run([0.0, 0.0, 0.1], P0, zs, us)
    expected = _bicycle_ukf([0.0, 0.0, 0.1], P0, zs, us, 0.01, ukf.sensors.covariance())
    # 1e-10: the same filter; the two differ in the order of their sums and solves only
    assert _rel(run.x_post, expected) < 1e-10
    with pytest.raises(ModelError, match="alpha must lie in"):
        UnscentedKalmanFilter(model, DT, [[0.01]], noise_inputs=["delta"], alpha=0.0)
