"""Input laws for simulation: what the inputs ``u`` are at time ``t`` and state ``x``.

Every law is an :class:`AbstractInput`: called with ``(t, x)`` it returns ``u``, for one state
``x`` of shape (n,) (giving (m,)) or a batch of shape (N, n) (giving (N, m)), and
:meth:`~AbstractInput.jacobian` gives ``du/dx`` for implicit integrators and linearisation of
the closed loop.

- :class:`OpenLoop`: ``u = fn(t)``, a user function of time, or constants;
- :class:`Sampled`: samples at given times, zero-order hold or linear;
- :class:`Expression`: text or sympy expressions of ``t``, the states and the parameters;
- :class:`LinearFeedback`: ``u = u0 - K (x - x0)``;
- :class:`ClosedLoop`: ``u = fn(t, x)``, a user function;
- :class:`Saturated`: any law clipped to input bounds (one-sided thrusters stay >= 0).

:func:`as_input` turns the usual shorthands (a mapping of expressions, an array of constants,
a function of time, ``None``) into one of these; :func:`symbolic_law` gives the closed form of
a law as sympy expressions, for symbolic integrators.

Writing a new law: subclass :class:`AbstractInput`, set ``m`` and ``closed_loop`` and implement
``__call__`` and ``jacobian`` for both shapes of ``x``.
"""

from __future__ import annotations

import numbers
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import sympy as sp

from ..errors import (
    InputSpecError,
    ModelError,
    NoClosedFormError,
    NonFiniteError,
    ShapeError,
    UndeclaredSymbolError,
    UnknownMethodError,
)
from ..model.expressions import parse_expression
from ..model.model import TIME

if TYPE_CHECKING:
    from ..model.model import Model

__all__ = [
    "AbstractInput",
    "OpenLoop",
    "Sampled",
    "Expression",
    "LinearFeedback",
    "ClosedLoop",
    "Saturated",
    "saturate",
    "as_input",
    "symbolic_law",
    "InputSpecError",
]


def _time(t: float) -> float:
    value = float(t)
    if not np.isfinite(value):
        raise NonFiniteError(f"time t must be finite, got {t!r}")
    return value


def _states(x: np.ndarray, n: int | None = None) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2) or (n is not None and arr.shape[-1] != n):
        want = "(n,) or (N, n)" if n is None else f"({n},) or (N, {n})"
        raise ShapeError(f"x must have shape {want}, got {arr.shape}")
    return arr


def _checked_u(value: Any, m: int, t: float, what: str) -> np.ndarray:
    u = np.asarray(value, dtype=float)
    if u.ndim == 0 and m == 1:
        u = u.reshape(1)
    if u.shape != (m,):
        raise ShapeError(f"{what} must return {m} input values, got shape {u.shape} at t={t}")
    if not np.all(np.isfinite(u)):
        raise NonFiniteError(f"{what} returned non-finite inputs {u.tolist()} at t={t}")
    return u


def _vector(value: Any, what: str, length: int | None = None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (length is not None and arr.shape != (length,)):
        want = "a vector" if length is None else f"shape ({length},)"
        raise ShapeError(f"{what} must have {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{what} holds non-finite values {arr.tolist()}")
    return arr


class AbstractInput(ABC):
    """An input law ``u(t, x)``; the interface every simulation input implements.

    Attributes
    ----------
    m : int
        Number of inputs.
    closed_loop : bool
        Whether ``u`` depends on the state ``x``.
    """

    m: int
    closed_loop: bool

    @abstractmethod
    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        """The inputs at time ``t`` and state ``x``.

        Parameters
        ----------
        t : float
        x : ndarray, shape (n,) or (N, n)

        Returns
        -------
        ndarray, shape (m,) or (N, m)
        """

    @abstractmethod
    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray | None:
        """``du/dx`` at ``(t, x)``: shape (m, n) or (N, m, n).

        ``None`` means zero for an open-loop law (``closed_loop`` False) and unknown for a
        closed-loop law (a user function given without its Jacobian).
        """


class OpenLoop(AbstractInput):
    """Open-loop inputs ``u = fn(t)`` from a function of time.

    Parameters
    ----------
    fn : callable
        ``fn(t)`` returns a number when ``m == 1`` or a sequence of ``m`` numbers.
    m : int
        Number of inputs.

    Examples
    --------
    >>> law = OpenLoop(lambda t: [t, 2 * t], 2)
    >>> law(1.5, np.zeros(3)).tolist(), law(1.0, np.zeros((2, 3))).shape
    ([1.5, 3.0], (2, 2))
    """

    closed_loop = False

    def __init__(self, fn: Callable[[float], Any], m: int) -> None:
        if not callable(fn):
            raise InputSpecError(f"OpenLoop needs a function of time, not {fn!r}")
        self.fn = fn
        self.m = int(m)
        #: The constant inputs of a law made by :meth:`constant`, else None.
        self.constant_value: np.ndarray | None = None

    @classmethod
    def constant(cls, u0: Sequence[float] | np.ndarray) -> OpenLoop:
        """Constant inputs ``u = u0``.

        Examples
        --------
        >>> OpenLoop.constant([1.0, 0.0])(3.0, np.zeros(2)).tolist()
        [1.0, 0.0]
        """
        value = _vector(u0, "constant input u0")
        law = cls(lambda t: value, value.size)
        law.constant_value = value
        return law

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        tv = _time(t)
        u = _checked_u(self.fn(tv), self.m, tv, "the open-loop input function")
        xa = _states(x)
        return np.tile(u, (xa.shape[0], 1)) if xa.ndim == 2 else u

    def jacobian(self, t: float, x: np.ndarray) -> None:
        """``None``: an open-loop law does not depend on ``x``."""
        return None


class Sampled(AbstractInput):
    """Open-loop inputs given as samples at increasing times, held or interpolated.

    Parameters
    ----------
    times : array_like, shape (K,)
        Strictly increasing, finite sample times.
    values : array_like, shape (K, m) or (K,) for one input
        Finite input values at those times.
    hold : {"zoh", "linear"}
        ``"zoh"``: the value of the last sample at or before ``t`` (at a sample time, that
        sample). ``"linear"``: linear interpolation between samples. Before the first and after
        the last sample the end values are held.

    Examples
    --------
    >>> zoh = Sampled([0.0, 1.0], [[0.0], [2.0]])
    >>> linear = Sampled([0.0, 1.0], [0.0, 2.0], hold="linear")
    >>> zoh(0.5, np.zeros(1)).tolist(), zoh(1.0, np.zeros(1)).tolist(), linear(0.5, [0.0])
    ([0.0], [2.0], array([1.]))
    """

    closed_loop = False

    def __init__(
        self,
        times: Sequence[float] | np.ndarray,
        values: Sequence[float] | Sequence[Sequence[float]] | np.ndarray,
        hold: Literal["zoh", "linear"] = "zoh",
    ) -> None:
        if hold not in ("zoh", "linear"):
            raise UnknownMethodError(f"unknown hold {hold!r}; holds are: zoh, linear")
        tk = np.asarray(times, dtype=float)
        uk = np.asarray(values, dtype=float)
        if uk.ndim == 1:
            uk = uk[:, None]
        if tk.ndim != 1 or tk.size == 0:
            raise ShapeError(f"sample times must be a non-empty vector, got shape {tk.shape}")
        if uk.ndim != 2 or uk.shape[0] != tk.size:
            raise ShapeError(
                f"sample values must have shape ({tk.size}, m) to match {tk.size} times, "
                f"got {uk.shape}"
            )
        if not np.all(np.isfinite(tk)) or not np.all(np.isfinite(uk)):
            raise NonFiniteError("sample times and values must be finite")
        if np.any(np.diff(tk) <= 0):
            raise ShapeError("sample times must be strictly increasing")
        self.times, self.values, self.hold = tk, uk, hold
        self.m = uk.shape[1]

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        tv = _time(t)
        if self.hold == "zoh":
            # side="right": at exactly a sample time, take that sample rather than the one before
            k = np.searchsorted(self.times, tv, side="right") - 1
            u = self.values[min(max(k, 0), self.times.size - 1)].copy()
        else:
            u = np.array([np.interp(tv, self.times, col) for col in self.values.T])
        xa = _states(x)
        return np.tile(u, (xa.shape[0], 1)) if xa.ndim == 2 else u

    def jacobian(self, t: float, x: np.ndarray) -> None:
        """``None``: an open-loop law does not depend on ``x``."""
        return None


def _defaults(model: Model, defaults: Any, params: Mapping[str, Any] | None) -> np.ndarray:
    if defaults is None:
        return np.zeros(model.n_inputs)
    if isinstance(defaults, str):
        return model.operating_point_values(defaults, params)[1]
    return model.vector(defaults, "u")


def _real_derivative(expr: sp.Expr, wrt: Sequence[sp.Symbol]) -> list[sp.Expr]:
    # Model symbols carry no assumptions, so sympy would differentiate abs(x) into re/im parts;
    # differentiate in real dummies instead. Steps (floor, sign) have derivative 0 almost
    # everywhere: drop the DiracDelta and unevaluated Derivative terms they leave.
    real = {s: sp.Dummy(s.name, real=True) for s in (*wrt, TIME)}
    back = {d: s for s, d in real.items()}
    expr_r = expr.xreplace(real)
    out = []
    for s in wrt:
        d = sp.diff(expr_r, real[s])
        d = d.replace(lambda e: isinstance(e, (sp.DiracDelta, sp.Derivative)), lambda e: 0)
        out.append(d.xreplace(back))
    return out


class Expression(AbstractInput):
    """Inputs given as expressions of ``t``, the states and the parameters.

    Parameters
    ----------
    model : Model
    laws : mapping of input name to str, sympy expression or number
        Text is read with :func:`~symdyn.model.expressions.parse_expression` (never ``eval``).
        Parameters are replaced by their values; inputs may not depend on other inputs.
    defaults : None, str or array_like, shape (m,)
        Values of the inputs not in ``laws``: zeros, the ``u0`` of the named operating point, or
        the given values.
    params : mapping of str to float, optional
        Overrides of the model's default parameter values (checked).

    Attributes
    ----------
    expressions : dict of str to sympy.Expr
        Every input's expression, parameters replaced by numbers.

    Examples
    --------
    >>> from symdyn import load_model
    >>> law = Expression(load_model("bicycle"), {"delta": "-0.5*y + 0.1*sin(t/L)"})
    >>> law.closed_loop, law(0.0, np.array([0.0, 0.2, 0.0])).tolist()
    (True, [-0.1])
    """

    def __init__(
        self,
        model: Model,
        laws: Mapping[str, str | sp.Expr | float],
        defaults: None | str | Sequence[float] | np.ndarray = None,
        *,
        params: Mapping[str, Any] | None = None,
    ) -> None:
        unknown = [k for k in laws if k not in model.input_names]
        if unknown:
            raise ModelError(
                f"model {model.name!r} has no input {', '.join(map(repr, unknown))}; inputs "
                f"are {', '.join(model.input_names) or 'none'}"
            )
        u0 = _defaults(model, defaults, params)
        values = model.param_values(params)
        to_number = {model.namespace[k]: sp.Float(v) for k, v in values.items()}
        names = {"t": TIME, **{k: model.namespace[k] for k in (*model.state_names, *values)}}
        allowed = frozenset(names.values())
        exprs: dict[str, sp.Expr] = {}
        used: set[sp.Basic] = set()
        for i, name in enumerate(model.input_names):
            spec = laws.get(name, u0[i])
            if isinstance(spec, str):
                expr = parse_expression(spec, names)
            elif isinstance(spec, sp.Expr):
                expr = spec
                extra = expr.free_symbols - allowed
                if extra:
                    raise UndeclaredSymbolError(
                        f"input law for {name!r} holds {', '.join(sorted(map(str, extra)))}; "
                        f"it may use only {', '.join(names)}"
                    )
            elif isinstance(spec, numbers.Real) and not isinstance(spec, bool):
                expr = sp.Float(_vector(spec, f"input {name!r}")[0])
            else:
                raise InputSpecError(
                    f"input law for {name!r} must be a string, a sympy expression or a number, "
                    f"not {spec!r}"
                )
            used |= expr.free_symbols & set(to_number)
            exprs[name] = expr.xreplace(to_number)
        self.model_name = model.name
        self.expressions = exprs
        #: The parameter values the laws were built with, of the parameters they use.
        self.param_values = {str(p): values[str(p)] for p in sorted(used, key=str)}
        self.m = model.n_inputs
        self.n = model.n_states
        x_syms = list(model.x)
        self.closed_loop = any(e.free_symbols & set(x_syms) for e in exprs.values())
        args = [TIME, *x_syms]
        self._u = sp.lambdify(args, list(exprs.values()), modules="numpy", dummify=True, cse=True)
        jac = [d for e in exprs.values() for d in _real_derivative(e, x_syms)]
        self._jac = sp.lambdify(args, jac, modules="numpy", dummify=True, cse=True)

    def _evaluate(self, fn: Callable[..., list[Any]], t: float, x: np.ndarray) -> np.ndarray:
        xa = _states(x, self.n)
        batch = xa.shape[:-1]
        # Constant entries come back as scalars: broadcast them to the batch.
        parts = [np.broadcast_to(np.asarray(v, dtype=float), batch) for v in fn(_time(t), *xa.T)]
        return np.stack(parts, axis=-1) if parts else np.zeros((*batch, 0))

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return self._evaluate(self._u, t, x)

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray | None:
        """Exact ``du/dx`` from sympy, shape (m, n) or (N, m, n); ``None`` for open loop."""
        if not self.closed_loop:
            return None
        flat = self._evaluate(self._jac, t, x)
        return flat.reshape(*flat.shape[:-1], self.m, self.n)


class LinearFeedback(AbstractInput):
    """Linear state feedback ``u = u0 - K (x - x0)`` about an operating point.

    Parameters
    ----------
    u0 : array_like, shape (m,)
    K : array_like, shape (m, n)
        Gain, e.g. from :func:`symdyn.lqr`.
    x0 : array_like, shape (n,)

    Examples
    --------
    >>> law = LinearFeedback([1.0], [[2.0, 0.5]], [0.0, 0.0])
    >>> law(0.0, np.array([1.0, 2.0])).tolist()
    [-2.0]
    """

    closed_loop = True

    def __init__(
        self,
        u0: Sequence[float] | np.ndarray,
        K: Sequence[Sequence[float]] | np.ndarray,
        x0: Sequence[float] | np.ndarray,
    ) -> None:
        self.u0 = _vector(u0, "u0")
        self.x0 = _vector(x0, "x0")
        self.K = np.asarray(K, dtype=float)
        m, n = self.u0.size, self.x0.size
        if self.K.shape != (m, n):
            raise ShapeError(f"K must have shape (m, n) = ({m}, {n}), got {self.K.shape}")
        if not np.all(np.isfinite(self.K)):
            raise NonFiniteError("K holds non-finite values")
        self.m = m

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        _time(t)
        xa = _states(x, self.x0.size)
        return self.u0 - (xa - self.x0) @ self.K.T

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray:
        """``-K``, shape (m, n), or (N, m, n) for a batch."""
        xa = _states(x, self.x0.size)
        return np.broadcast_to(-self.K, (*xa.shape[:-1], *self.K.shape)).copy()


class ClosedLoop(AbstractInput):
    """Closed-loop inputs ``u = fn(t, x)`` from a user function.

    Parameters
    ----------
    fn : callable
        ``fn(t, x)`` with ``x`` of shape (n,) returns ``m`` numbers.
    m : int
        Number of inputs.
    jacobian : callable, optional
        ``jacobian(t, x)`` returns ``du/dx`` of shape (m, n); unknown (``None``) when omitted.
    vectorized : bool
        Whether ``fn`` (and ``jacobian``) also accept a batch ``x`` of shape (N, n) and return
        (N, m) (and (N, m, n)). When False a batch is evaluated row by row.

    Examples
    --------
    >>> law = ClosedLoop(lambda t, x: [-x[0]], 1)
    >>> law(0.0, np.array([[1.0, 0.0], [2.0, 0.0]])).tolist()
    [[-1.0], [-2.0]]
    """

    closed_loop = True

    def __init__(
        self,
        fn: Callable[[float, np.ndarray], Any],
        m: int,
        jacobian: Callable[[float, np.ndarray], Any] | None = None,
        *,
        vectorized: bool = False,
    ) -> None:
        if not callable(fn) or (jacobian is not None and not callable(jacobian)):
            raise InputSpecError("ClosedLoop needs functions fn(t, x) (and jacobian(t, x))")
        self.fn, self.jac, self.m, self.vectorized = fn, jacobian, int(m), vectorized

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        tv, xa = _time(t), _states(x)
        what = "the closed-loop input function"
        if xa.ndim == 1:
            return _checked_u(self.fn(tv, xa), self.m, tv, what)
        if not self.vectorized:
            return np.array([_checked_u(self.fn(tv, row), self.m, tv, what) for row in xa])
        u = np.asarray(self.fn(tv, xa), dtype=float)
        if u.shape != (xa.shape[0], self.m):
            raise ShapeError(f"{what} must return shape {(xa.shape[0], self.m)}, got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise NonFiniteError(f"{what} returned non-finite inputs at t={tv}")
        return u

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray | None:
        """The user's Jacobian, shape (m, n) or (N, m, n); ``None`` when none was given."""
        if self.jac is None:
            return None
        tv, xa = _time(t), _states(x)
        n = xa.shape[-1]
        if xa.ndim == 2 and not self.vectorized:
            J = np.array([np.asarray(self.jac(tv, row), dtype=float) for row in xa])
        else:
            J = np.asarray(self.jac(tv, xa), dtype=float)
        if J.shape != (*xa.shape[:-1], self.m, n):
            raise ShapeError(f"the input Jacobian must have shape (m, n) = ({self.m}, {n})")
        return J


def saturate(u: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inputs clipped to their bounds, and which of them were clipped.

    Parameters
    ----------
    u : ndarray, shape (m,) or (N, m)
    lower, upper : ndarray, shape (m,)
        Bounds; ``-inf``/``inf`` where unbounded (as from ``model.input_bounds()``).

    Returns
    -------
    u_clipped : ndarray, like ``u``
    saturated : ndarray of bool, like ``u``
        True where ``u`` lay strictly outside its bounds (a value exactly at a bound is not
        saturated: the law itself put it there).

    Examples
    --------
    >>> u, mask = saturate(np.array([-1.0, 0.5]), np.zeros(2), np.ones(2))
    >>> u.tolist(), mask.tolist()
    ([0.0, 0.5], [True, False])
    """
    ua = np.asarray(u, dtype=float)
    mask = (ua < lower) | (ua > upper)
    return np.clip(ua, lower, upper), mask


class Saturated(AbstractInput):
    """A law whose inputs are clipped to bounds, e.g. one-sided thrusters that never go negative.

    Pure: it records nothing; :meth:`mask` says where the bounds are active.

    Parameters
    ----------
    law : AbstractInput
    lower, upper : array_like, shape (m,)
        Bounds, ``-inf``/``inf`` where unbounded; ``lower <= upper``.

    Examples
    --------
    >>> law = Saturated(OpenLoop.constant([-2.0, 3.0]), [0.0, 0.0], [np.inf, 1.0])
    >>> law(0.0, np.zeros(2)).tolist(), law.mask(0.0, np.zeros(2)).tolist()
    ([0.0, 1.0], [True, True])
    """

    def __init__(
        self,
        law: AbstractInput,
        lower: Sequence[float] | np.ndarray,
        upper: Sequence[float] | np.ndarray,
    ) -> None:
        if not isinstance(law, AbstractInput):
            raise InputSpecError(f"Saturated wraps an AbstractInput, not {law!r}")
        lo = np.asarray(lower, dtype=float).reshape(-1)
        hi = np.asarray(upper, dtype=float).reshape(-1)
        if lo.shape != (law.m,) or hi.shape != (law.m,):
            raise ShapeError(f"bounds must have shape ({law.m},), got {lo.shape} and {hi.shape}")
        if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
            raise ModelError(f"bounds must satisfy lower <= upper, got {lo} and {hi}")
        self.law, self.lower, self.upper = law, lo, hi
        self.m, self.closed_loop = law.m, law.closed_loop

    @classmethod
    def from_model(
        cls, law: AbstractInput, model: Model, params: Mapping[str, Any] | None = None
    ) -> Saturated:
        """``law`` clipped to the model's input bounds at the given parameter values.

        Examples
        --------
        >>> from symdyn import load_model
        >>> craft = load_model("point_mass_spacecraft")
        >>> law = Saturated.from_model(OpenLoop.constant([-1.0] * 6), craft)
        >>> float(law(0.0, np.zeros(6)).min())
        0.0
        """
        return cls(law, *model.input_bounds(params))

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return saturate(self.law(t, x), self.lower, self.upper)[0]

    def mask(self, t: float, x: np.ndarray) -> np.ndarray:
        """Which inputs are saturated at ``(t, x)``: bool, shape (m,) or (N, m)."""
        return saturate(self.law(t, x), self.lower, self.upper)[1]

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray | None:
        """The law's Jacobian with the rows of saturated inputs zeroed (clipped: constant)."""
        J = self.law.jacobian(t, x)
        if J is None:
            return None
        return np.where(self.mask(t, x)[..., None], 0.0, J)


def as_input(
    model: Model,
    spec: Any,
    *,
    defaults: None | str | Sequence[float] | np.ndarray = None,
    params: Mapping[str, Any] | None = None,
) -> AbstractInput:
    """An input law for ``model`` from any of the usual shorthands.

    Parameters
    ----------
    model : Model
    spec : AbstractInput, callable, mapping, array_like or None
        An input law (returned as is); a function ``fn(t)`` (:class:`OpenLoop`); a mapping
        ``{input name: text, sympy expression or number}`` (:class:`Expression`); constant
        values, shape (m,) (:meth:`OpenLoop.constant`); or ``None``: the defaults.
    defaults : None, str or array_like, shape (m,)
        Inputs not given: zeros, the ``u0`` of the named operating point, or these values.
    params : mapping of str to float, optional
        Parameter overrides, used by expressions and operating points.

    Raises
    ------
    InputSpecError
        (a ``TypeError``) for a spec of another kind, e.g. a bare string.
    ModelError
        For an input name the model does not have (the message lists its inputs).
    ShapeError
        For constants of the wrong length, or a law with the wrong number of inputs.

    Examples
    --------
    >>> from symdyn import load_model
    >>> bike = load_model("bicycle")
    >>> as_input(bike, {"delta": "0.1*sin(0.5*t)"}).closed_loop
    False
    >>> as_input(bike, None)(0.0, np.zeros(3)).tolist()
    [0.0]
    """
    m = model.n_inputs
    if isinstance(spec, AbstractInput):
        law = spec
    elif isinstance(spec, Mapping):
        law = Expression(model, spec, defaults, params=params)
    elif spec is None:
        law = OpenLoop.constant(_defaults(model, defaults, params))
    elif isinstance(spec, (str, bytes)):
        raise InputSpecError(
            f"an input spec cannot be a bare string ({spec!r}); give a mapping "
            f"{{input name: expression}}, e.g. {{{model.input_names[0]!r}: {spec!r}}}"
            if m
            else f"model {model.name!r} has no inputs; give None"
        )
    elif callable(spec):
        law = OpenLoop(spec, m)
    elif isinstance(spec, (Sequence, np.ndarray, numbers.Real)) and not isinstance(spec, bool):
        law = OpenLoop.constant(model.vector(spec, "u"))
    else:
        raise InputSpecError(
            f"cannot make an input law from {type(spec).__name__} {spec!r}: give an "
            "AbstractInput, a function of t, a mapping {input name: expression}, an array of "
            f"{m} constants, or None"
        )
    if law.m != m:
        raise ShapeError(
            f"model {model.name!r} has {m} input{'s' * (m != 1)}, the input law gives {law.m}"
        )
    return law


def symbolic_law(
    model: Model,
    law: AbstractInput,
    params: Mapping[str, Any] | None = None,
    *,
    allow_saturation: bool = True,
) -> tuple[sp.Expr, ...]:
    """The closed form of an input law: one sympy expression of ``t`` and the states per input.

    For integrators that need the closed loop ``f(t, x, u(t, x))`` symbolically (CasADi) and
    for exact responses. Parameters appear as numbers.

    Parameters
    ----------
    model : Model
    law : AbstractInput
        An :class:`Expression`, a :class:`LinearFeedback`, constants
        (:meth:`OpenLoop.constant`), or one of these :class:`Saturated`.
    params : mapping of str to float, optional
        The parameter values of the simulation; an :class:`Expression` must have been built
        with the same values of the parameters it uses.
    allow_saturation : bool
        Whether finite bounds of a :class:`Saturated` law may appear (as ``Min``/``Max``);
        when False they raise :class:`~symdyn.errors.NoClosedFormError`.

    Returns
    -------
    tuple of sympy.Expr, length m

    Raises
    ------
    NoClosedFormError
        For laws given as Python functions or samples, or saturation when not allowed.
    ModelError
        For an :class:`Expression` built with other parameter values than ``params``.

    Examples
    --------
    >>> from symdyn import load_model
    >>> bike = load_model("bicycle")
    >>> law = Saturated.from_model(Expression(bike, {"delta": "-2*y"}), bike)
    >>> symbolic_law(bike, law)
    (Min(1.5707963267949, Max(-1.5707963267949, -2*y)),)
    """
    if law.m != model.n_inputs:
        raise ShapeError(f"model {model.name!r} has {model.n_inputs} inputs, the law {law.m}")
    if isinstance(law, Saturated):
        inner = symbolic_law(model, law.law, params, allow_saturation=allow_saturation)
        bounded = np.isfinite(law.lower) | np.isfinite(law.upper)
        if bounded.any() and not allow_saturation:
            raise NoClosedFormError(
                "the law is saturated at finite bounds, which are not allowed here"
            )
        out = []
        for expr, lo, hi in zip(inner, law.lower, law.upper):
            if np.isfinite(lo):
                expr = sp.Max(expr, sp.Float(lo))
            if np.isfinite(hi):
                expr = sp.Min(expr, sp.Float(hi))
            out.append(expr)
        return tuple(out)
    if isinstance(law, Expression):
        wanted = model.param_values(params)
        differ = [k for k, v in law.param_values.items() if wanted[k] != v]
        if differ:
            shown = ", ".join(f"{k}={law.param_values[k]} (not {wanted[k]})" for k in differ)
            raise ModelError(
                f"the input law was built with {shown}; build it with the simulation's "
                "parameters (as_input(model, spec, params=params))"
            )
        return tuple(law.expressions.values())
    if isinstance(law, LinearFeedback):
        if law.x0.size != model.n_states:
            raise ShapeError(
                f"the feedback law has {law.x0.size} states, the model {model.n_states}"
            )
        dx = sp.Matrix(model.x) - sp.Matrix(law.x0.tolist())
        u = sp.Matrix(law.u0.tolist()) - sp.Matrix(law.K.tolist()) * dx
        return tuple(u)
    if isinstance(law, OpenLoop) and law.constant_value is not None:
        return tuple(sp.Float(v) for v in law.constant_value)
    raise NoClosedFormError(
        f"a {type(law).__name__} law has no closed form; give an Expression (text or sympy), "
        "a LinearFeedback or constants, optionally Saturated"
    )
