"""Exact exponentials by structure: the spectral closed form of rational matrices, the
resolvent of symbolic triangular and block-triangular ones (evaluated at random rational values
of their symbols), and the ZOH and FOH built on them.

References: the textbook closed form of a 2x2 with eigenvalues a +- i b,
e^{At} = e^{at} (cos(bt) I + sin(bt) / b (A - a I)); mpmath's expm at 50 digits (an
independent arbitrary-precision Taylor/Pade implementation) at random times; scipy.linalg.expm
and symdyn's numeric (Van Loan, scipy-convention) ZOH and FOH; the defining ODE
d/dt e^{At} = A e^{At}, e^{A 0} = I, checked exactly.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from symdyn.linear.discretize import discretize, discretize_symbolic
from symdyn.linear.expm import (
    ExpmBlock,
    NoClosedFormError,
    NoStructuralRuleError,
    expm_plan,
    expm_symbolic,
)
from symdyn.linear.expm_closed_form import collect_exponentials, spectral_factors

R = sp.Rational
t = sp.Symbol("t")
dt = sp.Symbol("dt", positive=True)

#: The lightly damped oscillator of issue 14 (eigenvalues -1/10 +- i sqrt(399)/10).
OSCILLATOR = sp.Matrix([[0, 1], [-4, -R(1, 5)]])
#: Two masses and three springs with light damping: eigenvalues in two complex pairs,
#: characteristic polynomial (s^2 + s/10 + 1)(s^2 + s/10 + 3).
TWO_MASS = sp.Matrix([[0, 0, 1, 0], [0, 0, 0, 1], [-2, 1, -R(1, 10), 0], [1, -2, 0, -R(1, 10)]])

#: Rational matrices, one per kind of eigen-structure the spectral method handles.
MATRICES = {
    "oscillator (complex pair)": OSCILLATOR,
    "two-mass (two complex pairs)": TWO_MASS,
    "real irrational pair 1 +- sqrt(7)": sp.Matrix([[1, 2], [3, -1]]),
    "repeated complex pair +-i, defective": sp.Matrix(
        [[0, 1, 1, 0], [-1, 0, 0, 1], [0, 0, 0, 1], [0, 0, -1, 0]]
    ),
    "complex pair and rational -1": sp.Matrix([[1, 2, 0], [-3, 1, 1], [0, 0, -1]]),
    "Van Loan of the oscillator (pair and 0)": sp.Matrix([[0, 1, 0], [-4, -R(1, 5), 1], [0, 0, 0]]),
    "rational eigenvalues 1, 2, 2, defective (S J S^-1)": sp.Matrix(
        [[1, 1, 0], [-R(1, 2), R(5, 2), R(1, 2)], [-R(1, 2), R(1, 2), R(3, 2)]]
    ),
}

#: Random times, both signs (e^{-At} is the inverse), fixed seed.
TIMES = np.random.default_rng(14).uniform(-2.0, 3.0, size=4)


def to_mp(M: sp.Matrix) -> mpmath.matrix:
    """An exact (or 60-digit) sympy matrix as a 50-digit mpmath matrix."""
    with mpmath.workdps(50):
        return mpmath.matrix([[mpmath.mpf(str(e.evalf(60))) for e in row] for row in M.tolist()])


def mp_expm(M: sp.Matrix) -> mpmath.matrix:
    with mpmath.workdps(50):
        return mpmath.expm(to_mp(M))


def mp_reference(A: sp.Matrix, time_: float) -> mpmath.matrix:
    return mp_expm(A * sp.nsimplify(time_))


def closed_at(E: sp.Matrix, time_: float) -> mpmath.matrix:
    return to_mp(E.xreplace({t: sp.nsimplify(time_)}))


def relative_difference(X: mpmath.matrix, Y: mpmath.matrix) -> float:
    with mpmath.workdps(50):
        return float(mpmath.mnorm(X - Y, 1) / mpmath.mnorm(Y, 1))


# ------------------------------------------------------------------------------- the plan


@pytest.mark.parametrize("name", list(MATRICES))
def test_rational_cyclic_blocks_get_the_spectral_method(name):
    """Every case is one block with a cycle of couplings (neither nilpotent nor triangular):
    before the spectral method, each went to sympy's Matrix.exp."""
    A = MATRICES[name]
    assert expm_plan(A) == (ExpmBlock(tuple(range(A.rows)), "spectral"),)


def test_what_the_spectral_method_refuses():
    """Symbols (a 2x2 block: the block-triangular method instead), floats, and an irreducible
    cubic over Q (s^3 - 2: Cardano's radicals are no useful closed form, and no other rule
    covers a 3-cycle: refused up front) are not spectral."""
    a = sp.Symbol("a")
    rotation = sp.Matrix([[0, -a], [a, 0]])
    assert spectral_factors(rotation) is None
    assert expm_plan(rotation) == (ExpmBlock((0, 1), "block-triangular"),)
    assert spectral_factors(sp.Matrix([[0, 1.0], [-4.0, -0.2]])) is None
    companion = sp.Matrix([[0, 1, 0], [0, 0, 1], [2, 0, 0]])  # s^3 - 2
    assert spectral_factors(companion) is None
    assert expm_plan(companion)[0].method == "refused"
    with pytest.raises(NoStructuralRuleError, match="irreducible factor of degree 3 or more"):
        expm_symbolic(companion, t)
    with pytest.raises(NoClosedFormError, match="degree 3 or more"):
        expm_plan(companion, method="spectral")


# ------------------------------------------------------------------------ closed forms


def test_oscillator_is_the_textbook_2x2_closed_form():
    """a = -1/10, b = sqrt(399)/10: e^{At} = e^{at} (cos(bt) I + sin(bt)/b (A - a I)), exactly
    (the difference collects to the zero matrix: the functions are linearly independent)."""
    a, b = -R(1, 10), sp.sqrt(399) / 10
    expected = sp.exp(a * t) * (
        sp.cos(b * t) * sp.eye(2) + sp.sin(b * t) / b * (OSCILLATOR - a * sp.eye(2))
    )
    E = expm_symbolic(OSCILLATOR, t)
    assert (E - expected).applyfunc(collect_exponentials) == sp.zeros(2, 2)


@pytest.mark.parametrize("name", list(MATRICES))
def test_real_form_solves_the_defining_ode_exactly(name):
    """Real form: no I, no cosh or sinh; E' = A E and E(0) = I hold exactly (collected to 0)."""
    A = MATRICES[name]
    E = expm_symbolic(A, t)
    assert not E.has(sp.I, sp.cosh, sp.sinh)
    assert (E.diff(t) - A * E).applyfunc(collect_exponentials) == sp.zeros(*A.shape)
    assert E.subs(t, 0) == sp.eye(A.rows)


@pytest.mark.parametrize("name", list(MATRICES))
def test_against_mpmath_at_50_digits(name):
    """Both sides hold ~50 correct digits (the closed form evaluated by evalf(50), mpmath's expm
    at 50 digits of a matrix with |A t|_1 <= 15): 1e-40 leaves 10 digits for the
    cancellation inside either evaluation."""
    A = MATRICES[name]
    E = expm_symbolic(A, t)
    for time_ in TIMES:
        assert relative_difference(closed_at(E, time_), mp_reference(A, time_)) < 1e-40


@pytest.mark.parametrize("name", list(MATRICES))
def test_against_scipy(name):
    """scipy's expm is backward stable: its normwise relative error is a few ulps times the
    condition of e^{At} at these |A t|_1 <= 15 (measured <= 2e-14); 1e-12 leaves a margin."""
    A = MATRICES[name]
    E = expm_symbolic(A, t)
    for time_ in TIMES:
        reference = scipy.linalg.expm(np.array(A, dtype=float) * time_)
        exact = np.array(E.xreplace({t: sp.nsimplify(time_)}).evalf(30), dtype=float)
        error = np.linalg.norm(exact - reference, 1) / np.linalg.norm(reference, 1)
        assert error < 1e-12


# ------------------------------------------------------------- symbolic blocks (resolvent)

pa, pb, pc, pd, pe = sp.symbols("a b c d e")
pk = sp.Symbol("k", positive=True)

#: Symbolic blocks, one per kind the resolvent methods handle, and the method each gets.
SYMBOLIC = {
    "triangular, repeated eigenvalues a, a, d, d": (
        sp.Matrix([[pa, 1, pb, 0], [0, pa, 1, pc], [0, 0, pd, 1], [0, 0, 0, pd]]),
        "triangular",
    ),
    "oscillator, complex pair": (sp.Matrix([[0, 1], [-pk, -pe]]), "block-triangular"),
    "real pair +- sqrt(k)": (sp.Matrix([[0, 1], [pk, 0]]), "block-triangular"),
    "oscillator driven by a state (Van Loan shape)": (
        sp.Matrix([[0, 1, 0], [-pk, -pe, pb], [0, 0, pa]]),
        "block-triangular",
    ),
    "two coupled oscillators, repeated complex pair, defective": (
        sp.Matrix([[0, 1, 1, 0], [-pk, 0, 0, 1], [0, 0, 0, 1], [0, 0, -pk, 0]]),
        "block-triangular",
    ),
    "a state feeding an oscillator": (
        sp.Matrix([[pa, 1, 0], [0, 0, 1], [0, -pk, pe]]),
        "block-triangular",
    ),
}


def random_values(rng: np.random.Generator) -> dict[sp.Symbol, sp.Rational]:
    """Random rationals (fixed seed): a, b, c, d in [-2, 2], e (damping) in [0, 1/2], k in
    [1, 5], so that the oscillators stay oscillators (e^2 < 4 k) and every value is exact."""

    def rational(low: float, high: float) -> sp.Rational:
        return sp.Rational(int(rng.integers(round(low * 64), round(high * 64) + 1)), 64)

    values = {x: rational(-2, 2) for x in (pa, pb, pc, pd)}
    return values | {pe: rational(0, 0.5), pk: rational(1, 5)}


@pytest.mark.parametrize("name", list(SYMBOLIC))
def test_symbolic_blocks_against_mpmath_at_50_digits(name):
    """Each symbolic case at three random rational points (fixed seed) and the random times:
    the closed form evaluated at 60 digits against mpmath's 50-digit expm of the same exact
    matrix (|A t|_1 <= 18). 1e-40, as for the spectral cases: both sides hold ~50 digits, and
    10 are left for the cancellation inside either evaluation."""
    A, method = SYMBOLIC[name]
    assert [blk.method for blk in expm_plan(A)] == [method]
    E = expm_symbolic(A, t)
    assert not E.has(sp.I, sp.cosh, sp.sinh)
    rng = np.random.default_rng(1414)
    for _ in range(3):
        values = random_values(rng)
        point, at_point = A.xreplace(values), E.xreplace(values)
        for time_ in TIMES:
            error = relative_difference(closed_at(at_point, time_), mp_reference(point, time_))
            assert error < 1e-40, (values, time_, error)


# -------------------------------------------------------------------------- ZOH and FOH


def mp_van_loan(A: sp.Matrix, B: sp.Matrix, step: sp.Rational, hold: str) -> list[sp.Matrix]:
    """Ad, Bd (and Bd1) from the augmented exponential at 50 digits (mpmath), scipy's FOH
    convention: Bd = Gamma1 - Gamma2 + Phi Gamma2, Bd1 = Gamma2."""
    n, m = B.shape
    size = n + m if hold == "zoh" else n + 2 * m
    M = sp.zeros(size, size)
    M[:n, :n], M[:n, n : n + m] = A * step, B * step
    if hold == "foh":
        M[n : n + m, n + m :] = sp.eye(m)
    with mpmath.workdps(50):
        E = sp.Matrix(mp_expm(M).tolist())
    phi, gamma1 = E[:n, :n], E[:n, n : n + m]
    if hold == "zoh":
        return [phi, gamma1]
    gamma2 = E[:n, n + m :]
    return [phi, gamma1 - gamma2 + phi * gamma2, gamma2]


@pytest.mark.parametrize("hold", ["zoh", "foh"])
@pytest.mark.parametrize(
    "A, B",
    [(OSCILLATOR, sp.Matrix([0, 1])), (TWO_MASS, sp.Matrix([[0, 0], [0, 0], [1, 0], [0, 1]]))],
    ids=["oscillator", "two-mass"],
)
def test_exact_hold_against_mpmath_and_numeric(A, B, hold):
    """Exact ZOH/FOH at dt = 37/100 and 2: to 1e-40 relative of mpmath's 50-digit Van Loan
    exponential (both ~50 digits, as above), and to 1e-13 of symdyn's numeric discretize
    (scipy's expm of |M dt|_1 <= 13: a few ulps times its condition)."""
    d = discretize_symbolic(A, B, dt, hold)
    exact = [d.Ad, d.Bd] + ([d.Bd1] if hold == "foh" else [])
    assert not any(X.has(sp.I, sp.cosh, sp.sinh) for X in exact)
    for step in (R(37, 100), R(2)):
        reference = mp_van_loan(A, B, step, hold)
        numeric = discretize(np.array(A, dtype=float), np.array(B, dtype=float), float(step), hold)
        numeric_parts = [numeric.Ad, numeric.Bd] + ([numeric.Bd1] if hold == "foh" else [])
        for X, Y, Z in zip(exact, reference, numeric_parts):
            value = to_mp(X.xreplace({dt: step}))
            assert relative_difference(value, to_mp(Y)) < 1e-40
            scale = np.linalg.norm(Z, 1)
            np.testing.assert_allclose(
                np.array(value.tolist(), dtype=float), Z, rtol=0, atol=1e-13 * scale
            )


def test_double_integrator_foh_is_the_polynomial_closed_form():
    """The lecture's double integrator (nilpotent, not spectral) keeps its exact polynomials:
    Phi = [[1, dt], [0, 1]], Gamma2 = [dt^2/6, dt/2] (int_0^dt e^{As}(dt - s) ds B / dt), and
    Bd = Gamma1 - Gamma2 + Phi Gamma2 = [dt^2/2 - dt^2/6 + 2 dt^2/3, dt] = [dt^2, dt]; and
    the numeric FOH at dt = 0.37."""
    d = discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1]), dt, "foh")
    assert d.Ad == sp.Matrix([[1, dt], [0, 1]])
    assert sp.simplify(d.Bd1 - sp.Matrix([dt**2 / 6, dt / 2])) == sp.zeros(2, 1)
    assert sp.simplify(d.Bd - sp.Matrix([dt**2, dt])) == sp.zeros(2, 1)
    numeric = discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.37, "foh")
    # 1e-15: scipy's expm of a nilpotent 4x4 is its truncated series, within an ulp or two
    np.testing.assert_allclose(numeric.Bd.ravel(), [0.37**2, 0.37], rtol=1e-15)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_symbolic_oscillator_hold_against_mpmath(hold):
    """The oscillator with symbolic stiffness k and damping e (a symbolic 2x2 block inside
    Van Loan's matrix: the block-triangular method), at three random rational (k, e) and
    dt = 37/100 and 2: to 1e-40 relative of mpmath's 50-digit Van Loan exponential (both
    ~50 digits, as above)."""
    A, B = sp.Matrix([[0, 1], [-pk, -pe]]), sp.Matrix([0, 1])
    d = discretize_symbolic(A, B, dt, hold)
    exact = [d.Ad, d.Bd] + ([d.Bd1] if hold == "foh" else [])
    assert not any(X.has(sp.I, sp.cosh, sp.sinh) for X in exact)
    rng = np.random.default_rng(2718)
    for _ in range(3):
        values = random_values(rng)
        for step in (R(37, 100), R(2)):
            reference = mp_van_loan(A.xreplace(values), B, step, hold)
            for X, Y in zip(exact, reference):
                value = to_mp(X.xreplace(values | {dt: step}))
                assert relative_difference(value, to_mp(Y)) < 1e-40, (values, step)
