"""Process noise in discrete time: ``Ad`` and ``Qd`` of ``x' = A x + G w`` by Van Loan's method.

Continuous white noise ``w`` with power spectral density ``Qc`` (``E[w(t) w(s)^T] =
Qc delta(t - s)``) entering ``x' = A x + G w`` gives, sampled every ``dt``, the discrete
model ``x_{k+1} = Ad x_k + w_k`` with ``Ad = e^{A dt}`` and ``w_k`` zero-mean with covariance

    Qd = int_0^dt e^{A s} G Qc G^T e^{A^T s} ds.

This is the process-noise covariance of a discrete Kalman filter's prediction step.
Van Loan (1978) reads ``Ad`` and ``Qd`` off one exponential. With ``W = G Qc G^T``,

    E = exp([[-A, W], [0, A^T]] dt) = [[E11, E12], [0, E22]],

``E22 = e^{A^T dt}``, so ``Ad = E22^T``, and ``E12 = e^{-A dt} Qd``, so ``Qd = Ad E12``.
No ``A^-1`` is formed: singular ``A`` (integrators) is fine.

:func:`discretize_noise` works with floats (:func:`~symdyn.linear.expm.expm_numeric`),
:func:`discretize_noise_symbolic` exactly (:func:`~symdyn.linear.expm.expm_symbolic`, so
symbolic in ``dt`` where the structure of the Van Loan matrix allows), and
:func:`discretize_noise_linearization` takes ``A`` (and by default ``G``) from a
:class:`~symdyn.linear.linearize.Linearization`.

Accuracy of the numeric route: ``E12`` holds ``e^{-A dt}``, so for a large ``||A dt||`` the
product ``Ad E12`` loses digits (about ``e^{2 ||A dt||}`` times the rounding of ``E``); keep
``||A dt||`` of order 1 or below, as a filter's time step usually is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from ..checks import symbolic_time_step, time_step
from ..errors import (
    ModelError,
    NonFiniteError,
    NoStructuralRuleError,
    ShapeError,
    SymbolicMatrixError,
)
from ..suggest import with_hint
from .expm import expm_numeric, expm_symbolic
from .expm_closed_form import collect_exponentials
from .linearize import Linearization
from .matrix_checks import (
    NON_FINITE,
    column_matrix,
    covariance,
    numeric_array,
    numeric_square,
    symbolic_square,
)

__all__ = [
    "discretize_noise",
    "discretize_noise_linearization",
    "discretize_noise_symbolic",
]

_NUMERIC_HINT = "use discretize_noise_symbolic, or substitute numbers first"
_SYMBOLIC_HINT = "use discretize_noise; or pass sympy.Matrix(...) for an exact result"

_VAN_LOAN = "the Van Loan matrix [[-A, G Qc G^T], [0, A^T]]"


# ------------------------------------------------------------------------------ numeric


def _density(Qc: ArrayLike, q: int) -> np.ndarray:
    """``Qc`` as a symmetric positive semidefinite float array of shape (q, q)."""
    M = numeric_array(Qc, "Qc", _NUMERIC_HINT)
    if M.ndim == 0 and q == 1:
        M = M.reshape(1, 1)
    if M.shape != (q, q):
        raise ShapeError(
            f"Qc must have shape (q, q) = ({q}, {q}) to match G's {q} columns, got {M.shape}"
        )
    return covariance(M, q, "Qc", definite=False, hint="Qc is a power spectral density")


def _numeric_dt(dt: Any) -> float:
    if isinstance(dt, (sp.Basic, sp.MatrixBase)) and dt.free_symbols:
        raise SymbolicMatrixError(f"dt is symbolic ({dt}): {_NUMERIC_HINT}")
    return time_step(dt)


def _overflow(A: np.ndarray, dt: float) -> NonFiniteError:
    norm = float(np.linalg.norm(A, 1)) * dt
    return NonFiniteError(
        f"Qd by Van Loan overflows: e^(M dt) of {_VAN_LOAN} holds e^(-A dt) and e^(A dt), "
        f"which grow like e^||A dt|| (||A dt|| = {norm:.6g}, the 1-norm), beyond the float "
        "range past about 709: use a smaller dt"
    )


def _van_loan(A: np.ndarray, W: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Ad E12)`` of ``E = e^{[[-A, W], [0, A^T]] dt}``: ``Qd`` before symmetrising."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n), dtype=np.result_type(A, W))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, W, A.T
    try:
        E = expm_numeric(M, dt)
    except NonFiniteError:
        raise _overflow(A, dt) from None  # said in terms of A and dt, not of M and t
    Ad = E[n:, n:].T.copy()
    with np.errstate(over="ignore", invalid="ignore"):
        Qd = Ad @ E[:n, n:]
    if not np.all(np.isfinite(Qd)):
        raise _overflow(A, dt)
    return Ad, Qd


def discretize_noise(
    A: ArrayLike, G: ArrayLike, Qc: ArrayLike, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """``Ad = e^{A dt}`` and ``Qd = int_0^dt e^{A s} G Qc G^T e^{A^T s} ds``, numerically.

    The discrete model of ``x' = A x + G w``, ``w`` continuous white noise with power spectral
    density ``Qc``, is ``x_{k+1} = Ad x_k + w_k`` with ``cov(w_k) = Qd``; both are read off
    one exponential of the Van Loan matrix (see :mod:`symdyn.linear.noise`).

    Parameters
    ----------
    A : array_like, shape (n, n)
        Finite real numbers; singular ``A`` is fine.
    G : array_like, shape (n, q) or (n,)
        How the noise enters; a 1-D array of length n is one noise column, shape (n, 1).
    Qc : array_like, shape (q, q), or a number when q = 1
        Power spectral density of ``w`` (units of ``w^2`` per hertz, i.e. ``w^2 s``):
        symmetric positive semidefinite.
    dt : float
        Time step, a finite real number > 0.

    Returns
    -------
    Ad : numpy.ndarray, shape (n, n)
    Qd : numpy.ndarray, shape (n, n)
        Symmetric, positive semidefinite up to rounding.

    Raises
    ------
    SymbolicMatrixError
        ``A``, ``G``, ``Qc`` or ``dt`` holds free symbols (use
        :func:`discretize_noise_symbolic`); the message names which.
    ShapeError
        ``A`` is not square, ``G`` has not n rows, ``Qc`` is not (q, q).
    NonFiniteError
        NaN or infinity in an argument, or the exponential overflows (``||A dt||`` too
        large): use a smaller ``dt``.
    ModelError
        ``Qc`` is complex, not symmetric (the message names the entries) or not positive
        semidefinite (the message gives its smallest eigenvalue).
    TimeStepError
        ``dt`` is not a real number, or ``dt <= 0``.

    Examples
    --------
    The double integrator driven by white acceleration noise, ``Qc = q``:
    ``Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``.

    >>> import numpy as np
    >>> Ad, Qd = discretize_noise([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 2.0, 0.1)
    >>> Ad.tolist()
    [[1.0, 0.1], [0.0, 1.0]]
    >>> (Qd * 1e3).round(8).tolist()  # 2 [[1/3000, 1/200], [1/200, 1/10]], times 1000
    [[0.66666667, 10.0], [10.0, 200.0]]
    """
    a = numeric_square(A, "A", _NUMERIC_HINT)
    if np.iscomplexobj(a):
        raise ModelError("A must be real for a noise covariance (its entries are complex)")
    g = column_matrix(numeric_array(G, "G", _NUMERIC_HINT), a.shape[0], "G", "q")
    if np.iscomplexobj(g):
        raise ModelError("G must be real for a noise covariance (its entries are complex)")
    qc = _density(Qc, g.shape[1])
    step = _numeric_dt(dt)
    Ad, Qd = _van_loan(a, g @ qc @ g.T, step)
    # Qd = Ad E12 is symmetric in exact arithmetic; the float product differs from its
    # transpose by rounding only (a few eps ||Qd||, see the tests): averaging removes that.
    return Ad, (Qd + Qd.T) / 2


# ----------------------------------------------------------------------------- symbolic


def _symbolic_matrix(value: Any, name: str) -> sp.Matrix:
    if isinstance(value, np.ndarray):
        raise SymbolicMatrixError(f"{name} is a numeric array: {_SYMBOLIC_HINT}")
    if isinstance(value, sp.Expr) and not isinstance(value, sp.MatrixBase):
        return sp.Matrix([[value]])
    if not isinstance(value, (sp.MatrixBase, list, tuple)):
        raise ShapeError(f"{name} must be a sympy Matrix, got {type(value).__name__}")
    matrix = sp.Matrix(value)  # a flat list becomes a column
    if matrix.has(*NON_FINITE):
        raise NonFiniteError(f"{name} holds NaN or infinity: {matrix.tolist()}")
    return matrix


def _symbolic_density(Qc: Any, q: int) -> sp.Matrix:
    """``Qc`` checked: shape (q, q), exactly symmetric, not known to be indefinite."""
    M = _symbolic_matrix(sp.sympify(Qc) if isinstance(Qc, (int, float)) else Qc, "Qc")
    if M.shape != (q, q):
        raise ShapeError(
            f"Qc must have shape (q, q) = ({q}, {q}) to match G's {q} columns, got {M.shape}"
        )
    for i in range(q):
        for j in range(i + 1, q):
            if sp.simplify(M[i, j] - M[j, i]) != 0:
                raise ModelError(
                    f"Qc must be symmetric: Qc[{i}, {j}] = {M[i, j]} but Qc[{j}, {i}] = {M[j, i]}"
                )
    if M.is_positive_semidefinite is False:
        detail = "sympy finds it indefinite"
        if not M.free_symbols:
            smallest = float(np.linalg.eigvalsh(np.array(M.evalf(), dtype=float))[0])
            detail = f"its smallest eigenvalue is {smallest:.6g}"
        raise ModelError(f"Qc must be positive semidefinite (a power spectral density); {detail}")
    return M


def _tidy(entry: sp.Expr) -> sp.Expr:
    # as the exact discretisations do: rational entries factored; sums of exponentials
    # (times cos, sin) collected by function and each coefficient factored, far cheaper
    # than sympy.simplify and bounded
    if entry.is_rational_function():
        return sp.factor(entry)
    return collect_exponentials(entry)


def discretize_noise_symbolic(
    A: sp.Matrix, G: sp.Matrix, Qc: sp.Matrix, dt: sp.Expr
) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix]:
    """Exact ``Ad = e^{A dt}`` and ``Qd = int_0^dt e^{A s} G Qc G^T e^{A^T s} ds``.

    The exponential of the Van Loan matrix ``[[-A, G Qc G^T], [0, A^T]]`` is taken by
    :func:`~symdyn.linear.expm.expm_symbolic`, decided by its structure (nilpotent,
    triangular, spectral for rational entries, block-triangular), so ``Qd`` is symbolic in
    ``dt`` and in the symbols of ``A``, ``G`` and ``Qc`` where that structure allows.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
    G : sympy.Matrix, shape (n, q)
        A flat list of n entries is one noise column.
    Qc : sympy.Matrix, shape (q, q), or a scalar expression when q = 1
        Power spectral density of the noise: exactly symmetric. A ``Qc`` that sympy can
        show is not positive semidefinite is refused; one whose definiteness depends on its
        symbols is accepted.
    dt : sympy expression or number
        Time step, usually a symbol (declare it ``positive=True`` to help simplification).
        Refused when known not to be positive.

    Returns
    -------
    Ad : sympy.ImmutableMatrix, shape (n, n)
    Qd : sympy.ImmutableMatrix, shape (n, n)
        Symmetric: the upper triangle is computed and mirrored (``Qd`` is symmetric in exact
        arithmetic, so this is no approximation).

    Raises
    ------
    SymbolicMatrixError
        A numpy array for ``A``, ``G``, ``Qc`` or ``dt`` (use :func:`discretize_noise`).
    ShapeError, NonFiniteError, TimeStepError
        As in :func:`discretize_noise`.
    ModelError
        ``Qc`` is not symmetric, or is known not to be positive semidefinite.
    NoStructuralRuleError
        No structural rule covers a block of the Van Loan matrix (e.g. three states coupled
        in a cycle with symbolic entries); raised before any work, with ``expm_symbolic``'s
        reason and the alternatives (:func:`discretize_noise` at numeric values).

    Examples
    --------
    >>> import sympy as sp
    >>> dt, q = sp.symbols("dt q", positive=True)
    >>> Ad, Qd = discretize_noise_symbolic(
    ...     sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1]), sp.Matrix([[q]]), dt
    ... )
    >>> Qd
    Matrix([
    [dt**3*q/3, dt**2*q/2],
    [dt**2*q/2,      dt*q]])
    """
    a = symbolic_square(A, "A", _SYMBOLIC_HINT)
    n = a.rows
    g = _symbolic_matrix(G, "G")
    if g.rows != n:
        raise ShapeError(f"G must have shape (n, q) = ({n}, q) to match A, got {g.shape}")
    qc = _symbolic_density(Qc, g.cols)
    if isinstance(dt, np.ndarray):
        raise SymbolicMatrixError(f"dt is a numeric array: {_SYMBOLIC_HINT}")
    step = symbolic_time_step(dt)
    M = sp.zeros(2 * n, 2 * n)
    M[:n, :n], M[:n, n:], M[n:, n:] = -a, g * qc * g.T, a.T
    try:
        E = expm_symbolic(M, step)
    except NoStructuralRuleError as exc:
        raise NoStructuralRuleError(
            f"Qd by Van Loan needs e^(M dt) of {_VAN_LOAN}, {2 * n} x {2 * n} (rows and "
            f"columns 0..{n - 1} hold -A, {n}..{2 * n - 1} hold A^T): {exc}. For Qd itself, "
            "discretize_noise gives it at numeric values"
        ) from exc
    Ad = E[n:, n:].T
    E12 = E[:n, n:]
    Qd = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            Qd[i, j] = Qd[j, i] = _tidy((Ad[i, :] * E12[:, j])[0, 0])
    return sp.ImmutableMatrix(Ad), sp.ImmutableMatrix(Qd)


# ------------------------------------------------------------------------ linearisation


def _noise_inputs(lin: Linearization, inputs: Sequence[str] | None) -> list[int]:
    names = list(lin.input_names)
    if inputs is None:
        if not names:
            raise ModelError(f"model {lin.model!r} has no inputs: give G, how the noise enters x'")
        return list(range(len(names)))
    if isinstance(inputs, str):
        inputs = [inputs]
    unknown = [name for name in inputs if name not in names]
    if unknown:
        message = f"unknown inputs {unknown} of model {lin.model!r}; inputs are {names}"
        raise ModelError(with_hint(message, unknown, names))
    if not inputs:
        raise ModelError("inputs is empty: name at least one input the noise enters by")
    return [names.index(name) for name in inputs]


def discretize_noise_linearization(
    lin: Linearization,
    Qc: Any,
    dt: Any,
    *,
    inputs: Sequence[str] | None = None,
    G: Any = None,
) -> tuple[Any, Any]:
    """``Ad`` and ``Qd`` of a linearisation, with noise on its inputs or through ``G``.

    By default the noise enters where the inputs do: ``G`` is the columns of ``B`` of the
    inputs named in ``inputs`` (all inputs when neither ``inputs`` nor ``G`` is given), so
    ``w`` is a white disturbance added to those inputs, ``Qc`` in their units squared times
    seconds. The offset ``f0`` of a linearisation away from an equilibrium does not change
    ``Qd`` (it is deterministic), so it is not used here.

    Parameters
    ----------
    lin : Linearization
        Numeric (uses :func:`discretize_noise`) or symbolic (uses
        :func:`discretize_noise_symbolic`).
    Qc : array_like or sympy.Matrix, shape (q, q)
        Power spectral density of the noise, q the number of noise columns.
    dt : float or sympy expression
        Time step.
    inputs : sequence of str, optional
        Input names (in their order, ``Qc``'s rows follow it); a single name is accepted.
    G : array_like or sympy.Matrix, shape (n, q), optional
        The noise matrix itself, instead of ``inputs``.

    Returns
    -------
    (Ad, Qd)
        As :func:`discretize_noise` or :func:`discretize_noise_symbolic` return them.

    Raises
    ------
    ModelError
        Both ``inputs`` and ``G`` given; an unknown input name (with a suggestion); no
        inputs and no ``G``; and the errors of :func:`discretize_noise` on ``Qc``.

    Examples
    --------
    >>> from symdyn import linearize, load_model
    >>> lin = linearize(load_model("double_integrator"), "rest")  # m = 1: B = [0, 1/m]
    >>> Ad, Qd = discretize_noise_linearization(lin, [[2.0]], 0.1, inputs=["u"])
    >>> float(Qd[1, 1])  # Qc dt / m^2
    0.2
    """
    if G is not None and inputs is not None:
        raise ModelError("give inputs (noise on those inputs) or G (the noise matrix), not both")
    if G is None:
        columns = _noise_inputs(lin, inputs)
        if lin.symbolic:
            G = sp.Matrix(lin.B).extract(list(range(lin.B.shape[0])), columns)
        else:
            G = np.asarray(lin.B)[:, columns]
    if lin.symbolic:
        return discretize_noise_symbolic(sp.Matrix(lin.A), G, Qc, dt)
    return discretize_noise(lin.A, G, Qc, dt)
