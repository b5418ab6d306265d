"""Physics checks of the quadrotor model and of the generic 6-DOF rigid body.

Every test states where its reference comes from: a closed form written out in the test
(from the conventions of ``models/quadrotor.py`` and the docstrings of ``symdyn``), a
conservation law of the exact dynamics (energy and inertial angular momentum of a torque-free
body), or an independent numerical method (``scipy.integrate.solve_ivp``, central finite
differences). No expected value is copied from the library's own output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import symdyn
from symdyn import ParameterError

# ---------------------------------------------------------------------------- helpers

ROTOR_THRUSTS = ("T1", "T2", "T3", "T4")


@pytest.fixture(scope="module")
def plus():
    return symdyn.load_model("quadrotor")


@pytest.fixture(scope="module")
def xlayout():
    return symdyn.load_model("quadrotor", layout="x")


def _sym(model, *names):
    return [model.symbol(n) for n in names]


def _is_zero(expr) -> bool:
    return sp.simplify(expr) == 0


def _closed_form_dcm(phi, theta, psi) -> np.ndarray:
    """Inertial-to-body DCM of the 3-2-1 sequence, written out here from the elementary frame
    rotations (independent of ``symdyn.dcm_321``)."""
    c, s = np.cos, np.sin
    r1 = np.array([[1, 0, 0], [0, c(phi), s(phi)], [0, -s(phi), c(phi)]])
    r2 = np.array([[c(theta), 0, -s(theta)], [0, 1, 0], [s(theta), 0, c(theta)]])
    r3 = np.array([[c(psi), s(psi), 0], [-s(psi), c(psi), 0], [0, 0, 1]])
    return r1 @ r2 @ r3


_PHI, _THETA, _PSI = sp.symbols("phi theta psi")
#: ``symdyn.dcm_321`` made numeric once (evaluating the sympy matrix per sample is slow).
_DCM_321 = sp.lambdify((_PHI, _THETA, _PSI), symdyn.dcm_321(_PHI, _THETA, _PSI), "numpy")


def _numeric_rhs(model, params=None, inputs=None):
    """``f`` at the given parameter values (and inputs), lambdified in the states only.

    ``model.evaluate`` checks shapes, finiteness and singularities on every call; the
    integrations here call the bare lambdified ``f`` instead, and the tests spot-check it
    against ``model.evaluate`` along the trajectory."""
    f = model.f_with_params(params)
    if inputs is not None:
        f = f.xreplace({model.symbol(k): sp.Float(v) for k, v in inputs.items()})
    fn = sp.lambdify([list(model.x)], list(f), modules="numpy", cse=True)
    return lambda t, x: np.asarray(fn(x), dtype=float)


def _torque_free_invariants(sol, inertia: np.ndarray):
    """Rotational kinetic energy ``w^T I w / 2`` and inertial angular momentum
    ``H_I = C_BI^T I w`` along a trajectory of the 12 rigid-body states."""
    w = sol.y[9:12]
    energy = 0.5 * np.einsum("it,ij,jt->t", w, inertia, w)
    h_inertial = np.array(
        [
            np.asarray(_DCM_321(*sol.y[6:9, k]), dtype=float).T @ inertia @ w[:, k]
            for k in range(w.shape[1])
        ]
    )
    return energy, h_inertial


def _integrate(rhs, x0, t_end, n_samples=1001):
    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=np.linspace(0.0, t_end, n_samples),
    )
    assert sol.success, sol.message
    return sol


def test_lambdified_dcm_matches_closed_form():
    """Reference: the 3-2-1 DCM written out from R1, R2, R3 in this file; the conservation
    tests below read the attitude through ``symdyn.dcm_321``."""
    eps = np.finfo(float).eps
    # Both sides use the same np.sin/np.cos values, so only their arithmetic differs: each
    # entry (<= 1) is a sum of at most two products of three factors, rounded at most 4
    # times on each side (the BLAS behind @ may fuse some with FMA): <= 8 eps in all;
    # measured <= 1 eps over 3000 random angles.
    same_trig = 8 * eps
    # Here the error of sin and cos themselves enters (sin^2 + cos^2 = 1 only to their
    # accuracy): <= 2 eps measured with glibc's (< 1 ulp); NumPy's vector loops on AVX-512
    # (SVML) are allowed 4 ulps, and sin/cos off by up to 4 ulps gave up to 14 eps
    # (emulated). 32 eps covers any of them; a wrong rotation is off by O(1).
    trig_error = 32 * eps
    for angles in [(0.3, -0.2, 1.0), (-1.1, 0.7, -2.5), (0.0, 0.0, 0.0)]:
        c = np.asarray(_DCM_321(*angles), dtype=float)
        np.testing.assert_allclose(c, _closed_form_dcm(*angles), rtol=0, atol=same_trig)
        np.testing.assert_allclose(c @ c.T, np.eye(3), rtol=0, atol=trig_error)
        assert np.linalg.det(c) == pytest.approx(1.0, abs=trig_error)


# ---------------------------------------------------------------------------- 1. hover


@pytest.mark.parametrize("fixture", ["plus", "xlayout"])
def test_hover_is_an_exact_equilibrium(fixture, request):
    """Reference: equilibrium condition f(x0, u0) = 0, checked symbolically in the parameters,
    and the closed-form hover thrust m g / 4 per rotor (weight shared by four equal rotors)."""
    model = request.getfixturevalue(fixture)
    op = model.operating_point("hover")
    m, g = _sym(model, "m", "g")
    for name in ROTOR_THRUSTS:
        assert _is_zero(op.u[name] - m * g / 4), (name, op.u[name])
    assert all(op.x[n] == 0 for n in model.state_names)
    subs = {model.symbol(k): v for k, v in {**op.x, **op.u}.items()}
    residual = model.f.xreplace(subs)
    assert all(_is_zero(e) for e in residual), residual.T


@pytest.mark.parametrize("fixture", ["plus", "xlayout"])
def test_hover_is_a_numeric_equilibrium(fixture, request):
    """Reference: f(x0, u0) = 0 at the default parameter values, and u0 = m g / 4 computed
    here from the default m and g."""
    model = request.getfixturevalue(fixture)
    x0, u0 = model.operating_point_values("hover")
    d = model.defaults
    np.testing.assert_allclose(u0, np.full(4, d["m"] * d["g"] / 4), rtol=1e-15)
    np.testing.assert_allclose(model.evaluate(x0, u0), np.zeros(12), rtol=0, atol=1e-12)
    # also with other parameter values (the hover point is an expression of them)
    params = {"m": 1.7, "g": 3.71}
    x0, u0 = model.operating_point_values("hover", params)
    np.testing.assert_allclose(u0, np.full(4, 1.7 * 3.71 / 4), rtol=1e-15)
    np.testing.assert_allclose(model.evaluate(x0, u0, params), np.zeros(12), atol=1e-12)


# ---------------------------------------------------------------------------- 2. free fall


@pytest.mark.parametrize("fixture", ["plus", "xlayout"])
def test_free_fall_symbolic(fixture, request):
    """Reference: with no thrust and no velocity (so no drag) only gravity acts, at the centre
    of mass: v' = g e_D = (0, 0, g) for every attitude and every body rate (closed form)."""
    model = request.getfixturevalue(fixture)
    subs = {model.symbol(n): 0 for n in (*ROTOR_THRUSTS, "vx", "vy", "vz")}
    accel = model.f[3:6, :].xreplace(subs)
    expected = sp.Matrix([0, 0, model.symbol("g")])
    assert all(_is_zero(a - e) for a, e in zip(accel, expected)), accel.T
    # before the substitution the accelerations do depend on the attitude (through C_BI^T)
    assert {model.symbol(n) for n in ("phi", "theta", "psi")} <= model.f[3:6, :].free_symbols


def test_free_fall_numeric(plus):
    """Reference: v' = (0, 0, g) with g the model's default value, at an arbitrary attitude
    and nonzero body rates (closed form)."""
    x = dict.fromkeys(plus.state_names, 0.0)
    x.update(x=1.0, y=-2.0, z=-30.0, phi=0.3, theta=-0.2, psi=1.0, p=0.5, q=-1.5, r=2.0)
    out = plus.evaluate(x, np.zeros(4))
    np.testing.assert_allclose(out[3:6], [0.0, 0.0, plus.defaults["g"]], rtol=0, atol=1e-15)
    # and with gravity overridden
    out = plus.evaluate(x, np.zeros(4), params={"g": 1.62})
    np.testing.assert_allclose(out[3:6], [0.0, 0.0, 1.62], rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------- 3. torque-free spin

_INERTIA_NAMES = ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz")
_INERTIA_VALUES = (0.02, 0.03, 0.04, 0.001, -0.002, 0.0015)


@pytest.fixture(scope="module")
def free_body():
    """A torque-free rigid body with a full inertia tensor, assembled from the core."""
    m = sp.Symbol("m")
    inertia = symdyn.inertia_tensor(*sp.symbols(_INERTIA_NAMES))
    body = symdyn.RigidBody(m, inertia)
    eom = symdyn.rigid_body_6dof(body, [])
    params = [symdyn.Parameter("m", 2.0, "kg", positive=True)] + [
        symdyn.Parameter(n, v, "kg m^2", positive=n in ("Ixx", "Iyy", "Izz"))
        for n, v in zip(_INERTIA_NAMES, _INERTIA_VALUES)
    ]
    model = symdyn.Model(
        "free_body",
        eom.states,
        eom.inputs,
        params,
        eom.f,
        constraints=eom.constraints,
        singularities=eom.singularities,
    )
    return body, model


def test_full_inertia_tensor_is_physical(free_body):
    """Reference: a physical inertia tensor is symmetric positive definite and its principal
    moments obey I1 + I2 >= I3 (numpy eigenvalues); the model's constraint must agree and
    reject a tensor that is not."""
    _, model = free_body
    tensor = np.array(symdyn.inertia_tensor(*_INERTIA_VALUES), dtype=float)
    assert np.count_nonzero(tensor - np.diag(np.diag(tensor))) == 6  # full, not diagonal
    np.testing.assert_array_equal(tensor, tensor.T)
    eig = np.linalg.eigvalsh(tensor)
    assert eig.min() > 0.0
    assert eig[0] + eig[1] >= eig[2]
    model.param_values()  # the defaults pass the declared constraints
    with pytest.raises(ParameterError, match="positive definite"):
        model.param_values({"Ixy": 0.05})
    with pytest.raises(ParameterError, match="triangle"):
        model.param_values({"Ixx": 0.01, "Iyy": 0.01, "Izz": 0.05})


def test_full_inertia_euler_equation_symbolic(free_body):
    """Reference: Euler's equation I w' + w x (I w) = 0 for a torque-free body (closed form,
    symbolic in all six inertia components); translation is unforced, v' = 0."""
    body, model = free_body
    w = sp.Matrix(model.x[9:12])
    wdot = model.f[9:12, :]
    inertia = symdyn.inertia_tensor(*_sym(model, *_INERTIA_NAMES))
    residual = inertia * wdot + w.cross(inertia * w)
    assert all(_is_zero(e) for e in residual)
    assert list(model.f[3:6, :]) == [0, 0, 0]


def test_torque_free_spin_full_inertia_conserves_energy_and_momentum(free_body):
    """Reference: conservation laws of a torque-free rigid body, integrated with scipy
    (DOP853, rtol = atol = 1e-12): rotational kinetic energy w^T I w / 2 and the inertial
    angular momentum C_BI^T I w are constant. Spin mostly about the principal axis of largest
    inertia (a stable spin), so the 3-2-1 pitch stays far from gimbal lock."""
    _, model = free_body
    inertia = np.array(symdyn.inertia_tensor(*_INERTIA_VALUES), dtype=float)
    _, vectors = np.linalg.eigh(inertia)
    major = vectors[:, 2] * np.sign(vectors[2, 2])
    x0 = np.zeros(12)
    x0[0:6] = [1.0, 2.0, 3.0, 0.1, -0.2, 0.3]
    x0[6:9] = [0.05, -0.1, 0.2]
    x0[9:12] = 5.0 * major + np.array([0.3, -0.2, 0.1])

    rhs = _numeric_rhs(model)
    t_end = 50.0
    sol = _integrate(rhs, x0, t_end)
    # the lambdified rhs is the model's f: spot-check against evaluate along the trajectory
    for k in (0, 250, 500, 1000):
        xk = sol.y[:, k]
        np.testing.assert_allclose(rhs(0.0, xk), model.evaluate(xk), rtol=1e-13, atol=1e-13)

    assert np.max(np.abs(sol.y[7])) < 1.2  # far from theta = +-pi/2
    energy, h_inertial = _torque_free_invariants(sol, inertia)
    h_norm = np.linalg.norm(h_inertial[0])
    energy_err = np.max(np.abs(energy - energy[0])) / energy[0]
    h_err = np.max(np.abs(h_inertial - h_inertial[0])) / h_norm
    print(f"\nfull-inertia torque-free spin, {t_end:g} s: relative energy error {energy_err:.2e}, "
          f"relative |H_I| componentwise error {h_err:.2e}, "
          f"max |theta| {np.max(np.abs(sol.y[7])):.3f} rad")  # fmt: skip
    assert energy_err < 1e-9
    assert h_err < 1e-9
    # the motion is a real nutation, not a steady spin about a body axis
    assert np.ptp(sol.y[9]) > 0.1 and np.ptp(sol.y[10]) > 0.1
    # the attitude really moves: H_I is constant although the body rotates many times
    assert abs(sol.y[8, -1] - sol.y[8, 0]) > 50.0
    # unforced translation: straight line at constant velocity (closed form)
    np.testing.assert_allclose(sol.y[3:6, -1], x0[3:6], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sol.y[0:3, -1], x0[0:3] + t_end * x0[3:6], rtol=1e-10)


def test_torque_free_spin_quadrotor_conserves_energy_and_momentum(plus):
    """Reference: the quadrotor with D = 0 and T = 0 is a free rigid body in uniform gravity,
    which acts at the centre of mass and exerts no torque: w^T I w / 2 and C_BI^T I w are
    conserved (scipy DOP853 integration), and the centre of mass falls on the parabola
    r(t) = r0 + v0 t + g t^2 e_D / 2 (closed form)."""
    params = {"D": 0.0, "Ix": 0.01, "Iy": 0.015, "Iz": 0.02}
    inertia = np.diag([params["Ix"], params["Iy"], params["Iz"]])
    g = plus.defaults["g"]
    x0 = np.array([0.0, 0.0, -10.0, 1.0, -0.5, -3.0, 0.1, -0.05, 0.4, 0.3, -0.2, 5.0])
    u0 = np.zeros(4)
    rhs = _numeric_rhs(plus, params, inputs=dict.fromkeys(ROTOR_THRUSTS, 0.0))
    t_end = 50.0
    sol = _integrate(rhs, x0, t_end)
    for k in (0, 250, 500, 1000):
        xk = sol.y[:, k]
        np.testing.assert_allclose(rhs(0.0, xk), plus.evaluate(xk, u0, params), rtol=1e-13,
                                   atol=1e-13)  # fmt: skip

    assert np.max(np.abs(sol.y[7])) < 1.2
    energy, h_inertial = _torque_free_invariants(sol, inertia)
    h_norm = np.linalg.norm(h_inertial[0])
    energy_err = np.max(np.abs(energy - energy[0])) / energy[0]
    h_err = np.max(np.abs(h_inertial - h_inertial[0])) / h_norm
    print(f"\nquadrotor torque-free spin (D=0, T=0), {t_end:g} s: relative energy error "
          f"{energy_err:.2e}, relative |H_I| componentwise error {h_err:.2e}, "
          f"max |theta| {np.max(np.abs(sol.y[7])):.3f} rad")  # fmt: skip
    assert energy_err < 1e-9
    assert h_err < 1e-9
    # the motion is not trivially a spin about a body axis: the rates vary
    assert np.ptp(sol.y[9]) > 0.1 and np.ptp(sol.y[10]) > 0.1
    # translation: ballistic, independent of the tumbling
    t = sol.t
    expected_v = x0[3:6, None] + np.outer([0.0, 0.0, g], t)
    expected_r = x0[0:3, None] + np.outer(x0[3:6], t) + 0.5 * np.outer([0.0, 0.0, g], t**2)
    np.testing.assert_allclose(sol.y[3:6], expected_v, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(sol.y[0:3], expected_r, rtol=1e-11, atol=1e-8)


# ---------------------------------------------------------------------------- 4. tilted rotors


def _level_at_rest(model, thrust):
    subs = {model.symbol(n): 0 for n in model.state_names}
    subs.update({model.symbol(n): thrust for n in ROTOR_THRUSTS})
    return model.f.xreplace(subs)


def test_uniform_pitch_tilt_force_symbolic():
    """Reference: closed form of the body force of four rotors pitched by beta with equal
    thrust T: sum of -T R_{R,B} z_R = 4 T (-sin beta, 0, -cos beta), with
    R_{R,B} = (R1(0) R2(beta))^T; at level attitude v' = g e_D + F_B / m."""
    beta = sp.Rational(1, 10)  # 0.1 rad, exact
    model = symdyn.load_model("quadrotor", tilt=(0, beta))
    T = sp.Symbol("T", positive=True)
    m, g = _sym(model, "m", "g")
    f = _level_at_rest(model, T)
    expected = [-4 * T * sp.sin(beta) / m, 0, g - 4 * T * sp.cos(beta) / m]
    assert all(_is_zero(a - e) for a, e in zip(f[3:6, :], expected)), f[3:6, :].T
    # equal thrusts on a symmetric layout: still no moment (the tilt is uniform)
    assert all(_is_zero(e) for e in f[9:12, :]), f[9:12, :].T


def test_uniform_pitch_tilt_force_general_attitude():
    """Reference: v' = g e_D + C_BI^T F_B / m with the constant body force
    F_B = 4 T (-sin beta, 0, -cos beta) and C_BI = R1(phi) R2(theta) R3(psi) written out here."""
    beta = sp.Rational(1, 10)
    model = symdyn.load_model("quadrotor", tilt=(0, beta))
    T = sp.Symbol("T", positive=True)
    phi, theta, psi = _sym(model, "phi", "theta", "psi")
    m, g, D = _sym(model, "m", "g", "D")
    c, s = sp.cos, sp.sin
    r1 = sp.Matrix([[1, 0, 0], [0, c(phi), s(phi)], [0, -s(phi), c(phi)]])
    r2 = sp.Matrix([[c(theta), 0, -s(theta)], [0, 1, 0], [s(theta), 0, c(theta)]])
    r3 = sp.Matrix([[c(psi), s(psi), 0], [-s(psi), c(psi), 0], [0, 0, 1]])
    force_body = 4 * T * sp.Matrix([-s(beta), 0, -c(beta)])
    v = sp.Matrix(_sym(model, "vx", "vy", "vz"))
    expected = sp.Matrix([0, 0, g]) + ((r1 * r2 * r3).T * force_body - D * v) / m
    f = model.f.xreplace({model.symbol(n): T for n in ROTOR_THRUSTS})
    assert all(_is_zero(a - e) for a, e in zip(f[3:6, :], expected))


def test_uniform_pitch_tilt_force_numeric():
    """Reference: vx' = -4 T sin(beta) / m, vy' = 0, vz' = g - 4 T cos(beta) / m at level
    attitude and rest (closed form, math.sin/cos at the default m and g)."""
    beta, thrust = 0.1, 2.0
    model = symdyn.load_model("quadrotor", tilt=(0, beta))
    d = model.defaults
    out = model.evaluate(np.zeros(12), np.full(4, thrust))
    expected = [-4 * thrust * math.sin(beta) / d["m"], 0.0,
                d["g"] - 4 * thrust * math.cos(beta) / d["m"]]  # fmt: skip
    np.testing.assert_allclose(out[3:6], expected, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(out[9:12], np.zeros(3), atol=1e-13)


def test_uniform_roll_tilt_gives_positive_y_force():
    """Reference: rotor_orientation's docstring: a positive tilt_roll tips the thrust towards
    +y_B; closed form 4 T (0, sin alpha, -cos alpha) for four equal rotors."""
    alpha = sp.Rational(3, 20)
    model = symdyn.load_model("quadrotor", tilt=(alpha, 0))
    T = sp.Symbol("T", positive=True)
    m, g = _sym(model, "m", "g")
    f = _level_at_rest(model, T)
    expected = [0, 4 * T * sp.sin(alpha) / m, g - 4 * T * sp.cos(alpha) / m]
    assert all(_is_zero(a - e) for a, e in zip(f[3:6, :], expected)), f[3:6, :].T
    model_num = symdyn.load_model("quadrotor", tilt=(0.15, 0))
    out = model_num.evaluate(np.zeros(12), np.full(4, 2.0))
    d = model_num.defaults
    assert out[4] == pytest.approx(4 * 2.0 * math.sin(0.15) / d["m"], rel=1e-14)
    assert out[4] > 0.0


@pytest.mark.parametrize("tilt", [(0, 0.1), (0.1, 0), (0.05, -0.1)])
def test_uniform_tilt_has_no_hover(tilt):
    """Reference: with all rotor planes tilted alike, equal thrusts give a net lateral force
    4 T sin(tilt) != 0 at level attitude, so no level hover exists (closed form above)."""
    model = symdyn.load_model("quadrotor", tilt=tilt)
    assert model.operating_points == ()
    with pytest.raises(symdyn.ModelError, match="no operating point"):
        model.operating_point("hover")


def test_cant_configuration_hover():
    """Reference: rotors canted by a alternately about their arms (lateral forces of opposite
    rotors cancel); the vertical balance 4 T cos(a) = m g gives T = m g / (4 cos a) (closed
    form), and f vanishes there symbolically and numerically."""
    a = sp.Rational(1, 10)
    tilt = [(a, 0), (0, -a), (-a, 0), (0, a)]
    model = symdyn.load_model("quadrotor", tilt=tilt)
    op = model.operating_point("hover")
    m, g = _sym(model, "m", "g")
    for name in ROTOR_THRUSTS:
        assert _is_zero(op.u[name] - m * g / (4 * sp.cos(a))), op.u[name]
    residual = _level_at_rest(model, m * g / (4 * sp.cos(a)))
    assert all(_is_zero(e) for e in residual), residual.T
    # with a float angle, numerically
    model_num = symdyn.load_model("quadrotor", tilt=[(0.1, 0), (0, -0.1), (-0.1, 0), (0, 0.1)])
    x0, u0 = model_num.operating_point_values("hover")
    d = model_num.defaults
    np.testing.assert_allclose(u0, np.full(4, d["m"] * d["g"] / (4 * math.cos(0.1))), rtol=1e-14)
    np.testing.assert_allclose(model_num.evaluate(x0, u0), np.zeros(12), atol=1e-12)


# ---------------------------------------------------------------------------- 5. moments


def test_plus_layout_moments_closed_form(plus):
    """Reference: N = sum(N_i + l_i x F_i) with F_i = -T_i z_B, N_i = s_i k T_i z_B, rotor 1 on
    +x_B, 2 on +y_B, 3 on -x_B, 4 on -y_B, spins (+, -, +, -): p' = l (T4 - T2) / Ix,
    q' = l (T1 - T3) / Iy, r' = k (T1 - T2 + T3 - T4) / Iz at zero rates."""
    T1, T2, T3, T4 = _sym(plus, *ROTOR_THRUSTS)
    l, k, Ix, Iy, Iz = _sym(plus, "l", "k", "Ix", "Iy", "Iz")
    subs = {plus.symbol(n): 0 for n in ("p", "q", "r")}
    wdot = plus.f[9:12, :].xreplace(subs)
    expected = [l * (T4 - T2) / Ix, l * (T1 - T3) / Iy, k * (T1 - T2 + T3 - T4) / Iz]
    assert all(_is_zero(a - e) for a, e in zip(wdot, expected)), wdot.T
    # the moments do not depend on attitude, position or velocity
    assert wdot.free_symbols <= {T1, T2, T3, T4, l, k, Ix, Iy, Iz}


@pytest.mark.parametrize("layout", ["plus", "x"])
def test_moments_from_rotor_sum(layout):
    """Reference: N = sum(N_i + l_i x F_i) assembled here from the arm vectors and spins of
    the quadrotor CONVENTIONS (x layout: plus layout turned by 45 deg), then Euler's equation
    w' = I^-1 (N - w x I w) with a diagonal I, including the gyroscopic term."""
    model = symdyn.load_model("quadrotor", layout=layout)
    thrusts = _sym(model, *ROTOR_THRUSTS)
    l, k, Ix, Iy, Iz = _sym(model, "l", "k", "Ix", "Iy", "Iz")
    if layout == "plus":
        arms = [(l, 0, 0), (0, l, 0), (-l, 0, 0), (0, -l, 0)]
    else:
        h = l / sp.sqrt(2)
        arms = [(h, h, 0), (-h, h, 0), (-h, -h, 0), (h, -h, 0)]
    spins = (1, -1, 1, -1)
    z = sp.Matrix([0, 0, 1])
    moment = sp.zeros(3, 1)
    for arm, spin, thrust in zip(arms, spins, thrusts):
        force = -thrust * z
        moment += spin * k * thrust * z + sp.Matrix(arm).cross(force)
    w = sp.Matrix(_sym(model, "p", "q", "r"))
    inertia = sp.diag(Ix, Iy, Iz)
    expected = inertia.inv() * (moment - w.cross(inertia * w))
    assert all(_is_zero(a - e) for a, e in zip(model.f[9:12, :], expected))


# ---------------------------------------------------------------------------- 6. Jacobian


@pytest.mark.parametrize(
    "options", [{}, {"layout": "x"}, {"tilt": [(0.1, 0), (0, -0.1), (-0.1, 0), (0, 0.1)]}]
)
def test_jacobian_matches_finite_differences(options):
    """Reference: central finite differences of model.evaluate (step 1e-6 scaled), error
    O(h^2) + O(eps/h), against the exact symbolic Jacobians df/dx and df/du."""
    model = symdyn.load_model("quadrotor", **options)
    rng = np.random.default_rng(20240613)
    x = rng.uniform(-1.0, 1.0, 12)
    x[7] = rng.uniform(-1.0, 1.0)  # |theta| <= 1: far from gimbal lock
    u = rng.uniform(1.0, 4.0, 4)
    values = {s: float(v) for s, v in zip(model.x, x)}
    values.update({s: float(v) for s, v in zip(model.u, u)})
    values.update({model.symbol(k): v for k, v in model.defaults.items()})

    for wrt_states, wrt, base in ((True, model.x, x), (False, model.u, u)):
        jac = np.array(model.f.jacobian(wrt).xreplace(values), dtype=float)
        fd = np.zeros_like(jac)
        for j in range(len(base)):
            h = 1e-6 * (1.0 + abs(base[j]))
            plus_, minus_ = base.copy(), base.copy()
            plus_[j] += h
            minus_[j] -= h
            if wrt_states:
                fd[:, j] = (model.evaluate(plus_, u) - model.evaluate(minus_, u)) / (2 * h)
            else:
                fd[:, j] = (model.evaluate(x, plus_) - model.evaluate(x, minus_)) / (2 * h)
        scale = np.abs(jac).max()
        assert scale > 0.0
        np.testing.assert_allclose(fd, jac, rtol=1e-6, atol=1e-6 * scale)


# ---------------------------------------------------------------------------- 7. small angles


def test_small_angle_option_rows(plus):
    """Reference: the small-angle shortcut [phi, theta, psi]' = [p, q, r] (closed form); the
    other nine rows are the exact model's."""
    small = symdyn.load_model("quadrotor", attitude="small_angle")
    p, q, r = _sym(small, "p", "q", "r")
    assert list(small.f[6:9, :]) == [p, q, r]
    assert small.f[0:6, :] == plus.f[0:6, :]
    assert small.f[9:12, :] == plus.f[9:12, :]
    assert small.singularities == ()
    # no gimbal lock guard needed: it evaluates at theta = pi/2
    x = np.zeros(12)
    x[7], x[9:12] = math.pi / 2, [0.1, 0.2, 0.3]
    np.testing.assert_allclose(small.evaluate(x, np.zeros(4))[6:9], [0.1, 0.2, 0.3])
    with pytest.raises(symdyn.GimbalLockError):
        plus.evaluate(x, np.zeros(4))


def test_small_angle_is_first_order_accurate(plus):
    """Reference: W(phi, theta) = I + O(|phi| + |theta|) (Taylor expansion of the exact 3-2-1
    Euler-rate matrix): the difference of the Euler-rate rows at phi = theta = eps is O(eps),
    so doubling eps doubles it, and it is bounded by ~eps |w|."""
    small = symdyn.load_model("quadrotor", attitude="small_angle")
    rates = np.array([0.4, -0.7, 1.1])
    u = np.full(4, 2.0)

    def diff(eps):
        x = np.zeros(12)
        x[6:8] = eps
        x[8] = 0.3
        x[9:12] = rates
        return plus.evaluate(x, u)[6:9] - small.evaluate(x, u)[6:9]

    eps = 1e-4
    d1, d2 = np.linalg.norm(diff(eps)), np.linalg.norm(diff(2 * eps))
    assert d1 > 0.0
    assert d2 / d1 == pytest.approx(2.0, rel=1e-3)
    assert d1 <= 2 * eps * np.linalg.norm(rates)
    # the leading term, from the Taylor expansion: eps * (r, -r, q)
    p_, q_, r_ = rates
    np.testing.assert_allclose(diff(eps), eps * np.array([r_, -r_, q_]), rtol=0, atol=5 * eps**2)
    # symbolically: the first-order Taylor coefficient in eps is nonzero and the zeroth is zero
    e = sp.Symbol("epsilon")
    phi, theta = _sym(plus, "phi", "theta")
    delta = (plus.f[6:9, :] - small.f[6:9, :]).xreplace({phi: e, theta: e})
    series = [sp.series(d, e, 0, 2).removeO() for d in delta]
    p, q, r = _sym(plus, "p", "q", "r")
    assert all(_is_zero(s_ - t_) for s_, t_ in zip(series, [e * r, -e * r, e * q]))
