"""Continuous to discrete: every method against scipy and python-control, exact forms, guards.

References: scipy.signal.cont2discrete and python-control's c2d (which calls it), the
lecture's double-integrator slide (Ad = [[1, dt], [0, 1]], Bd = [dt^2/(2m), dt/m]), the
defining one-step rules (trapezoidal, backward Euler) and scipy.signal.lsim, which integrates
a linearly interpolated input exactly (the first-order hold's assumption).
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest
import scipy.signal
import sympy as sp
from references import hover_jacobians

from symdyn.errors import NonFiniteError, ShapeError, SingularityError
from symdyn.linear.discretize import (
    METHODS,
    Discretization,
    TimeStepError,
    discretize,
    discretize_symbolic,
)
from symdyn.linear.expm import NoStructuralRuleError, SymbolicMatrixError, UnknownMethodError

DT = 0.05
SCIPY_NAME = {
    "zoh": "zoh",
    "foh": "foh",
    "tustin": "bilinear",
    "euler": "euler",
    "backward-euler": "backward_diff",
}
CONTROL_NAME = SCIPY_NAME | {"tustin": "tustin"}

D, m, g, l, k, Ix, Iy, Iz = sp.symbols("D m g l k I_x I_y I_z", positive=True)
dt = sp.Symbol("dt", positive=True)
#: The quadrotor model's default parameter values, as exact rationals.
HOVER_VALUES = {
    D: sp.Rational(1, 10),
    m: 1,
    g: sp.Rational(981, 100),
    l: sp.Rational(1, 5),
    k: sp.Rational(1, 50),
    Ix: sp.Rational(1, 100),
    Iy: sp.Rational(1, 100),
    Iz: sp.Rational(1, 50),
}


def hover_AB() -> tuple[sp.Matrix, sp.Matrix]:
    """The quadrotor linearised at hover, by hand (tests/references.py), in this file's symbols."""
    return hover_jacobians(m, g, l, k, Ix, Iy, Iz, D)


def numeric(matrix: sp.Matrix, values: dict) -> np.ndarray:
    return np.array(matrix.xreplace(values).evalf(30), dtype=float)


def random_stable(seed: int, n: int = 4, m_: int = 2) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)  # shift every eigenvalue left
    return A, rng.normal(size=(n, m_))


def systems() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    A_h, B_h = hover_AB()
    return {
        "random-stable-1": random_stable(1),
        "random-stable-2": random_stable(2, n=6, m_=3),
        "double-integrator": (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1 / 1.3]])),
        "hover-12x12": (numeric(A_h, HOVER_VALUES), numeric(B_h, HOVER_VALUES)),
    }


SYSTEMS = systems()


# ------------------------------------------------------------------ against scipy and control


@pytest.mark.parametrize("name", SYSTEMS)
@pytest.mark.parametrize("method", list(SCIPY_NAME))
def test_matches_scipy_cont2discrete(name, method):
    """scipy.signal.cont2discrete with the corresponding name; Ad and Bd to 1e-12."""
    A, B = SYSTEMS[name]
    C, Dm = np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1]))
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, C, Dm), DT, method=SCIPY_NAME[method])
    d = discretize(A, B, DT, method)
    np.testing.assert_allclose(d.Ad, Ad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d.Bd, Bd, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", SYSTEMS)
@pytest.mark.parametrize("method", list(CONTROL_NAME))
def test_matches_python_control_c2d(name, method):
    """control.c2d(control.ss(A, B, C, D), dt, method) (it calls scipy); Ad and Bd to 1e-12."""
    A, B = SYSTEMS[name]
    sys_c = control.ss(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], B.shape[1])))
    sys_d = control.c2d(sys_c, DT, method=CONTROL_NAME[method])
    d = discretize(A, B, DT, method)
    np.testing.assert_allclose(d.Ad, sys_d.A, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d.Bd, sys_d.B, rtol=0, atol=1e-12)


def test_python_control_tustin_output_convention():
    """Found while checking control's tustin: it returns our Ad and Bd = (I - A dt/2)^-1 B dt
    (scipy's gbt, no sqrt(dt) scaling) with Cd = C (I - A dt/2)^-1, Dd = D + C Bd / 2, i.e. the
    state xi_k = (I - A dt/2) x_k - (dt/2) B u_k; documented in Discretization."""
    A, B = SYSTEMS["random-stable-1"]
    C = np.arange(A.shape[0], dtype=float).reshape(1, -1)
    sys_d = control.c2d(control.ss(A, B, C, np.zeros((1, 2))), DT, method="tustin")
    d = discretize(A, B, DT, "tustin")
    L = np.eye(A.shape[0]) - A * DT / 2
    np.testing.assert_allclose(sys_d.C, np.linalg.solve(L.T, C.T).T, atol=1e-12)
    np.testing.assert_allclose(sys_d.D, C @ d.Bd / 2, atol=1e-12)


def test_zoh_double_integrator_closed_form():
    """The lecture: Ad = [[1, dt], [0, 1]], Bd = [dt^2/(2m), dt/m], at m = 1.3 (singular A)."""
    A, B = SYSTEMS["double-integrator"]
    d = discretize(A, B, DT)
    np.testing.assert_allclose(d.Ad, [[1, DT], [0, 1]], atol=1e-15)
    np.testing.assert_allclose(d.Bd, [[DT**2 / (2 * 1.3)], [DT / 1.3]], atol=1e-15)


def test_tustin_and_backward_euler_are_their_one_step_rules():
    """With u held over a step: trapezoidal x1 = x0 + dt/2 A (x0 + x1) + dt B u, backward Euler
    x1 = x0 + dt (A x1 + B u); and scipy's state xi = (I - alpha A dt) x - alpha dt B u for the
    rule with u at the ends of the step (Discretization's notes)."""
    A, B = SYSTEMS["random-stable-1"]
    rng = np.random.default_rng(5)
    x0, u0, u1 = rng.normal(size=4), rng.normal(size=2), rng.normal(size=2)
    d = discretize(A, B, DT, "tustin")
    x1 = d.Ad @ x0 + d.Bd @ u0
    np.testing.assert_allclose(x1, x0 + DT / 2 * A @ (x0 + x1) + DT * B @ u0, atol=1e-13)
    x1_ends = np.linalg.solve(
        np.eye(4) - A * DT / 2, x0 + DT / 2 * (A @ x0 + B @ (u0 + u1))
    )  # trapezoidal rule with u0 at the start and u1 at the end
    xi = lambda x, u: (np.eye(4) - A * DT / 2) @ x - DT / 2 * B @ u  # noqa: E731
    np.testing.assert_allclose(xi(x1_ends, u1), d.Ad @ xi(x0, u0) + d.Bd @ u0, atol=1e-13)
    d = discretize(A, B, DT, "backward-euler")
    x1 = d.Ad @ x0 + d.Bd @ u0
    np.testing.assert_allclose(x1, x0 + DT * (A @ x1 + B @ u0), atol=1e-13)


def test_foh_state_is_x_minus_gamma2_u():
    """scipy.signal.lsim (linear interpolation of u, integrated exactly) gives x_k; the foh
    recursion propagates xi_k = x_k - Bd1 u_k."""
    A, B = SYSTEMS["random-stable-1"]
    rng = np.random.default_rng(7)
    steps, x0 = 8, rng.normal(size=4)
    u = rng.normal(size=(steps + 1, 2))
    times = DT * np.arange(steps + 1)
    _, _, x_ref = scipy.signal.lsim((A, B, np.eye(4), np.zeros((4, 2))), u, times, X0=x0)
    d = discretize(A, B, DT, "foh")
    xi = x0 - d.Bd1 @ u[0]
    for j in range(steps):
        xi = d.Ad @ xi + d.Bd @ u[j]
    np.testing.assert_allclose(xi + d.Bd1 @ u[steps], x_ref[steps], atol=1e-10)


def test_registry_and_result_type():
    """One registry; 'bilinear' is Tustin; results are frozen with read-only arrays."""
    assert set(METHODS) == {"zoh", "foh", "tustin", "bilinear", "euler", "backward-euler"}
    assert METHODS["bilinear"] is METHODS["tustin"]
    assert all(entry.name == name for name, entry in METHODS.items() if name != "bilinear")
    d = discretize(*SYSTEMS["double-integrator"], DT, "bilinear")
    assert isinstance(d, Discretization) and d.method == "tustin" and d.Bd1 is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.Ad = np.eye(2)
    with pytest.raises(ValueError, match="read-only"):
        d.Ad[0, 0] = 2.0
    assert discretize(*SYSTEMS["double-integrator"], DT, "foh").Bd1.shape == (2, 1)


# ------------------------------------------------------------------------------------ exact


def test_symbolic_zoh_double_integrator_is_the_lecture_closed_form():
    """The lecture's slide, exactly: Ad = [[1, dt], [0, 1]], Bd = [dt^2/(2m), dt/m]."""
    d = discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1 / m]), dt)
    assert sp.simplify(d.Ad - sp.Matrix([[1, dt], [0, 1]])) == sp.zeros(2, 2)
    assert sp.simplify(d.Bd - sp.Matrix([dt**2 / (2 * m), dt / m])) == sp.zeros(2, 1)
    assert d.method == "zoh" and d.dt == dt


def test_symbolic_zoh_hover_matches_numeric():
    """Exact ZOH of the 12x12 hover model at the default values and dt = 0.05 equals the
    numeric (Van Loan) ZOH to 1e-12."""
    A, B = hover_AB()
    d = discretize_symbolic(A, B, dt, "zoh")
    values = HOVER_VALUES | {dt: sp.Rational(1, 20)}
    ref = discretize(numeric(A, HOVER_VALUES), numeric(B, HOVER_VALUES), DT)
    np.testing.assert_allclose(numeric(d.Ad, values), ref.Ad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(numeric(d.Bd, values), ref.Bd, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", ["euler", "tustin", "backward-euler"])
def test_symbolic_implicit_and_euler_match_numeric(method):
    """Exact Euler / Tustin / backward Euler of the hover model equal the numeric ones."""
    A, B = hover_AB()
    d = discretize_symbolic(A, B, dt, method)
    values = HOVER_VALUES | {dt: sp.Rational(1, 20)}
    ref = discretize(numeric(A, HOVER_VALUES), numeric(B, HOVER_VALUES), DT, method)
    np.testing.assert_allclose(numeric(d.Ad, values), ref.Ad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(numeric(d.Bd, values), ref.Bd, rtol=0, atol=1e-12)


def test_symbolic_foh_matches_numeric():
    """Exact first-order hold of a damped double integrator x'' = -c x' + u / m against the
    numeric (scipy-convention) one, Bd1 included."""
    c = sp.Symbol("c", positive=True)
    A, B = sp.Matrix([[0, 1], [0, -c]]), sp.Matrix([0, 1 / m])
    d = discretize_symbolic(A, B, dt, "foh")
    values = {c: sp.Rational(3, 10), m: sp.Rational(13, 10), dt: sp.Rational(1, 20)}
    ref = discretize(numeric(A, values), numeric(B, values), DT, "foh")
    for exact, approx in [(d.Ad, ref.Ad), (d.Bd, ref.Bd), (d.Bd1, ref.Bd1)]:
        np.testing.assert_allclose(numeric(exact, values), approx, rtol=0, atol=1e-14)


def fields_of(d) -> list:
    """The fields of a Discretization, each compared with == (sympy matrices, numbers)."""
    return [getattr(d, f.name) for f in dataclasses.fields(d)]


@pytest.mark.parametrize("method", ["zoh", "foh"])
def test_a_dense_symbolic_a_is_refused_by_structure(method):
    """A dense symbolic 4x4 A (a quartic characteristic polynomial with symbolic coefficients)
    has no exact hold: refused up front, naming the coupled states and the numeric
    alternative, whatever the machine's speed (no timer is involved)."""
    A = sp.Matrix(4, 4, lambda i, j: sp.Symbol(f"a{i}{j}"))
    with pytest.raises(
        NoStructuralRuleError, match=r"the states \[0, 1, 2, 3\] are coupled"
    ) as info:
        discretize_symbolic(A, sp.ones(4, 1), dt, method)
    assert "discretize(..., method='zoh')" in str(info.value)


def test_budget_is_deprecated_and_changes_nothing():
    """budget= of the exact discretisations warns (DeprecationWarning) and has no effect, even
    a microsecond or a value that used to be refused."""
    A, B = sp.Matrix([[0, 1], [0, -m]]), sp.Matrix([0, 1])
    expected = discretize_symbolic(A, B, dt, "foh")
    for budget in (1e-6, None, 0):
        with pytest.warns(DeprecationWarning, match="budget no longer has an effect"):
            got = discretize_symbolic(A, B, dt, "foh", budget=budget)
        assert fields_of(got) == fields_of(expected)


# -------------------------------------------------------------------------------- bad input

A2, B2 = SYSTEMS["double-integrator"]


@pytest.mark.parametrize("bad", [0.0, -0.1, 0])
def test_non_positive_dt_is_refused(bad):
    with pytest.raises(TimeStepError, match="dt must be a finite number > 0"):
        discretize(A2, B2, bad)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, sp.nan, sp.oo])
def test_non_finite_dt_is_refused(bad):
    with pytest.raises(NonFiniteError, match="dt must be a finite number > 0"):
        discretize(A2, B2, bad)


@pytest.mark.parametrize("bad", ["0.1", None, [0.1], np.array([0.1]), True, 0.1j])
def test_dt_that_is_not_a_number_is_refused(bad):
    with pytest.raises(TimeStepError, match="dt must be a real number"):
        discretize(A2, B2, bad)


def test_dt_as_numpy_or_sympy_number_is_accepted():
    for step in (np.float64(DT), np.array(DT), sp.Rational(1, 20)):
        np.testing.assert_allclose(discretize(A2, B2, step).Ad, [[1, DT], [0, 1]])


def test_non_square_A_is_refused():
    with pytest.raises(ShapeError, match="A must be a square matrix"):
        discretize(np.zeros((2, 3)), np.zeros((2, 1)), DT)
    with pytest.raises(ShapeError, match="A must be a square matrix"):
        discretize_symbolic(sp.zeros(2, 3), sp.zeros(2, 1), dt)


def test_B_with_the_wrong_number_of_rows_is_refused():
    with pytest.raises(ShapeError, match=r"B must have shape \(n, m\) = \(2, m\)"):
        discretize(A2, np.zeros((3, 1)), DT)
    with pytest.raises(ShapeError, match=r"B must have shape"):
        discretize(A2, np.zeros(3), DT)  # 1-D of the wrong length
    with pytest.raises(ShapeError, match=r"B must have shape"):
        discretize_symbolic(sp.zeros(2, 2), sp.zeros(3, 1), dt)


def test_one_dimensional_B_is_one_input_column():
    d = discretize(A2, np.array([0.0, 1 / 1.3]), DT)
    assert d.Bd.shape == (2, 1)
    np.testing.assert_allclose(d.Bd, discretize(A2, B2, DT).Bd)
    assert discretize_symbolic(sp.zeros(2, 2), [0, 1], dt).Bd.shape == (2, 1)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_entries_are_refused(bad):
    with pytest.raises(NonFiniteError, match="A holds NaN or infinity"):
        discretize([[0.0, bad], [0.0, 0.0]], B2, DT)
    with pytest.raises(NonFiniteError, match="B holds NaN or infinity"):
        discretize(A2, [[0.0], [bad]], DT)
    with pytest.raises(NonFiniteError, match="B holds NaN or infinity"):
        discretize_symbolic(sp.zeros(2, 2), sp.Matrix([0, sp.sympify(bad)]), dt)


def test_unknown_method_lists_the_valid_names():
    with pytest.raises(UnknownMethodError, match="zoh, foh, tustin, bilinear, euler, backward-eul"):
        discretize(A2, B2, DT, "rk4")
    with pytest.raises(ValueError, match="valid methods are"):
        discretize_symbolic(sp.zeros(2, 2), sp.zeros(2, 1), dt, "impulse")


def test_symbolic_input_to_numeric_discretize_is_refused():
    with pytest.raises(SymbolicMatrixError, match=r"A is symbolic \(holds symbols m\): use discr"):
        discretize(sp.Matrix([[0, 1], [0, -1 / m]]), B2, DT)
    with pytest.raises(SymbolicMatrixError, match=r"B is symbolic \(holds symbols m\)"):
        discretize(A2, sp.Matrix([0, 1 / m]), DT)
    with pytest.raises(SymbolicMatrixError, match="dt is symbolic"):
        discretize(A2, B2, dt)
    d = discretize(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1]), DT)  # numbers only pass
    np.testing.assert_allclose(d.Ad, [[1, DT], [0, 1]])


def test_numeric_arrays_to_discretize_symbolic_are_refused():
    with pytest.raises(SymbolicMatrixError, match="A is a numeric array: use discretize; or"):
        discretize_symbolic(A2, sp.Matrix([0, 1]), dt)
    with pytest.raises(SymbolicMatrixError, match="B is a numeric array"):
        discretize_symbolic(sp.Matrix(A2), B2, dt)


@pytest.mark.parametrize(
    "bad",
    [0, -sp.Rational(1, 10), sp.Symbol("h", negative=True), sp.Symbol("h", nonpositive=True), sp.I],
)
def test_symbolic_dt_known_not_positive_is_refused(bad):
    with pytest.raises(TimeStepError, match="dt must be positive"):
        discretize_symbolic(sp.zeros(2, 2), sp.zeros(2, 1), bad)


def test_symbolic_dt_may_be_a_plain_symbol_or_number():
    """An undeclared symbol may be positive, so it is accepted; so are numbers > 0."""
    h = sp.Symbol("h")
    assert discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), [0, 1], h).Ad == sp.Matrix(
        [[1, h], [0, 1]]
    )
    d = discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), [0, 1], sp.Rational(1, 10))
    assert d.Bd == sp.Matrix([sp.Rational(1, 200), sp.Rational(1, 10)])
    with pytest.raises(NonFiniteError):
        discretize_symbolic(sp.zeros(2, 2), sp.zeros(2, 1), sp.oo)


def test_singular_implicit_step_is_refused():
    """Tustin with dt = 2 / lambda for an eigenvalue lambda = 20 of A: I - A dt/2 singular."""
    with pytest.raises(SingularityError, match="singular"):
        discretize([[20.0]], [[1.0]], 0.1, "tustin")
    with pytest.raises(SingularityError, match="singular"):
        discretize_symbolic(sp.Matrix([[20]]), sp.Matrix([[1]]), sp.Rational(1, 10), "tustin")
