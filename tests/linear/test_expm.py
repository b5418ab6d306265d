"""Matrix exponentials: exact e^{At} against closed forms and scipy.linalg.expm, and the guards.

References: the lecture's bicycle slide (e^{At} = I + A t since A^2 = 0) and its MATLAB example
(exp vs expm of [[0, 1], [0, 0]]); textbook closed forms (Jordan block, rotation generator);
scipy.linalg.expm (Al-Mohy and Higham's scaling and squaring) at sample parameter values; and
the defining ODE d/dt e^{At} = A e^{At}, e^{A 0} = I.
"""

from __future__ import annotations

import re
import signal
import threading
import time

import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from references import hover_jacobians

from symdyn.errors import NonFiniteError, ShapeError, SymdynError
from symdyn.linear.expm import (
    BudgetError,
    ExpmBlock,
    NoClosedFormError,
    SymbolicBudgetExceeded,
    SymbolicMatrixError,
    UnknownMethodError,
    expm_numeric,
    expm_plan,
    expm_symbolic,
)

t, a, b, c, v, w = sp.symbols("t a b c v w")
D, m, g = sp.symbols("D m g", positive=True)
VALUES = {a: 0.3, b: -0.7, c: 1.1, v: 2.0, w: 1.3}
T = 0.37


def is_zero(matrix: sp.Matrix) -> bool:
    return sp.simplify(matrix) == sp.zeros(*matrix.shape)


def at_values(E: sp.Matrix, values: dict, time_: float = T) -> np.ndarray:
    """E evaluated with exact rationals then 30 digits, so cancellation costs no accuracy."""
    exact = {k: sp.nsimplify(val) for k, val in values.items()} | {t: sp.nsimplify(time_)}
    return np.array(E.xreplace(exact).evalf(30), dtype=float)


def scipy_reference(A: sp.Matrix, values: dict, time_: float = T) -> np.ndarray:
    """scipy's expm at the same values. Its error is what the tolerances of the comparisons
    with at_values (exact to 30 digits) must cover. Scaling and squaring with a Pade
    approximant is backward stable, and these matrices (|A t|_1 <= 3.7) are well
    conditioned, so any BLAS/LAPACK, CPU or rounding of its products is off by a few ulps:
    measured <= 1 ulp of max |E| here (4.4e-16 absolute for the hover, whose entries reach
    3.6, 2.2e-16 for the upper triangular case, less for the rest). 1e-14 (45 ulps of 1;
    1e-12 for the hover) leaves a wide margin. The structural zeros of triangular cases stay
    exactly zero on every machine (products of triangular matrices are triangular, and the
    Pade denominator, close to I, is factored without row exchanges), which the rtol-only
    comparisons rely on."""
    return scipy.linalg.expm(np.array(A.xreplace(values), dtype=float) * time_)


def hover_A(D: sp.Expr, m: sp.Expr, g: sp.Expr) -> sp.Matrix:
    """The structure of the quadrotor linearised at hover (by hand: tests/references.py):
    position from velocity, linear drag, gravity tilting the thrust, Euler rates from body
    rates. The input matrix's parameters do not enter A."""
    return hover_jacobians(m, g, 1, 1, 1, 1, 1, D)[0]


# ------------------------------------------------------------------- closed forms and scipy


def test_bicycle_is_identity_plus_At_by_the_nilpotent_method():
    """The lecture's bicycle slide: A = [[0, v], [0, 0]], A^2 = 0, so e^{At} = I + A t."""
    A = sp.Matrix([[0, v], [0, 0]])
    assert expm_plan(A) == (ExpmBlock((0, 1), "nilpotent"),)
    E = expm_symbolic(A, t)
    assert E == sp.eye(2) + A * t
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), atol=1e-14)


def test_nilpotent_chain_3x3_is_the_truncated_series():
    """A chain a, b with A^3 = 0: I + A t + A^2 t^2 / 2 (series by hand), and scipy."""
    A = sp.Matrix([[0, a, 0], [0, 0, b], [0, 0, 0]])
    assert [blk.method for blk in expm_plan(A)] == ["nilpotent"]
    E = expm_symbolic(A, t)
    assert is_zero(E - sp.Matrix([[1, a * t, a * b * t**2 / 2], [0, 1, b * t], [0, 0, 1]]))
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), atol=1e-14)


def test_nilpotent_without_triangular_structure():
    """[[a, a], [-a, -a]] squares to zero but is no permuted triangle: still I + A t."""
    A = sp.Matrix([[a, a], [-a, -a]])
    assert [blk.method for blk in expm_plan(A)] == ["nilpotent"]
    assert is_zero(expm_symbolic(A, t) - (sp.eye(2) + A * t))


def test_jordan_block_with_repeated_symbolic_eigenvalue():
    """Textbook: e^{[[a, 1], [0, a]] t} = e^{a t} [[1, t], [0, 1]]."""
    A = sp.Matrix([[a, 1], [0, a]])
    assert [blk.method for blk in expm_plan(A)] == ["triangular"]
    E = expm_symbolic(A, t)
    assert is_zero(E - sp.exp(a * t) * sp.Matrix([[1, t], [0, 1]]))
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), rtol=1e-14)


def test_upper_triangular_with_distinct_symbolic_eigenvalues():
    """Eigenvalues a, b, c: against scipy, and the defining ODE E' = A E with E(0) = I."""
    A = sp.Matrix([[a, 1, 2], [0, b, 3], [0, 0, c]])
    E = expm_symbolic(A, t)
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), rtol=1e-13)
    assert is_zero(E.diff(t) - A * E)
    assert E.subs(t, 0).applyfunc(sp.simplify) == sp.eye(3)


def test_lower_triangular_is_permuted_to_upper():
    """[[a, 0], [1, b]] is triangular in the order (1, 0); scipy as the reference."""
    A = sp.Matrix([[a, 0], [1, b]])
    assert expm_plan(A) == (ExpmBlock((1, 0), "triangular"),)
    E = expm_symbolic(A, t)
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), rtol=1e-13)


def test_rotation_generator_gives_rotation_matrix():
    """Textbook: e^{[[0, -w], [w, 0]] t} = [[cos wt, -sin wt], [sin wt, cos wt]]."""
    A = sp.Matrix([[0, -w], [w, 0]])
    assert [blk.method for blk in expm_plan(A)] == ["sympy"]
    E = expm_symbolic(A, t)
    expected = sp.Matrix([[sp.cos(w * t), -sp.sin(w * t)], [sp.sin(w * t), sp.cos(w * t)]])
    assert is_zero(E - expected)
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), atol=1e-14)


def test_block_diagonal_mix_is_decoupled():
    """A bicycle, a rotation and a Jordan block interleaved in states 0..5 are found as three
    blocks, each by its own method; the assembled result against scipy."""
    A = sp.zeros(6, 6)
    A[0, 3] = v  # bicycle block on states (0, 3)
    A[1, 4], A[4, 1] = -w, w  # rotation block on states (1, 4)
    A[2, 2], A[2, 5], A[5, 5] = a, 1, a  # Jordan block on states (2, 5)
    assert expm_plan(A) == (
        ExpmBlock((0, 3), "nilpotent"),
        ExpmBlock((1, 4), "sympy"),
        ExpmBlock((2, 5), "triangular"),
    )
    E = expm_symbolic(A, t)
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), atol=1e-14)
    assert E[0, 1] == 0 and E[1, 2] == 0  # no coupling appears between blocks


def test_hover_quadrotor_12x12_is_exact():
    """The linearised quadrotor at hover with drag (eigenvalues 0 and -D/m): against scipy at
    D = 0.1, m = 1, g = 9.81, t = 0.37, and the defining ODE. budget=None: how long sympy
    takes depends on the machine and its load, and is no part of this test's verdict."""
    A = hover_A(D, m, g)
    E = expm_symbolic(A, t, budget=None)
    values = {D: 0.1, m: 1.0, g: 9.81}
    np.testing.assert_allclose(at_values(E, values), scipy_reference(A, values), atol=1e-12)
    assert is_zero(E.diff(t) - A * E)
    assert {blk.method for blk in expm_plan(A)} == {"triangular", "nilpotent"}


def test_forced_methods_agree_or_refuse():
    """method='sympy' on the bicycle gives the nilpotent result; forcing a method that does not
    apply raises NoClosedFormError; unknown names list the valid ones."""
    bicycle = sp.Matrix([[0, v], [0, 0]])
    assert is_zero(expm_symbolic(bicycle, t, method="sympy") - (sp.eye(2) + bicycle * t))
    assert is_zero(expm_symbolic(bicycle, t, method="triangular") - (sp.eye(2) + bicycle * t))
    rotation = sp.Matrix([[0, -w], [w, 0]])
    with pytest.raises(NoClosedFormError, match="not nilpotent"):
        expm_symbolic(rotation, t, method="nilpotent")
    with pytest.raises(NoClosedFormError, match="not triangular"):
        expm_symbolic(rotation, t, method="triangular")
    with pytest.raises(UnknownMethodError, match="auto, nilpotent, triangular, spectral, sympy"):
        expm_symbolic(rotation, t, method="pade")


# ------------------------------------------------------------------------ the lecture's trap


def test_elementwise_exp_is_not_the_matrix_exponential():
    """The lecture's MATLAB example: exp([0 1; 0 0]) = [1 e; 1 1] elementwise (numpy.exp does
    the same), while expm([0 1; 0 0]) = [1 1; 0 1] = I + A."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(np.exp(A), [[1.0, np.e], [1.0, 1.0]])
    np.testing.assert_allclose(expm_numeric(A), [[1.0, 1.0], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(expm_numeric(A, 2.5), np.eye(2) + 2.5 * A, atol=1e-15)


# ------------------------------------------------------------------------------------ guards


def test_symbolic_matrix_to_expm_numeric_is_refused():
    """A sympy Matrix (or object array) with symbols names the right function; numbers pass."""
    with pytest.raises(SymbolicMatrixError, match=r"A is symbolic \(holds symbols v\): use exp"):
        expm_numeric(sp.Matrix([[0, v], [0, 0]]))
    with pytest.raises(TypeError, match="use expm_symbolic, or substitute numbers first"):
        expm_numeric(np.array([[0, v], [0, 0]], dtype=object))
    with pytest.raises(SymbolicMatrixError, match="t is symbolic"):
        expm_numeric([[0.0, 1.0], [0.0, 0.0]], t)
    numbers_only = sp.Matrix([[0, sp.Rational(1, 2)], [0, sp.pi]])
    # rtol 1e-15 is no cross-machine comparison: float(pi) is the correctly rounded double,
    # as np.pi, so both sides are scipy's expm of the same doubles in the same process
    np.testing.assert_allclose(
        expm_numeric(numbers_only, T),
        scipy.linalg.expm(np.array([[0, 0.5], [0, np.pi]]) * T),
        rtol=1e-15,
    )


def test_numeric_array_to_expm_symbolic_is_refused():
    """A numpy array names expm_numeric and sympy.Matrix(A)."""
    with pytest.raises(SymbolicMatrixError, match="A is a numeric array: use expm_numeric; or"):
        expm_symbolic(np.eye(2), t)
    assert expm_symbolic([[0, v], [0, 0]], t) == sp.Matrix([[1, t * v], [0, 1]])  # lists pass


@pytest.mark.parametrize(
    "A", [np.zeros((2, 3)), np.zeros(3), np.zeros((2, 2, 2)), np.zeros((0, 0)), 1.0]
)
def test_expm_numeric_refuses_non_square(A):
    """Only (n, n) with n >= 1 is a square matrix."""
    with pytest.raises(ShapeError, match="square"):
        expm_numeric(A)


def test_expm_symbolic_refuses_non_square():
    with pytest.raises(ShapeError, match="square"):
        expm_symbolic(sp.Matrix([[a, b, c]]), t)
    with pytest.raises(ShapeError, match="sympy Matrix"):
        expm_symbolic(a, t)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_entries_and_times_are_refused(bad):
    """NaN and infinity in A or t, numeric and symbolic."""
    with pytest.raises(NonFiniteError):
        expm_numeric([[0.0, bad], [0.0, 0.0]])
    with pytest.raises(NonFiniteError):
        expm_numeric(np.eye(2), bad)
    with pytest.raises(NonFiniteError):
        expm_symbolic(sp.Matrix([[0, sp.sympify(bad)], [0, 0]]), t)
    with pytest.raises(NonFiniteError):
        expm_symbolic(sp.eye(2), sp.sympify(bad))


def test_non_numeric_inputs_are_shape_errors():
    """Strings and arrays where scalars belong (the project's ShapeError for "not numeric")."""
    with pytest.raises(ShapeError):
        expm_numeric([["a", "b"], ["c", "d"]])
    with pytest.raises(ShapeError):
        expm_numeric(np.eye(2), [1.0, 2.0])
    with pytest.raises(ShapeError):
        expm_numeric(np.eye(2), "1")


def test_errors_share_the_symdyn_base():
    """Every new error is a SymdynError and the built-in a user would catch."""
    assert issubclass(SymbolicMatrixError, SymdynError) and issubclass(
        SymbolicMatrixError, TypeError
    )
    assert issubclass(SymbolicBudgetExceeded, TimeoutError)
    assert issubclass(NoClosedFormError, ArithmeticError)
    assert issubclass(UnknownMethodError, ValueError) and issubclass(BudgetError, ValueError)


# ------------------------------------------------------------------------------------ budget


def dense_symbolic(n: int) -> sp.Matrix:
    return sp.Matrix(n, n, lambda i, j: sp.Symbol(f"a{i}{j}"))


def test_budget_stops_a_hard_case_and_restores_the_previous_handler():
    """A dense 5x5 symbolic matrix (a quintic characteristic polynomial) cannot finish; with
    budget=0.5 it is stopped, and the caller's SIGALRM handler and timer are back in place
    afterwards (the timer resumed, charged with the time that passed).

    Robust on a slow or loaded machine: the stop is checked by what the error reports and
    by the state of the handler and timer, and the only bound on elapsed time is a generous
    one (below)."""
    fired = []

    def previous_handler(signum, frame):
        fired.append(signum)

    caller_delay = 600.0  # the caller's own timer: far longer than this test can take
    old = signal.signal(signal.SIGALRM, previous_handler)
    try:
        start = time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, caller_delay)
        with pytest.raises(
            SymbolicBudgetExceeded,
            match=r"expm_symbolic ran \d+\.\d\d s and was stopped at its budget of 0\.5 s: "
            r"use expm_numeric",
        ) as info:
            expm_symbolic(dense_symbolic(5), t, budget=0.5)
        remaining, _ = signal.getitimer(signal.ITIMER_REAL)
        elapsed = time.monotonic() - start
        # the reported run time: not before the budget (SIGALRM never comes early), and no
        # longer than the call took (0.005: the message's rounding to 2 decimals)
        reported = float(re.search(r"ran (\d+\.\d\d) s", str(info.value)).group(1))
        assert 0.5 - 0.005 <= reported <= elapsed + 0.005
        # Promptness is the feature, so it keeps a bound, sized for any machine: unguarded,
        # this case runs for hours; guarded, the alarm lands at 0.5 s and is acted on at the
        # next bytecode (a long C call inside sympy can delay that). 60 s = 120 budgets is
        # crossed only by a guard that failed, never by a slow or loaded machine.
        assert elapsed < 60.0
        assert signal.getsignal(signal.SIGALRM) is previous_handler
        # resumed, not restarted: charged at least the budget's 0.5 s; and not charged more
        # than the time that passed (2 * elapsed covers the few statements between the
        # module's clock reading and its pause of the timer, however the machine stretches
        # them); 0.01 s for the timer's and the clock's granularity
        assert caller_delay - 2 * elapsed - 0.01 <= remaining <= caller_delay - 0.5 + 0.01
        assert fired == []
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_budget_is_not_enforced_outside_the_main_thread():
    """Documented: SIGALRM belongs to the main thread, so a worker thread runs unbounded (here a
    quick case, which must still work)."""
    results = []
    worker = threading.Thread(
        target=lambda: results.append(expm_symbolic(sp.Matrix([[0, v], [0, 0]]), t, budget=0.5))
    )
    worker.start()
    worker.join(timeout=30)
    assert results == [sp.Matrix([[1, t * v], [0, 1]])]


@pytest.mark.parametrize("budget", [0, -1.0, float("nan"), "fast", True])
def test_bad_budgets_are_refused(budget):
    with pytest.raises(BudgetError, match="positive number of seconds"):
        expm_symbolic(sp.eye(2), t, budget=budget)


def test_no_budget_means_no_limit():
    assert expm_symbolic(sp.Matrix([[a]]), t, budget=None) == sp.Matrix([[sp.exp(a * t)]])
    assert expm_symbolic(sp.Matrix([[a]]), t, budget=float("inf")) == sp.Matrix([[sp.exp(a * t)]])


def test_a_caller_timer_due_during_the_computation_fires_just_after():
    """The caller's timer is paused while the budget runs, then resumed: one that fell due in
    the meantime fires right after the call, into the caller's own handler."""
    fired = []
    old = signal.signal(signal.SIGALRM, lambda signum, frame: fired.append(signum))
    try:
        signal.setitimer(signal.ITIMER_REAL, 1e-3)
        # A finite budget, so that the guard (which pauses the caller's timer) is in force,
        # but one that no machine runs out of: this test is about the caller's timer, not
        # speed. The hover case takes far longer than 1 ms: were the timer not paused, it
        # would fall due into the guard's handler and end the call with
        # SymbolicBudgetExceeded.
        E = expm_symbolic(hover_A(D, m, g), t, budget=3600)
        # resumed with at least 1 ms left: wait for it (the 60 s only bounds a broken timer)
        deadline = time.monotonic() + 60.0
        while not fired and time.monotonic() < deadline:
            time.sleep(1e-3)
        assert fired == [signal.SIGALRM]
        assert E[0, 0] == 1
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
