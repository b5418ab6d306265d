"""Matrix exponentials ``e^{At}``, numeric and exact.

The solution of ``x' = A x`` is ``x(t) = e^{At} x(0)`` with the *matrix* exponential
``e^{At} = I + A t + (A t)^2 / 2! + ...``. The lecture's pitfall: MATLAB's ``exp`` is
elementwise, so ``exp([0 1; 0 0]) = [1 e; 1 1]``, while ``expm([0 1; 0 0]) = [1 1; 0 1]``.
``numpy.exp`` is elementwise too (and so is ``sympy.exp`` applied entry by entry). symdyn's
names say which is which: :func:`expm_numeric` (floats, scaling and squaring) and
:func:`expm_symbolic` (exact, sympy). Each refuses the other's kind of matrix with a message
naming the right function, rather than silently doing something else.

:func:`expm_symbolic` splits ``A`` into independent blocks (the connected components of its
sparsity graph) and exponentiates each by the cheapest exact method that applies, in this
order: ``"nilpotent"`` (``A^k = 0``: the series stops), ``"triangular"`` (triangular after a
permutation: the resolvent ``(sI - A)^{-1}`` by back substitution, inverted term by term
after partial fractions), ``"spectral"`` (rational entries whose characteristic polynomial
factors over the rationals into linear and quadratic factors: the real closed form from the
eigen-structure, :mod:`symdyn.linear.expm_closed_form`), ``"sympy"`` (``Matrix.exp``: the
remaining diagonalisable and Jordan cases, symbolic ones included).
:func:`expm_plan` says which method each block gets. The whole computation runs under a
wall-clock budget, see :func:`expm_symbolic`: a guard that raises, naming the limit and how
to lift it; it never changes a result. The structural methods cost polynomial time; what a
budget can stop is sympy's path on blocks with symbols (a dense symbolic 5x5 runs for hours).

:func:`exact_expm` (no checks, no budget) is shared with :mod:`symdyn.linear.discretize`; it is
not in ``__all__`` and not public API. The checks of matrix arguments are in
:mod:`symdyn.linear.matrix_checks`.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike
from sympy.matrices.exceptions import MatrixError

from .. import _budget
from .._budget import check_budget
from ..checks import finite_expression, finite_real
from ..errors import (
    BudgetError,
    NoClosedFormError,
    ShapeError,
    SymbolicBudgetExceeded,
    SymbolicMatrixError,
    UnknownMethodError,
)
from ..suggest import with_hint
from .expm_closed_form import expm_spectral, spectral_factors
from .expm_structured import expm_structured
from .matrix_checks import finite_result, free_symbols, numeric_square, symbolic_square

__all__ = [
    "EXPM_METHODS",
    "BudgetError",
    "ExpmBlock",
    "NoClosedFormError",
    "SymbolicBudgetExceeded",
    "SymbolicMatrixError",
    "UnknownMethodError",
    "expm_numeric",
    "expm_plan",
    "expm_symbolic",
]

#: The names ``method=`` accepts in :func:`expm_symbolic`, in the order ``"auto"`` tries them.
EXPM_METHODS: tuple[str, ...] = ("auto", "nilpotent", "triangular", "spectral", "sympy")

_T = TypeVar("_T")


@dataclass(frozen=True)
class ExpmBlock:
    """One independent block of ``A`` and the exact method :func:`expm_symbolic` uses for it.

    ``indices`` are the block's rows (and columns) of ``A``. For ``"triangular"`` they are in
    the order that makes ``A[indices, indices]`` upper triangular; otherwise ascending.
    """

    indices: tuple[int, ...]
    method: str


# --------------------------------------------------------------------------------- numeric


def expm_numeric(A: ArrayLike, t: float = 1.0) -> np.ndarray:
    """Numeric matrix exponential ``e^{A t}``, not elementwise ``exp``.

    Scaling and squaring (Al-Mohy and Higham 2009) on ``A t`` permuted to block triangular
    form, with the 1x1 and 2x2 diagonal blocks and the superdiagonal between 1x1 blocks
    recomputed exactly after every squaring (:mod:`symdyn.linear.expm_structured`). Never
    less accurate than ``scipy.linalg.expm`` beyond rounding at the conditioning of ``e^A``,
    and to 1e-16 on triangular matrices where scipy loses digits (``[[1, 1e8],
    [0, 1 + 1e-8]]``: scipy 1.35e-9; see tests/linear/test_expm_numeric.py).

    Parameters
    ----------
    A : array_like, shape (n, n)
        Finite numbers. A sympy Matrix of pure numbers is converted; one holding free symbols
        is refused (use :func:`expm_symbolic`, or substitute numbers first).
    t : float
        Time; any finite real number (negative ``t`` gives the inverse ``e^{-A|t|}``).

    Returns
    -------
    numpy.ndarray, shape (n, n)

    Raises
    ------
    SymbolicMatrixError
        ``A`` or ``t`` holds free symbols.
    ShapeError
        ``A`` is not a square matrix of numbers, or ``t`` is not a real scalar.
    NonFiniteError
        ``A`` or ``t`` holds NaN or infinity; or the exponential overflows (``||A t||`` too
        large for floats, e.g. ``A = [[1000]]``): the message gives ``||A t||`` and says to
        use a smaller ``t``.

    Examples
    --------
    >>> expm_numeric([[0.0, 1.0], [0.0, 0.0]])  # I + A, not numpy.exp's [[1, e], [1, 1]]
    array([[1., 1.],
           [0., 1.]])
    """
    matrix = numeric_square(A, "A", "use expm_symbolic, or substitute numbers first")
    time_ = _numeric_time(t)
    return finite_result(
        lambda: expm_structured(matrix * time_), lambda e: {"e^(A t)": e},
        "the exponential e^(A t)", matrix, ("t", time_),
    )  # fmt: skip


def _numeric_time(t: Any) -> float:
    if free_symbols(t):
        raise SymbolicMatrixError(
            f"t is symbolic ({t}): use expm_symbolic, or substitute a number first"
        )
    return finite_real(t, "t", type_error=ShapeError)


# -------------------------------------------------------------------------------- symbolic


def _symbolic_time(t: Any) -> sp.Expr:
    return finite_expression(t, "t", type_error=ShapeError)


def _check_method(method: str) -> None:
    if method not in EXPM_METHODS:
        message = f"unknown expm method {method!r}; valid methods are: {', '.join(EXPM_METHODS)}"
        raise UnknownMethodError(with_hint(message, str(method), EXPM_METHODS))


def expm_symbolic(
    A: sp.Matrix, t: sp.Expr, *, budget: float | None = 20.0, method: str = "auto"
) -> sp.Matrix:
    """Exact matrix exponential ``e^{A t}`` of a sympy Matrix, simplified entry by entry.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
        Entries may hold symbols. A numpy array is refused (use :func:`expm_numeric`, or pass
        ``sympy.Matrix(A)`` for an exact result).
    t : sympy expression or number
        Time, usually a symbol.
    budget : float or None
        Wall-clock limit in seconds for the whole computation (``None``: no limit). Enforced
        with ``SIGALRM`` only when called from the main thread on POSIX; from another thread
        (or on Windows) it cannot be enforced and the computation runs to the end.
    method : {"auto", "nilpotent", "triangular", "spectral", "sympy"}
        ``"auto"`` picks per independent block, in that order (see :func:`expm_plan`); a name
        forces that method on every block, and raises if it does not apply.

    Returns
    -------
    sympy.Matrix, shape (n, n)

    Raises
    ------
    SymbolicMatrixError
        ``A`` is a numpy array.
    ShapeError, NonFiniteError
        ``A`` is not square, or ``A`` or ``t`` holds NaN or infinity.
    SymbolicBudgetExceeded
        The computation ran past ``budget``.
    NoClosedFormError
        A forced method does not apply, or sympy found no closed form (eigenvalues).

    Notes
    -----
    The result is generic in the symbols: where distinct symbolic eigenvalues coincide at
    particular values (``a = b`` in ``1 / (a - b)``), substitute those values before calling,
    so that the repeated eigenvalue is treated as such. Symbols are treated as complex
    unless declared otherwise; declaring them (``positive=True``) helps simplification.

    Examples
    --------
    >>> import sympy as sp
    >>> v, t = sp.symbols("v t")
    >>> expm_symbolic(sp.Matrix([[0, v], [0, 0]]), t)  # the lecture's bicycle: I + A t
    Matrix([
    [1, t*v],
    [0,   1]])
    """
    matrix = symbolic_square(
        A, "A", "use expm_numeric; or pass sympy.Matrix(A) for an exact result"
    )
    time_ = _symbolic_time(t)
    _check_method(method)
    seconds = check_budget(budget)
    return _budget.run_within_budget(
        lambda: exact_expm(matrix, time_, method), seconds, "expm_symbolic", "expm_numeric"
    )


def expm_plan(
    A: sp.Matrix, *, method: str = "auto", budget: float | None = 20.0
) -> tuple[ExpmBlock, ...]:
    """The independent blocks of ``A`` and the exact method :func:`expm_symbolic` uses for each.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
    method : {"auto", "nilpotent", "triangular", "spectral", "sympy"}
        As in :func:`expm_symbolic`.
    budget : float or None
        Wall-clock limit in seconds (the nilpotency test multiplies matrices).

    Returns
    -------
    tuple of ExpmBlock
        One per connected component of the graph with an edge ``i - j`` where
        ``A[i, j] != 0`` or ``A[j, i] != 0``, ordered by their smallest index.

    Examples
    --------
    >>> import sympy as sp
    >>> expm_plan(sp.Matrix([[0, sp.Symbol("v")], [0, 0]]))
    (ExpmBlock(indices=(0, 1), method='nilpotent'),)
    """
    matrix = symbolic_square(A, "A", "pass sympy.Matrix(A)")
    _check_method(method)
    seconds = check_budget(budget)
    return _budget.run_within_budget(
        lambda: _plan(matrix, method), seconds, "expm_plan", "expm_numeric"
    )


def exact_expm(A: sp.Matrix, t: sp.Expr, method: str = "auto") -> sp.Matrix:
    """``e^{A t}`` by :func:`expm_plan`'s blocks, without input checks or budget."""
    result = sp.zeros(A.rows, A.cols)
    for block in _plan(A, method):
        idx = list(block.indices)
        sub = A.extract(idx, idx)
        if block.method == "nilpotent":
            sub_exp = _expm_nilpotent(sub, t)
        elif block.method == "triangular":
            sub_exp = _expm_triangular(sub, t)
            if sub_exp is None:  # partial fractions gave a form we do not invert
                if method == "triangular":
                    raise NoClosedFormError("the triangular method found no closed form")
                sub_exp = _expm_sympy(sub, t)
        elif block.method == "spectral":
            sub_exp = expm_spectral(sub, t)
            assert sub_exp is not None  # _plan chose this method because its test passed
        else:
            sub_exp = _expm_sympy(sub, t)
        for i, row in enumerate(idx):
            for j, col in enumerate(idx):
                result[row, col] = sub_exp[i, j]
    return result


# ---------------------------------------------------------------------------------- graphs


def _nonzero(entry: sp.Expr) -> bool:
    # Structural test: an entry that is zero only after simplification counts as an edge,
    # which is conservative (a larger block, never a wrong one).
    return entry.is_zero is not True


def _components(A: sp.Matrix) -> list[tuple[int, ...]]:
    """Connected components of the undirected sparsity graph, each sorted, by smallest index."""
    parent = list(range(A.rows))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for (i, j), entry in A.todok().items():
        if i != j and _nonzero(entry):
            parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for i in range(A.rows):
        groups.setdefault(root(i), []).append(i)
    return sorted(tuple(g) for g in groups.values())


def _topological_order(A: sp.Matrix) -> list[int] | None:
    """An order making ``A`` upper triangular (edge i -> j for ``A[i, j] != 0``), or None.

    None when the directed graph has a cycle other than self-loops, i.e. a strongly connected
    component with more than one node.
    """
    n = A.rows
    successors: list[list[int]] = [[] for _ in range(n)]
    indegree = [0] * n
    for (i, j), entry in A.todok().items():
        if i != j and _nonzero(entry):
            successors[i].append(j)
            indegree[j] += 1
    ready = [i for i in range(n) if indegree[i] == 0]
    heapq.heapify(ready)  # smallest index first: keeps the given order where it can
    order: list[int] = []
    while ready:
        i = heapq.heappop(ready)
        order.append(i)
        for j in successors[i]:
            indegree[j] -= 1
            if indegree[j] == 0:
                heapq.heappush(ready, j)
    return order if len(order) == n else None


def _plan(A: sp.Matrix, method: str) -> tuple[ExpmBlock, ...]:
    return tuple(_plan_block(A, comp, method) for comp in _components(A))


def _plan_block(A: sp.Matrix, comp: tuple[int, ...], method: str) -> ExpmBlock:
    sub = A.extract(list(comp), list(comp))
    order = _topological_order(sub)
    if method in ("auto", "nilpotent"):
        if _nilpotent_powers(sub, order) is not None:
            return ExpmBlock(comp, "nilpotent")
        if method == "nilpotent":
            raise NoClosedFormError(f"A[{list(comp)}] is not nilpotent; use method='auto'")
    if method in ("auto", "triangular"):
        if order is not None:
            return ExpmBlock(tuple(comp[i] for i in order), "triangular")
        if method == "triangular":
            raise NoClosedFormError(
                f"A[{list(comp)}] is not triangular under any permutation; use method='auto'"
            )
    if method in ("auto", "spectral"):
        if spectral_factors(sub) is not None:
            return ExpmBlock(comp, "spectral")
        if method == "spectral":
            raise NoClosedFormError(
                f"A[{list(comp)}] holds symbols or non-rational numbers, or its characteristic "
                "polynomial has an irreducible factor of degree 3 or more over the rationals; "
                "use method='auto'"
            )
    return ExpmBlock(comp, "sympy")


# --------------------------------------------------------------------------------- methods


def _is_exact_zero(entry: sp.Expr) -> bool:
    if entry == 0:
        return True
    expanded = sp.expand(entry)
    if expanded == 0:
        return True
    if expanded.is_rational_function():
        return sp.cancel(expanded) == 0  # canonical for rational functions: the test is exact
    return sp.simplify(expanded) == 0


def _nilpotent_powers(A: sp.Matrix, order: Sequence[int] | None) -> list[sp.Matrix] | None:
    """``[I, A, ..., A^(k-1)]`` when ``A^k = 0`` for some ``k <= n``, else None."""
    n = A.rows
    if order is not None:
        # triangular: the eigenvalues are the diagonal, so nilpotent iff the diagonal is zero
        if not all(_is_exact_zero(A[i, i]) for i in range(n)):
            return None
    elif not _is_exact_zero(A.trace()):  # the trace is the sum of the eigenvalues
        return None
    powers = [sp.eye(n)]
    power = A
    for _ in range(n):
        if all(_is_exact_zero(e) for e in power):
            return powers
        powers.append(power)
        power = (power * A).applyfunc(lambda e: sp.S.Zero if _is_exact_zero(e) else sp.expand(e))
    return None


def _expm_nilpotent(A: sp.Matrix, t: sp.Expr) -> sp.Matrix:
    powers = _nilpotent_powers(A, _topological_order(A))
    assert powers is not None  # _plan chose this method because the test passed
    series = sp.zeros(A.rows, A.cols)
    for j, power in enumerate(powers):
        series += power * t**j / sp.factorial(j)
    return series.applyfunc(lambda e: sp.factor(sp.cancel(e)) if e.is_rational_function() else e)


def _expm_triangular(U: sp.Matrix, t: sp.Expr) -> sp.Matrix | None:
    """``e^{U t}`` of an upper-triangular ``U`` through its resolvent, or None if stuck."""
    n = U.rows
    s = sp.Dummy("s")
    resolvent: dict[tuple[int, int], sp.Expr] = {}
    for j in range(n):
        resolvent[j, j] = 1 / (s - U[j, j])
        for i in range(j - 1, -1, -1):
            # row i of (sI - U) R = I, solved for R[i, j] from the rows below it
            terms = [
                U[i, k] * resolvent[k, j]
                for k in range(i + 1, j + 1)
                if (k, j) in resolvent and _nonzero(U[i, k])
            ]
            if terms:
                resolvent[i, j] = sp.Add(*terms) / (s - U[i, i])
    result = sp.zeros(n, n)
    for (i, j), entry in resolvent.items():
        if i == j:
            result[i, j] = sp.exp(U[i, i] * t)
            continue
        inverse = _inverse_laplace(entry, s, t)
        if inverse is None:
            return None
        result[i, j] = _tidy_exponential_polynomial(inverse)
    return result


def _inverse_laplace(F: sp.Expr, s: sp.Symbol, t: sp.Expr) -> sp.Expr | None:
    """Inverse Laplace transform of a proper rational ``F(s)`` with linear factors only.

    Term by term after partial fractions: ``c / (s - lam)^k -> c t^(k-1) e^(lam t) / (k-1)!``.
    """
    total = []
    for term in sp.Add.make_args(sp.apart(sp.together(F), s)):
        coefficient, rest = term.as_independent(s, as_Add=False)
        base, exponent = rest.as_base_exp()
        if not (exponent.is_Integer and exponent < 0):
            return None
        linear = sp.Poly(base, s)
        if linear.degree() != 1:
            return None
        k = -int(exponent)
        alpha, beta = linear.all_coeffs()
        lam = -beta / alpha
        total.append(coefficient / alpha**k * t ** (k - 1) * sp.exp(lam * t) / sp.factorial(k - 1))
    return sp.Add(*total)


def _tidy_exponential_polynomial(entry: sp.Expr) -> sp.Expr:
    """``sum_i p_i(t) e^(lam_i t)`` collected by exponential, each ``p_i`` factored.

    Far cheaper than ``sympy.simplify`` on these sums, and as readable.
    """
    expanded = sp.expand(entry, power_exp=False)
    exponentials = sorted(expanded.atoms(sp.exp), key=sp.default_sort_key)
    if not exponentials:
        return sp.factor(expanded)
    parts = sp.collect(expanded, exponentials, evaluate=False)
    return sp.Add(*(sp.factor(coefficient) * key for key, coefficient in parts.items()))


def _expm_sympy(A: sp.Matrix, t: sp.Expr) -> sp.Matrix:
    try:
        exponential = (A * t).exp()
    except (NotImplementedError, ValueError, MatrixError) as exc:
        raise NoClosedFormError(
            f"sympy found no closed form for e^(A t) ({exc}): use expm_numeric at numeric values"
        ) from None
    return exponential.applyfunc(_tidy_general)


def _tidy_general(entry: sp.Expr) -> sp.Expr:
    if entry.has(sp.I):
        # complex-conjugate eigenvalues come back as exp(+-I w t); real matrices give real
        # entries, which read as cos and sin
        entry = entry.rewrite(sp.cos)
    return sp.simplify(entry)
