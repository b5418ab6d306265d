"""The quadrotor's EKF near hover is consistent over 500 Monte-Carlo runs (NEES and NIS).

Reference: the chi-square laws of a consistent filter (Bar-Shalom, Li and Kirubarajan,
"Estimation with Applications to Tracking and Navigation", ch. 5.4). Over N independent runs
the NEES summed over the runs at one step is chi-square with N n degrees of freedom, and the
NIS summed over runs and steps chi-square with N K m (a consistent filter's innovations are
white in time; its estimation errors are not, so the NEES is judged step by step). The truth
runs the model's own f (RK4) with noise of Van Loan's Qd at the true state, the readings the
declared sensors with their sigma: what the filter assumes, so a failure is the filter's.
Seeded draws: the same verdict on every machine.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import symdyn

N, STEPS, DT, QC = 500, 30, 0.02, 1e-4  # QC: thrust noise of 0.01 N per sqrt(Hz)


@pytest.mark.slow
def test_time_averaged_nees_and_nis_lie_in_their_95_percent_bounds():
    quad = symdyn.load_model("quadrotor")
    ekf = symdyn.ExtendedKalmanFilter(quad, DT, QC * np.eye(4), noise_inputs=quad.input_names)
    x_hover, u = quad.operating_point_values("hover")
    # attitude and rate errors of 0.03 rad and 0.03 rad/s: over 0.6 s open loop no sample
    # tumbles towards the Euler angles' singularity (a larger spread lets a few do)
    P0 = np.diag([0.5] * 3 + [0.1] * 3 + [1e-3] * 3 + [1e-3] * 3)
    rhs, rk4 = symdyn.numpy_rhs(quad), symdyn.get_stepper("rk4")
    H = np.array(ekf.sensors.jacobians()[0], dtype=float)  # each reading one state
    sigmas = np.sqrt(np.diag(ekf.R))
    rng = np.random.default_rng(2026)
    nees, nis = np.empty((N, STEPS)), np.empty((N, STEPS))
    for r in range(N):
        x = x_hover + rng.multivariate_normal(np.zeros(12), P0)
        est = symdyn.Estimate(x_hover.copy(), P0)
        for k in range(STEPS):
            A, B = rhs.jacobian_x(0.0, x, u), rhs.jacobian_u(0.0, x, u)
            _, Qk = symdyn.discretize_noise(A, B, QC * np.eye(4), DT)
            x = rk4.step(lambda t, xi: rhs(t, xi, u), 0.0, x, DT)[0]
            x = x + rng.multivariate_normal(np.zeros(12), Qk)
            z = H @ x + sigmas * rng.normal(size=len(sigmas))
            est, inno = ekf.update(ekf.predict(est, u), z, u, step=k)
            e = x - est.x
            nees[r, k], nis[r, k] = e @ np.linalg.solve(est.P, e), inno.nis
    m = len(sigmas)
    low, high = stats.chi2.ppf([0.025, 0.975], N * STEPS * m) / (N * STEPS)
    assert low < nis.mean() < high, (nis.mean(), low, high)  # time-averaged NIS, m = 9
    step_low, step_high = stats.chi2.ppf([0.025, 0.975], N * 12) / N
    per_step = nees.mean(axis=0)
    inside = np.mean((step_low < per_step) & (per_step < step_high))
    # each step's run average lies in its 95 % band with probability 0.95; over 30 steps a
    # consistent filter has fewer than 5 outside with probability > 0.99 (binomial)
    assert inside >= 25 / 30, (per_step, step_low, step_high)
