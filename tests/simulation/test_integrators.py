"""The fixed-step integrators: tableaus, orders, exact discrete maps, stability, Newton, batches.

Each test names its reference: the lecture's formulas, a closed-form solution, scipy's DOP853
at rtol 1e-13, or a hand-computed discrete map.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from fractions import Fraction as F

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from symdyn.errors import ShapeError, SymdynError, TimeStepError, UnknownMethodError
from symdyn.simulation.integrators import (
    EULER,
    HEUN,
    METHODS,
    RK4,
    AbstractStepper,
    BackwardEuler,
    ButcherTableau,
    DivergenceError,
    ExplicitRungeKutta,
    MissingJacobianError,
    NewtonError,
    TableauError,
    get_stepper,
    integrate_fixed,
    stiffness_hint,
)

NAMES = ("euler", "rk2", "rk4", "backward-euler")
T_FINAL = 2.0
DTS = 0.1 / 2.0 ** np.arange(5)  # 0.1 ... 0.00625: asymptotic, and above round-off for RK4


# --- problems -------------------------------------------------------------------------------


def forced_scalar(t, x):
    """x' = -x + sin(3 t): the input sin(3 t) is folded in, so stage times matter."""
    return -x + np.sin(3 * t)


def forced_scalar_jac(t, x):
    return -np.ones(x.shape + (1,))


def forced_scalar_exact(t, x0):
    return (x0 + 0.3) * np.exp(-t) + (np.sin(3 * t) - 3 * np.cos(3 * t)) / 10


def forced_pendulum(t, x):
    """A damped pendulum driven by 0.5 cos(2 t); elementwise, so batches are exact."""
    x1, x2 = x[..., 0], x[..., 1]
    return np.stack([x2, -np.sin(x1) - 0.2 * x2 + 0.5 * np.cos(2 * t)], axis=-1)


def forced_pendulum_jac(t, x):
    J = np.zeros(x.shape + (2,))
    J[..., 0, 1] = 1.0
    J[..., 1, 0] = -np.cos(x[..., 0])
    J[..., 1, 1] = -0.2
    return J


PENDULUM_X0 = np.array([1.0, 0.0])


@pytest.fixture(scope="module")
def pendulum_reference():
    sol = solve_ivp(
        forced_pendulum, (0.0, T_FINAL), PENDULUM_X0, method="DOP853", rtol=1e-13, atol=1e-13
    )
    return sol.y[:, -1]


class WrongRK4(AbstractStepper):
    """RK4 with every stage evaluated at t_k (the input frozen over the step): a planted bug."""

    name, order, implicit, stability_limit = "wrong-rk4", 4, False, None

    def step(self, rhs, t, x, dt, jac=None):
        w1 = rhs(t, x)
        w2 = rhs(t, x + dt / 2 * w1)
        w3 = rhs(t, x + dt / 2 * w2)
        w4 = rhs(t, x + dt * w3)
        return x + dt / 6 * (w1 + 2 * w2 + 2 * w3 + w4), 4

    def stability_polynomial(self, z):
        return 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24


def fitted_order(stepper, problem, reference):
    """Least-squares slope of log(error at T_FINAL) against log(dt)."""
    rhs, jac, x0, exact = {
        "scalar": (forced_scalar, forced_scalar_jac, np.array([1.0]), None),
        "pendulum": (forced_pendulum, forced_pendulum_jac, PENDULUM_X0, reference),
    }[problem]
    if exact is None:
        exact = forced_scalar_exact(T_FINAL, x0)
    errors = []
    for dt in DTS:
        _, X, _ = integrate_fixed(stepper, rhs, 0.0, x0, dt, round(T_FINAL / dt), jac=jac)
        errors.append(np.max(np.abs(X[-1] - exact)))
    return np.polyfit(np.log(DTS), np.log(errors), 1)[0]


# --- tableaus -------------------------------------------------------------------------------


@pytest.mark.parametrize("tableau", [EULER, HEUN, RK4], ids=lambda tb: tb.name)
def test_tableau_invariants(tableau):
    # reference: the row-sum and order conditions, checked here independently of tableau.py
    a, b, c = (np.array(v, dtype=object) for v in (tableau.a, tableau.b, tableau.c))
    s = len(b)
    assert all(a[i][j] == 0 for i in range(s) for j in range(i, s))
    assert [sum(row) for row in a] == list(c)
    assert sum(b) == 1
    assert all(isinstance(v, sp.Rational) for v in (*b, *c, *a.ravel()))
    assert tableau.a_float.shape == (s, s) and not tableau.a_float.flags.writeable
    np.testing.assert_array_equal(tableau.b_float, np.array(tableau.b, dtype=float))
    if tableau.order >= 2:
        assert b @ c == sp.Rational(1, 2)
    if tableau.order >= 4:
        assert b @ (c**3) == sp.Rational(1, 4)
        assert b @ (a @ (a @ c)) == sp.Rational(1, 24)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tableau.order = 5


def test_the_lectures_tableaus():
    # reference: the lecture's RK2 (w2 at t_k + dt from w1, weights 1/2) and RK4
    assert HEUN.c == (0, 1) and HEUN.b == (sp.Rational(1, 2),) * 2 and HEUN.a[1][0] == 1
    assert RK4.c == (0, sp.Rational(1, 2), sp.Rational(1, 2), 1)
    assert RK4.b == tuple(sp.Rational(k, 6) for k in (1, 2, 2, 1))
    assert (RK4.a[1][0], RK4.a[2][1], RK4.a[3][2]) == (sp.Rational(1, 2), sp.Rational(1, 2), 1)
    assert sum(1 for row in RK4.a for v in row if v != 0) == 3


@pytest.mark.parametrize(
    ("a", "b", "c", "order", "condition"),
    [
        ([[0, 0], [1, 0]], [F(1, 2), F(3, 4)], [0, 1], 1, "sum(b) = 1"),
        ([[0, 0], [1, 0]], [F(1, 2), F(1, 2)], [0, F(1, 2)], 2, "row 1 of a sums to 1"),
        ([[0, 0], [1, 0]], [F(1, 2), F(1, 2)], [0, 1], 4, "b.c^2 = 1/3"),
        ([[0, 0], [1, 0]], [F(1, 2), F(1, 2)], [0, 1], 3, "b.c^2 = 1/3"),
        ([[0, 1], [1, 0]], [F(1, 2), F(1, 2)], [1, 1], 1, "strictly lower triangular"),
        ([[0, 0], [0.5, 0]], [F(1, 2), F(1, 2)], [0, F(1, 2)], 1, "not exact"),
        ([[0, 0], [1, 0]], [F(1, 2), F(1, 2)], [0], 1, "must agree"),
    ],
    ids=["b-sum", "row-sum", "heun-as-order-4", "heun-as-order-3", "implicit", "float", "shape"],
)
def test_corrupted_tableau_raises_naming_the_condition(a, b, c, order, condition):
    # reference: the definitions of the conditions
    with pytest.raises(TableauError, match=re.escape(condition)):
        ButcherTableau("broken", a, b, c, order)
    assert issubclass(TableauError, SymdynError) and issubclass(TableauError, ValueError)


def test_heun_as_order_two_and_rk4_conditions_hold_exactly():
    ButcherTableau("rk2-again", HEUN.a, HEUN.b, HEUN.c, 2)
    ButcherTableau("rk4-again", RK4.a, RK4.b, RK4.c, 4)


# --- convergence orders ---------------------------------------------------------------------


@pytest.mark.parametrize("problem", ["scalar", "pendulum"])
@pytest.mark.parametrize(
    ("name", "order", "tolerance"),
    [("euler", 1, 0.15), ("backward-euler", 1, 0.15), ("rk2", 2, 0.15), ("rk4", 4, 0.2)],
)
def test_convergence_order_on_forced_problems(name, order, tolerance, problem, pendulum_reference):
    # reference: the closed form of x' = -x + sin(3t); DOP853 at rtol 1e-13 for the pendulum
    slope = fitted_order(get_stepper(name), problem, pendulum_reference)
    assert abs(slope - order) <= tolerance, f"{name} on {problem}: slope {slope:.3f}"


@pytest.mark.parametrize("problem", ["scalar", "pendulum"])
def test_order_test_catches_rk4_with_wrong_stage_times(problem, pendulum_reference):
    # reference: the RK4 order test above; a stepper that ignores the stage times must fail it
    slope = fitted_order(WrongRK4(), problem, pendulum_reference)
    assert slope < 3.8, f"the planted bug went unnoticed (slope {slope:.3f})"


def test_rk4_calls_rhs_at_the_lectures_stage_times():
    # reference: the lecture's RK4 (t_k, t_k + dt/2 twice, t_k + dt) and RK2 (t_k, t_k + dt)
    for name, expected in (("rk4", [1.0, 1.05, 1.05, 1.1]), ("rk2", [1.0, 1.1]), ("euler", [1.0])):
        times = []

        def rhs(t, x):
            times.append(t)
            return -x

        _, n = get_stepper(name).step(rhs, 1.0, np.array([1.0]), 0.1)
        assert n == len(expected)
        np.testing.assert_allclose(times, expected, rtol=0, atol=1e-15)


# --- exactness: closed forms and discrete maps ----------------------------------------------


@pytest.mark.parametrize("name", ["rk2", "rk4"])
def test_double_integrator_is_exact(name):
    # reference: p(t) = p0 + v0 t + F/m t^2 / 2, v(t) = v0 + F/m t (quadratic in t). A dyadic
    # dt makes the grid and the exact solution representable, so round-off does not hide a bug
    # (with dt = 0.01 the reference formula alone is off by ~7e-15).
    F_over_m, x0, dt, n = 2.5, np.array([1.0, -0.5]), 1 / 128, 1000

    def rhs(t, x):
        return np.stack([x[..., 1], np.full_like(x[..., 1], F_over_m)], axis=-1)

    t, X, _ = integrate_fixed(get_stepper(name), rhs, 0.0, x0, dt, n)
    exact = np.stack([x0[0] + x0[1] * t + F_over_m * t**2 / 2, x0[1] + F_over_m * t], axis=-1)
    scale = np.max(np.abs(exact), axis=1)
    assert np.max(np.max(np.abs(X - exact), axis=1) / scale) <= 1e-14


def _matrix_polynomial(coefficients, M):
    P = np.zeros_like(M)
    for c in reversed(coefficients):
        P = P @ M + c * np.eye(len(M))
    return P


@pytest.mark.parametrize("name", NAMES)
def test_harmonic_oscillator_follows_the_exact_discrete_map(name):
    # reference: x_1000 = R(A dt)^1000 x0 with R written out here (Taylor polynomials of exp
    # truncated at the method's order, or (I - A dt)^-1), not taken from the stepper
    w, dt, n = 3.0, 0.01, 1000
    A = np.array([[0.0, 1.0], [-(w**2), 0.0]])
    x0 = np.array([1.0, 0.5])
    M = A * dt
    step_map = {
        "euler": _matrix_polynomial([1, 1], M),
        "rk2": _matrix_polynomial([1, 1, 1 / 2], M),
        "rk4": _matrix_polynomial([1, 1, 1 / 2, 1 / 6, 1 / 24], M),
        "backward-euler": np.linalg.inv(np.eye(2) - M),
    }[name]
    expected = np.linalg.matrix_power(step_map, n) @ x0

    def rhs(t, x):
        return np.stack([x[..., 1], -(w**2) * x[..., 0]], axis=-1)

    def jac(t, x):
        return np.broadcast_to(A, x.shape + (2,))

    _, X, n_evals = integrate_fixed(get_stepper(name), rhs, 0.0, x0, dt, n, jac=jac)
    np.testing.assert_allclose(X[-1], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    if name != "backward-euler":
        assert n_evals == n * len(get_stepper(name).tableau.b)


# --- stability ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "limit"), [("euler", 2.0), ("rk2", 2.0), ("rk4", 2.785293563405282)]
)
def test_stability_limits(name, limit):
    # reference: the known real-axis stability intervals [-2, 0], [-2, 0], [-2.7853, 0]
    stepper = get_stepper(name)
    assert abs(stepper.stability_limit - limit) <= 1e-12
    assert abs(abs(stepper.stability_polynomial(-stepper.stability_limit)) - 1) <= 1e-12
    assert get_stepper("backward-euler").stability_limit is None


def test_stability_polynomials_are_exact():
    # reference: R(z) = truncated exp for euler, rk2, rk4 (b^T (I - zA)^-1 1 by hand); 1/(1-z)
    z = sp.Symbol("z")
    taylor = [sp.Integer(1), z, z**2 / 2, z**3 / 6, z**4 / 24]
    for name, degree in (("euler", 1), ("rk2", 2), ("rk4", 4)):
        R = get_stepper(name).stability_polynomial(z)
        assert sp.expand(R - sum(taylor[: degree + 1])) == 0
    assert sp.simplify(get_stepper("backward-euler").stability_polynomial(z) - 1 / (1 - z)) == 0
    assert get_stepper("rk4").stability_polynomial(1j) == pytest.approx(
        complex(sum(term.subs(z, sp.I) for term in taylor))
    )


def test_stiffness_hint():
    # reference: |R(-10)| = 9 for euler, 291 for rk4, 1/11 for backward euler
    hint = stiffness_hint(get_stepper("euler"), [-1000.0, -1.0], 0.01)
    assert hint is not None
    assert "dt = 0.01" in hint and "euler" in hint and "lambda = -1000" in hint
    assert "|R(lambda dt)| = 9" in hint and "dt < 0.002" in hint and "backward-euler" in hint
    hint = stiffness_hint(get_stepper("rk4"), np.array([-1000.0 + 0j]), 0.01)
    assert hint is not None and "rk4" in hint and "dt < 0.00278529" in hint
    assert stiffness_hint(get_stepper("backward-euler"), [-1000.0], 0.01) is None
    assert stiffness_hint(get_stepper("rk4"), [-1000.0], 1e-4) is None
    assert stiffness_hint(get_stepper("euler"), [5.0, 0.0], 1.0) is None  # growing mode: physics
    # a complex mode: the limit is found along its ray, and |R| there is 1
    lam = -100 + 100j
    hint = stiffness_hint(get_stepper("euler"), [lam], 0.05)
    dt_max = float(hint.split("dt < ")[1].split()[0])
    assert abs(1 + lam * dt_max) == pytest.approx(1, abs=1e-5)  # Euler's disk |1 + z| = 1
    with pytest.raises(TimeStepError):
        stiffness_hint(get_stepper("euler"), [-1.0], 0.0)


def test_euler_on_a_stiff_system_raises_divergence_not_nan():
    # reference: |1 - 1000 * 0.01| = 9 > 1 grows until it overflows; 1/(1 + 10) per step decays
    def rhs(t, x):
        return -1000.0 * x

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no wall of overflow warnings either
        with pytest.raises(DivergenceError) as info:
            integrate_fixed(get_stepper("euler"), rhs, 0.0, [1.0], 0.01, 1000)
    exc = info.value
    assert isinstance(exc, ArithmeticError) and isinstance(exc, SymdynError)
    assert exc.stability_limit == get_stepper("euler").stability_limit
    assert 300 < exc.step < 400 and exc.t == pytest.approx(exc.step * 0.01) and exc.rows is None
    assert "step" in str(exc) and "2" in str(exc) and "backward-euler" in str(exc)

    def jac(t, x):
        return np.full(x.shape + x.shape[-1:], -1000.0)

    _, X, _ = integrate_fixed(get_stepper("backward-euler"), rhs, 0.0, [1.0], 0.01, 100, jac=jac)
    assert np.all(np.diff(X[:, 0]) < 0)
    np.testing.assert_allclose(X[:, 0], 11.0 ** -np.arange(101), rtol=1e-12)


def test_divergence_names_the_batch_rows():
    rates = np.array([[1.0], [1.0], [1000.0], [1.0], [1000.0]])

    def rhs(t, x):
        return -rates * x

    with pytest.raises(DivergenceError, match="rows 2, 4") as info:
        integrate_fixed(get_stepper("rk4"), rhs, 0.0, np.ones((5, 1)), 0.01, 1000)
    assert info.value.rows == (2, 4)
    assert info.value.stability_limit == pytest.approx(2.785293563405282, abs=1e-12)
    # the way symdyn.simulate rebuilds it with a hint
    again = DivergenceError(f"{info.value} hint", stability_limit=info.value.stability_limit)
    assert again.stability_limit == info.value.stability_limit


# --- Newton ---------------------------------------------------------------------------------


def test_backward_euler_on_stiff_van_der_pol():
    # reference: scipy's Radau at rtol 1e-10; backward Euler is 1st order, so 1e-3 agreement
    mu = 1000.0

    def rhs(t, x):
        x1, x2 = x[..., 0], x[..., 1]
        return np.stack([x2, mu * (1 - x1**2) * x2 - x1], axis=-1)

    def jac(t, x):
        x1, x2 = x[..., 0], x[..., 1]
        J = np.zeros(x.shape + (2,))
        J[..., 0, 1] = 1.0
        J[..., 1, 0] = -2 * mu * x1 * x2 - 1
        J[..., 1, 1] = mu * (1 - x1**2)
        return J

    x0, dt, n = np.array([2.0, 0.0]), 0.01, 100
    assert stiffness_hint(get_stepper("rk4"), np.linalg.eigvals(jac(0.0, x0)), dt) is not None
    stepper = get_stepper("backward-euler")
    _, X, n_evals = integrate_fixed(stepper, rhs, 0.0, x0, dt, n, jac=jac)
    reference = solve_ivp(rhs, (0, n * dt), x0, method="Radau", jac=jac, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(X[-1], reference.y[:, -1], atol=1e-3)
    assert n_evals < 10 * n  # a few Newton iterations per step
    stats = stepper.solve(rhs, 0.0, x0, dt, jac)
    assert stats.n_rhs == stats.iterations + 1 and stats.n_jac == stats.iterations
    assert stats.iterations <= 10


def test_newton_fails_where_the_implicit_equation_has_no_root():
    # reference: x = 1 + 2 x^2 has discriminant 1 - 8 < 0, so no real solution exists
    def rhs(t, x):
        return x**2

    def jac(t, x):
        return 2 * x[..., None]

    with pytest.raises(NewtonError, match=r"t = 0 to t = 2.*residual.*smaller dt") as info:
        get_stepper("backward-euler").step(rhs, 0.0, np.array([1.0]), 2.0, jac)
    assert isinstance(info.value, ArithmeticError)


def test_newton_reports_a_singular_matrix():
    # reference: f = 10 x with dt = 0.1 makes I - dt J = 0
    with pytest.raises(NewtonError, match="singular"):
        get_stepper("backward-euler").step(
            lambda t, x: 10.0 * x, 0.0, np.array([1.0]), 0.1, lambda t, x: np.array([[10.0]])
        )


def test_backward_euler_needs_the_jacobian():
    with pytest.raises(MissingJacobianError, match="backward-euler needs the model's Jacobian"):
        integrate_fixed(get_stepper("backward-euler"), forced_scalar, 0.0, [1.0], 0.1, 3)
    assert issubclass(MissingJacobianError, TypeError)
    assert issubclass(MissingJacobianError, SymdynError)


def test_newton_settings_are_checked():
    with pytest.raises(SymdynError):
        BackwardEuler(tol=0.0)
    with pytest.raises(SymdynError):
        BackwardEuler(max_iter=0)
    with pytest.raises(NewtonError, match="did not converge in 1 iterations"):
        BackwardEuler(max_iter=1).step(forced_pendulum, 0.0, PENDULUM_X0, 0.5, forced_pendulum_jac)


# --- batches --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_batch_equals_rows_exactly(name):
    # reference: each row stepped on its own, bit for bit
    rng = np.random.default_rng(7)
    X0 = rng.normal(size=(5, 2))
    stepper = get_stepper(name)
    batch, _ = stepper.step(forced_pendulum, 0.3, X0, 0.05, forced_pendulum_jac)
    rows = np.stack(
        [stepper.step(forced_pendulum, 0.3, x, 0.05, forced_pendulum_jac)[0] for x in X0]
    )
    assert batch.shape == (5, 2)
    np.testing.assert_array_equal(batch, rows)
    _, XB, _ = integrate_fixed(stepper, forced_pendulum, 0.0, X0, 0.1, 30, forced_pendulum_jac)
    assert XB.shape == (31, 5, 2)
    for i, x0 in enumerate(X0):
        _, Xi, _ = integrate_fixed(stepper, forced_pendulum, 0.0, x0, 0.1, 30, forced_pendulum_jac)
        np.testing.assert_array_equal(XB[:, i], Xi)


# --- registry and arguments -----------------------------------------------------------------


def test_registry():
    for name in NAMES:
        stepper = get_stepper(name)
        assert isinstance(stepper, AbstractStepper) and stepper.name == name
        assert METHODS[name] is stepper
    assert get_stepper("heun") is get_stepper("rk2")
    assert isinstance(get_stepper("rk4"), ExplicitRungeKutta)
    assert [get_stepper(n).order for n in NAMES] == [1, 2, 4, 1]
    assert [get_stepper(n).implicit for n in NAMES] == [False, False, False, True]
    with pytest.raises(UnknownMethodError, match="'rk5'.*euler, rk2, heun, rk4, backward-euler"):
        get_stepper("rk5")
    with pytest.raises(UnknownMethodError):
        get_stepper(["rk4"])


@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf, "0.1", True])
def test_bad_time_step(dt):
    with pytest.raises(TimeStepError, match="dt"):
        integrate_fixed(get_stepper("rk4"), forced_scalar, 0.0, [1.0], dt, 10)


@pytest.mark.parametrize("n_steps", [0, -3, 2.5])
def test_bad_step_count(n_steps):
    with pytest.raises(TimeStepError, match="n_steps"):
        integrate_fixed(get_stepper("rk4"), forced_scalar, 0.0, [1.0], 0.1, n_steps)


def test_grid_counts_and_post_step_hook():
    # reference: a constant rate 1 wrapped to [-pi, pi) by the hook; t_k = k dt, no drift
    seen = []

    def wrap(t, x):
        seen.append(t)
        return (x + np.pi) % (2 * np.pi) - np.pi

    t, X, n_evals = integrate_fixed(
        get_stepper("rk2"), lambda t, x: np.ones_like(x), 0.0, [0.0], 0.1, 100, post_step=wrap
    )
    assert t.shape == (101,) and t[-1] == 10.0 and t[37] == 37 * 0.1
    assert seen == list(t[1:])
    assert n_evals == 200
    assert np.all((-np.pi <= X) & (X < np.pi))
    assert X[-1, 0] == pytest.approx(10.0 - 4 * np.pi, abs=1e-12)


def test_wrong_shapes_are_named():
    with pytest.raises(ShapeError, match="rhs"):
        get_stepper("rk4").step(lambda t, x: np.zeros(3), 0.0, np.ones(2), 0.1)
    with pytest.raises(ShapeError, match="jac"):
        get_stepper("backward-euler").step(
            lambda t, x: -x, 0.0, np.ones(2), 0.1, lambda t, x: -np.eye(3)
        )
