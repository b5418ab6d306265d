"""Matrix exponentials ``e^{At}``, numeric and exact.

The solution of ``x' = A x`` is ``x(t) = e^{At} x(0)`` with the *matrix* exponential
``e^{At} = I + A t + (A t)^2 / 2! + ...``. The lecture's pitfall: MATLAB's ``exp`` is
elementwise, so ``exp([0 1; 0 0]) = [1 e; 1 1]``, while ``expm([0 1; 0 0]) = [1 1; 0 1]``.
``numpy.exp`` is elementwise too (and so is ``sympy.exp`` applied entry by entry). symdyn's
names say which is which: :func:`expm_numeric` (floats, scaling and squaring) and
:func:`expm_symbolic` (exact, sympy). Each refuses the other's kind of matrix with a message
naming the right function, rather than silently doing something else.

:func:`expm_symbolic` splits ``A`` into independent blocks and exponentiates each by the
first exact method whose structural rule it meets (:mod:`symdyn.linear.expm_rules`):
``"nilpotent"``, ``"triangular"``, ``"spectral"`` (rational entries, characteristic
polynomial in linear and quadratic factors over the rationals), ``"block-triangular"``
(diagonal blocks of size 1 and 2, symbolic entries allowed). Each rule bounds its work. A
block that meets none is refused before any work with :class:`NoStructuralRuleError`, which
names the block, the rule it fails and the alternatives; nothing depends on elapsed time.
:func:`expm_plan` says which method each block gets. Sympy's general path (``Matrix.exp``)
runs only on request, ``method="sympy"``, with no limit.

:func:`exact_expm` (no checks) is shared with :mod:`symdyn.linear.discretize`; it is not in
``__all__`` and not public API. The checks of matrix arguments are in
:mod:`symdyn.linear.matrix_checks`.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from ..checks import finite_expression, finite_real
from ..errors import (
    BudgetError,
    NoClosedFormError,
    NoStructuralRuleError,
    ShapeError,
    SymbolicBudgetExceeded,
    SymbolicMatrixError,
    UnknownMethodError,
)
from ..suggest import with_hint
from .expm_closed_form import expm_spectral
from .expm_resolvent import expm_block_triangular, expm_nilpotent, expm_sympy, expm_triangular
from .expm_rules import EXPM_METHODS, REFUSED, ExpmBlock, plan
from .expm_structured import expm_structured
from .matrix_checks import finite_result, free_symbols, numeric_square, symbolic_square

__all__ = [
    "EXPM_METHODS",
    "BudgetError",
    "ExpmBlock",
    "NoClosedFormError",
    "NoStructuralRuleError",
    "SymbolicBudgetExceeded",
    "SymbolicMatrixError",
    "UnknownMethodError",
    "expm_numeric",
    "expm_plan",
    "expm_symbolic",
]

#: ``budget=`` given: accepted for backward compatibility, with this warning.
BUDGET_DEPRECATION = "budget no longer has an effect: exact exponentials are decided by structure"

#: The alternatives a refusal names.
ALTERNATIVES = (
    "use expm_numeric (or discretize(..., method='zoh')) at numeric values of the symbols, "
    "substitute values for some of them first, or ask for sympy's general path with "
    "method='sympy' (no time limit: it may run for hours)"
)

#: The default of the deprecated ``budget=`` arguments: "not given".
UNSET_BUDGET: Any = object()


def warn_budget(budget: object, stacklevel: int = 3) -> None:
    """The deprecation warning of a ``budget=`` argument, where one was given."""
    if budget is not UNSET_BUDGET:
        warnings.warn(BUDGET_DEPRECATION, DeprecationWarning, stacklevel=stacklevel)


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
    matrix = _fast_square(A)
    if matrix is None:
        matrix = numeric_square(A, "A", "use expm_symbolic, or substitute numbers first")
    time_ = float(t) if type(t) in (float, int) and math.isfinite(t) else _numeric_time(t)
    return finite_result(
        lambda: expm_structured(matrix * time_), lambda e: {"e^(A t)": e},
        "the exponential e^(A t)", matrix, ("t", time_),
    )  # fmt: skip


def _fast_square(A: Any) -> np.ndarray | None:
    """``A`` itself when it is already a finite float (or complex) square array, else None.

    The full checks (:func:`~symdyn.linear.matrix_checks.numeric_square`) cost tens of
    microseconds; these two tests cost one, and accept exactly the arrays they would.
    """
    if (
        type(A) is np.ndarray
        and A.dtype in (np.float64, np.complex128)
        and A.ndim == 2
        and A.shape[0] == A.shape[1] > 0
        and np.isfinite(A).all()
    ):
        return A
    return None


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
    A: sp.Matrix, t: sp.Expr, *, budget: Any = UNSET_BUDGET, method: str = "auto"
) -> sp.Matrix:
    """Exact matrix exponential ``e^{A t}`` of a sympy Matrix, decided by structure.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
        Entries may hold symbols. A numpy array is refused (use :func:`expm_numeric`, or pass
        ``sympy.Matrix(A)`` for an exact result).
    t : sympy expression or number
        Time, usually a symbol.
    budget : object, optional
        Deprecated, no effect (a :class:`DeprecationWarning`): the work of every method that
        ``"auto"`` picks is bounded by the structure of ``A``, and the rest is refused up
        front, so no wall-clock limit is needed.
    method : {"auto", "nilpotent", "triangular", "spectral", "block-triangular", "sympy"}
        ``"auto"`` picks per independent block, in that order but for ``"sympy"`` (see
        :func:`expm_plan`); a name forces that method on every block, and raises if it does
        not apply. ``"sympy"`` is sympy's general ``Matrix.exp`` on every block, on request
        only: it has no bound on its work (a dense symbolic 5x5 runs for hours).

    Returns
    -------
    sympy.Matrix, shape (n, n)

    Raises
    ------
    SymbolicMatrixError
        ``A`` is a numpy array.
    ShapeError, NonFiniteError
        ``A`` is not square, or ``A`` or ``t`` holds NaN or infinity.
    NoStructuralRuleError
        With ``"auto"``: a block meets no structural rule (a cycle of 3 or more coupled
        states that is not rational with linear and quadratic factors, e.g. a cubic
        characteristic polynomial with symbolic coefficients); raised before any work, the
        message names the block, the rule and the alternatives.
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
    warn_budget(budget)
    matrix = symbolic_square(
        A, "A", "use expm_numeric; or pass sympy.Matrix(A) for an exact result"
    )
    time_ = _symbolic_time(t)
    _check_method(method)
    return exact_expm(matrix, time_, method)


def expm_plan(
    A: sp.Matrix, *, method: str = "auto", budget: Any = UNSET_BUDGET
) -> tuple[ExpmBlock, ...]:
    """The independent blocks of ``A`` and the exact method :func:`expm_symbolic` uses for each.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
    method : {"auto", "nilpotent", "triangular", "spectral", "block-triangular", "sympy"}
        As in :func:`expm_symbolic`.
    budget : object, optional
        Deprecated, no effect (a :class:`DeprecationWarning`).

    Returns
    -------
    tuple of ExpmBlock
        One per connected component of the graph with an edge ``i - j`` where
        ``A[i, j] != 0`` or ``A[j, i] != 0``, ordered by their smallest index. A block that
        no rule covers has the method ``"refused"`` and its ``reason``; :func:`expm_symbolic`
        raises :class:`NoStructuralRuleError` with it.

    Examples
    --------
    >>> import sympy as sp
    >>> expm_plan(sp.Matrix([[0, sp.Symbol("v")], [0, 0]]))
    (ExpmBlock(indices=(0, 1), method='nilpotent'),)
    """
    warn_budget(budget)
    matrix = symbolic_square(A, "A", "pass sympy.Matrix(A)")
    _check_method(method)
    return plan(matrix, method)


def exact_expm(A: sp.Matrix, t: sp.Expr, method: str = "auto") -> sp.Matrix:
    """``e^{A t}`` by :func:`expm_plan`'s blocks, without input checks.

    Raises
    ------
    NoStructuralRuleError
        A block is refused: before any exponential is formed.
    """
    blocks = plan(A, method)
    refused = [block for block in blocks if block.method == REFUSED]
    if refused:
        raise NoStructuralRuleError(
            "no exact exponential by structure: "
            + "; ".join(block.reason for block in refused)
            + f". Instead, {ALTERNATIVES}"
        )
    result = sp.zeros(A.rows, A.cols)
    for block in blocks:
        idx = list(block.indices)
        sub_exp = _exponential(A.extract(idx, idx), t, block.method)
        for i, row in enumerate(idx):
            for j, col in enumerate(idx):
                result[row, col] = sub_exp[i, j]
    return result


def _exponential(sub: sp.Matrix, t: sp.Expr, method: str) -> sp.Matrix:
    """``e^{sub t}`` by ``method`` (the plan chose it because its rule holds)."""
    if method == "nilpotent":
        return expm_nilpotent(sub, t)
    if method == "spectral":
        result = expm_spectral(sub, t)
        assert result is not None  # the plan chose this method because its test passed
        return result
    if method == "sympy":
        return expm_sympy(sub, t)
    solve = expm_triangular if method == "triangular" else expm_block_triangular
    result = solve(sub, t)
    if result is None:  # partial fractions left a form that is not inverted here
        raise NoClosedFormError(
            f"the {method} method found no closed form for a block of {sub.rows} states "
            f"(partial fractions left a factor of degree 3 or more): {ALTERNATIVES}"
        )
    return result
