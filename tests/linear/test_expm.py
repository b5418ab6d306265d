"""Matrix exponentials: exact e^{At} against closed forms and scipy.linalg.expm, and the guards.

References: the lecture's bicycle slide (e^{At} = I + A t since A^2 = 0) and its MATLAB example
(exp vs expm of [[0, 1], [0, 0]]); textbook closed forms (Jordan block, rotation generator);
scipy.linalg.expm (Al-Mohy and Higham's scaling and squaring) at sample parameter values; and
the defining ODE d/dt e^{At} = A e^{At}, e^{A 0} = I.
"""

from __future__ import annotations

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
    NoStructuralRuleError,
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
    """Textbook: e^{[[0, -w], [w, 0]] t} = [[cos wt, -sin wt], [sin wt, cos wt]]: a symbolic
    2x2 block, the smallest case of the block-triangular method (its adjugate over s^2 + w^2,
    inverted term by term), exactly the textbook form; sympy's general path agrees."""
    A = sp.Matrix([[0, -w], [w, 0]])
    assert [blk.method for blk in expm_plan(A)] == ["block-triangular"]
    E = expm_symbolic(A, t)
    expected = sp.Matrix([[sp.cos(w * t), -sp.sin(w * t)], [sp.sin(w * t), sp.cos(w * t)]])
    assert E == expected
    assert is_zero(expm_symbolic(A, t, method="sympy") - expected)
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
        ExpmBlock((1, 4), "block-triangular"),
        ExpmBlock((2, 5), "triangular"),
    )
    E = expm_symbolic(A, t)
    np.testing.assert_allclose(at_values(E, VALUES), scipy_reference(A, VALUES), atol=1e-14)
    assert E[0, 1] == 0 and E[1, 2] == 0  # no coupling appears between blocks


def test_hover_quadrotor_12x12_is_exact():
    """The linearised quadrotor at hover with drag (eigenvalues 0 and -D/m): against scipy at
    D = 0.1, m = 1, g = 9.81, t = 0.37, and the defining ODE."""
    A = hover_A(D, m, g)
    E = expm_symbolic(A, t)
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
    with pytest.raises(NoClosedFormError, match="holds symbols"):
        expm_symbolic(rotation, t, method="spectral")
    assert is_zero(
        expm_symbolic(rotation, t, method="block-triangular") - expm_symbolic(rotation, t)
    )
    with pytest.raises(NoClosedFormError, match="strongly coupled sub-block of 3 or more"):
        expm_symbolic(dense_symbolic(3), t, method="block-triangular")
    with pytest.raises(
        UnknownMethodError, match="auto, nilpotent, triangular, spectral, block-triangular, sympy"
    ):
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


# ------------------------------------------------------------ decided by structure, no timer


def dense_symbolic(n: int) -> sp.Matrix:
    return sp.Matrix(n, n, lambda i, j: sp.Symbol(f"a{i}{j}"))


@pytest.mark.parametrize(("n", "detail"), [(4, "irreducible quartic factor"), (5, "")])
def test_a_dense_symbolic_block_is_refused_before_any_work(n, detail, monkeypatch):
    """A dense symbolic 4x4 or 5x5 (a quartic or quintic characteristic polynomial with
    symbolic coefficients, whose roots are no closed form; the 5x5 ran for hours in sympy) meets
    no structural rule: NoStructuralRuleError names the block, the rule it fails and the
    alternatives, and no exponential is attempted (each method is replaced by one that fails
    this test if it is called)."""
    import symdyn.linear.expm as expm_module

    def attempted(*args):
        raise AssertionError("an exponential was attempted for a refused block")

    for name in ("expm_nilpotent", "expm_triangular", "expm_spectral", "expm_block_triangular",
                 "expm_sympy"):  # fmt: skip
        monkeypatch.setattr(expm_module, name, attempted)
    (block,) = expm_plan(dense_symbolic(n))
    assert block.method == "refused" and block.indices == tuple(range(n))
    with pytest.raises(NoStructuralRuleError) as info:
        expm_symbolic(dense_symbolic(n), t)
    message = str(info.value)
    assert f"the states {list(range(n))} are coupled in a cycle" in message
    assert f"strongly connected block of size {n}" in message and detail in message
    assert "use expm_numeric" in message and "method='sympy'" in message
    assert isinstance(info.value, NoClosedFormError)  # callers catching the old error still do


def test_a_refusal_names_only_the_block_no_rule_covers():
    """A rational 3-cycle with the irreducible cubic s^3 - s - 1 next to a bicycle block: the
    refusal names states 1..3 and the cubic over the rationals, not the bicycle's states."""
    A = sp.zeros(5, 5)
    A[0, 4] = v
    A[1, 2], A[2, 3], A[3, 1], A[3, 2] = 1, 1, 1, 1  # companion of s^3 - s - 1
    assert [blk.method for blk in expm_plan(A)] == ["nilpotent", "refused"]
    with pytest.raises(NoStructuralRuleError, match=r"states \[1, 2, 3\] are coupled") as info:
        expm_symbolic(A, t)
    assert "irreducible factor of degree 3 or more over the rationals" in str(info.value)
    assert "[0, 4]" not in str(info.value)


def test_sympy_general_path_is_still_available_on_request():
    """method='sympy' runs sympy's Matrix.exp on a refused structure where it can: the rational
    3-cycle with the reducible s^3 - s = s (s - 1) (s + 1) is spectral under 'auto', and
    sympy's path gives the same (by the defining ODE and at t = 0)."""
    A = sp.Matrix([[0, 1, 0], [0, 0, 1], [0, 1, 0]])
    assert expm_plan(A, method="sympy") == (ExpmBlock((0, 1, 2), "sympy"),)
    E = expm_symbolic(A, t, method="sympy")
    assert is_zero(E - expm_symbolic(A, t))
    assert is_zero(E.diff(t) - A * E) and E.subs(t, 0) == sp.eye(3)


@pytest.mark.parametrize("budget", [None, 1e-6, 0.5, 3600, float("inf"), 0, "fast"])
def test_budget_is_deprecated_and_changes_nothing(budget):
    """budget= is accepted with a DeprecationWarning and has no effect, whatever its value (one
    that used to be refused, or a microsecond that used to stop the 12x12 hover): the same
    result as without it."""
    A = hover_A(D, m, g)
    with pytest.warns(DeprecationWarning, match="budget no longer has an effect"):
        E = expm_symbolic(A, t, budget=budget)
    assert E == expm_symbolic(A, t)
    with pytest.warns(DeprecationWarning, match="decided by structure"):
        assert expm_plan(A, budget=budget) == expm_plan(A)
