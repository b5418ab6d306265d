"""Continuous to discrete time: ``x' = A x + B u`` becomes ``x_{k+1} = Ad x_k + Bd u_k``.

The methods live in one registry, :data:`METHODS`, found by name:

- ``"zoh"``: zero-order hold, ``u`` constant over each step (the lecture's choice). Exact:
  ``Ad = e^{A dt}``, ``Bd = int_0^dt e^{A s} ds B``, both read off one exponential of the
  augmented matrix ``[[A, B], [0, 0]] dt`` (Van Loan), so singular ``A`` (integrators) needs
  no ``A^-1``.
- ``"foh"``: first-order hold, ``u`` linear between samples; the convention of
  ``scipy.signal.cont2discrete(method="foh")``, see :func:`discretize`.
- ``"tustin"`` (alias ``"bilinear"``): ``Ad = (I - A dt/2)^-1 (I + A dt/2)``,
  ``Bd = (I - A dt/2)^-1 B dt``, as scipy's ``"bilinear"`` for the state equation.
- ``"euler"``: forward Euler, ``Ad = I + A dt``, ``Bd = B dt``.
- ``"backward-euler"``: ``Ad = (I - A dt)^-1``, ``Bd = (I - A dt)^-1 B dt`` (scipy's
  ``"backward_diff"``).

To add a method, write its numeric (and, if it has one, exact) function returning
``(Ad, Bd, Bd1)`` and register a :class:`DiscretizationMethod` in :data:`METHODS`.
:func:`discretize` works with floats, :func:`discretize_symbolic` exactly with sympy.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.linalg
import sympy as sp
from numpy.typing import ArrayLike

from ..checks import symbolic_time_step, time_step
from ..errors import (
    NonFiniteError,
    ShapeError,
    SingularityError,
    SymbolicMatrixError,
    TimeStepError,
    UnknownMethodError,
)
from ..suggest import with_hint
from .discretization import Discretization, read_only
from .expm import UNSET_BUDGET, exact_expm, warn_budget
from .expm_closed_form import collect_exponentials
from .expm_structured import expm_structured
from .linearize import Linearization
from .matrix_checks import (
    column_matrix,
    finite_result,
    numeric_array,
    numeric_square,
    symbolic_square,
)

__all__ = [
    "METHODS",
    "Discretization",
    "DiscretizationMethod",
    "TimeStepError",
    "discretize",
    "discretize_symbolic",
    "discretize_linearization",
]

_NUMERIC_HINT = "use discretize_symbolic, or substitute numbers first"
_SYMBOLIC_HINT = "use discretize; or pass sympy.Matrix(...) for an exact result"

#: ``(Ad, Bd, Bd1)``; ``Bd1`` is None except for first-order hold.
_Numeric = tuple[np.ndarray, np.ndarray, np.ndarray | None]
_Symbolic = tuple[sp.Matrix, sp.Matrix, sp.Matrix | None]


@dataclass(frozen=True)
class DiscretizationMethod:
    """One entry of :data:`METHODS`: a name, a summary and its numeric and exact functions.

    ``numeric(A, B, dt)`` takes float arrays, shapes (n, n) and (n, m), and ``dt > 0``;
    ``symbolic(A, B, dt)`` the same as sympy Matrices, or is None where no exact form is
    implemented. Both return ``(Ad, Bd, Bd1)``, ``Bd1`` None except for first-order hold.
    """

    name: str
    summary: str
    numeric: Callable[[np.ndarray, np.ndarray, float], _Numeric]
    symbolic: Callable[[sp.Matrix, sp.Matrix, sp.Expr], _Symbolic] | None


# ----------------------------------------------------------------------------- numeric maths


def _zoh(A: np.ndarray, B: np.ndarray, dt: float) -> _Numeric:
    n, m = B.shape
    augmented = np.zeros((n + m, n + m), dtype=np.result_type(A, B))
    augmented[:n, :n], augmented[:n, n:] = A, B
    exponential = expm_structured(augmented * dt)
    return exponential[:n, :n], exponential[:n, n:], None


def _foh(A: np.ndarray, B: np.ndarray, dt: float) -> _Numeric:
    n, m = B.shape
    # expm([[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]) = [[Phi, Gamma1, Gamma2], [0, I, I], [0, 0, I]]
    augmented = np.zeros((n + 2 * m, n + 2 * m), dtype=np.result_type(A, B))
    augmented[:n, :n], augmented[:n, n : n + m] = A * dt, B * dt
    augmented[n : n + m, n + m :] = np.eye(m)
    exponential = expm_structured(augmented)
    phi, gamma1, gamma2 = (
        exponential[:n, :n],
        exponential[:n, n : n + m],
        exponential[:n, n + m :],
    )
    return phi, gamma1 - gamma2 + phi @ gamma2, gamma2


def _implicit(A: np.ndarray, B: np.ndarray, dt: float, alpha: float, what: str) -> _Numeric:
    """The generalised bilinear transform with the input held over the step.

    ``(I - alpha A dt) x_{k+1} = (I + (1 - alpha) A dt) x_k + B dt u_k``: forward Euler is
    ``alpha = 0``, Tustin ``1/2``, backward Euler ``1`` (scipy's ``gbt``).
    """
    n = A.shape[0]
    eye = np.eye(n)
    lhs = eye - alpha * dt * A
    rhs = np.hstack([eye + (1 - alpha) * dt * A, B * dt])
    try:
        solution = scipy.linalg.solve(lhs, rhs)  # one factorisation for Ad and Bd
    except np.linalg.LinAlgError:
        raise SingularityError(
            f"{what}: I - {alpha:g} A dt is singular (A has the eigenvalue {1 / (alpha * dt):g} "
            "= 1/(alpha dt)); choose another dt"
        ) from None
    return solution[:, :n], solution[:, n:], None


def _tustin(A: np.ndarray, B: np.ndarray, dt: float) -> _Numeric:
    return _implicit(A, B, dt, 0.5, "tustin")


def _backward_euler(A: np.ndarray, B: np.ndarray, dt: float) -> _Numeric:
    return _implicit(A, B, dt, 1.0, "backward-euler")


def _euler(A: np.ndarray, B: np.ndarray, dt: float) -> _Numeric:
    return np.eye(A.shape[0]) + A * dt, B * dt, None


# ---------------------------------------------------------------------------- symbolic maths


def _zoh_symbolic(A: sp.Matrix, B: sp.Matrix, dt: sp.Expr) -> _Symbolic:
    n, m = B.shape
    augmented = sp.zeros(n + m, n + m)
    augmented[:n, :n], augmented[:n, n:] = A, B
    exponential = exact_expm(augmented, dt)
    return exponential[:n, :n], exponential[:n, n:], None


def _foh_symbolic(A: sp.Matrix, B: sp.Matrix, dt: sp.Expr) -> _Symbolic:
    n, m = B.shape
    # scipy's augmented exponential is e^{N dt}, N = [[A, B, 0], [0, 0, I/dt], [0, 0, 0]].
    # N = S N1 S^-1 with N1 = N at dt = 1 in its I/dt block and S = diag(I, I, dt I), so
    # e^{N dt} = S e^{N1 dt} S^-1: the same blocks, the last divided by dt. N1 is free of dt
    # (rational where A and B are: the spectral closed form applies, see expm_plan).
    augmented = sp.zeros(n + 2 * m, n + 2 * m)
    augmented[:n, :n], augmented[:n, n : n + m] = A, B
    augmented[n : n + m, n + m :] = sp.eye(m)
    exponential = exact_expm(augmented, dt)
    phi, gamma1, gamma2 = (
        exponential[:n, :n],
        exponential[:n, n : n + m],
        (exponential[:n, n + m :] / dt).applyfunc(_tidy_exponential),
    )
    Bd = (gamma1 - gamma2 + phi * gamma2).applyfunc(_tidy_exponential)
    return phi, Bd, gamma2


def _implicit_symbolic(
    A: sp.Matrix, B: sp.Matrix, dt: sp.Expr, alpha: sp.Rational, what: str
) -> _Symbolic:
    n = A.rows
    eye = sp.eye(n)
    lhs = eye - alpha * dt * A
    try:
        solution = lhs.LUsolve((eye + (1 - alpha) * dt * A).row_join(B * dt))
    except ValueError as exc:  # sympy: "Matrix det == 0; not invertible."
        raise SingularityError(f"{what}: I - {alpha} A dt is singular ({exc})") from None
    solution = solution.applyfunc(_tidy)
    return solution[:, :n], solution[:, n:], None


def _tustin_symbolic(A: sp.Matrix, B: sp.Matrix, dt: sp.Expr) -> _Symbolic:
    return _implicit_symbolic(A, B, dt, sp.Rational(1, 2), "tustin")


def _backward_euler_symbolic(A: sp.Matrix, B: sp.Matrix, dt: sp.Expr) -> _Symbolic:
    return _implicit_symbolic(A, B, dt, sp.S.One, "backward-euler")


def _euler_symbolic(A: sp.Matrix, B: sp.Matrix, dt: sp.Expr) -> _Symbolic:
    return sp.eye(A.rows) + A * dt, B * dt, None


def _tidy(entry: sp.Expr) -> sp.Expr:
    # rational entries have a canonical factored form, far cheaper than sympy.simplify
    return sp.factor(entry) if entry.is_rational_function() else sp.simplify(entry)


def _tidy_exponential(entry: sp.Expr) -> sp.Expr:
    # The entry is a sum of c(dt) e^{a dt} (cos, sin)(b dt) terms, the c and a, b rational
    # or symbolic: collected by those functions and factored, far cheaper than
    # sympy.simplify (minutes on a 2x2 FOH) and bounded
    if entry.is_rational_function():
        return _tidy(entry)
    return collect_exponentials(entry)


_TUSTIN = DiscretizationMethod(
    "tustin", "bilinear transform (trapezoidal rule)", _tustin, _tustin_symbolic
)

#: The discretisation methods by name. ``"bilinear"`` is an alias of ``"tustin"``.
METHODS: dict[str, DiscretizationMethod] = {
    "zoh": DiscretizationMethod("zoh", "zero-order hold (exact)", _zoh, _zoh_symbolic),
    "foh": DiscretizationMethod(
        "foh", "first-order hold (scipy's convention)", _foh, _foh_symbolic
    ),
    "tustin": _TUSTIN,
    "bilinear": _TUSTIN,
    "euler": DiscretizationMethod("euler", "forward Euler", _euler, _euler_symbolic),
    "backward-euler": DiscretizationMethod(
        "backward-euler", "backward Euler", _backward_euler, _backward_euler_symbolic
    ),
}


# -------------------------------------------------------------------------------- validation


def _method(name: str) -> DiscretizationMethod:
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        message = f"unknown discretisation method {name!r}; valid methods are: {', '.join(METHODS)}"
        hint = with_hint(message, name, METHODS) if isinstance(name, str) else message
        raise UnknownMethodError(hint) from None


def _numeric_dt(dt: Any) -> float:
    if isinstance(dt, (sp.Basic, sp.MatrixBase)) and dt.free_symbols:
        raise SymbolicMatrixError(f"dt is symbolic ({dt}): {_NUMERIC_HINT}")
    return time_step(dt)


def _symbolic_dt(dt: Any) -> sp.Expr:
    if isinstance(dt, np.ndarray):
        raise SymbolicMatrixError(f"dt is a numeric array: {_SYMBOLIC_HINT}")
    return symbolic_time_step(dt)


# ------------------------------------------------------------------------------------ public


def discretize(A: ArrayLike, B: ArrayLike, dt: float, method: str = "zoh") -> Discretization:
    """Numeric discretisation of ``x' = A x + B u`` with time step ``dt``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Finite numbers; singular ``A`` is fine (no ``A^-1`` is formed).
    B : array_like, shape (n, m) or (n,)
        Finite numbers. A 1-D array of length n is one input column, shape (n, 1).
    dt : float
        Time step, a finite real number > 0.
    method : str
        A name in :data:`METHODS`: ``"zoh"``, ``"foh"``, ``"tustin"`` (or ``"bilinear"``),
        ``"euler"``, ``"backward-euler"``.

    Returns
    -------
    Discretization
        ``Ad``, ``Bd`` as read-only arrays. For ``"foh"`` (scipy's convention,
        ``cont2discrete(method="foh")``): with ``Phi = e^{A dt}``,
        ``Gamma1 = int_0^dt e^{A s} ds B`` and ``Gamma2 = (1/dt) int_0^dt e^{A s}(dt - s) ds B``,
        ``Ad = Phi`` and ``Bd = Gamma1 - Gamma2 + Phi Gamma2`` propagate the transformed state
        ``xi_k = x_k - Gamma2 u_k``; ``Bd1`` is ``Gamma2``.

    Raises
    ------
    SymbolicMatrixError
        ``A``, ``B`` or ``dt`` holds free symbols (use :func:`discretize_symbolic`).
    ShapeError
        ``A`` is not square or ``B`` has not n rows.
    NonFiniteError
        NaN or infinity in ``A``, ``B`` or ``dt``; or an output overflows (``||A dt||`` too
        large, e.g. ``A = [[1000]]``, ``dt = 1``): the message gives ``||A dt||`` and says to
        use a smaller ``dt``.
    TimeStepError
        ``dt`` is not a real number, or ``dt <= 0``.
    UnknownMethodError
        ``method`` is not in :data:`METHODS`.
    SingularityError
        Tustin or backward Euler with ``I - alpha A dt`` singular.

    Examples
    --------
    >>> d = discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1)  # double integrator, m = 1
    >>> d.Ad
    array([[1. , 0.1],
           [0. , 1. ]])
    >>> d.Bd.ravel()  # [dt^2 / 2, dt]
    array([0.005, 0.1  ])
    """
    entry = _method(method)
    a = numeric_square(A, "A", _NUMERIC_HINT)
    b = column_matrix(numeric_array(B, "B", _NUMERIC_HINT), a.shape[0], "B", "m")
    step = _numeric_dt(dt)
    Ad, Bd, Bd1 = finite_result(
        lambda: entry.numeric(a, b, step), lambda r: dict(zip(("Ad", "Bd", "Bd1"), r)),
        f"the {entry.name} discretisation", a, ("dt", step),
    )  # fmt: skip
    return Discretization(
        read_only(Ad), read_only(Bd), step, entry.name, None if Bd1 is None else read_only(Bd1)
    )


def discretize_symbolic(
    A: sp.Matrix,
    B: sp.Matrix,
    dt: sp.Expr,
    method: str = "zoh",
    *,
    budget: Any = UNSET_BUDGET,
) -> Discretization:
    """Exact discretisation of ``x' = A x + B u`` with sympy Matrices.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
    B : sympy.Matrix, shape (n, m)
        A flat list of n entries is one input column.
    dt : sympy expression or number
        Time step, usually a symbol. Refused when known not to be positive: a number <= 0,
        or a symbol declared ``negative=True`` or ``nonpositive=True``.
    method : str
        A name in :data:`METHODS`. ``"zoh"`` and ``"foh"`` use
        :func:`~symdyn.linear.expm.expm_symbolic` of the augmented matrices (Van Loan), decided
        by their structure, the others sympy's ``LUsolve``.
    budget : object, optional
        Deprecated, no effect (a :class:`DeprecationWarning`), as in
        :func:`~symdyn.linear.expm.expm_symbolic`.

    Returns
    -------
    Discretization
        ``Ad``, ``Bd`` (and ``Bd1`` for ``"foh"``) as ``sympy.ImmutableMatrix``.

    Raises
    ------
    SymbolicMatrixError
        A numpy array for ``A``, ``B`` or ``dt`` (use :func:`discretize`).
    ShapeError, NonFiniteError, TimeStepError, UnknownMethodError, SingularityError
        As in :func:`discretize`.
    NoStructuralRuleError
        ``"zoh"`` or ``"foh"`` of an ``A`` with a block that no structural rule covers
        (e.g. three states coupled in a cycle with symbolic entries: a cubic characteristic
        polynomial); raised before any work, naming the block and the alternatives
        (:func:`discretize` at numeric values).

    Examples
    --------
    >>> import sympy as sp
    >>> dt, m = sp.symbols("dt m", positive=True)
    >>> d = discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1 / m]), dt)
    >>> d.Ad, d.Bd.T
    (Matrix([
    [1, dt],
    [0,  1]]), Matrix([[dt**2/(2*m), dt/m]]))
    """
    warn_budget(budget)
    entry = _method(method)
    a = symbolic_square(A, "A", _SYMBOLIC_HINT)
    b = _symbolic_input_columns(B, a.rows)
    step = _symbolic_dt(dt)
    if entry.symbolic is None:
        raise NotImplementedError(f"no exact form of {entry.name!r}: use discretize()")
    Ad, Bd, Bd1 = entry.symbolic(a, b, step)
    return Discretization(
        sp.ImmutableMatrix(Ad),
        sp.ImmutableMatrix(Bd),
        step,
        entry.name,
        None if Bd1 is None else sp.ImmutableMatrix(Bd1),
    )


def _symbolic_input_columns(B: Any, n: int) -> sp.Matrix:
    if isinstance(B, np.ndarray):
        raise SymbolicMatrixError(f"B is a numeric array: {_SYMBOLIC_HINT}")
    if not isinstance(B, (sp.MatrixBase, list, tuple)):
        raise ShapeError(f"B must be a sympy Matrix, got {type(B).__name__}")
    matrix = sp.Matrix(B)  # a flat list becomes a column
    if matrix.rows != n:
        raise ShapeError(f"B must have shape (n, m) = ({n}, m) to match A, got {matrix.shape}")
    if matrix.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise NonFiniteError(f"B holds NaN or infinity: {matrix.tolist()}")
    return matrix


def discretize_linearization(
    lin: Linearization,
    dt: Any,
    method: str = "zoh",
    *,
    budget: Any = UNSET_BUDGET,
) -> Discretization:
    """Discretise a linearisation, keeping its offset ``f0`` when it is not an equilibrium.

    In deviation coordinates ``dx = x - x0``, ``du = u - u0`` the linearisation reads
    ``dx' = A dx + B du + f0``. The offset is discretised with the same method as an extra
    input held at 1, so nothing is dropped: ``dx_{k+1} = Ad dx_k + Bd du_k + offset``.

    Parameters
    ----------
    lin : Linearization
        Numeric (uses :func:`discretize`) or symbolic (uses :func:`discretize_symbolic`).
    dt : float or sympy expression
        Time step.
    method : str
        A name in :data:`METHODS`.
    budget : object, optional
        Deprecated, no effect (a :class:`DeprecationWarning`).

    Returns
    -------
    Discretization
        With ``offset`` set when ``f0 != 0``, and ``linearization`` set to ``lin`` (so that
        :func:`symdyn.to_ss` names the states and inputs and applies its offset policy).

    Examples
    --------
    >>> from symdyn import linearize, load_model
    >>> lin = linearize(load_model("bicycle"), "straight", warn=False)  # x' = v: f0 = [1, 0, 0]
    >>> discretize_linearization(lin, 0.5).offset  # x advances by v dt per step
    array([0.5, 0. , 0. ])
    """
    warn_budget(budget)
    if lin.symbolic:
        f0 = sp.Matrix(lin.f0)
        moving = any(sp.simplify(e) != 0 for e in f0)
        B = sp.Matrix.hstack(sp.Matrix(lin.B), f0) if moving else sp.Matrix(lin.B)
        d = discretize_symbolic(sp.Matrix(lin.A), B, dt, method)
        if not moving:
            return replace(d, linearization=lin)
        m = lin.B.shape[1]
        split = (d.Bd[:, :m], d.Bd[:, m], None if d.Bd1 is None else d.Bd1[:, :m])
        return Discretization(
            d.Ad, split[0], d.dt, d.method, split[2], sp.ImmutableMatrix(split[1]), lin
        )
    moving = bool(np.any(np.asarray(lin.f0) != 0))
    B = np.column_stack([lin.B, lin.f0]) if moving else lin.B
    d = discretize(lin.A, B, dt, method)
    if not moving:
        return replace(d, linearization=lin)
    m = lin.B.shape[1]
    return Discretization(
        d.Ad, read_only(d.Bd[:, :m]), d.dt, d.method,
        None if d.Bd1 is None else read_only(d.Bd1[:, :m]), read_only(d.Bd[:, m].copy()), lin,
    )  # fmt: skip
