"""Analytic responses of linear time-invariant systems, and the superposition test.

The solution of ``x' = A x + B u(t)``, ``x(0) = x0`` (the lecture's "Example: LTI systems") is

    x(t) = e^{A t} x0 + int_0^t e^{A (t - tau)} B u(tau) dtau.

:func:`lti_response` evaluates it exactly with sympy: ``e^{A t}`` from
:func:`~symdyn.linear.expm.expm_symbolic`, ``e^{A (t - tau)}`` by substituting ``t - tau`` for
``t``,
and the convolution integral entry by entry. :func:`lti_response_of` does the same for a
symbolic :class:`~symdyn.linear.linearize.Linearization` ``x' = f0 + A (x - x0) + B (u - u0)``, in
the
model's own coordinates, offset ``f0`` included.

"LTI" is a property, not a form: a system is linear when its responses superpose (the lecture's
side note). :func:`superposition_gap` measures how far a user-supplied simulation is from that,
so that a linearised model can be told apart from the nonlinear one it approximates.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from typing import Any, TypeAlias, cast

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from .. import _budget
from .._budget import check_budget
from ..errors import (
    ModelError,
    NoClosedFormError,
    NonFiniteError,
    ShapeError,
    SymbolicMatrixError,
)
from .expm import expm_symbolic
from .linearize import Linearization
from .matrix_checks import symbolic_square

__all__ = ["lti_response", "lti_response_of", "superposition_gap"]

_HINT = "use a numeric simulation, or sympy.Matrix(...) for an exact result"
_NUMERIC_ALTERNATIVE = "a numeric simulation (scipy.integrate.solve_ivp)"
_NON_FINITE = (sp.nan, sp.zoo, sp.oo, -sp.oo)

#: An input signal ``u(t)``: one expression (one input) or one expression per input.
InputSignal: TypeAlias = sp.Expr | float | Sequence[sp.Expr | float] | sp.MatrixBase


def lti_response(
    A: sp.Matrix,
    B: sp.Matrix,
    x0: sp.Matrix | Sequence[Any],
    u: InputSignal,
    t: sp.Symbol,
    *,
    tau: sp.Symbol | None = None,
    budget: float | None = 20.0,
) -> sp.Matrix:
    """Exact state ``x(t) = e^{A t} x0 + int_0^t e^{A (t - tau)} B u(tau) dtau`` of an LTI system.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
        Constant in time (must not hold ``t``); may hold parameters.
    B : sympy.Matrix, shape (n, m)
        Constant in time. A flat list of ``n`` entries is one input column.
    x0 : sympy.Matrix or sequence, n entries
        Initial state; numbers or symbols (``y0``), not depending on ``t``.
    u : sympy expression, or sequence or sympy.Matrix of m expressions
        The input as a function of the symbol ``t`` (``delta_max * sin(omega * t)``); a single
        expression when ``m = 1``. It may hold any other symbols (parameters such as
        ``delta_max`` or ``omega``), except ``tau``.
    t : sympy.Symbol
        Time, the symbol ``u`` is written in.
    tau : sympy.Symbol, optional
        The integration variable; by default a fresh dummy that cannot clash with anything.
        It does not appear in the result.
    budget : float or None
        Wall-clock limit in seconds for the whole computation (``None``: no limit), for sympy's
        integrals of the input; enforced with ``SIGALRM`` only when called from the main thread
        on POSIX. ``e^{A t}`` itself is decided by structure
        (:func:`~symdyn.linear.expm.expm_symbolic`).

    Returns
    -------
    sympy.Matrix, shape (n, 1)
        Each entry simplified.

    Raises
    ------
    SymbolicMatrixError
        ``A``, ``B``, ``x0`` or ``u`` is a numpy array.
    ShapeError, NonFiniteError
        Shapes that do not fit (``A`` square, ``B`` with ``n`` rows, ``x0`` with ``n``
        entries, ``u`` with one entry per column of ``B``); non-symbol ``t`` (a number such
        as ``0`` or ``-1`` is a ShapeError; NaN or infinity a NonFiniteError); NaN or infinity
        in the arguments.
    ModelError
        ``A``, ``B`` or ``x0`` depends on ``t`` (not time-invariant), or ``tau`` appears in
        the arguments or equals ``t``.
    NoStructuralRuleError
        ``A`` has a block that no structural rule of
        :func:`~symdyn.linear.expm.expm_symbolic` covers (raised before any integral).
    NoClosedFormError
        sympy found no closed form (for ``e^{A t}`` or for an integral).
    SymbolicBudgetExceeded
        The computation ran past ``budget``.

    Notes
    -----
    Like :func:`~symdyn.linear.expm.expm_symbolic`, the result is generic in the symbols: integrals
    are taken without sympy's case split on parameter values, so ``int_0^t e^{a (t - tau)} dtau``
    is ``(e^{a t} - 1) / a``, valid for ``a != 0``. Substitute special values (``a = 0``,
    ``omega = 0``) before calling, rather than after.

    Examples
    --------
    >>> import sympy as sp
    >>> t, r0, v0 = sp.symbols("t r0 v0")
    >>> A, B = sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1])  # double integrator, unit mass
    >>> lti_response(A, B, [r0, v0], 1, t).T  # unit force from (r0, v0)
    Matrix([[r0 + t**2/2 + t*v0, t + v0]])
    """
    seconds = check_budget(budget)
    matrix_A, matrix_B, initial, signal = _checked_system(A, B, x0, u)
    time_, tau_ = _checked_times(t, tau, (matrix_A, matrix_B, initial), signal)

    def compute() -> sp.Matrix:
        forcing = matrix_B * signal.xreplace({time_: tau_})
        return _simplified(_response(matrix_A, initial, forcing, time_, tau_))

    return _budget.run_within_budget(compute, seconds, "lti_response", _NUMERIC_ALTERNATIVE)


def lti_response_of(
    lin: Linearization,
    x0: sp.Matrix | Sequence[Any],
    u: InputSignal,
    t: sp.Symbol,
    *,
    tau: sp.Symbol | None = None,
    budget: float | None = 20.0,
) -> sp.Matrix:
    """Exact state ``x(t)`` of a symbolic linearisation ``x' = f0 + A (x - xl) + B (u - ul)``.

    ``xl``, ``ul`` are the linearisation point (``lin.x0``, ``lin.u0``). In deviations
    ``dx = x - xl``, ``du = u - ul`` the model is ``dx' = A dx + B du + f0``, so

        x(t) = xl + e^{A t} (x0 - xl) + int_0^t e^{A (t - tau)} (B du(tau) + f0) dtau:

    the offset ``f0`` (non-zero away from an equilibrium) is integrated like a constant input.

    Parameters
    ----------
    lin : Linearization
        From :func:`~symdyn.linear.linearize.linearize_symbolic` (``lin.symbolic`` true), possibly
        reduced with :meth:`~symdyn.linear.linearize.Linearization.reduce`.
    x0 : sympy.Matrix or sequence, n entries
        Initial state in the model's coordinates (not a deviation), in ``lin.state_names``
        order.
    u : sympy expression, or sequence or sympy.Matrix of m expressions
        The model's input (not a deviation) as a function of ``t``, in ``lin.input_names``
        order.
    t : sympy.Symbol
        Time, counted from the start of the response. ``lin.t0`` plays no part: for a model
        with explicit time dependence the Jacobians are frozen at ``lin.t0``.
    tau, budget
        As in :func:`lti_response`.

    Returns
    -------
    sympy.Matrix, shape (n, 1)

    Raises
    ------
    SymbolicMatrixError
        ``lin`` is numeric (from :func:`~symdyn.linear.linearize.linearize`), or an argument is a
        numpy array.
    ShapeError, NonFiniteError, ModelError, NoClosedFormError, SymbolicBudgetExceeded
        As in :func:`lti_response`.

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn import load_model, linearize_symbolic
    >>> lin = linearize_symbolic(load_model("bicycle"), "straight", warn=False)  # f0 = [v, 0, 0]
    >>> lti_response_of(lin, [0, 0, 0], 0, sp.Symbol("t")).T  # driving straight: x(t) = v t
    Matrix([[t*v, 0, 0]])
    """
    if not isinstance(lin, Linearization):
        raise ShapeError(f"lin must be a Linearization, got {type(lin).__name__}")
    if not lin.symbolic:
        raise SymbolicMatrixError(
            f"linearisation of {lin.model!r} is numeric: use a numeric simulation, or "
            "linearize_symbolic for an exact result"
        )
    seconds = check_budget(budget)
    matrix_A, matrix_B, initial, signal = _checked_system(lin.A, lin.B, x0, u)
    point = sp.Matrix(lin.x0)
    offset = sp.Matrix(lin.f0)
    u_point = sp.Matrix(lin.u0).reshape(matrix_B.cols, 1)
    time_, tau_ = _checked_times(
        t, tau, (matrix_A, matrix_B, initial, point, offset, u_point), signal
    )

    def compute() -> sp.Matrix:
        deviation = signal.xreplace({time_: tau_}) - u_point
        forcing = matrix_B * deviation + offset
        return _simplified(point + _response(matrix_A, initial - point, forcing, time_, tau_))

    return _budget.run_within_budget(compute, seconds, "lti_response_of", _NUMERIC_ALTERNATIVE)


def superposition_gap(
    simulate: Callable[[Any, np.ndarray], ArrayLike],
    inputs: Sequence[Any],
    initial_states: Sequence[ArrayLike],
    weights: Sequence[float],
) -> float:
    """How far a simulation is from superposing: zero (to rounding) for a linear system.

    With weights ``a_i``, returns

        max | simulate(sum a_i u_i, sum a_i x0_i) - sum a_i simulate(u_i, x0_i) |

    over every time and state. The lecture's side note: a system is linear when applying
    ``alpha u_1 + beta u_2`` gives ``alpha x_1 + beta x_2``; the initial states must be weighted
    too (with all ``x0_i = 0`` this is the zero-state test). An affine model (a linearisation
    with an offset ``f0 != 0``) does not superpose either, unless the weights sum to 1.

    Parameters
    ----------
    simulate : callable ``simulate(u, x0) -> array_like``
        User-supplied: the states on a fixed time grid (any shape, the same on every call),
        for an input ``u`` as given in ``inputs`` (or their weighted sum) and an initial state
        ``x0`` (a float ndarray).
    inputs : sequence
        The inputs ``u_i``, all of one kind: callables ``u_i(t)`` (combined pointwise into
        ``t -> sum a_i u_i(t)``), or values that scale and add (sympy expressions in ``t``,
        arrays of samples), combined as ``sum a_i u_i``.
    initial_states : sequence of array_like, shape (n,)
        One per input.
    weights : sequence of float
        One per input.

    Returns
    -------
    float
        Absolute, in the units of the states: compare it with their scale.

    Raises
    ------
    ShapeError
        Lengths that differ or are zero, inputs of mixed kinds, initial states or simulation
        results of differing shapes.
    NonFiniteError
        A weight, initial state or simulation result holds NaN or infinity.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.linspace(0.0, 1.0, 101)
    >>> def euler(f):  # forward Euler on the grid: any simulate(u, x0) will do
    ...     def simulate(u, x0):
    ...         x = [x0]
    ...         for t0, t1 in zip(grid[:-1], grid[1:]):
    ...             x.append(x[-1] + (t1 - t0) * f(x[-1], u(t0)))
    ...         return np.array(x)
    ...     return simulate
    >>> inputs, states, weights = [np.sin, lambda t: 1.0], [[1.0], [0.0]], [0.7, -1.3]
    >>> superposition_gap(euler(lambda x, u: -x + u), inputs, states, weights) < 1e-12
    True
    >>> superposition_gap(euler(lambda x, u: -x**3 + u), inputs, states, weights) > 1e-2
    True
    """
    if not (len(inputs) == len(initial_states) == len(weights)) or not weights:
        raise ShapeError(
            "give one initial state and one weight per input, at least one of each; got "
            f"{len(inputs)} inputs, {len(initial_states)} initial states, {len(weights)} weights"
        )
    a = [_weight(w, i) for i, w in enumerate(weights)]
    states = [_state(x, i) for i, x in enumerate(initial_states)]
    if len({x.shape for x in states}) > 1:
        raise ShapeError(f"initial states differ in shape: {[x.shape for x in states]}")
    combined_state = sum((w * x for w, x in zip(a, states)), np.zeros_like(states[0]))
    combined_input = _combine(inputs, a)

    def run(u: Any, x0: np.ndarray, what: str) -> np.ndarray:
        out = np.asarray(simulate(u, x0.copy()), dtype=float)
        if not np.all(np.isfinite(out)):
            raise NonFiniteError(f"simulate returned NaN or infinity for {what}")
        return out

    combined = run(combined_input, combined_state, "the combined input")
    parts = [run(u, x, f"input {i}") for i, (u, x) in enumerate(zip(inputs, states))]
    shapes = {combined.shape} | {p.shape for p in parts}
    if len(shapes) > 1:
        raise ShapeError(f"simulate returned arrays of differing shapes: {sorted(shapes)}")
    superposed = sum((w * p for w, p in zip(a, parts)), np.zeros_like(combined))
    return float(np.max(np.abs(combined - superposed), initial=0.0))


# ------------------------------------------------------------------------------- exact


def _response(
    A: sp.Matrix, initial: sp.Matrix, forcing: sp.Matrix, t: sp.Symbol, tau: sp.Symbol
) -> sp.Matrix:
    """``e^{A t} initial + int_0^t e^{A (t - tau)} forcing(tau) dtau``, unsimplified."""
    transition = expm_symbolic(A, t)  # bounded by structure; the caller's budget covers the rest
    integrand = transition.xreplace({t: t - tau}) * forcing
    convolution = integrand.applyfunc(lambda entry: _integral(entry, t, tau))
    return transition * initial + convolution


def _integral(entry: sp.Expr, t: sp.Symbol, tau: sp.Symbol) -> sp.Expr:
    # expanding splits e^{a (t - tau)} into e^{a t} e^{-a tau} and sums into terms sympy
    # integrates one by one; conds="none" keeps the generic branch (see lti_response's Notes)
    expanded = sp.expand(entry)
    if expanded == 0:
        return sp.S.Zero
    result = sp.integrate(expanded, (tau, 0, t), conds="none")
    if result.has(sp.Integral):
        raise NoClosedFormError(
            f"sympy found no closed form for int_0^t {expanded} d{tau}: use a numeric "
            "simulation (scipy.integrate.solve_ivp), or an input sympy can integrate"
        )
    return result


def _simplified(x: sp.Matrix) -> sp.Matrix:
    return x.applyfunc(sp.simplify)


# ---------------------------------------------------------------------------- checking


def _checked_system(
    A: Any, B: Any, x0: Any, u: Any
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix, sp.Matrix]:
    """``A`` (n, n), ``B`` (n, m), ``x0`` (n, 1) and ``u`` (m, 1) as sympy matrices."""
    matrix_A = symbolic_square(A, "A", _HINT)
    n = matrix_A.rows
    matrix_B = _symbolic(B, "B")
    if matrix_B.rows != n:
        raise ShapeError(f"B must have shape (n, m) with n = {n} rows; got {matrix_B.shape}")
    initial = _vector(x0, "x0", n, f"the {n} states")
    m = matrix_B.cols
    if isinstance(u, (sp.MatrixBase, list, tuple, np.ndarray)):
        signal = _vector(u, "u", m, f"the {m} columns of B")
    else:
        signal = _vector([u], "u", m, f"the {m} columns of B")
    return matrix_A, matrix_B, initial, signal


def _symbolic(value: Any, name: str) -> sp.Matrix:
    if isinstance(value, np.ndarray):
        raise SymbolicMatrixError(f"{name} is a numeric array: {_HINT}")
    try:
        matrix = sp.Matrix(value)
    except (TypeError, ValueError, sp.SympifyError) as exc:
        raise ShapeError(
            f"{name} must be a sympy Matrix or a sequence of expressions: {exc}"
        ) from None
    if matrix.has(*_NON_FINITE):
        raise NonFiniteError(f"{name} holds NaN or infinity: {matrix.tolist()}")
    return matrix


def _vector(value: Any, name: str, length: int, what: str) -> sp.Matrix:
    """``value`` as a column of ``length`` entries (a row or column Matrix, or a sequence)."""
    entries = value if isinstance(value, (list, tuple)) else [value]
    if any(_is_signal_function(v) for v in entries):
        raise ShapeError(f"{name} must be sympy expressions in t (e.g. sp.sin(t)), not callables")
    vector = _symbolic(value, name)
    if len(vector) != length or (length and 1 not in vector.shape):
        raise ShapeError(f"{name} must have one entry for each of {what}; got {vector.shape}")
    return vector.reshape(length, 1)


def _checked_times(
    t: Any, tau: Any, constants: Sequence[sp.Matrix], signal: sp.Matrix
) -> tuple[sp.Symbol, sp.Symbol]:
    """``t`` and ``tau`` as distinct symbols; ``constants`` free of both, ``signal`` of ``tau``."""
    if not isinstance(t, sp.Symbol):
        message = f"t must be a sympy Symbol (substitute numbers afterwards), got {t!r}"
        # NaN and infinity are refused as on every route, as non-finite
        raise (NonFiniteError if _is_non_finite_number(t) else ShapeError)(message)
    if tau is None:
        tau = sp.Dummy("tau")
    elif not isinstance(tau, sp.Symbol) or tau == t:
        raise ModelError(f"tau must be a sympy Symbol other than t, got {tau!r}")
    for matrix in constants:
        if matrix.has(t):
            raise ModelError(
                f"the system depends on {t} ({list(matrix)}): the formula holds only for "
                "time-invariant A, B, initial state and offset f0; use a numeric simulation"
            )
    if any(matrix.has(tau) for matrix in (*constants, signal)):
        raise ModelError(f"the integration variable {tau} appears in the arguments: pick another")
    return t, tau


# --------------------------------------------------------------------------- numeric


def _weight(value: Any, index: int) -> float:
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, sp.Expr, np.generic)):
        raise ShapeError(f"weight {index} must be a real number, got {value!r}")
    try:
        weight = float(value)
    except TypeError:
        raise ShapeError(f"weight {index} must be a real number, got {value!r}") from None
    if not np.isfinite(weight):
        raise NonFiniteError(f"weight {index} is not finite: {weight}")
    return weight


def _state(value: ArrayLike, index: int) -> np.ndarray:
    try:
        state = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"initial state {index} is not a numeric array: {exc}") from None
    if not np.all(np.isfinite(state)):
        raise NonFiniteError(f"initial state {index} holds NaN or infinity: {state.tolist()}")
    return state


def _is_non_finite_number(value: Any) -> bool:
    if isinstance(value, sp.Basic):
        return value.has(*_NON_FINITE)
    try:
        # numbers.Number declares no __complex__; complex() refuses what has none (TypeError).
        return isinstance(value, numbers.Number) and not np.isfinite(complex(cast(Any, value)))
    except (TypeError, ValueError):
        return False


def _is_signal_function(u: Any) -> bool:
    return callable(u) and not isinstance(u, sp.Basic)


def _combine(inputs: Sequence[Any], weights: Sequence[float]) -> Any:
    """``sum a_i u_i``: pointwise for callables, by arithmetic for values."""
    functions = [_is_signal_function(u) for u in inputs]
    if all(functions):

        def combined(time_: float) -> np.ndarray:
            # an array, not sum()'s start 0: superposition_gap passes at least one input
            terms = (w * np.asarray(u(time_), dtype=float) for w, u in zip(weights, inputs))
            return cast(np.ndarray, sum(terms))

        return combined
    if any(functions):
        raise ShapeError("inputs must all be callables u(t), or all be values (expressions)")
    return sum(w * u for w, u in zip(weights, inputs))
