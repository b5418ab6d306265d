"""Process-noise discretisation by Van Loan: ``Ad`` and ``Qd``, numeric and exact.

References, test by test:

- the double integrator's closed form ``Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``
  (``int_0^dt [s, 1]^T q [s, 1] ds`` by hand) and ``Ad = [[1, dt], [0, 1]]``;
- a 50-digit quadrature: ``mpmath.quad`` (tanh-sinh) of ``e^{A s} G Qc G^T e^{A^T s}`` with
  ``e^{A s}`` from ``mpmath.expm`` at ``mp.dps = 50``, independent of symdyn's exponentials,
  on a 3-state damped oscillator driven through a first-order lag (2 noise inputs, a full
  ``Qc``); the exact route is checked against the same quadrature at 40 digits;
- invariants of the exact ``Qd``: symmetry, positive semi-definiteness, the semigroup
  identity ``Qd(2 dt) = Ad Qd Ad^T + Qd`` (split the integral at ``dt``), and the small-step
  limit ``Qd / dt = G Qc G^T + (A W + W A^T) dt / 2 + O(dt^2)`` (Taylor expansion of the
  integrand);
- for a linearisation: the same function on its ``A`` and ``B`` columns.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy as sp

from symdyn import linearize, linearize_symbolic, load_model
from symdyn.errors import (
    ModelError,
    NonFiniteError,
    NoStructuralRuleError,
    ShapeError,
    SymbolicMatrixError,
    TimeStepError,
)
from symdyn.linear.noise import (
    _van_loan,
    discretize_noise,
    discretize_noise_linearization,
    discretize_noise_symbolic,
)

EPS = float(np.finfo(float).eps)
DOUBLE_INTEGRATOR = np.array([[0.0, 1.0], [0.0, 0.0]])

# The 3-state damped oscillator: position, velocity, a lagged force (w = 2 rad/s, zeta = 0.1,
# lag 0.5 s); noise on the velocity and on the force, correlated. Rational, so that the
# exact route applies too.
R = sp.Rational
OSC_A = sp.Matrix([[0, 1, 0], [-4, -R(2, 5), 1], [0, 0, -2]])
OSC_G = sp.Matrix([[0, 0], [R(3, 10), 0], [0, 1]])
OSC_QC = sp.Matrix([[2, R(1, 2)], [R(1, 2), 1]])
OSC_DT = R(2, 5)


def _float(matrix: sp.Matrix) -> np.ndarray:
    return np.array(matrix.evalf(20), dtype=float)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


# --------------------------------------------------------------------- closed form


@pytest.mark.parametrize("dt", [1e-3, 0.1, 1.0, 7.5])
def test_double_integrator_numeric_matches_the_closed_form(dt):
    q = 2.5
    Ad, Qd = discretize_noise(DOUBLE_INTEGRATOR, [0.0, 1.0], q, dt)
    closed = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    np.testing.assert_array_equal(Ad, [[1.0, dt], [0.0, 1.0]])  # I + A dt: exact in floats
    # The Van Loan matrix is nilpotent (M^4 = 0): the exponential is a short polynomial in
    # M dt, so each entry carries a few roundings; 16 eps relative to the entry is that
    # with room, per entry (the entries span dt^3 to dt: a norm-wise bound would hide them).
    np.testing.assert_allclose(Qd, closed, rtol=16 * EPS, atol=0.0)


def test_double_integrator_symbolic_is_exact():
    dt, q, m = sp.symbols("dt q m", positive=True)
    closed = q * sp.Matrix([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    Ad, Qd = discretize_noise_symbolic(sp.Matrix(DOUBLE_INTEGRATOR.astype(int)), [0, 1], q, dt)
    assert Ad == sp.Matrix([[1, dt], [0, 1]])
    assert sp.simplify(Qd - closed) == sp.zeros(2, 2)
    # a force noise on a mass m: G = [0, 1/m], Qd scales by 1/m^2
    _, Qd_m = discretize_noise_symbolic(sp.Matrix([[0, 1], [0, 0]]), [0, 1 / m], [[q]], dt)
    assert sp.simplify(Qd_m - closed / m**2) == sp.zeros(2, 2)
    # a number for dt: exact rationals, no floats
    _, Qd_r = discretize_noise_symbolic(sp.Matrix([[0, 1], [0, 0]]), [0, 1], 1, R(1, 10))
    assert Qd_r == sp.Matrix([[R(1, 3000), R(1, 200)], [R(1, 200), R(1, 10)]])


# ------------------------------------------------------------------------ quadrature


@pytest.fixture(scope="module")
def quadrature() -> mpmath.matrix:
    """``Qd`` of the damped oscillator by 50-digit quadrature (mpmath, independent)."""
    with mpmath.workdps(50):
        A = mpmath.matrix(OSC_A.tolist())
        W = mpmath.matrix((OSC_G * OSC_QC * OSC_G.T).tolist())
        cache: dict[object, mpmath.matrix] = {}

        def integrand(s: mpmath.mpf) -> mpmath.matrix:
            if s not in cache:  # one exponential per node, shared by the 6 entries
                E = mpmath.expm(A * s)
                cache[s] = E * W * E.T
            return cache[s]

        dt = mpmath.mpf(OSC_DT.p) / OSC_DT.q
        Qd = mpmath.matrix(3, 3)
        for i in range(3):
            for j in range(i, 3):
                value, error = mpmath.quad(lambda s: integrand(s)[i, j], [0, dt], error=True)
                assert error < mpmath.mpf(10) ** -40  # tanh-sinh: the reference holds 40 digits
                Qd[i, j] = Qd[j, i] = value
        return Qd


def test_numeric_matches_a_50_digit_quadrature(quadrature):
    Ad, Qd = discretize_noise(_float(OSC_A), _float(OSC_G), _float(OSC_QC), float(OSC_DT))
    reference = np.array(quadrature.tolist(), dtype=float)
    # Rounding of E is a few eps ||E||; Qd = Ad E12 multiplies it by ||Ad|| ||e^{-A dt}||,
    # here about e^{2 ||A dt||_1} ~ 20 (||A dt||_1 = 1.76), so the error bound is some
    # 1e2 eps = 2e-14: 1e-13 relative to max |Qd| holds with margin (observed ~1e-16).
    assert _relative(Qd, reference) < 1e-13
    with mpmath.workdps(50):
        Ad_ref = mpmath.expm(mpmath.matrix(OSC_A.tolist()) * mpmath.mpf("0.4"))
    # Ad = E22^T is e^{A^T dt} transposed: the accuracy of one exponential, a few eps ||Ad||
    assert _relative(Ad, np.array(Ad_ref.tolist(), dtype=float)) < 1e-14


def test_exact_matches_the_quadrature_to_40_digits(quadrature):
    dt = sp.Symbol("dt", positive=True)
    Ad, Qd = discretize_noise_symbolic(OSC_A, OSC_G, OSC_QC, dt)
    assert dt in Qd.free_symbols  # symbolic in dt, not a number
    exact = Qd.subs(dt, OSC_DT).evalf(50)
    with mpmath.workdps(50):
        gap = max(abs(mpmath.mpf(str(exact[i, j])) - quadrature[i, j]) for i in range(3)
                  for j in range(3))  # fmt: skip
        scale = max(abs(quadrature[i, j]) for i in range(3) for j in range(3))
        # the quadrature's own error bound (1e-40 absolute, checked above), relative
        assert gap / scale < mpmath.mpf(10) ** -38
    Ad_exact = sp.exp(OSC_A * OSC_DT)  # sympy's own exponential of the rational matrix
    assert _relative(_float(Ad.subs(dt, OSC_DT)), _float(Ad_exact)) < 1e-15


# ----------------------------------------------------------------------- invariants


def _random_case(seed: int, stable: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 5-state A, stable or unstable, whose noise reaches a 2-dimensional subspace only.

    In rotated coordinates ``A = T [[A11, A12], [0, A22]] T^T`` with ``G = T [G1; 0]``: the
    last 3 coordinates get no noise, so ``Qd`` has exact rank 2 and 3 zero eigenvalues, the
    hardest case for semi-definiteness (rounding decides their sign). ``T`` is orthogonal,
    so it adds no rounding of its own beyond eps.
    """
    rng = np.random.default_rng(seed)
    n, k = 5, 2
    block = rng.standard_normal((n, n))
    block[k:, :k] = 0.0
    top = float(np.linalg.eigvals(block).real.max())
    block -= (top + 0.5 if stable else top - 0.5) * np.eye(n)  # max Re(eig) = -0.5 or +0.5
    T, _ = np.linalg.qr(rng.standard_normal((n, n)))
    G = np.zeros((n, 2))
    G[:k] = rng.standard_normal((k, 2))
    return T @ block @ T.T, T @ G, np.diag([1.0, 0.3])


CASES = [(seed, stable) for seed in range(12) for stable in (True, False)]


@pytest.mark.parametrize(("seed", "stable"), CASES)
def test_qd_is_symmetric_and_positive_semidefinite(seed, stable):
    A, G, Qc = _random_case(seed, stable)
    n, dt = A.shape[0], 0.3
    Ad, Qd = discretize_noise(A, G, Qc, dt)
    size = float(np.linalg.norm(Qd, 2))
    # before symmetrising, Ad E12 differs from its transpose by rounding only: ||A dt|| is
    # about 1, so a few eps ||Qd|| (observed at most 4 eps over 200 cases); 16 eps is room
    _, raw = _van_loan(A, G @ Qc @ G.T, dt)
    assert float(np.abs(raw - raw.T).max()) <= 16 * EPS * size
    assert np.array_equal(Qd, Qd.T)  # exactly symmetric as returned
    # eigvalsh's backward error is a few n eps ||Qd||: the zero eigenvalues of the exact Qd
    # may come out that negative and no more (observed at most 0.3 n eps ||Qd||)
    eigenvalues = np.linalg.eigvalsh(Qd)
    assert eigenvalues.min() >= -n * EPS * size
    assert np.sum(eigenvalues > 1e-8 * size) == 2  # rank 2: the noise reaches 2 directions


@pytest.mark.parametrize(("seed", "stable"), CASES[:8])
def test_qd_over_two_steps_is_the_semigroup_sum(seed, stable):
    A, G, Qc = _random_case(seed, stable)
    dt = 0.2
    Ad, Qd = discretize_noise(A, G, Qc, dt)
    Ad2, Qd2 = discretize_noise(A, G, Qc, 2 * dt)
    # e^{A 2dt} = (e^{A dt})^2, each to a few eps ||Ad||: 1e-14 relative is room
    assert _relative(Ad2, Ad @ Ad) < 1e-14
    composed = Ad @ Qd @ Ad.T + Qd
    # both sides carry the Van Loan rounding (~1e2 eps ||Qd|| at ||A 2 dt|| ~ 1, see the
    # quadrature test): 1e-13 relative to ||Qd(2 dt)|| holds with margin
    assert float(np.abs(Qd2 - composed).max()) < 1e-13 * float(np.abs(Qd2).max())


def test_small_steps_approach_g_qc_gt_dt_linearly():
    A = _float(OSC_A)
    G, Qc = _float(OSC_G), _float(OSC_QC)
    W = G @ Qc @ G.T
    steps = np.logspace(-1, -4, 7)
    errors = []
    for dt in steps:
        _, Qd = discretize_noise(A, G, Qc, dt)
        errors.append(float(np.abs(Qd / dt - W).max()))
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    # Qd/dt - W = (A W + W A^T) dt / 2 + O(dt^2): the error is first order in dt. The dt^2
    # term shifts the fitted slope by about its relative size at dt = 0.1 (~0.1 of the
    # first term here), so 1 +- 0.05 is tight enough to tell first from second order.
    assert abs(slope - 1.0) < 0.05
    first_order = (A @ W + W @ A.T) / 2
    _, Qd = discretize_noise(A, G, Qc, 1e-4)
    # the leading coefficient itself: (Qd/dt - W)/dt - first_order is O(dt) = O(1e-4) times
    # ||A||^2 ||W|| ~ 20; the rounding of Qd/dt^2 (eps ||W|| / dt ~ 2e-12) is far smaller
    np.testing.assert_allclose((Qd / 1e-4 - W) / 1e-4, first_order, rtol=0, atol=5e-3)


# ------------------------------------------------------------------- linearisation


def test_a_linearization_takes_noise_on_its_inputs():
    model = load_model("double_integrator")
    lin = linearize(model, "rest", params={"m": 2.0})
    Ad, Qd = discretize_noise_linearization(lin, [[3.0]], 0.1, inputs=["u"])
    dt, q = 0.1, 3.0 / 2.0**2  # a force noise on a mass of 2: acceleration PSD Qc / m^2
    closed = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    np.testing.assert_allclose(Qd, closed, rtol=16 * EPS)  # as the closed-form test
    same = discretize_noise_linearization(lin, 3.0, 0.1)  # all inputs: the same G
    assert np.array_equal(same[1], Qd)
    explicit = discretize_noise_linearization(lin, [[1.0]], 0.1, G=[[0.0], [1.0]])
    assert np.array_equal(explicit[1], discretize_noise(lin.A, [0.0, 1.0], 1.0, 0.1)[1])

    dt_s, q_s = sp.symbols("dt q", positive=True)
    sym = linearize_symbolic(model, "rest")
    m = sp.Symbol("m", positive=True)
    _, Qd_s = discretize_noise_linearization(sym, [[q_s]], dt_s, inputs="u")
    expected = q_s / m**2 * sp.Matrix([[dt_s**3 / 3, dt_s**2 / 2], [dt_s**2 / 2, dt_s]])
    assert sp.simplify(Qd_s.subs(sp.Symbol("m"), m) - expected) == sp.zeros(2, 2)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"inputs": ["uu"]}, "unknown inputs ['uu'] of model 'double_integrator'; inputs are "
                             "['u']; did you mean 'u'?"),
        ({"inputs": []}, "inputs is empty"),
        ({"inputs": ["u"], "G": [[0.0], [1.0]]}, "not both"),
    ],
)  # fmt: skip
def test_a_linearization_refuses_bad_noise_inputs(kwargs, message):
    lin = linearize(load_model("double_integrator"), "rest")
    with pytest.raises(ModelError, match=message.replace("[", r"\[").replace("]", r"\]")):
        discretize_noise_linearization(lin, [[1.0]], 0.1, **kwargs)


# --------------------------------------------------------------------- bad inputs

A2, G2 = DOUBLE_INTEGRATOR, np.array([[0.0], [1.0]])
x = sp.Symbol("x")

BAD_NUMERIC = [
    ((np.ones((2, 3)), G2, [[1.0]], 0.1), ShapeError, r"A must be a square matrix"),
    ((A2, np.ones((3, 1)), [[1.0]], 0.1), ShapeError, r"G must have shape \(n, q\) = \(2, q\)"),
    ((A2, G2, np.eye(2), 0.1), ShapeError, r"Qc must have shape \(q, q\) = \(1, 1\)"),
    ((A2, G2, [[np.nan]], 0.1), NonFiniteError, r"Qc holds NaN or infinity"),
    (([[0.0, np.inf], [0.0, 0.0]], G2, [[1.0]], 0.1), NonFiniteError, r"A holds NaN or infinity"),
    ((A2, np.ones((2, 2)), [[1.0, 2.0], [0.0, 1.0]], 0.1), ModelError,
     r"Qc must be symmetric: Qc\[0, 1\] = 2 but Qc\[1, 0\] = 0"),
    ((A2, np.ones((2, 2)), [[1.0, 2.0], [2.0, 1.0]], 0.1), ModelError,
     r"Qc must be positive semidefinite.*smallest eigenvalue is -1"),
    ((A2, G2, [[1.0]], 0.0), TimeStepError, r"dt must be a finite number > 0, got 0.0"),
    ((A2, G2, [[1.0]], -0.1), TimeStepError, r"dt must be a finite number > 0"),
    ((A2, G2, [[1.0]], np.inf), NonFiniteError, r"dt must be a finite number > 0, got inf"),
    ((sp.Matrix([[0, x], [0, 0]]), G2, [[1.0]], 0.1), SymbolicMatrixError,
     r"A is symbolic \(holds symbols x\): use discretize_noise_symbolic"),
    ((A2, sp.Matrix([0, x]), [[1.0]], 0.1), SymbolicMatrixError, r"G is symbolic"),
    ((A2, G2, sp.Matrix([[x]]), 0.1), SymbolicMatrixError, r"Qc is symbolic"),
    ((A2, G2, [[1.0]], sp.Symbol("dt")), SymbolicMatrixError, r"dt is symbolic \(dt\)"),
    ((A2 * 1j, G2, [[1.0]], 0.1), ModelError, r"A must be real"),
    (([[1000.0]], [1.0], [[1.0]], 1.0), NonFiniteError,
     r"Qd by Van Loan overflows: .*\|\|A dt\|\| = 1000.*use a smaller dt"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "error", "message"), BAD_NUMERIC)
def test_numeric_refuses_bad_input(args, error, message):
    with pytest.raises(error, match=message):
        discretize_noise(*args)


dt_ = sp.Symbol("dt", positive=True)
A_s, G_s = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1])
a, b, c = sp.symbols("a b c")

BAD_SYMBOLIC = [
    ((A2, G_s, [[1]], dt_), SymbolicMatrixError, r"A is a numeric array: use discretize_noise"),
    ((A_s, G2, [[1]], dt_), SymbolicMatrixError, r"G is a numeric array"),
    ((A_s, G_s, [[1]], np.array(0.1)), SymbolicMatrixError, r"dt is a numeric array"),
    ((A_s, sp.Matrix([0, 1, 0]), [[1]], dt_), ShapeError, r"G must have shape \(n, q\)"),
    ((A_s, G_s, sp.eye(2), dt_), ShapeError, r"Qc must have shape \(q, q\) = \(1, 1\)"),
    ((A_s, G_s, [[sp.nan]], dt_), NonFiniteError, r"Qc holds NaN or infinity"),
    ((A_s, sp.eye(2), sp.Matrix([[1, a], [0, 1]]), dt_), ModelError,
     r"Qc must be symmetric: Qc\[0, 1\] = a but Qc\[1, 0\] = 0"),
    ((A_s, sp.eye(2), sp.Matrix([[1, 2], [2, 1]]), dt_), ModelError,
     r"positive semidefinite .*smallest eigenvalue is -1"),
    ((A_s, G_s, [[1]], -1), TimeStepError, r"dt must be positive"),
    ((sp.Matrix([[0, a, 0], [0, 0, b], [c, 0, 0]]), sp.Matrix([1, 0, 0]), [[1]], dt_),
     NoStructuralRuleError,
     r"Qd by Van Loan needs e\^\(M dt\) of the Van Loan matrix .*6 x 6.*0\.\.2 hold -A.*"
     r"coupled in a cycle.*discretize_noise gives it at numeric values"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "error", "message"), BAD_SYMBOLIC)
def test_symbolic_refuses_bad_input(args, error, message):
    with pytest.raises(error, match=message):
        discretize_noise_symbolic(*args)
