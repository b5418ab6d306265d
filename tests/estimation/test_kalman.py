"""The discrete linear Kalman filter against independent references.

References: the steady state against SciPy's discrete Riccati solver
(``scipy.linalg.solve_discrete_are``) and python-control's ``dlqe``; the recursion against a
textbook filter written out here in the standard (non-Joseph) form; consistency by the
chi-square law of the NIS and NEES over seeded Monte-Carlo runs; the model is the ZOH double
integrator with the closed-form process noise ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl
from scipy import stats

from symdyn.errors import ModelError, NonFiniteError, ShapeError
from symdyn.estimation import Estimate, KalmanFilter

DT, Q_PSD, SIGMA = 0.1, 0.5, 0.1
F = np.array([[1.0, DT], [0.0, 1.0]])
B = np.array([[DT**2 / 2], [DT]])
QD = Q_PSD * np.array([[DT**3 / 3, DT**2 / 2], [DT**2 / 2, DT]])  # closed form (Van Loan)
H = np.array([[1.0, 0.0]])
R = np.array([[SIGMA**2]])


def _filter(**changes) -> KalmanFilter:
    fields = {"F": F, "H": H, "Q": QD, "R": R, "B": B} | changes
    return KalmanFilter(**fields)


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


def test_steady_state_is_scipys_riccati_solution_and_control_dlqe():
    control = pytest.importorskip("control")
    ss = _filter().steady_state()
    P = sl.solve_discrete_are(F.T, H.T, QD, R)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    # 1e-10: the DARE is solved to ~1e-14 here (a 2x2, well conditioned); the two routes
    # round differently, nothing more
    assert _rel(ss.P_prior, P) < 1e-10 and _rel(ss.K, K) < 1e-10
    L, P_dlqe, E = control.dlqe(F, np.eye(2), H, QD, R)
    # python-control's L is the predictor gain F K of the a-priori form; its P the a-priori P
    assert _rel(ss.P_prior, P_dlqe) < 1e-10 and _rel(F @ ss.K, L) < 1e-10
    assert np.all(np.abs(ss.poles) < 1)
    np.testing.assert_allclose(np.sort_complex(ss.poles), np.sort_complex(E), rtol=1e-10)


def test_the_recursion_converges_to_the_steady_state():
    kf, ss = _filter(), _filter().steady_state()
    rng = np.random.default_rng(1)
    run = kf.run(np.zeros(2), 10 * np.eye(2), rng.normal(size=(400, 1)), np.zeros((400, 1)))
    # the Riccati recursion contracts geometrically (|poles| ~ 0.8 here): after 400 steps
    # the gain and covariance are at the steady state to rounding
    assert _rel(run.K[-1], ss.K) < 1e-10 and _rel(run.P_post[-1], ss.P_post) < 1e-10


def _textbook(x, P, zs, us):
    """The standard form, written out independently: K = P H'(HPH' + R)^-1, P = (I - KH) P."""
    xs = []
    for z, u in zip(zs, us):
        x = F @ x + B @ u
        P = F @ P @ F.T + QD
        K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
        x = x + K @ (z - H @ x)
        P = (np.eye(2) - K @ H) @ P
        xs.append(x)
    return np.array(xs), P


def test_estimates_equal_a_textbook_filter():
    rng = np.random.default_rng(2)
    zs, us = rng.normal(size=(50, 1)), rng.normal(size=(50, 1))
    run = _filter().run([1.0, -1.0], np.diag([4.0, 1.0]), zs, us)
    expected, P = _textbook(np.array([1.0, -1.0]), np.diag([4.0, 1.0]), zs, us)
    # 1e-12: Joseph and standard forms are equal in exact arithmetic and differ by rounding
    # accumulated over 50 well-conditioned steps
    assert _rel(run.x_post, expected) < 1e-12 and _rel(run.P_post[-1], P) < 1e-12


def test_the_joseph_form_keeps_the_covariance_symmetric_and_psd():
    run = _filter(R=[[1e-12]]).run(np.zeros(2), 1e6 * np.eye(2), np.ones((30, 1)),
                                   np.zeros((30, 1)))  # fmt: skip
    for P in run.P_post:
        assert np.array_equal(P, P.T)
        assert np.linalg.eigvalsh(P).min() >= -1e-14 * np.abs(P).max()


def _truth(rng, steps, runs):
    """``runs`` trajectories of the double integrator driven by N(0, Qd), measured with
    N(0, R) noise, from x0 ~ N(0, P0)."""
    P0 = np.diag([1.0, 0.25])
    chol_q, chol_p = np.linalg.cholesky(QD), np.linalg.cholesky(P0)
    x = (chol_p @ rng.normal(size=(2, runs))).T
    xs, zs = np.empty((runs, steps, 2)), np.empty((runs, steps, 1))
    for k in range(steps):
        x = x @ F.T + (chol_q @ rng.normal(size=(2, runs))).T
        xs[:, k], zs[:, k] = x, x[:, :1] + SIGMA * rng.normal(size=(runs, 1))
    return P0, xs, zs


def test_nis_and_nees_are_chi_square_over_monte_carlo_runs():
    steps, runs = 50, 200
    P0, xs, zs = _truth(np.random.default_rng(3), steps, runs)
    kf = _filter(B=None)
    nis, nees = np.empty((runs, steps)), np.empty((runs, steps))
    for r in range(runs):
        run = kf.run(np.zeros(2), P0, zs[r])
        nis[r], nees[r] = run.nis, run.nees(xs[r])
    # a consistent filter's innovations are white: the NIS summed over runs and steps is
    # chi-square with runs * steps * m degrees of freedom. Its estimation errors are not
    # white in time, so the NEES is judged per step: summed over the independent runs it is
    # chi-square with runs * n degrees of freedom, at each of three steps. Each sum lies in
    # its 99.9 % interval (seeded draws: the same verdict on every machine).
    checks = [(nis.sum(), runs * steps)] + [(nees[:, k].sum(), 2 * runs) for k in (9, 29, 49)]
    for total, dof in checks:
        low, high = stats.chi2.ppf([0.0005, 0.9995], dof)
        assert low < total < high, (total, dof)


def test_bad_inputs_are_refused_with_what_is_wrong():
    with pytest.raises(ModelError, match="R must be positive definite"):
        _filter(R=[[0.0]])
    with pytest.raises(ModelError, match="Q must be positive semidefinite"):
        _filter(Q=-QD)
    with pytest.raises(ModelError, match="Q must be symmetric"):
        _filter(Q=[[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ShapeError, match=r"H must have shape \(m, 2\)"):
        _filter(H=[[1.0, 0.0, 0.0]])
    with pytest.raises(ShapeError, match="F must be a square matrix"):
        _filter(F=np.ones((2, 3)))
    with pytest.raises(NonFiniteError, match="F holds NaN"):
        _filter(F=[[1.0, np.nan], [0.0, 1.0]])
    kf = _filter()
    with pytest.raises(ModelError, match="P must be positive semidefinite"):
        kf.estimate([0.0, 0.0], [[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(ShapeError, match="give u"):
        kf.predict(Estimate(np.zeros(2), np.eye(2)))
    with pytest.raises(NonFiniteError, match="measurement z at step 3"):
        kf.run(np.zeros(2), np.eye(2), [[0.0], [0.0], [0.0], [np.nan]], np.zeros((4, 1)))
    with pytest.raises(ShapeError, match=r"z must have shape \(N, 1\)"):
        kf.run(np.zeros(2), np.eye(2), np.zeros((4, 2)), np.zeros((4, 1)))
    with pytest.raises(ShapeError, match="state_names must name 2"):
        _filter(state_names=("x",))


def test_no_steady_state_for_an_undetectable_system():
    # only the velocity measured: the position, an integrator (|z| = 1), is never seen
    with pytest.raises(ModelError, match=r"not detectable.*x\[0\]"):
        _filter(H=[[0.0, 1.0]]).steady_state()
