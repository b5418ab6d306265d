"""expm_numeric against 50-digit mpmath on the classic hard matrices, and scipy side by side.

The reference is ``mpmath.expm`` at 50 significant digits of the float matrix itself (each
entry converted exactly), so the error measured is the algorithm's alone, not the rounding of
the input. Its own error is about 1e-50 times the condition number of the exponential (at most
2e36 here), far below every float error it is compared with. The matrices: Moler and Van Loan
(1978, 2003), Ward (1977), Kenney and Laub (1989; 1998, examples 2, 3, 5 and p. 655),
Al-Mohy and Higham (2009, 2012), the NAG F01ECF example, Laub, Moler's badly scaled matrix
(2012), nilpotent, defective, stiff, permuted, quasi-triangular and Van Loan block matrices,
and seeded random ones (John Burkardt's test_matrix_exponential collects most of the classic
ones; the Kenney-Laub matrices as in the matrices-mp-cosm collection).

The accuracy claim and its margin: on every case ``expm_numeric``'s normwise relative error
(1-norm) is at most ``scipy``'s, ``scipy.linalg.expm``'s error on the same matrix, or a
margin. On the cases whose diagonal blocks are all 1x1 or real 2x2 (computed in closed form,
with the superdiagonal between 1x1 blocks) the margin is ``4u`` (``u = 2^-53``): no
allowance for conditioning, only for the last roundings of the result's entries. On the
others (one block: plain scaling and squaring) it is ``u (4 + kappa)``, ``kappa`` the
relative condition number of ``e^A`` (``scipy.linalg.expm_cond``): below ``u kappa`` a
difference is rounding luck, not accuracy (perturbing ``A`` by one rounding of its entries
moves ``e^A`` by up to that much, so no float algorithm can promise less). Three general
cases need it, each by less than 3x and below ``u (4 + kappa)``: Ward 3 (kappa 1.5e4) 5.4e-14
against scipy's 4.0e-14, Ward 4 (kappa 1.7) 1.1e-16 against 3.7e-17, and Moler's badly
scaled matrix (kappa 3e37) 3.21e-13 against 3.12e-13; the same algorithm with one squaring
more or less moves Ward 3 anywhere between 3e-14 and 4e-13.
Measured outside this file, on 400 seeded random 2x2 and triangular matrices, the exact
blocks were within ``max(scipy, 4u)`` except on nearly defective 2x2 blocks (eigenvalues
equal to 6 digits), where they stayed below ``0.06 u kappa``.
"""

from __future__ import annotations

import functools

import mpmath
import numpy as np
import pytest
import scipy.linalg
import scipy.sparse
import scipy.sparse.csgraph

from symdyn.errors import NonFiniteError
from symdyn.linear.discretize import discretize
from symdyn.linear.expm import expm_numeric
from symdyn.linear.expm_structured import block_order

U = 2.0**-53
EPS = float(np.spacing(1.0))


def forsythe(n: int, corner: float) -> np.ndarray:
    """Ward's test 4: a Jordan block of 0 with ``corner`` in the bottom-left entry."""
    A = np.diag(np.ones(n - 1), 1)
    A[-1, 0] = corner
    return A


def random_cases() -> dict[str, np.ndarray]:
    """Seeded triangular (entries over eight decades), quasi-triangular and general matrices."""
    rng = np.random.default_rng(14)
    scales = 10.0 ** rng.uniform(-4, 4, size=(6, 6))
    upper = np.triu(rng.standard_normal((6, 6)) * scales)
    quasi = np.triu(rng.standard_normal((6, 6)), -1)
    quasi[2, 1] = quasi[4, 3] = quasi[5, 4] = 0.0  # blocks (0, 1), (2, 3), (4,), (5,)
    quasi[1, 0], quasi[0, 1], quasi[3, 2], quasi[2, 3] = -2.0, 1.5, -0.5, 3.0
    perm = rng.permutation(6)
    return {
        "random upper triangular 6": upper,
        "random quasi-triangular 6": quasi,
        "random permuted triangular 6": upper[np.ix_(perm, perm)],
        "random general 5": rng.standard_normal((5, 5)) * 3,
    }


#: The test set: name -> matrix.
CASES: dict[str, np.ndarray] = {
    "Al-Mohy-Higham [[1, 1e8], [0, 1 + 1e-8]]": np.array([[1, 1e8], [0, 1 + 1e-8]]),
    "near-defective [[1, 1e6], [0, 1 + 1e-6]]": np.array([[1, 1e6], [0, 1 + 1e-6]]),
    "Kenney-Laub 1998 ex. 2": np.array([[0.1, 1e6], [0, 0.1]]),
    "Kenney-Laub 1998 ex. 3": np.array([[-1, 1e7], [0, -1e7]]),
    "Kenney-Laub 1998 ex. 5": np.array([[0, 1e6], [0, 0.0]]),
    "Kenney-Laub 1998 p. 655 (5x5 stiff)": np.array(
        [
            [0, 3.8e3, 0, 0, 0],
            [0, -3.8e3, 1, 0, 0],
            [0, 0, -1, 5.5e6, 0],
            [0, 0, 0, -5.5e6, 2.7e7],
            [0, 0, 0, 0, -2.7e7],
        ]
    ),  # fmt: skip
    "Kenney-Laub 1989 p. 206": np.array(
        [[48, -49, 50, 49], [0, -2, 100, 0], [0, -1, -2, 1], [-50, 50, 50, -52]], float
    ),
    "NAG F01ECF": np.array([[1, 2, 2, 2], [3, 1, 1, 2], [3, 2, 1, 2], [3, 3, 3, 1]], float),
    "Moler-Van Loan [[-49, 24], [-64, 31]]": np.array([[-49, 24], [-64, 31]], float),
    "Moler-Van Loan nilpotent": np.diag([6.0, 6.0, 6.0], 1),
    "Moler-Van Loan defective [[1, 1], [0, 1]]": np.array([[1, 1], [0, 1]], float),
    "Moler-Van Loan [[1 + eps, 1], [0, 1 - eps]]": np.array([[1 + EPS, 1], [0, 1 - EPS]]),
    "Moler badly scaled": np.array(
        [[0, 1e-8, 0], [-(2e10 + 4e8 / 6), -3, 2e10], [200 / 3, 0, -200 / 3]]
    ),
    "Laub [[0, 1], [-39, -40]]": np.array([[0, 1], [-39, -40]], float),
    "Ward 1 defective": np.array([[4, 2, 0], [1, 4, 1], [1, 1, 4]], float),
    "Ward 2 symmetric": np.array(
        [
            [29.87942128909879, 0.7815750847907159, -2.289519314033932],
            [0.7815750847907159, 25.72656945571064, 8.680737820540137],
            [-2.289519314033932, 8.680737820540137, 34.39400925519054],
        ]
    ),  # fmt: skip
    "Ward 3": np.array([[-131, 19, 18], [-390, 56, 54], [-387, 57, 52]], float),
    "Ward 4 Forsythe 10": forsythe(10, 1e-10),
    "Wikipedia [[21, 17, 6], ...]": np.array([[21, 17, 6], [-5, -1, -6], [4, 4, 16]], float),
    "symmetric [[1, 3], [3, 2]]": np.array([[1, 3], [3, 2]], float),
    "triangular logm (Al-Mohy-Higham 2012)": np.array(
        [
            [
                -1.12867982029050462,
                9.61418377142025565e4,
                -4.52485573953179264e9,
                2.92496941103871812e14,
            ],
            [0, -1.20101052953082288, 9.63469687211303099e4, -4.68104828911105442e9],
            [0, 0, -1.13289322264498393, 9.53249183094775653e4],
            [0, 0, 0, -1.17947533272554850],
        ]
    ),  # fmt: skip
    "stiff triangular": np.array([[-1e4, 1, 0], [0, -1, 1e3], [0, 0, -1e-3]]),
    "lower triangular, close eigenvalues": np.array([[1, 0, 0], [1e4, 2, 0], [3, 1e4, 2 + 1e-9]]),
    "Pascal (nilpotent, lower)": np.diag(np.arange(1, 10.0), -1),
    "oscillator and a real pole": np.array([[0, 1, 0], [-4, -0.2, 1], [0, 0, -3]]),
    "two coupled 2x2 blocks": np.array(
        [[0, 3, 1, 0], [-3, 0, 0, 1], [0, 0, -1, 50], [0, 0, -0.02, -1]]
    ),
    "2x2 block, eigenvalues -10 and -1490": np.array([[-750, 740], [740, -750.0]]),
    "Van Loan ZOH block of an oscillator": np.array(
        [[0, 0.01, 0], [-0.04, -0.002, 0.01], [0, 0, 0]]
    ),
} | random_cases()


def exactly_structured(A: np.ndarray) -> bool:
    """Every diagonal block is 1x1 or a real 2x2: all computed in closed form."""
    return np.isrealobj(A) and all(len(block) <= 2 for block in block_order(A)[1])


@functools.cache
def reference(name: str) -> mpmath.matrix:
    with mpmath.workdps(50):
        return mpmath.expm(mpmath.matrix(CASES[name].tolist()))  # floats convert exactly


def relative_error(X: np.ndarray, E: mpmath.matrix) -> float:
    """``||X - E||_1 / ||E||_1`` in 50 digits (X's entries exact)."""
    with mpmath.workdps(50):
        difference = mpmath.matrix(X.tolist()) - E
        return float(mpmath.mnorm(difference, 1) / mpmath.mnorm(E, 1))


@pytest.mark.parametrize("name", list(CASES))
def test_never_less_accurate_than_scipy(name):
    """Within max(scipy, u (4 + kappa)) on every case; max(scipy, 4u) on the exact ones."""
    A = CASES[name]
    ours = relative_error(expm_numeric(A), reference(name))
    theirs = relative_error(scipy.linalg.expm(A), reference(name))
    if ours <= max(theirs, 4 * U):
        return
    assert not exactly_structured(A), (ours, theirs)
    margin = U * (4 + scipy.linalg.expm_cond(A))  # slow (n^2 Frechet derivatives): only here
    assert ours <= margin, (ours, theirs, margin)


@pytest.mark.parametrize("name", list(CASES))
def test_within_ten_times_scipy_or_rounding(name):
    """The plain form of the claim, without condition numbers: at most 10 times scipy's error
    or 1e-15 (4.5 u: the last roundings of a well conditioned result's entries). 10x covers
    the general (one-block) cases, where both errors are rounding luck at the u kappa level
    and one squaring more or less moves them by up to 10x (Ward 3: 3e-14 to 4e-13); measured
    at most 3x (Ward 4, 1.1e-16 against 3.7e-17, below the floor) and 1.35x above it (Ward 3)."""
    ours = relative_error(expm_numeric(CASES[name]), reference(name))
    theirs = relative_error(scipy.linalg.expm(CASES[name]), reference(name))
    assert ours <= max(10 * theirs, 1e-15), (ours, theirs)


#: The issue's cases: scipy 1.35e-9 and 9.3e-13.
TARGETS = ["Al-Mohy-Higham [[1, 1e8], [0, 1 + 1e-8]]", "NAG F01ECF"]


@pytest.mark.parametrize("name", TARGETS)
def test_targets_of_issue_14(name):
    """1e-14 (45 u): the issue's target."""
    assert relative_error(expm_numeric(CASES[name]), reference(name)) <= 1e-14


#: kappa 2e36: only the comparison with scipy applies (ours 9e-8, scipy 5e-7).
HOPELESS = {"triangular logm (Al-Mohy-Higham 2012)"}


@pytest.mark.parametrize(
    "name", [n for n, A in CASES.items() if exactly_structured(A) and n not in HOPELESS]
)
def test_exactly_structured_cases_are_accurate_to_rounding(name):
    """Exact blocks and not hopelessly conditioned (kappa < 1e16): within 16u of e^A.

    Measured up to 5.4u (the random 6x6 triangular: entries beyond the first superdiagonal
    come from the squarings, each adding roundings); 16u leaves room for another BLAS's
    summation order.
    """
    assert relative_error(expm_numeric(CASES[name]), reference(name)) <= 16 * U


def test_the_test_set_has_both_kinds():
    """The exact path is exercised by triangular, permuted and quasi-triangular cases."""
    exact = {n for n, A in CASES.items() if exactly_structured(A)}
    assert {"random permuted triangular 6", "random quasi-triangular 6"} <= exact
    assert {"Laub [[0, 1], [-39, -40]]", "two coupled 2x2 blocks"} <= exact
    assert {"NAG F01ECF", "Ward 3", "Ward 1 defective"}.isdisjoint(exact)


def test_references_agree_with_closed_forms():
    """The mpmath reference against independent closed forms (so the matrices are right)."""
    # Moler-Van Loan: A = U diag(-17, -1) U^-1
    U_, V = np.array([[3, 1], [4, 2]], float), np.array([[1, -0.5], [-2, 1.5]])
    closed = U_ * np.exp([-17.0, -1.0]) @ V
    E = reference("Moler-Van Loan [[-49, 24], [-64, 31]]")
    assert relative_error(closed, E) <= 4 * U
    # NAG F01ECF's printed result (4 decimals, entries ~ 600-1000)
    printed = np.array([
        [740.7038, 610.8500, 542.2743, 549.1753],
        [731.2510, 603.5524, 535.0884, 542.2743],
        [823.7630, 679.4257, 603.5524, 610.8500],
        [998.4355, 823.7630, 731.2510, 740.7038],
    ])  # fmt: skip
    assert relative_error(printed, reference("NAG F01ECF")) <= 1e-7
    # nilpotent: I + A + A^2/2 + A^3/6 exactly
    N = CASES["Moler-Van Loan nilpotent"]
    series = np.eye(4) + N + N @ N / 2 + N @ N @ N / 6
    assert relative_error(series, reference("Moler-Van Loan nilpotent")) == 0.0


def test_block_order_finds_the_triangular_and_2x2_structure():
    """Permuted triangular: all blocks 1x1; quasi-triangular: the planted 2x2 blocks."""
    order, blocks = block_order(CASES["random permuted triangular 6"])
    assert all(len(block) == 1 for block in blocks)
    T = CASES["random permuted triangular 6"][np.ix_(order, order)]
    assert np.all(np.tril(T, -1) == 0)
    order, blocks = block_order(CASES["random quasi-triangular 6"])
    assert order.tolist() == list(range(6))
    assert blocks == [(0, 1), (2, 3), (4,), (5,)]
    assert block_order(CASES["NAG F01ECF"])[1] == [(0, 1, 2, 3)]


def test_structural_zeros_are_exact():
    """Entries below the diagonal blocks are exact zeros, also after a permutation."""
    A = CASES["lower triangular, close eigenvalues"]
    assert np.all(np.triu(expm_numeric(A), 1) == 0)
    A = CASES["two coupled 2x2 blocks"]
    assert np.all(expm_numeric(A)[2:, :2] == 0)


def test_time_argument_and_complex_entries():
    """e^{A t} = e^{(A t)}; a complex triangular matrix against its 50-digit reference."""
    A = CASES["Al-Mohy-Higham [[1, 1e8], [0, 1 + 1e-8]]"]
    E = reference("Al-Mohy-Higham [[1, 1e8], [0, 1 + 1e-8]]")
    assert relative_error(expm_numeric(A / 4, 4.0), E) <= 4 * U  # A / 4 and 4 A/4 are exact
    Z = np.array([[1 + 2j, 1e6, 3], [0, 1 + 2j + 1e-6j, -1j], [0, 0, -5 + 0.5j]])
    with mpmath.workdps(50):
        Ez = mpmath.expm(mpmath.matrix(Z.tolist()))
    assert relative_error(expm_numeric(Z), Ez) <= 8 * U


def test_huge_norms_overflow_to_a_clear_error_or_stay_exact():
    """Nilpotent with a 1e100 entry is exact (I + A); e^(1e300) raises NonFiniteError."""
    np.testing.assert_array_equal(expm_numeric([[0.0, 1e100], [0.0, 0.0]]), [[1, 1e100], [0, 1]])
    assert expm_numeric([[-1e200]])[0, 0] == 0.0
    with pytest.raises(NonFiniteError, match="use a smaller t"):
        expm_numeric([[1e300, 1e300], [0.0, 1.0]])
    with pytest.raises(NonFiniteError, match="use a smaller t"):
        expm_numeric([[0.0, 1.0], [-1.0, 800.0]])


def test_zoh_inherits_the_accuracy():
    """ZOH of A = [[1, 1e8], [0, 1 + 1e-8]], B = [0, 1]: Ad and Bd from the 50-digit e^{[[A, B],
    [0, 0]]} (scipy's Ad alone is off by 1e-9)."""
    A = CASES["Al-Mohy-Higham [[1, 1e8], [0, 1 + 1e-8]]"]
    B = np.array([[0.0], [1.0]])
    augmented = np.block([[A, B], [np.zeros((1, 3))]])
    with mpmath.workdps(50):
        E = mpmath.expm(mpmath.matrix(augmented.tolist()))
    result = discretize(A, B, 1.0, method="zoh")
    Ad, Bd = np.asarray(result.Ad), np.asarray(result.Bd)
    assert relative_error(np.block([[Ad, Bd], [np.zeros((1, 2)), np.ones((1, 1))]]), E) <= 4 * U


def test_block_order_is_block_triangular_on_random_patterns():
    """Random sparsity patterns (closure path and csgraph path): the permuted matrix has no
    entry below its diagonal blocks, and the blocks are csgraph's strong components."""
    rng = np.random.default_rng(7)
    for n in [1, 2, 3, 5, 8, 13, 40, 130]:
        M = (rng.random((n, n)) < 2.0 / n) * rng.standard_normal((n, n))
        order, blocks = block_order(M)
        block_of = np.empty(n, dtype=int)
        for index, block in enumerate(blocks):
            block_of[list(block)] = index
        T = M[np.ix_(order, order)]
        assert not np.any(T[block_of[:, None] > block_of[None, :]])
        graph = scipy.sparse.csr_matrix(M != 0)
        count, _ = scipy.sparse.csgraph.connected_components(graph, connection="strong")
        assert len(blocks) == count
