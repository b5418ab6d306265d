"""dlqe and observability (symdyn.interop.control.estimator).

References, per test:

- the steady-state gain: python-control's ``dlqe`` and scipy's ``solve_discrete_are(A', C',
  G QN G', RN)`` (the estimator's Riccati equation as the dual of the regulator's). For the
  ZOH double integrator it is also checked against the closed form of the steady-state
  alpha-beta filter (Kalata's tracking index; Bar-Shalom, Li and Kirubarajan, "Estimation with
  Applications to Tracking and Navigation", section 6.5). For a random 4-state system it is
  also checked against the time-varying Kalman filter's a-priori covariance recursion iterated
  to its fixed point, which shares no code with either solver;
- the innovation form: the relations between the predictor gain ``L``, the update gain
  ``M = P C' (C P C' + RN)^-1``, the a-priori ``P`` and the a-posteriori ``(I - M C) P``,
  each an identity of the Kalman filter, and ``E = eig(A - L C)`` by numpy;
- observability: the double integrator by hand (``O = [[1, 0], [0, 1]]`` with position
  measured, ``[[0, 1], [0, 0]]`` with velocity only: the position's eigenvector ``[1, 0]`` is
  in the null space of ``C``);
- the Gramian: the closed form of a damped oscillator solved by hand from
  ``A' W + W A + C' C = 0``, ``W = 1/(2a)`` for ``x' = -a x``, the discrete series
  ``sum (A')^k C' C A^k`` summed until its terms vanish, and the Lyapunov equation's residual;
- bad inputs: the message of each error names the matrix and the problem.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from symdyn import (
    ModelError,
    NonFiniteError,
    ShapeError,
    SymbolicMatrixError,
    discretize,
    discretize_linearization,
    discretize_symbolic,
    linearize,
    linearize_symbolic,
    load_model,
)
from symdyn.interop.control.estimator import Observability, dlqe, observability

EPS = np.finfo(float).eps
DT = 0.1
# the acceptance tolerance; the two solvers agree to about 1e-14 here (measured)
GAIN_RTOL = 1e-10


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.asarray(a) - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def rest():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return linearize(load_model("double_integrator"), "rest")


@pytest.fixture(scope="module")
def zoh(rest):
    return discretize_linearization(rest, DT)  # m = 1: Ad = [[1, dt], [0, 1]], Bd = [dt^2/2, dt]


@pytest.fixture(scope="module")
def random4():
    """An unstable 4-state system (spectral radius 1.2), two noises, two measurements."""
    rng = np.random.default_rng(16)
    A = rng.normal(size=(4, 4))
    A *= 1.2 / np.abs(np.linalg.eigvals(A)).max()
    G, C = rng.normal(size=(4, 2)), rng.normal(size=(2, 4))
    M, N = rng.normal(size=(2, 2)), rng.normal(size=(2, 2))
    return A, G, C, M @ M.T, N @ N.T + np.eye(2)


def scipy_reference(A, G, C, QN, RN):
    noise = G @ QN @ G.T
    P = scipy.linalg.solve_discrete_are(A.T, C.T, (noise + noise.T) / 2, RN)
    return A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + RN), P


# ------------------------------------------------------------------------------ the gain


@pytest.mark.parametrize("sigma_w, sigma_v", [(2.0, 0.5), (30.0, 0.1)])
def test_double_integrator_gain_is_the_alpha_beta_filter(zoh, sigma_w, sigma_v):
    C, QN, RN = np.array([[1.0, 0.0]]), [[sigma_w**2]], [[sigma_v**2]]
    L, P, E = dlqe(zoh, zoh.Bd, C, QN, RN)
    # closed form: tracking index lam, update gain M = [alpha, beta / dt], and L = Ad M
    lam = sigma_w * DT**2 / sigma_v
    r = np.sqrt(lam**2 + 8 * lam)
    alpha = -(lam**2 + 8 * lam - (lam + 4) * r) / 8
    beta = (lam**2 + 4 * lam - lam * r) / 4
    assert rel(L, zoh.Ad @ np.array([[alpha], [beta / DT]])) < GAIN_RTOL
    L_ref, P_ref = scipy_reference(zoh.Ad, zoh.Bd, C, np.array(QN), np.array(RN))
    assert rel(L, L_ref) < GAIN_RTOL and rel(P, P_ref) < GAIN_RTOL
    L_c, P_c, E_c = control.dlqe(zoh.Ad, zoh.Bd, C, QN, RN)
    assert rel(L, L_c) < GAIN_RTOL and rel(P, P_c) < GAIN_RTOL
    assert rel(np.sort_complex(E), np.sort_complex(E_c)) < GAIN_RTOL


def test_random_system_gain_matches_control_scipy_and_the_riccati_recursion(random4):
    A, G, C, QN, RN = random4
    L, P, E = dlqe(A, G, C, QN, RN)
    L_ref, P_ref = scipy_reference(A, G, C, QN, RN)
    assert rel(L, L_ref) < GAIN_RTOL and rel(P, P_ref) < GAIN_RTOL
    # python-control itself refuses this G QN G' (symmetric only to rounding, tested to an
    # absolute eps); with G = I and the symmetrised product it solves the same equation
    noise = G @ QN @ G.T
    L_c, P_c, _ = control.dlqe(A, np.eye(4), C, (noise + noise.T) / 2, RN)
    assert rel(L, L_c) < GAIN_RTOL and rel(P, P_c) < GAIN_RTOL
    # the time-varying filter's a-priori covariance, from P0 = 0, converges to P
    X = np.zeros((4, 4))
    for _ in range(2000):
        S = C @ X @ C.T + RN
        new = A @ X @ A.T - A @ X @ C.T @ np.linalg.solve(S, C @ X @ A.T) + noise
        done = np.linalg.norm(new - X) <= 1e-15 * np.linalg.norm(new)
        X = new
        if done:
            break
    assert done
    # the recursion contracts by max|E|^2 ~ 0.25 a step: stopped at a 1e-15 step, its error
    # is a few ulps times the conditioning of P (measured 5e-15)
    assert rel(P, X) < 1e-12


def test_innovation_form_relations(random4):
    A, G, C, QN, RN = random4
    L, P, E = dlqe(A, G, C, QN, RN)
    S = C @ P @ C.T + RN  # innovation covariance
    M = P @ C.T @ np.linalg.inv(S)  # update (filter-form) gain
    posterior = (np.eye(4) - M @ C) @ P
    # identities of O(1) products with cond(S) < 100: 1e-12 leaves two orders to spare
    assert rel(L, A @ M) < 1e-12  # the predictor gain python-control returns is A M
    assert rel(P, A @ posterior @ A.T + G @ QN @ G.T) < 1e-12  # P is the a-priori covariance
    assert rel(posterior, P - M @ S @ M.T) < 1e-12  # the update removes M S M'
    assert np.all(np.abs(E) < 1)
    assert rel(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - L @ C))) < 1e-12
    assert np.all(np.linalg.eigvalsh((P + P.T) / 2) > 0)


def test_python_control_returns_a_marginal_estimator_that_dlqe_refuses(zoh):
    # no process noise: python-control gives L = 0 and E = [1, 1] without an error
    L_c, _, E_c = control.dlqe(zoh.Ad, np.zeros((2, 1)), [[1.0, 0.0]], [[1.0]], [[1.0]])
    assert np.all(L_c == 0) and np.allclose(np.abs(E_c), 1.0)
    with pytest.raises(ModelError, match=r"no stable estimator .* gets no process noise"):
        dlqe(zoh, np.zeros((2, 1)), [[1.0, 0.0]], [[1.0]], [[1.0]])
    # noise on the position only: the velocity's mode at z = 1 is not driven, and named
    with pytest.raises(ModelError, match=r"eigenvalue 1\+0j \(states v\)"):
        dlqe(zoh, [[1.0], [0.0]], [[1.0, 0.0]], [[1.0]], [[1.0]])


def test_undetectable_modes_are_named(zoh):
    with pytest.raises(
        ModelError,
        match=r"model 'double_integrator': \(A, C\) is not detectable, .*eigenvalue 1\+0j "
        r"\(states x\) and \|z\| >= 1",
    ):
        dlqe(zoh, zoh.Bd, [[0.0, 1.0]], [[1.0]], [[1.0]])
    # arrays: the states by index
    with pytest.raises(ModelError, match=r"^dlqe: \(A, C\) .*\(states x\[0\]\)"):
        dlqe(np.asarray(zoh.Ad), np.eye(2), [0.0, 1.0], np.eye(2), [[1.0]])


def test_a_stable_unobserved_mode_is_detectable():
    # x2 decays (z = 0.5) and is not measured: detectable, so the estimator exists
    A = np.array([[1.0, 0.0], [0.0, 0.5]])
    L, P, E = dlqe(A, np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]])
    # the states are decoupled: x2 gets no gain, and its variance is q / (1 - a^2); entries
    # of order 1 from the Riccati solver, so rounding of a few eps
    assert np.all(np.abs(E) < 1) and L[1, 0] == pytest.approx(0.0, abs=1e-14)
    assert P[1, 1] == pytest.approx(1 / (1 - 0.25), rel=1e-12)
    obs = observability(A, [[1.0, 0.0]], discrete=True)
    assert (obs.observable, obs.detectable) == (False, True)
    assert obs.unobservable_modes == (pytest.approx(0.5),)
    assert obs.unobservable_states == (("x[1]",),)


# ------------------------------------------------------------------------- observability


def test_double_integrator_position_measured_is_observable(rest, zoh):
    continuous = observability(rest, [[1.0, 0.0]])
    assert isinstance(continuous, Observability)
    assert (continuous.rank, continuous.n, continuous.observable) == (2, 2, True)
    assert continuous.matrix.tolist() == [[1.0, 0.0], [0.0, 1.0]]  # [C; C A] by hand
    assert continuous.unobservable_modes == () and continuous.detectable
    assert continuous.gramian is None and "Re >= 0" in continuous.note  # A has 0, 0
    discrete = observability(zoh, [1.0, 0.0])
    assert discrete.discrete and discrete.rank == 2
    assert discrete.matrix.tolist() == [[1.0, 0.0], [1.0, DT]]
    assert discrete.gramian is None and "|z| >= 1" in discrete.note


def test_double_integrator_velocity_only_leaves_the_position_unobservable(rest, zoh):
    for system, mode in [(rest, 0.0), (zoh, 1.0)]:
        obs = observability(system, [[0.0, 1.0]])
        assert (obs.rank, obs.observable, obs.detectable) == (1, False, False)
        assert obs.unobservable_modes == (pytest.approx(mode),)
        assert obs.unobservable_states == (("x",),)
    arrays = observability(np.asarray(zoh.Ad), [[0.0, 1.0]], discrete=True)
    assert arrays.unobservable_states == (("x[0]",),) and arrays.state_names == ("x[0]", "x[1]")


def test_rank_survives_the_growth_of_A_powers():
    # a chain of 8 integrators scaled by 1e3, the end measured: O's last block is 1e21 times
    # its first; observable, and the scaled rank test says so
    A = np.diag(np.full(7, 1e3), k=1)
    C = np.zeros((1, 8))
    C[0, 0] = 1.0
    assert observability(A, C).rank == 8
    assert observability(A, C[:, ::-1]).rank == 1  # the other end: only itself seen


def lyapunov_bound(A, W, CtC, *, discrete):
    # a backward-stable solver leaves a residual of a modest multiple (10) of n eps times
    # the size of the terms added up in the equation
    a, w = np.linalg.norm(A, 2), np.linalg.norm(W, 2)
    terms = (a**2 + 1) * w if discrete else 2 * a * w
    return 10 * A.shape[0] * EPS * (terms + np.linalg.norm(CtC, 2))


def test_gramian_of_a_damped_oscillator_closed_form():
    w2, c = 4.0, 0.6  # x'' + c x' + w2 x = 0, position measured
    A, C = np.array([[0.0, 1.0], [-w2, -c]]), np.array([[1.0, 0.0]])
    W = observability(A, C).gramian
    assert W is not None
    b = 1 / (2 * w2)
    closed = np.array([[c * b + 1 / (2 * c), b], [b, b / c]])
    # the closed form's entries are O(1): a few ulps of the Schur solve (measured 2e-16)
    assert rel(W, closed) < 1e-13
    residual = np.linalg.norm(A.T @ W + W @ A + C.T @ C, 2)
    assert residual <= lyapunov_bound(A, W, C.T @ C, discrete=False)
    assert observability([[-3.0]], [[2.0]]).gramian.tolist() == [[pytest.approx(4 / 6)]]


def test_discrete_gramian_is_the_series_and_solves_its_equation(random4):
    _, _, C, _, _ = random4
    rng = np.random.default_rng(7)
    A = rng.normal(size=(4, 4))
    A *= 0.9 / np.abs(np.linalg.eigvals(A)).max()
    obs = observability(A, C, discrete=True)
    W = obs.gramian
    assert W is not None and obs.note == "" and not W.flags.writeable
    series, power = np.zeros((4, 4)), np.eye(4)
    for _ in range(5000):
        term = power.T @ C.T @ C @ power
        series += term
        power = power @ A
        if np.linalg.norm(term) < 1e-18 * np.linalg.norm(series):
            break
    # the series sums ~200 positive terms, each rounded: ~1e-15 relative (measured 1e-15)
    assert rel(W, series) < 1e-12
    residual = np.linalg.norm(A.T @ W @ A - W + C.T @ C, 2)
    assert residual <= lyapunov_bound(A, W, C.T @ C, discrete=True)


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "args, error, message",
    [
        (([[1.0, 0.1]], np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]]), ShapeError,
         r"A must be square"),
        (([1.0, 0.1], np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]]), ShapeError,
         r"A must be a 2-D array"),
        ((np.eye(2), np.eye(3), [[1.0, 0.0]], np.eye(3), [[1.0]]), ShapeError,
         r"G must be a 2-D array of shape \(2, any\), got shape \(3, 3\)"),
        ((np.eye(2), [1.0, 0.0], [[1.0, 0.0]], np.eye(2), [[1.0]]), ShapeError,
         r"G must be a 2-D array"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0, 0.0]], np.eye(2), [[1.0]]), ShapeError,
         r"C must be a 2-D array of shape \(any, 2\), got shape \(1, 3\)"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0]], np.eye(3), [[1.0]]), ShapeError,
         r"QN must have shape \(2, 2\)"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0]], np.eye(2), np.eye(2)), ShapeError,
         r"RN must have shape \(1, 1\)"),
        ((np.eye(2) * 1j, np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]]), ShapeError,
         r"A must be real"),
        (([[np.nan, 0.0], [0.0, 1.0]], np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]]),
         NonFiniteError, r"A holds NaN or infinity"),
        ((np.eye(2), np.eye(2), [[1.0, np.inf]], np.eye(2), [[1.0]]), NonFiniteError,
         r"C holds NaN or infinity"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0]], np.eye(2), [[np.inf]]), NonFiniteError,
         r"RN holds NaN or infinity"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0]], [[1.0, 0.5], [0.0, 1.0]], [[1.0]]), ModelError,
         r"QN must be symmetric"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0]], np.diag([1.0, -1.0]), [[1.0]]), ModelError,
         r"QN must be positive semidefinite; its smallest eigenvalue is -1"),
        ((np.eye(2), np.eye(2), [[1.0, 0.0], [0.0, 1.0]], np.eye(2), np.diag([1.0, 0.0])),
         ModelError, r"RN must be positive definite; its smallest eigenvalue is 0"),
        ((sp.Matrix([[sp.Symbol("a"), 0], [0, 1]]), np.eye(2), [[1.0, 0.0]], np.eye(2),
          [[1.0]]), SymbolicMatrixError, r"A is symbolic \(holds symbols a\)"),
    ],
)  # fmt: skip
def test_bad_arrays_raise_naming_the_problem(args, error, message):
    with pytest.raises(error, match=message):
        dlqe(*args)


def test_bad_systems_raise_naming_the_problem(rest, zoh):
    with pytest.raises(ModelError, match=r"dlqe is discrete-time; discretise"):
        dlqe(rest, np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]])
    dt = sp.Symbol("dt", positive=True)
    exact = discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([[0], [1]]), dt)
    with pytest.raises(SymbolicMatrixError, match=r"symbolic in dt: evaluate it first"):
        dlqe(exact, np.eye(2), [[1.0, 0.0]], np.eye(2), [[1.0]])
    with pytest.raises(ModelError, match=r"a Discretization is discrete-time"):
        observability(zoh, [[1.0, 0.0]], discrete=False)
    with pytest.raises(ModelError, match=r"a Linearization is continuous-time"):
        observability(rest, [[1.0, 0.0]], discrete=True)
    symbolic = linearize_symbolic(load_model("double_integrator"), "rest")
    with pytest.raises(ModelError, match=r"needs a numeric Linearization"):
        observability(symbolic, [[1.0, 0.0]])
    with pytest.raises(ShapeError, match=r"C must be a 2-D array of shape \(any, 2\)"):
        observability(rest, [[1.0, 0.0, 0.0]])
    # a Discretization without names (symdyn.discretize) names its states x1, x2
    plain = discretize([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], DT)
    with pytest.raises(ModelError, match=r"^dlqe: .*\(states x1\)"):
        dlqe(plain, plain.Bd, [[0.0, 1.0]], [[1.0]], [[1.0]])
