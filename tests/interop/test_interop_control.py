"""The hand-off to python-control: to_ss (continuous and discrete), to_nlsys, lqr and dlqr.

References, per test: the Linearization itself (what to_ss must copy exactly); the hover
eigenvalues by hand (A is block triangular: nine zeros and -D/m three times) and numpy's
eigvals; scipy's solve_ivp on the model's own f (model.evaluate), independent of
python-control; the Taylor remainder of the linearisation, O(eps^2), seen as an error ratio of
4 when eps halves; the closed-form circular arc of the kinematic bicycle at constant steering;
the lecture's bicycle linearisation A = [[0, v], [0, 0]], B = [0, v/L]; the Riccati equation
itself and scipy's solve_continuous_are; the PBH test done by hand for the parked bicycle;
for discretisations python-control's own c2d of the continuous system, control.dlqr, the
discrete Riccati equation itself and scipy's solve_discrete_are.
"""

from __future__ import annotations

import subprocess
import sys
import warnings

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy as sp

import symdyn
from symdyn import (
    Input,
    Model,
    ModelError,
    NonEquilibriumWarning,
    ParameterError,
    ShapeError,
    State,
    SymbolicMatrixError,
    discretize,
    discretize_linearization,
    linearize,
    linearize_symbolic,
    load_model,
)
from symdyn.interop.control import OFFSET_INPUT, dlqr, lqr, to_nlsys, to_ss

# solve_ivp and python-control's input_output_response get the same tolerances, so they can
# be compared to 1e-6 with three orders of magnitude to spare.
RTOL, ATOL = 1e-10, 1e-12


@pytest.fixture(scope="module")
def quad():
    return load_model("quadrotor")


@pytest.fixture(scope="module")
def hover(quad):
    return linearize(quad, "hover")


@pytest.fixture(scope="module")
def bicycle():
    return load_model("bicycle")


def straight(bicycle, **params):
    with pytest.warns(NonEquilibriumWarning):
        return linearize(bicycle, "straight", params=params)


def nonlinear(model, x0, u, T, params=None, method="RK45"):
    """Reference: scipy's solve_ivp on model.evaluate at constant input, states (n, len(T))."""
    sol = scipy.integrate.solve_ivp(
        lambda t, x: model.evaluate(x, u, params, t),
        (T[0], T[-1]),
        x0,
        method=method,
        t_eval=T,
        rtol=RTOL,
        atol=ATOL,
    )
    assert sol.success
    return sol.y


def linear(sys_, T, du, dx0):
    """python-control's forced_response at a constant input (exact for such inputs)."""
    U = np.repeat(np.asarray(du, dtype=float)[:, None], len(T), axis=1)
    return np.asarray(control.forced_response(sys_, T, U, dx0).states)


# ------------------------------------------------------------------------------------ to_ss
def test_to_ss_copies_A_B_exactly_with_the_model_names(quad, hover):
    """Reference: the Linearization; C = I and D = 0 by definition (outputs are the states)."""
    sys_ = to_ss(hover)
    assert np.array_equal(sys_.A, hover.A) and np.array_equal(sys_.B, hover.B)
    assert np.array_equal(sys_.C, np.eye(12)) and np.array_equal(sys_.D, np.zeros((12, 4)))
    assert sys_.state_labels == list(quad.state_names)
    assert sys_.input_labels == list(quad.input_names)
    assert sys_.output_labels == list(quad.state_names)
    assert sys_.name == "quadrotor" and sys_.isctime()


def test_to_ss_poles_are_the_hover_eigenvalues(quad, hover):
    """Reference: by hand, A at hover is block triangular with diagonal blocks 0 (positions,
    angles, rates) and -D/m (velocities); and numpy's eigvals of lin.A."""
    D, m = quad.defaults["D"], quad.defaults["m"]
    by_hand = np.sort(np.array([0.0] * 9 + [-D / m] * 3))
    poles = np.sort_complex(to_ss(hover).poles())
    np.testing.assert_allclose(poles, by_hand, rtol=0, atol=1e-12)
    np.testing.assert_allclose(poles, np.sort_complex(np.linalg.eigvals(hover.A)), atol=1e-12)


def test_to_ss_response_matches_the_nonlinear_model_to_second_order(quad, hover):
    """Reference: solve_ivp on model.evaluate. A constant thrust deviation eps (1, 0, 0, 1)
    (climb, roll and pitch at once) over 1 s: the linear response is the first-order term, so
    the difference is the Taylor remainder, O(eps^2) (here g (1 - cos phi) and the like): it
    must shrink by 4 when eps halves, and is ~6 eps relative to the response (measured). The
    integration error (DOP853, rtol 1e-10) is far below it."""
    T = np.linspace(0.0, 1.0, 101)
    sys_ = to_ss(hover)
    errors, sizes = [], []
    for eps in (4e-3, 2e-3):
        du = eps * np.array([1.0, 0.0, 0.0, 1.0])
        x_nl = nonlinear(quad, hover.x0, hover.u0 + du, T, method="DOP853")
        dx_lin = linear(sys_, T, du, np.zeros(12))
        errors.append(np.abs(x_nl - hover.x0[:, None] - dx_lin).max())
        sizes.append(np.abs(dx_lin).max())
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
    assert errors[0] < 0.05 * sizes[0]  # the linear term dominates


def test_to_ss_refuses_a_symbolic_linearization(bicycle):
    lin = linearize_symbolic(bicycle, "straight", warn=False)
    with pytest.raises(ModelError, match=r"symbolic.*linearize\(model"):
        to_ss(lin)
    with pytest.raises(ModelError, match="symbolic"):
        lqr(lin, np.eye(3), np.eye(1))


def test_to_ss_rejects_unknown_outputs(hover):
    with pytest.raises(ModelError, match="outputs must be 'states'"):
        to_ss(hover, outputs="positions")


# ------------------------------------------------------------------------------ offsets
def test_to_ss_refuses_the_bicycle_driving_straight(bicycle):
    """f0 = [v, 0, 0] != 0: python-control's ss would drop it; the message says so and names
    the reduction that works."""
    lin = straight(bicycle, v=2.0)
    np.testing.assert_array_equal(lin.f0, [2.0, 0.0, 0.0])
    with pytest.raises(ModelError, match="not an equilibrium") as info:
        to_ss(lin)
    message = str(info.value)
    assert "f0" in message and "d(x)/dt = 2" in message
    assert "lin.reduce(['y', 'theta'])" in message and "allow_offset=True" in message


def test_to_ss_accepts_the_reduced_bicycle(bicycle):
    """Reference: the lecture's A = [[0, v], [0, 0]], B = [0, v/L]."""
    v, L = 2.0, 1.5
    with pytest.warns(NonEquilibriumWarning):
        lin = linearize(bicycle, "straight", params={"v": v, "L": L}).reduce(["y", "theta"])
    sys_ = to_ss(lin)
    np.testing.assert_array_equal(sys_.A, [[0.0, v], [0.0, 0.0]])
    np.testing.assert_allclose(sys_.B, [[0.0], [v / L]], rtol=1e-15)
    assert sys_.state_labels == ["y", "theta"] and sys_.input_labels == ["delta"]


def test_allow_offset_carries_f0_as_an_input_held_at_one(bicycle):
    """Reference: the exact arc of the kinematic bicycle at constant steering delta = eps,
    theta = w t, x = (v/w) sin(w t), y = (v/w) (1 - cos(w t)), w = v tan(eps) / L. With the
    offset input at 1 the affine model is exact for delta = 0 (x = v t) and otherwise differs
    from the arc by O(eps^2) (x = v t - v w^2 t^3 / 6 + ...): ratio 4 when eps halves."""
    v, L = 2.0, 1.5
    lin = straight(bicycle, v=v, L=L)
    sys_ = to_ss(lin, allow_offset=True)
    assert sys_.input_labels == ["delta", OFFSET_INPUT]
    np.testing.assert_array_equal(sys_.B[:, 1], lin.f0)
    np.testing.assert_array_equal(sys_.B[:, :1], lin.B)
    np.testing.assert_array_equal(sys_.D, np.zeros((3, 2)))
    T = np.linspace(0.0, 2.0, 81)
    dx = linear(sys_, T, [0.0, 1.0], np.zeros(3))
    np.testing.assert_allclose(dx, np.vstack([v * T, 0 * T, 0 * T]), rtol=0, atol=1e-12)
    errors = []
    for eps in (0.02, 0.01):
        w = v * np.tan(eps) / L
        arc = np.vstack([v / w * np.sin(w * T), v / w * (1 - np.cos(w * T)), w * T])
        errors.append(np.abs(linear(sys_, T, [eps, 1.0], np.zeros(3)) - arc).max())
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)


def test_allow_offset_adds_the_column_at_an_equilibrium_too(hover):
    """The shape follows the argument, not the point: a zero column at hover."""
    sys_ = to_ss(hover, allow_offset=True)
    assert sys_.input_labels == ["T1", "T2", "T3", "T4", OFFSET_INPUT]
    np.testing.assert_array_equal(sys_.B[:, 4], hover.f0)
    assert np.abs(sys_.B[:, 4]).max() <= 1e-12


def test_allow_offset_refuses_an_input_with_the_offset_name():
    import sympy as sp

    model = Model("clash", [State("x")], [Input(OFFSET_INPUT)], [], [sp.Symbol(OFFSET_INPUT)])
    with pytest.raises(ModelError, match="rename that input"):
        to_ss(linearize(model, x=[0.0], u=[0.0]), allow_offset=True)


# ---------------------------------------------------------------------------- to_nlsys
def perturbed_hover(quad, params):
    x0, u0 = quad.operating_point_values("hover", params)
    dx = dict.fromkeys(quad.state_names, 0.0)
    dx.update(vz=0.1, phi=0.02, theta=-0.01, r=0.05)
    du = np.array([0.05, -0.02, 0.0, 0.03])
    return x0, u0, np.array([dx[n] for n in quad.state_names]), du


def test_to_nlsys_names_and_params(quad):
    sys_ = to_nlsys(quad, params={"m": 1.2})
    assert sys_.state_labels == list(quad.state_names) == sys_.output_labels
    assert sys_.input_labels == list(quad.input_names)
    assert sys_.name == "quadrotor" and sys_.params == quad.param_values({"m": 1.2})


def test_to_nlsys_response_matches_solve_ivp(quad):
    """Reference: solve_ivp on model.evaluate, same method (RK45) and tolerances, from a
    perturbed hover at m = 1.2 with a differential thrust."""
    params = {"m": 1.2}
    x0, u0, dx, du = perturbed_hover(quad, params)
    T = np.linspace(0.0, 1.0, 51)
    U = np.repeat((u0 + du)[:, None], len(T), axis=1)
    resp = control.input_output_response(
        to_nlsys(quad, params=params), T, U, x0 + dx,
        solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL},
    )  # fmt: skip
    reference = nonlinear(quad, x0 + dx, u0 + du, T, params)
    np.testing.assert_allclose(resp.states, reference, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(resp.outputs, resp.states)


def test_to_nlsys_matches_the_linear_ss_for_tiny_perturbations(quad, hover):
    """Reference: to_ss's forced_response. At eps = 1e-6 the nonlinear deviation equals the
    linear one up to the Taylor remainder, relative size ~ eps (1e-6); 1e-4 leaves room for
    the integration error (atol 1e-12 against a response of ~1e-6)."""
    eps = 1e-6
    _, _, dx, du = perturbed_hover(quad, None)
    dx, du = eps * dx / np.abs(dx).max(), eps * du / np.abs(du).max()
    T = np.linspace(0.0, 1.0, 51)
    U = np.repeat((hover.u0 + du)[:, None], len(T), axis=1)
    resp = control.input_output_response(
        to_nlsys(quad), T, U, hover.x0 + dx, solve_ivp_kwargs={"rtol": RTOL, "atol": 1e-16}
    )
    dx_lin = linear(to_ss(hover), T, du, dx)
    scale = np.abs(dx_lin).max()
    assert np.abs(resp.states - hover.x0[:, None] - dx_lin).max() <= 1e-4 * scale


def test_to_nlsys_checks_params(quad):
    with pytest.raises(ParameterError, match="no parameter 'mass'"):
        to_nlsys(quad, params={"mass": 1.0})
    sys_ = to_nlsys(quad)
    x0, u0 = quad.operating_point_values("hover")
    # python-control's params= of a call reaches the model (and its checks)
    np.testing.assert_array_equal(
        sys_.dynamics(0.0, x0, u0, params={"m": 2.0}), quad.evaluate(x0, u0, {"m": 2.0})
    )
    with pytest.raises(ParameterError, match="must be positive"):
        sys_.dynamics(0.0, x0, u0, params={"m": -1.0})


# --------------------------------------------------------------------------------- LQR
def test_lqr_at_hover_solves_the_riccati_equation(hover):
    """References: the Riccati equation itself (residual), scipy's solve_continuous_are, and
    numpy's eigenvalues of A - B K. (Without slycot, python-control solves the ARE with scipy
    too, so the residual is the independent check; the scipy S pins the solution.)"""
    A, B, Q, R = hover.A, hover.B, np.eye(12), np.eye(4)
    K, S, E = control.lqr(to_ss(hover), Q, R)
    assert K.shape == (4, 12)
    closed = np.linalg.eigvals(A - B @ K)
    assert closed.real.max() < 0
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(closed), atol=1e-9)
    residual = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T) @ S + Q
    assert np.abs(residual).max() <= 1e-8 * np.abs(S).max()
    S_ref = scipy.linalg.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(S, S_ref, rtol=1e-8, atol=1e-8 * np.abs(S_ref).max())
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ S_ref), rtol=1e-8, atol=1e-8)
    K2, S2, E2 = lqr(hover, Q, R)  # symdyn's checked wrapper gives the same numbers
    np.testing.assert_array_equal(K2, K)
    np.testing.assert_array_equal(S2, S)


def test_lqr_refuses_an_unstabilizable_pair(bicycle):
    """Reference: a parked bicycle (v = 0) has A = 0, B = 0, so by the PBH test no input
    reaches any state (rank [A - 0 I, B] = 0)."""
    lin = linearize(bicycle, "straight", params={"v": 0.0})
    assert not lin.A.any() and not lin.B.any()
    with pytest.raises(ModelError, match=r"not stabilizable.*states x, y, theta"):
        lqr(lin, np.eye(3), np.eye(1))


def test_lqr_refuses_a_non_equilibrium_point(bicycle):
    with pytest.raises(ModelError, match="not an equilibrium"):
        lqr(straight(bicycle), np.eye(3), np.eye(1))


def test_lqr_checks_the_weights(hover):
    with pytest.raises(ShapeError, match=r"Q must have shape \(12, 12\)"):
        lqr(hover, np.eye(3), np.eye(4))
    with pytest.raises(ModelError, match="R must be positive definite"):
        lqr(hover, np.eye(12), -np.eye(4))
    with pytest.raises(ModelError, match="Q must be symmetric"):
        lqr(hover, np.eye(12) + np.triu(np.ones((12, 12)), 1), np.eye(4))
    # python-control returns K = 0 and the open-loop poles here, without an error
    with pytest.raises(ModelError, match="not seen by Q"):
        lqr(hover, np.zeros((12, 12)), np.eye(4))


# ------------------------------------------------------------------- discrete: to_ss
# python-control's c2d names of symdyn's methods; both call scipy's cont2discrete or the same
# formulas, so Ad and Bd agree to round-off (1e-13 relative leaves a hundredfold margin).
C2D = {"zoh": "zoh", "foh": "foh", "tustin": "tustin", "euler": "euler",
       "backward-euler": "backward_diff"}  # fmt: skip
DT = 0.01


@pytest.mark.parametrize("method", list(C2D))
def test_discrete_to_ss_is_c2d_of_the_continuous_system(hover, method):
    """Reference: control.c2d(to_ss(lin), dt) for Ad and Bd. The outputs are the state itself
    (C = I); D = 0, except first-order hold, whose state is xi = x - Bd1 u so that D = Bd1, as
    c2d's Dd = D + C Gamma2. (For tustin and backward Euler, c2d pairs the same Ad, Bd with
    the output of another state, see Discretization's notes: only Ad, Bd are compared.)"""
    d = discretize_linearization(hover, DT, method)
    sys_ = to_ss(d)
    ref = control.c2d(to_ss(hover), DT, C2D[method])
    assert sys_.dt == DT and sys_.isdtime(strict=True)
    assert sys_.name == "quadrotor"
    assert sys_.state_labels == sys_.output_labels == list(hover.state_names)
    assert sys_.input_labels == list(hover.input_names)
    scale = np.abs(ref.A).max() + np.abs(ref.B).max()
    np.testing.assert_allclose(sys_.A, ref.A, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(sys_.B, ref.B, rtol=0, atol=1e-13 * scale)
    np.testing.assert_array_equal(sys_.C, np.eye(12))
    if method in ("zoh", "foh", "euler"):  # the same output equation as c2d
        np.testing.assert_allclose(sys_.C, ref.C, rtol=0, atol=1e-13)
        np.testing.assert_allclose(sys_.D, ref.D, rtol=0, atol=1e-13 * scale)
    else:
        np.testing.assert_array_equal(sys_.D, np.zeros((12, 4)))


def test_discrete_to_ss_of_plain_matrices_has_python_controls_names():
    """Reference: the lecture's double integrator, Ad = [[1, dt], [0, 1]], Bd = [dt^2/2, dt]."""
    sys_ = to_ss(discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1))
    assert sys_.dt == 0.1 and sys_.nstates == 2 and sys_.ninputs == 1
    # scipy's Pade approximant of a nilpotent matrix: a few roundings (measured <= 1 ulp);
    # 1e-14 (~45 ulps) holds for any BLAS
    np.testing.assert_allclose(sys_.B, [[0.005], [0.1]], rtol=1e-14)


def test_discrete_to_ss_refuses_the_offset_unless_carried(bicycle):
    """The bicycle driving straight: the offset x_{k+1} = x_k + v dt is refused as in the
    continuous to_ss; with allow_offset it is the input f0_offset held at 1, and then the whole
    system is c2d of the continuous to_ss(lin, allow_offset=True) (the offset discretised as an
    input held at 1, which is how discretize_linearization defines it)."""
    lin = straight(bicycle, v=2.0)
    d = discretize_linearization(lin, 0.5)
    np.testing.assert_allclose(d.offset, [1.0, 0.0, 0.0], rtol=1e-14)  # as above: ~45 ulps
    with pytest.raises(ModelError, match="not an equilibrium") as info:
        to_ss(d)
    assert "allow_offset=True" in str(info.value)
    sys_ = to_ss(d, allow_offset=True)
    assert sys_.input_labels == ["delta", OFFSET_INPUT] and sys_.dt == 0.5
    np.testing.assert_array_equal(sys_.B[:, 1], d.offset)
    ref = control.c2d(to_ss(lin, allow_offset=True), 0.5, "zoh")
    np.testing.assert_allclose(sys_.A, ref.A, rtol=0, atol=1e-14)
    np.testing.assert_allclose(sys_.B, ref.B, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(sys_.D, np.zeros((3, 2)))
    at_rest = to_ss(discretize_linearization(linearize(bicycle, "straight", params={"v": 0.0}),
                                             0.5), allow_offset=True)  # fmt: skip
    assert at_rest.input_labels == ["delta", OFFSET_INPUT]  # the shape follows the argument
    np.testing.assert_array_equal(at_rest.B[:, 1], 0.0)


def test_discrete_to_ss_asks_to_evaluate_a_symbolic_discretization():
    """Reference: c2d of the numeric linearisation at the same values (m = 2, dt = 0.1)."""
    model = load_model("double_integrator")
    d = discretize_linearization(linearize_symbolic(model, "rest"), sp.Symbol("dt", positive=True))
    with pytest.raises(SymbolicMatrixError, match=r"evaluate\(") as info:
        to_ss(d)
    assert "dt" in str(info.value) and "m" in str(info.value)
    with pytest.raises(SymbolicMatrixError, match="evaluate"):
        dlqr(d, np.eye(2), np.eye(1))
    sys_ = to_ss(d.evaluate({"m": 2.0, "dt": 0.1}))
    ref = control.c2d(to_ss(linearize(model, "rest", params={"m": 2.0})), 0.1)
    assert sys_.dt == 0.1 and sys_.state_labels == ["x", "v"] and sys_.input_labels == ["u"]
    # the exact closed form evaluated against scipy's Pade expm: a few ulps apart; 1e-14 (~45)
    np.testing.assert_allclose(sys_.A, ref.A, rtol=1e-14)
    np.testing.assert_allclose(sys_.B, ref.B, rtol=1e-14)


def test_discrete_to_ss_of_the_hover_is_c2d_zoh_with_names_and_dt(hover):
    """Reference: python-control's own control.c2d(to_ss(lin), dt, "zoh"), names included.
    c2d takes scipy's expm of the augmented matrix [[A, B], [0, 0]] dt; symdyn takes its own
    exponential (decided by the block structure, here polynomial: A is nilpotent apart from the
    drag terms), so the two agree to round-off, not bit for bit: 1e-12 of the largest entry
    leaves a thousandfold margin over the ~1e-15 seen. control.dlqr on the StateSpace itself
    then gives symdyn.dlqr's gain (the same matrices, so the same numbers)."""
    dt = 0.02
    d = discretize_linearization(hover, dt, "zoh")
    sys_ = to_ss(d)
    ref = control.c2d(to_ss(hover), dt, "zoh")
    assert sys_.isdtime(strict=True) and sys_.dt == ref.dt == dt
    assert sys_.state_labels == ref.state_labels == list(hover.state_names)
    assert sys_.input_labels == ref.input_labels == list(hover.input_names)
    assert sys_.output_labels == ref.output_labels
    for ours, theirs in ((sys_.A, ref.A), (sys_.B, ref.B), (sys_.C, ref.C), (sys_.D, ref.D)):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12 * max(1.0, abs(theirs).max()))
    Q, R = np.eye(12), 0.1 * np.eye(4)
    K, S, _ = symdyn.dlqr(d, Q, R)
    K_ref, S_ref, _ = control.dlqr(sys_, Q, R)
    np.testing.assert_array_equal(K, K_ref)
    np.testing.assert_array_equal(S, S_ref)


def test_discrete_to_ss_takes_the_discretizations_own_names(hover):
    """A Discretization's names (:attr:`Discretization.state_names`) go to the StateSpace:
    its linearisation's, else x1.., u1.. as its own printout names them."""
    d = discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1)
    assert d.state_names == ("x1", "x2") and d.input_names == ("u1",)
    bare = to_ss(d)
    assert bare.state_labels == bare.output_labels == ["x1", "x2"]
    assert bare.input_labels == ["u1"]
    named = to_ss(discretize_linearization(hover, DT))
    assert named.state_labels == list(hover.state_names)
    assert named.input_labels == list(hover.input_names)


# ------------------------------------------------------------------------------ dlqr
def test_dlqr_at_hover_solves_the_discrete_riccati_equation(hover):
    """References: control.dlqr, scipy's solve_discrete_are, the Riccati residual itself, and
    numpy's eigenvalues of Ad - Bd K (inside the unit circle)."""
    d = discretize_linearization(hover, DT)
    Ad, Bd, Q, R = np.asarray(d.Ad), np.asarray(d.Bd), np.eye(12), np.eye(4)
    K, S, E = dlqr(d, Q, R)
    K_ref, S_ref, _ = control.dlqr(Ad, Bd, Q, R)
    np.testing.assert_array_equal(K, K_ref)  # the checked wrapper, the same numbers
    S_scipy = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    # the ARE solvers agree to ~1e-8 of |S| here (S ~ 1e4: Ad has eigenvalues at 1)
    np.testing.assert_allclose(S, S_scipy, rtol=0, atol=1e-8 * np.abs(S_scipy).max())
    G = R + Bd.T @ S @ Bd
    residual = Ad.T @ S @ Ad - S - Ad.T @ S @ Bd @ np.linalg.solve(G, Bd.T @ S @ Ad) + Q
    assert np.abs(residual).max() <= 1e-8 * np.abs(S).max()
    np.testing.assert_allclose(K, np.linalg.solve(G, Bd.T @ S @ Ad), rtol=0,
                               atol=1e-8 * np.abs(K).max())  # fmt: skip
    closed = np.linalg.eigvals(Ad - Bd @ K)
    assert np.abs(closed).max() < 1.0
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(closed), atol=1e-9)
    assert symdyn.dlqr is dlqr


def test_dlqr_refuses_what_lqr_refuses(bicycle, hover):
    with pytest.raises(ModelError, match="not an equilibrium"):
        dlqr(discretize_linearization(straight(bicycle), DT), np.eye(3), np.eye(1))
    # a parked bicycle: Ad = I, Bd = 0, no input reaches any state (PBH at z = 1)
    parked = discretize_linearization(linearize(bicycle, "straight", params={"v": 0.0}), DT)
    with pytest.raises(ModelError, match=r"not stabilizable.*states x, y, theta"):
        dlqr(parked, np.eye(3), np.eye(1))
    d = discretize_linearization(hover, DT)
    with pytest.raises(ShapeError, match=r"Q must have shape \(12, 12\)"):
        dlqr(d, np.eye(3), np.eye(4))
    with pytest.raises(ModelError, match="R must be positive definite"):
        dlqr(d, np.eye(12), -np.eye(4))
    with pytest.raises(ModelError, match="not seen by Q"):
        dlqr(d, np.zeros((12, 12)), np.eye(4))
    with pytest.raises(ModelError, match="first-order hold"):
        dlqr(discretize_linearization(hover, DT, "foh"), np.eye(12), np.eye(4))


# ----------------------------------------------------------------------------- imports
def test_symdyn_does_not_import_python_control():
    code = (
        "import sys, symdyn, symdyn.interop, symdyn.interop.control; "
        "assert 'control' not in sys.modules, 'python-control imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_no_warning_at_an_equilibrium(hover):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        to_ss(hover)
