"""Matrix arguments of the linear stage, checked: numeric or symbolic, square, finite.

:func:`expm_numeric <symdyn.linear.expm.expm_numeric>` and the numeric discretisations take
finite float (or complex) arrays and refuse symbolic ones with a hint naming the exact
function; :func:`expm_symbolic <symdyn.linear.expm.expm_symbolic>`, the exact discretisations
and the closed-form responses (:mod:`symdyn.linear.lti`) take sympy matrices and refuse numpy
arrays the same way. These helpers are shared by those modules; they are not public API.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from ..errors import ModelError, NonFiniteError, ShapeError, SymbolicMatrixError

__all__ = [
    "NON_FINITE",
    "column_matrix",
    "covariance",
    "finite_result",
    "free_symbols",
    "numeric_array",
    "numeric_square",
    "symbolic_square",
]

#: The sympy values that are not finite numbers.
NON_FINITE = (sp.nan, sp.zoo, sp.oo, -sp.oo)

_T = TypeVar("_T")


def free_symbols(value: Any) -> set[sp.Symbol]:
    """The free symbols of a sympy object or of sympy objects inside an array-like."""
    if isinstance(value, (sp.Basic, sp.MatrixBase)):
        return set(value.free_symbols)
    if isinstance(value, (list, tuple)):
        try:
            value = np.asarray(value)
        except ValueError:  # ragged: reported as a shape error later
            return set()
    if isinstance(value, np.ndarray) and value.dtype == object:
        return set().union(*(free_symbols(v) for v in value.flat))
    return set()


def _symbol_names(symbols: set[sp.Symbol]) -> str:
    return ", ".join(sorted(str(s) for s in symbols))


def numeric_array(value: ArrayLike, name: str, hint: str) -> np.ndarray:
    """``value`` as a finite float (or complex) array; symbolic input raises with ``hint``."""
    symbols = free_symbols(value)
    if symbols:
        raise SymbolicMatrixError(
            f"{name} is symbolic (holds symbols {_symbol_names(symbols)}): {hint}"
        )
    if isinstance(value, sp.MatrixBase):
        value = value.tolist()
    try:
        array = np.asarray(value)
        kind = complex if np.iscomplexobj(array) or _holds_complex(array) else float
        array = array.astype(kind)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} is not a numeric array: {exc}") from None
    if not np.all(np.isfinite(array)):
        raise NonFiniteError(f"{name} holds NaN or infinity: {array.tolist()}")
    return array


def column_matrix(M: np.ndarray, n: int, name: str, cols: str) -> np.ndarray:
    """``M`` as a matrix of ``n`` rows: a 1-D ``M`` of length ``n`` is one column; else a
    ShapeError ``"{name} must have shape (n, {cols}) = (n, {cols}) to match A"``."""
    if M.ndim == 1 and M.shape[0] == n:
        return M.reshape(n, 1)
    if M.ndim != 2 or M.shape[0] != n:
        raise ShapeError(f"{name} must have shape (n, {cols}) = ({n}, {cols}) to match A, got "
                         f"{M.shape}")  # fmt: skip
    return M


#: A matrix counts as symmetric when ``max |M - M^T| <= SYMMETRY_RTOL * max |M|``, and as
#: positive semidefinite when its smallest eigenvalue is ``>= -SYMMETRY_RTOL * max |M|``.
#: Rounding in building ``M`` (a product such as ``G Qc G^T``) and in ``eigvalsh`` is a few
#: ``n eps max |M|`` (eps = 2.2e-16); 1e-12 leaves room for that up to n in the thousands and
#: still refuses any real asymmetry or negative eigenvalue.
SYMMETRY_RTOL = 1e-12


def covariance(
    value: ArrayLike, size: int, name: str, *, definite: bool, hint: str = ""
) -> np.ndarray:
    """``value`` as a symmetric positive (semi)definite float matrix of shape (size, size).

    The one check of a covariance, a power spectral density or a quadratic weight (LQR's Q
    and R, a Kalman filter's Q, R and P, Van Loan's Qc).

    Parameters
    ----------
    value : array_like
        Finite numbers.
    size : int
        The expected side.
    name : str
        For the messages, e.g. ``"R"``.
    definite : bool
        Positive definite (True) or semidefinite (False), judged against
        :data:`SYMMETRY_RTOL`.
    hint : str
        Appended in parentheses to a message (what the matrix is).

    Returns
    -------
    ndarray, shape (size, size)

    Raises
    ------
    ShapeError
        Not a numeric matrix of that shape.
    NonFiniteError
        NaN or infinity.
    SymbolicMatrixError
        Free symbols.
    ModelError
        Complex, not symmetric (the entries named), or not positive (semi)definite (the
        smallest eigenvalue named).

    Examples
    --------
    >>> covariance([[2.0, 0.0], [0.0, 1.0]], 2, "R", definite=True).tolist()
    [[2.0, 0.0], [0.0, 1.0]]
    >>> covariance([[1.0, 2.0], [2.0, 1.0]], 2, "R", definite=True)
    Traceback (most recent call last):
    ...
    symdyn.errors.ModelError: R must be positive definite; its smallest eigenvalue is -1
    """
    M = numeric_array(value, name, "give numbers (substitute the symbols first)")
    if M.ndim == 0 and size == 1:
        M = M.reshape(1, 1)
    if M.shape != (size, size):
        raise ShapeError(f"{name} must have shape ({size}, {size}), got {M.shape}")
    tail = f" ({hint})" if hint else ""
    if np.iscomplexobj(M):
        raise ModelError(f"{name} must be real{tail}")
    scale = float(np.abs(M).max(initial=0.0))
    asymmetry = np.abs(M - M.T)
    if float(asymmetry.max(initial=0.0)) > SYMMETRY_RTOL * scale:
        i, j = np.unravel_index(int(np.argmax(asymmetry)), asymmetry.shape)
        raise ModelError(f"{name} must be symmetric: {name}[{i}, {j}] = {M[i, j]:.6g} but "
                         f"{name}[{j}, {i}] = {M[j, i]:.6g}{tail}")  # fmt: skip
    M = (M + M.T) / 2  # symmetric to the last bit
    smallest = float(np.linalg.eigvalsh(M).min()) if size else 0.0
    if definite and smallest <= SYMMETRY_RTOL * scale:
        raise ModelError(
            f"{name} must be positive definite; its smallest eigenvalue is {smallest:.3g}{tail}"
        )
    if not definite and smallest < -SYMMETRY_RTOL * scale:
        raise ModelError(
            f"{name} must be positive semidefinite; its smallest eigenvalue is {smallest:.3g}{tail}"
        )
    return M


def _holds_complex(array: np.ndarray) -> bool:
    # sympy's I survives np.asarray as an object; float() of it would fail with a poor message
    return array.dtype == object and any(
        isinstance(v, sp.Basic) and v.is_real is False for v in array.flat
    )


def numeric_square(value: ArrayLike, name: str, hint: str) -> np.ndarray:
    """``value`` as a finite numeric square matrix, shape (n, n) with n >= 1."""
    array = numeric_array(value, name, hint)
    if array.ndim != 2 or array.shape[0] != array.shape[1] or array.shape[0] == 0:
        raise ShapeError(f"{name} must be a square matrix, shape (n, n); got shape {array.shape}")
    return array


def symbolic_square(value: Any, name: str, hint: str) -> sp.Matrix:
    """``value`` as a sympy square matrix with finite entries; a numpy array raises."""
    if isinstance(value, np.ndarray):
        raise SymbolicMatrixError(f"{name} is a numeric array: {hint}")
    if not isinstance(value, (sp.MatrixBase, list, tuple)):
        raise ShapeError(f"{name} must be a sympy Matrix, got {type(value).__name__}")
    matrix = sp.Matrix(value)
    if matrix.rows != matrix.cols or matrix.rows == 0:
        raise ShapeError(f"{name} must be a square matrix, shape (n, n); got {matrix.shape}")
    if matrix.has(*NON_FINITE):
        raise NonFiniteError(f"{name} holds NaN or infinity: {matrix.tolist()}")
    return matrix


def finite_result(
    compute: Callable[[], _T],
    parts: Callable[[_T], Mapping[str, np.ndarray | None]],
    what: str,
    A: np.ndarray,
    step: tuple[str, float],
) -> _T:
    """``compute()``, refused when an output overflows to infinity or NaN.

    The one check of a numeric exponential's (or discretisation's) outputs: with finite
    inputs, a non-finite output means ``e^(A t)`` left the float range (``||A t||`` > ~709
    for a real eigenvalue), so the message gives that norm and says to shorten the step.
    NumPy's overflow warnings inside ``compute`` are silenced: the error replaces them.

    Parameters
    ----------
    compute : callable
        The computation.
    parts : callable
        Its outputs by name (``{"Ad": ..., "Bd": ...}``), None for an absent one.
    what : str
        What was computed (``"the exponential e^(A t)"``, ``"the zoh discretisation"``).
    A : ndarray
        The matrix whose exponential it is.
    step : (str, float)
        The name and value of the time (``("t", 1.0)``, ``("dt", 0.01)``); the message gives
        ``||A||_1 |t|``.

    Raises
    ------
    NonFiniteError
        An output holds NaN or infinity.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        result = compute()
    bad = [k for k, v in parts(result).items() if v is not None and not np.all(np.isfinite(v))]
    if bad:
        name, value = step
        norm = float(np.linalg.norm(A, 1)) * abs(value)  # a float: overflows to inf quietly
        raise NonFiniteError(
            f"{what} overflows: {', '.join(bad)} {'holds' if len(bad) == 1 else 'hold'} NaN "
            f"or infinity (||A {name}|| = {norm:.6g}, the 1-norm; e^(A {name}) grows like "
            f"e^||A {name}||, beyond the float range past about 709): use a smaller {name}"
        )
    return result
