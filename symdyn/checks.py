"""The validators of scalar arguments: time steps, finite reals, counts.

One implementation of each rule, so that ``dt``, ``t0``, ``n_steps``, ``tol`` ... are
refused the same way, with the same words, wherever they enter symdyn. Each validator
returns the value in its canonical type (``float``, ``int`` or a sympy expression) and
raises on anything else; ``error=`` picks the exception class where a caller's domain has
its own (:class:`~symdyn.errors.DispersionError`, ``click.BadParameter``, ...).

The numeric rules, shared by all:

- ``bool`` (and ``numpy.bool_``) is never a number;
- ``int``, ``float``, ``fractions.Fraction``, numpy scalars, 0-d numpy arrays and sympy
  numbers (``Rational(1, 20)``, ``pi``) are; strings, lists, arrays of size > 0 and
  complex numbers are not;
- a count is an integer type (``int``, ``numpy.int64``): ``2.0`` is refused.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Any

import numpy as np
import sympy as sp

from .errors import NonFiniteError, NonFiniteTimeStepError, TimeStepError

__all__ = [
    "count",
    "finite_entries",
    "finite_expression",
    "finite_real",
    "point_text",
    "positive_real",
    "symbolic_time_step",
    "time_step",
]

#: ``error=`` takes an exception class, or any callable that makes one from a message.
ErrorFactory = Callable[[str], Exception]

_NON_FINITE = (sp.nan, sp.zoo, sp.oo, -sp.oo)

#: At most this many non-finite entries are listed by :func:`finite_entries`.
_SHOWN = 8


def _as_float(value: Any) -> float | None:
    """``value`` as a float (NaN/inf included), or ``None`` when it is not a real number."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, bool | np.bool_):
        return None
    if isinstance(value, sp.Basic):
        if isinstance(value, sp.Expr) and value.has(*_NON_FINITE):
            return math.nan if value.has(sp.nan, sp.zoo) else float(value)
        if isinstance(value, sp.Expr) and value.is_number and value.is_real:
            return float(value)
        return None
    if isinstance(value, numbers.Real):
        try:
            return float(value)
        except OverflowError:  # an int beyond float's range
            return math.inf
    return None


def finite_real(
    value: Any,
    name: str,
    *,
    error: ErrorFactory = NonFiniteError,
    type_error: ErrorFactory | None = None,
) -> float:
    """``value`` as a finite float.

    Parameters
    ----------
    value : object
        A real number (see the module docstring for what counts as one).
    name : str
        How the message names the argument.
    error : exception class, default NonFiniteError
        Raised for NaN or infinity, and for a non-number unless ``type_error`` is given.
    type_error : exception class, optional
        Raised instead of ``error`` when ``value`` is not a real number at all.

    Returns
    -------
    float

    Raises
    ------
    NonFiniteError
        (or ``error`` / ``type_error``) as above.

    Examples
    --------
    >>> import numpy as np
    >>> finite_real(np.float32(0.5), "t0"), finite_real(np.array(3), "t0")
    (0.5, 3.0)
    >>> finite_real(float("nan"), "t0")
    Traceback (most recent call last):
    ...
    symdyn.errors.NonFiniteError: t0 must be a finite real number, got nan
    >>> finite_real(True, "t0")
    Traceback (most recent call last):
    ...
    symdyn.errors.NonFiniteError: t0 must be a finite real number, got True
    """
    out = _as_float(value)
    if out is None:
        raise (type_error or error)(f"{name} must be a finite real number, got {value!r}")
    if not math.isfinite(out):
        raise error(f"{name} must be a finite real number, got {out!r}")
    return out


def positive_real(
    value: Any,
    name: str,
    *,
    error: ErrorFactory,
    nonfinite_error: ErrorFactory | None = None,
    kind: str = "a real number",
) -> float:
    """``value`` as a finite float > 0.

    Parameters
    ----------
    value : object
        A real number (see the module docstring).
    name : str
        How the message names the argument.
    error : exception class
        Raised for a non-number and for a number <= 0.
    nonfinite_error : exception class, optional
        Raised for NaN or infinity; default ``error``.
    kind : str
        What a non-number is told it should be, e.g. ``"a real number of seconds"``.

    Returns
    -------
    float

    Examples
    --------
    >>> from symdyn.errors import ParameterError
    >>> positive_real(1e-12, "tol", error=ParameterError)
    1e-12
    >>> positive_real(0, "tol", error=ParameterError)
    Traceback (most recent call last):
    ...
    symdyn.errors.ParameterError: tol must be a finite number > 0, got 0.0
    """
    out = _as_float(value)
    if out is None:
        raise error(f"{name} must be {kind}, got {value!r}")
    if not math.isfinite(out):
        raise (nonfinite_error or error)(f"{name} must be a finite number > 0, got {out!r}")
    if out <= 0:
        raise error(f"{name} must be a finite number > 0, got {out!r}")
    return out


def time_step(dt: Any, *, name: str = "dt", error: ErrorFactory | None = None) -> float:
    """A numeric time step ``dt`` as a float: real, finite and > 0.

    Parameters
    ----------
    dt : object
        Seconds; a number, numpy scalar, 0-d array or sympy number.
    name : str, default "dt"
        How the message names it (``"simulation.dt"``, ``"the time step"``).
    error : exception class, optional
        Raised for every refusal instead of symdyn's time-step errors.

    Returns
    -------
    float

    Raises
    ------
    TimeStepError
        ``dt`` is not a real number (``bool`` included), or is <= 0.
    NonFiniteTimeStepError
        ``dt`` is NaN or infinite; a :class:`TimeStepError` and a
        :class:`~symdyn.errors.NonFiniteError`.

    See Also
    --------
    symbolic_time_step : the rule for a ``dt`` that may be a symbol.

    Examples
    --------
    >>> import numpy as np
    >>> time_step(0.01), time_step(np.float32(0.5)), time_step(np.array(2))
    (0.01, 0.5, 2.0)
    >>> time_step(0.0)
    Traceback (most recent call last):
    ...
    symdyn.errors.TimeStepError: dt must be a finite number > 0, got 0.0
    >>> time_step("0.1")
    Traceback (most recent call last):
    ...
    symdyn.errors.TimeStepError: dt must be a real number of seconds, got '0.1'
    """
    return positive_real(
        dt,
        name,
        error=error or TimeStepError,
        nonfinite_error=error or NonFiniteTimeStepError,
        kind="a real number of seconds",
    )


def symbolic_time_step(dt: Any, *, name: str = "dt") -> sp.Expr:
    """A time step that may be symbolic, as a sympy expression.

    Anything sympy takes strictly (numbers, symbols, expressions; not strings) is accepted
    unless it is NaN or infinite, or is known not to be positive: a number <= 0, a
    non-real number, a symbol declared ``negative`` or ``nonpositive``. A plain symbol
    passes, since it may be positive.

    Parameters
    ----------
    dt : object
    name : str, default "dt"

    Returns
    -------
    sympy.Expr

    Raises
    ------
    TimeStepError
        Not a scalar expression, or known not to be positive.
    NonFiniteTimeStepError
        Holds NaN or infinity.

    Examples
    --------
    >>> import sympy as sp
    >>> symbolic_time_step(sp.Symbol("h")), symbolic_time_step(0.5)
    (h, 0.500000000000000)
    >>> symbolic_time_step(sp.Symbol("h", negative=True))
    Traceback (most recent call last):
    ...
    symdyn.errors.TimeStepError: dt must be positive, got h (known not to be positive)
    """
    try:
        value = sp.sympify(dt, strict=True)
    except sp.SympifyError:
        raise TimeStepError(f"{name} must be a sympy expression or a number, got {dt!r}") from None
    if not isinstance(value, sp.Expr) or isinstance(value, sp.MatrixBase | sp.MatrixExpr):
        raise TimeStepError(f"{name} must be a scalar expression, got {dt!r}")
    if value.has(*_NON_FINITE):
        raise NonFiniteTimeStepError(f"{name} must be finite, got {value}")
    if value.is_positive is False:
        raise TimeStepError(f"{name} must be positive, got {value} (known not to be positive)")
    return value


def finite_expression(value: Any, name: str, *, type_error: ErrorFactory) -> sp.Expr:
    """A scalar that may be symbolic (a time ``t``), as a sympy expression: not NaN or infinite.

    Numbers and sympy expressions are accepted (strings and ``bool`` are not: they are read
    strictly), unless they hold NaN or infinity or are known not to be real.

    Parameters
    ----------
    value : object
    name : str
        How the message names it.
    type_error : exception class
        Raised for a value that is not a real scalar expression.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    NonFiniteError
        The value holds NaN or infinity.

    Examples
    --------
    >>> import sympy as sp
    >>> finite_expression(sp.Symbol("t") + 1, "t", type_error=TypeError)
    t + 1
    >>> finite_expression("0.1", "t", type_error=TypeError)
    Traceback (most recent call last):
    ...
    TypeError: t must be a real number or a sympy expression, got '0.1'
    """
    if isinstance(value, bool | np.bool_ | str):
        raise type_error(f"{name} must be a real number or a sympy expression, got {value!r}")
    try:
        expr = sp.sympify(value, strict=True)
    except sp.SympifyError:
        raise type_error(
            f"{name} must be a real number or a sympy expression, got {value!r}"
        ) from None
    if not isinstance(expr, sp.Expr) or isinstance(expr, sp.MatrixBase | sp.MatrixExpr):
        raise type_error(f"{name} must be a scalar expression, got {value!r}")
    if expr.has(*_NON_FINITE):
        raise NonFiniteError(f"{name} must be finite, got {expr}")
    if expr.is_extended_real is False:
        raise type_error(f"{name} must be real, got {expr}")
    return expr


def count(value: Any, name: str, *, error: ErrorFactory, minimum: int | None = 1) -> int:
    """``value`` as an ``int`` >= ``minimum``.

    Parameters
    ----------
    value : object
        An integer type (``int``, numpy integers); ``bool`` and floats such as ``2.0``
        are refused.
    name : str
        How the message names it.
    error : exception class
        Raised for every refusal.
    minimum : int or None, default 1
        The smallest value allowed; ``None`` for no bound.

    Returns
    -------
    int

    Examples
    --------
    >>> import numpy as np
    >>> count(np.int64(3), "n", error=ValueError)
    3
    >>> count(2.0, "n", error=ValueError)
    Traceback (most recent call last):
    ...
    ValueError: n must be an integer >= 1, got 2.0
    >>> count(-2, "start", error=ValueError, minimum=None)
    -2
    """
    bound = "" if minimum is None else f" >= {minimum}"
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, numbers.Integral)
        or (minimum is not None and value < minimum)
    ):
        raise error(f"{name} must be an integer{bound}, got {value!r}")
    return int(value)


def _is_finite_entry(value: Any) -> bool:
    if isinstance(value, sp.Basic):
        return not value.has(*_NON_FINITE)
    try:
        return bool(np.isfinite(complex(value)))
    except (TypeError, ValueError):
        return True  # not a number: not this check's business


def finite_entries(
    values: Any,
    labels: Any,
    what: str,
    *,
    at: str,
    hint: str = "",
    error: ErrorFactory = NonFiniteError,
) -> None:
    """Refuse a result that holds NaN or infinity, naming the entries and the point.

    The one check of computed values (a right-hand side ``f``, a Jacobian, an exponential,
    a symbolic result at numbers): a non-finite result at a requested point is an error, never
    a printed ``inf``.

    Parameters
    ----------
    values : sequence
        Floats, numpy scalars or sympy expressions (``zoo``, ``nan``, ``oo`` count as
        non-finite), flat.
    labels : sequence of str
        One name per entry, e.g. ``"d(x)/dt"`` or ``"A[vx, theta]"``.
    what : str
        What was computed, for the message (``"model 'inv': f"``).
    at : str
        The point, for the message (``"x = 0, t = 0"``, see :func:`point_text`).
    hint : str
        What to do instead, appended to the message.
    error : exception class, default NonFiniteError

    Raises
    ------
    NonFiniteError
        (or ``error``) listing up to 8 of the non-finite entries.

    Examples
    --------
    >>> finite_entries([1.0, 2.0], ["a", "b"], "f", at="x = 0")
    >>> finite_entries([1.0, float("inf")], ["a", "b"], "f", at="x = 0")
    Traceback (most recent call last):
    ...
    symdyn.errors.NonFiniteError: f is not finite at x = 0: b = inf
    """
    bad = [(label, value) for label, value in zip(labels, values) if not _is_finite_entry(value)]
    if not bad:
        return
    shown = ", ".join(f"{label} = {value}" for label, value in bad[:_SHOWN])
    if len(bad) > _SHOWN:
        shown += f" and {len(bad) - _SHOWN} more"
    raise error(f"{what} is not finite at {at}: {shown}" + (f"; {hint}" if hint else ""))


def point_text(names: Any, values: Any) -> str:
    """``"x = 0, v = 1.5"``: names and values of a point.

    Numbers to 6 significant digits, exact sympy values (``pi/2``, ``g*m/4``) as sympy
    prints them.

    Examples
    --------
    >>> import sympy as sp
    >>> point_text(["x", "theta"], [0.0, 1.5707963267948966])
    'x = 0, theta = 1.5708'
    >>> point_text(["theta"], [sp.pi / 2])
    'theta = pi/2'
    >>> point_text([], [])
    'no values'
    """
    parts = []
    for name, value in zip(names, values):
        # exact values as sympy prints them, unless they are a float's exact rational
        exact = isinstance(value, sp.Basic) and not isinstance(value, sp.Float)
        exact = exact and not (isinstance(value, sp.Rational) and value.q > 1000)
        number = None if exact else _as_float(value)
        parts.append(f"{name} = {value}" if number is None else f"{name} = {number:.6g}")
    return ", ".join(parts) or "no values"
