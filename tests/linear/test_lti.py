"""Analytic LTI responses and the superposition test, against the lecture and numeric solvers.

References: the lecture's "Example: LTI systems" slide (the scalar solution and its derivation
d/dt x = a x + b u), its bicycle slides (A = [[0, v], [0, 0]], B = [0, v/L], e^{At} = I + A t,
the closed form for delta(t) = delta_max sin(omega t), the MATLAB values y0 = 1, theta0 = 0.1,
omega = 0.5, delta_max = 0.1, and the "linearized & analytical vs nonlinear" comparison), its
side note on the superposition principle, and scipy.integrate.solve_ivp at tight tolerances.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import symdyn
from symdyn.errors import (
    BudgetError,
    ModelError,
    NoClosedFormError,
    NoStructuralRuleError,
    ShapeError,
    SymbolicBudgetExceeded,
    SymbolicMatrixError,
)
from symdyn.linear.expm import expm_symbolic
from symdyn.linear.lti import lti_response, lti_response_of, superposition_gap

t, tau = sp.symbols("t tau")
a, b, x0 = sp.symbols("a b x0")
v, L = sp.symbols("v L")  # the bicycle model's parameter symbols
y0, theta0, omega, delta_max = sp.symbols("y0 theta0 omega delta_max")
DELTA = delta_max * sp.sin(omega * t)
#: The lecture's MATLAB example; v = L = 1 are the model's defaults.
LECTURE = {y0: 1, theta0: sp.Rational(1, 10), omega: sp.Rational(1, 2),
           delta_max: sp.Rational(1, 10), v: 1, L: 1}  # fmt: skip
GRID = np.linspace(0.0, 10.0, 201)
TIGHT = {"rtol": 1e-11, "atol": 1e-12}
# budget=None on the closed forms that take a noticeable time (0.5 to 2 s measured on a
# loaded 2-core machine, up to a tenth of the default budget of 20 s): how fast sympy runs
# is no part of these tests' verdicts (test_budget_stops_a_long_computation tests the guard)


def is_zero(matrix: sp.Matrix) -> bool:
    return sp.simplify(matrix) == sp.zeros(*matrix.shape)


@pytest.fixture(scope="module")
def bicycle() -> symdyn.Model:
    return symdyn.load_model("bicycle")


@pytest.fixture(scope="module")
def straight(bicycle: symdyn.Model) -> symdyn.Linearization:
    """The bicycle linearised at "straight", all three states (x' = v: an offset f0)."""
    return symdyn.linearize_symbolic(bicycle, "straight", warn=False)


@pytest.fixture(scope="module")
def reduced(straight: symdyn.Linearization) -> symdyn.Linearization:
    """The lecture's (y, theta) sub-model."""
    return straight.reduce(["y", "theta"])


@pytest.fixture(scope="module")
def sine_response(reduced: symdyn.Linearization) -> sp.Matrix:
    return lti_response(reduced.A, reduced.B, [y0, theta0], DELTA, t, budget=None)


def on_grid(x: sp.Matrix, values: dict, grid: np.ndarray = GRID) -> np.ndarray:
    """x(t) at the grid times, shape (len(grid), n)."""
    f = sp.lambdify(t, list(x.xreplace(values)), "numpy")
    return np.array([np.broadcast_to(f(time_), (len(x),)) for time_ in grid], dtype=float)


# ------------------------------------------------------------------------- scalar case


def test_scalar_step_response_is_the_lectures_closed_form():
    # lecture: x(t) = e^{at} x(0) + int_0^t e^{a(t - tau)} b u dtau; for u = 1 the integral is
    # b (e^{at} - 1) / a (generic in a, see lti_response's Notes)
    (x,) = lti_response(sp.Matrix([[a]]), sp.Matrix([[b]]), [x0], 1, t)
    assert sp.simplify(x - (sp.exp(a * t) * x0 + b * (sp.exp(a * t) - 1) / a)) == 0


@pytest.mark.parametrize("u", [sp.Integer(1), sp.sin(omega * t), t**2])
def test_scalar_response_satisfies_the_ode(u):
    # the lecture's derivation: d/dt of the solution is a x + b u, and x(0) = x0
    (x,) = lti_response(sp.Matrix([[a]]), sp.Matrix([[b]]), [x0], u, t, budget=None)
    assert sp.simplify(sp.diff(x, t) - (a * x + b * u)) == 0
    assert sp.simplify(x.subs(t, 0) - x0) == 0


def test_matrix_response_satisfies_the_ode():
    # lecture: "holds true with matrices A, B"; a triangular A with distinct eigenvalues
    A = sp.Matrix([[a, 1], [0, b]])
    B = sp.Matrix([[0, 1], [1, 0]])
    u = [sp.Integer(1), sp.exp(-t)]
    x = lti_response(A, B, [x0, 0], u, t, budget=None)
    assert is_zero(sp.diff(x, t) - A * x - B * sp.Matrix(u))
    assert is_zero(x.subs(t, 0) - sp.Matrix([x0, 0]))


def test_named_integration_variable_gives_the_same_result():
    A, B = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1])
    assert lti_response(A, B, [x0, 0], sp.sin(t), t, tau=tau) == lti_response(
        A, B, [x0, 0], sp.sin(t), t
    )


# -------------------------------------------------------------------------- the bicycle


def test_bicycle_matrices_and_nilpotent_exponential(reduced):
    # lecture: A = [[0, v], [0, 0]], B = [0, v/L], A^2 = O, so e^{At} = I + A t
    assert reduced.A == sp.Matrix([[0, v], [0, 0]])
    assert reduced.B == sp.Matrix([0, v / L])
    assert reduced.A**2 == sp.zeros(2, 2)
    transition = expm_symbolic(reduced.A, t)
    assert transition == sp.eye(2) + reduced.A * t == sp.Matrix([[1, v * t], [0, 1]])
    # the e^{At} x0 part of the response alone (delta = 0)
    free = lti_response(reduced.A, reduced.B, [y0, theta0], 0, t)
    assert free == sp.Matrix([y0 + v * t * theta0, theta0])


def test_bicycle_sine_steering_is_the_lectures_closed_form(sine_response):
    # typed in from the lecture's bicycle slide
    int_delta = delta_max / omega * (1 - sp.cos(omega * t))
    int_tau_delta = delta_max / omega**2 * (sp.sin(omega * t) - omega * t * sp.cos(omega * t))
    transition = sp.Matrix([[1, v * t], [0, 1]])
    lecture = transition * sp.Matrix([y0, theta0]) + transition * sp.Matrix(
        [-(v**2) / L * int_tau_delta, v / L * int_delta]
    )
    assert is_zero(sine_response - lecture)


def test_bicycle_closed_form_matches_the_linear_ode_numerically(sine_response):
    # solve_ivp of the lecture's linear (y, theta) system, MATLAB values
    closed = on_grid(sine_response, LECTURE)
    sol = solve_ivp(
        lambda time_, z: [z[1], 0.1 * np.sin(0.5 * time_)],
        (GRID[0], GRID[-1]), [1.0, 0.1], t_eval=GRID, method="DOP853", **TIGHT,
    )  # fmt: skip
    assert sol.success
    np.testing.assert_allclose(sol.y.T, closed, rtol=0, atol=1e-9)


def nonlinear_bicycle(model: symdyn.Model, steer, state0, grid: np.ndarray = GRID) -> np.ndarray:
    sol = solve_ivp(
        lambda time_, z: model.evaluate(z, [steer(time_)], t=time_),
        (grid[0], grid[-1]), state0, t_eval=grid, **TIGHT,
    )  # fmt: skip
    assert sol.success
    return sol.y.T


def test_linearised_closed_form_drifts_from_the_nonlinear_bicycle(bicycle, straight, sine_response):
    # the lecture's "linearized & analytical vs nonlinear" plot: x = 0, y = 1, theta = 0.1;
    # the full linearisation adds x(t) = x0 + v t to the (y, theta) closed form
    (x_lin,) = lti_response_of(straight, [0, y0, theta0], DELTA, t, budget=None)[:1, :]
    assert x_lin == v * t
    linear = np.column_stack([GRID, on_grid(sine_response, LECTURE)])
    nonlinear = nonlinear_bicycle(bicycle, lambda s: 0.1 * np.sin(0.5 * s), [0.0, 1.0, 0.1])
    gap = np.abs(nonlinear - linear)  # per state x, y, theta
    at = {T: gap[np.argmin(np.abs(GRID - T))] for T in (1.0, 5.0, 10.0)}
    position = {T: float(np.hypot(*g[:2])) for T, g in at.items()}
    # measured: at 5 s |dx| 0.192, |dy| 0.0207 m, |dtheta| 8.7e-4; at 10 s 0.652, 0.0865, 2.6e-4
    assert position[1.0] < position[5.0] < position[10.0]
    assert 0.15 < position[5.0] < 0.25 and 0.5 < position[10.0] < 0.8
    assert 0.01 < at[5.0][1] < at[10.0][1] < 0.15  # y grows too


def test_full_linearisation_with_offset_drives_straight(straight):
    # lecture: x(t) = v t about straight driving; the offset f0 = [v, 0, 0] must be integrated
    assert straight.f0 == sp.Matrix([v, 0, 0])
    x_start = sp.Symbol("x_start")
    response = lti_response_of(straight, [x_start, y0, theta0], 0, t, budget=None)
    assert response == sp.Matrix([x_start + v * t, y0 + v * t * theta0, theta0])
    # and the (y, theta) rows with steering are the reduced model's
    steered = lti_response_of(straight, [0, y0, theta0], DELTA, t, budget=None)
    reduced_rows = lti_response(straight.A[1:, 1:], straight.B[1:, :], [y0, theta0], DELTA, t,
                                budget=None)  # fmt: skip
    assert is_zero(steered[1:, :] - reduced_rows)


def test_linearisation_about_a_non_zero_point_uses_deviations(bicycle):
    # x' = f0 + A (x - xl) + B (u - ul) about theta_l = 1/10, delta_l = 1/5, by hand:
    # theta' = v tan(delta_l) / L (u = delta_l), so theta(t) = theta0 + v tan(delta_l) t / L;
    # y' = v sin(theta_l) + v cos(theta_l) (theta - theta_l), integrated from y0.
    # Dropping u0, x0 or f0 would lose or double one of these terms.
    theta_l, delta_l = sp.Rational(1, 10), sp.Rational(1, 5)
    lin = symdyn.linearize_symbolic(
        bicycle, x={"x": 0, "y": 0, "theta": theta_l}, u={"delta": delta_l}, warn=False
    )
    response = lti_response_of(lin, [0, y0, theta0], delta_l, t, budget=None)
    rate = v * sp.tan(delta_l) / L
    theta = theta0 + rate * t
    y = (
        y0
        + v * sp.sin(theta_l) * t
        + v * sp.cos(theta_l) * ((theta0 - theta_l) * t + rate * t**2 / 2)
    )
    x = v * sp.cos(theta_l) * t - v * sp.sin(theta_l) * ((theta0 - theta_l) * t + rate * t**2 / 2)
    assert is_zero(response - sp.Matrix([x, y, theta]))


# ------------------------------------------------------------------------- superposition


def ivp_simulate(model: symdyn.Model, grid: np.ndarray, columns=slice(None)):
    """simulate(u, x0) for superposition_gap: solve_ivp of the model, states on the grid."""

    def simulate(u, state0):
        sol = solve_ivp(
            lambda time_, z: model.evaluate(z, np.atleast_1d(u(time_)), t=time_),
            (grid[0], grid[-1]), state0, t_eval=grid, method="DOP853", **TIGHT,
        )  # fmt: skip
        assert sol.success
        return sol.y.T[:, columns]

    return simulate


def test_double_integrator_superposes():
    # lecture's side note: a linear system superposes (to solver tolerance)
    simulate = ivp_simulate(symdyn.load_model("double_integrator"), np.linspace(0, 5, 51))
    inputs = [np.sin, lambda s: 1.0]
    gap = superposition_gap(simulate, inputs, [[1.0, 0.0], [-0.5, 2.0]], [0.7, -1.3])
    # the solver's relative tolerance (1e-11) times the size of the states (x reaches ~10),
    # with margin; the nonlinear bicycle's gap below is ~3
    scale = np.max(np.abs(simulate(inputs[1], np.array([1.0, 0.0]))))
    assert gap < 1e-9 * (1.0 + scale)


def test_nonlinear_bicycle_does_not_superpose(bicycle):
    # lecture's side note, failing: two 0.3 rad steering steps, weights (1, 1). (y, theta)
    # only, so that the failure is the nonlinearity (sin, tan) and not the x' = v offset
    simulate = ivp_simulate(bicycle, np.linspace(0, 5, 51), columns=slice(1, 3))
    steps = [lambda s: 0.3, lambda s: 0.3]
    gap = superposition_gap(simulate, steps, [[0.0, 0.0, 0.0]] * 2, [1.0, 1.0])
    assert gap > 1e-3


def test_linearised_bicycle_superposes(reduced):
    # the closed form itself, used as the simulation: sympy inputs combine as expressions
    A, B = reduced.A.xreplace(LECTURE), reduced.B.xreplace(LECTURE)
    grid = np.linspace(0, 10, 41)

    def simulate(u, state0):
        return on_grid(lti_response(A, B, sp.Matrix(state0), u, t), {}, grid)

    inputs = [sp.Rational(1, 10) * sp.sin(t / 2), sp.Rational(3, 10)]
    gap = superposition_gap(simulate, inputs, [[1.0, 0.1], [0.0, -0.2]], [0.7, -1.3])
    assert gap < 1e-12


def test_affine_linearisation_superposes_only_for_weights_summing_to_one(straight):
    # x' = v: sum a_i x_i(t) carries sum a_i v t, the combined run v t
    values = {v: 1, L: 1}
    grid = np.linspace(0, 4, 5)

    def simulate(u, state0):
        response = lti_response_of(straight, sp.Matrix(state0), u, t, budget=None)
        return on_grid(response, values, grid)

    inputs = [sp.Rational(1, 10) * sp.sin(t), sp.Integer(0)]
    states = [[0.0, 1.0, 0.1], [0.5, 0.0, 0.0]]
    assert superposition_gap(simulate, inputs, states, [0.25, 0.75]) < 1e-12
    assert superposition_gap(simulate, inputs, states, [1.0, 1.0]) == pytest.approx(4.0)


def test_superposition_gap_rejects_bad_arguments():
    def simulate(u, state0):
        return np.zeros((3, 1))

    with pytest.raises(ShapeError, match="one weight per input"):
        superposition_gap(simulate, [np.sin], [[0.0], [1.0]], [1.0])
    with pytest.raises(ShapeError, match="at least one"):
        superposition_gap(simulate, [], [], [])
    with pytest.raises(ShapeError, match="all be callables"):
        superposition_gap(simulate, [np.sin, sp.sin(t)], [[0.0], [1.0]], [1.0, 1.0])
    with pytest.raises(ShapeError, match="differ in shape"):
        superposition_gap(simulate, [np.sin, np.cos], [[0.0], [1.0, 2.0]], [1.0, 1.0])


# ---------------------------------------------------------------------------- bad input


def test_numeric_arrays_are_refused(reduced):
    A, B = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1])
    numeric = np.array([[0.0, 1.0], [0.0, 0.0]])
    for args in [
        (numeric, B, [0, 0], 1),
        (A, np.array([[0.0], [1.0]]), [0, 0], 1),
        (A, B, np.zeros(2), 1),
        (A, B, [0, 0], np.ones(1)),
    ]:
        with pytest.raises(SymbolicMatrixError, match="use a numeric simulation, or sympy"):
            lti_response(*args, t)
    numeric_lin = symdyn.linearize(symdyn.load_model("double_integrator"), "rest")
    with pytest.raises(SymbolicMatrixError, match="linearize_symbolic"):
        lti_response_of(numeric_lin, [0, 0], 1, t)


@pytest.mark.parametrize(
    ("B", "state0", "u", "match"),
    [
        (sp.Matrix([0, 1, 0]), [0, 0], 1, "B must have shape"),
        (sp.Matrix([0, 1]), [0, 0, 0], 1, "x0 must have one entry for each of the 2 states"),
        (sp.Matrix([0, 1]), sp.Matrix([[0, 0], [0, 0]]), 1, "x0 must have one entry"),
        (sp.Matrix([0, 1]), [0, 0], [1, 2], "u must have one entry for each of the 1 col"),
        (sp.Matrix([[0, 0], [1, 1]]), [0, 0], sp.sin(t), "u must have one entry"),
        (sp.Matrix([0, 1]), [0, 0], np.sin, "not callables"),
    ],
)
def test_wrong_shapes_are_refused(B, state0, u, match):
    with pytest.raises(ShapeError, match=match):
        lti_response(sp.Matrix([[0, 1], [0, 0]]), B, state0, u, t)


def test_non_square_a_non_symbol_t_and_bad_budget_are_refused():
    B = sp.Matrix([0, 1])
    with pytest.raises(ShapeError, match="square"):
        lti_response(sp.Matrix([[0, 1]]), B, [0, 0], 1, t)
    with pytest.raises(ShapeError, match="Symbol"):
        lti_response(sp.Matrix([[0, 1], [0, 0]]), B, [0, 0], 1, 2.0)
    with pytest.raises(BudgetError):
        lti_response(sp.Matrix([[0, 1], [0, 0]]), B, [0, 0], 1, t, budget=0)


def test_time_varying_system_and_clashing_tau_are_refused():
    B = sp.Matrix([0, 1])
    with pytest.raises(ModelError, match="time-invariant"):
        lti_response(sp.Matrix([[0, t], [0, 0]]), B, [0, 0], 1, t)
    with pytest.raises(ModelError, match="integration variable"):
        lti_response(sp.Matrix([[0, 1], [0, 0]]), B, [0, 0], sp.sin(tau * t), t, tau=tau)
    with pytest.raises(ModelError, match="other than t"):
        lti_response(sp.Matrix([[0, 1], [0, 0]]), B, [0, 0], 1, t, tau=t)


def test_input_without_closed_form_integral_raises():
    # sympy 1.14 leaves int sin(sin(tau)) dtau unevaluated (checked: exp(t**2) sin(t) and
    # sin(t**2) exp(t) stay unevaluated too, but cost seconds; 1/(1 + t**4)**(1/3) integrates
    # to a hypergeometric function)
    with pytest.raises(NoClosedFormError, match="no closed form"):
        lti_response(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1]), [0, 0], sp.sin(sp.sin(t)), t)


def test_a_structure_no_rule_covers_is_refused_before_any_integral():
    """A dense symbolic 3x3 A (a cubic characteristic polynomial in its entries): e^{A t} is
    refused by structure (NoStructuralRuleError), not by the budget, whatever its size."""
    A = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"a{i}{j}"))
    with pytest.raises(NoStructuralRuleError, match="irreducible cubic"):
        lti_response(A, sp.Matrix([0, 0, 1]), [0, 0, 0], sp.sin(t), t, budget=None)


def test_budget_stops_a_long_computation(reduced):
    with pytest.raises(SymbolicBudgetExceeded, match="lti_response"):
        lti_response(reduced.A, reduced.B, [y0, theta0], DELTA, t, budget=1e-3)
