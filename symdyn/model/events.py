"""Events: where a function g(x, u, p) of a trajectory crosses zero, located on a fixed grid.

An :class:`Event` names a scalar expression ``g`` of the states, inputs and parameters (the
parachute deploys when ``h - h_deploy`` falls through zero). A model declares its events in
``Model.events``; a simulation on a fixed grid ``t_k`` finds them in two vectorised stages,
for a whole batch of N trajectories at once:

1. :func:`crossing_steps` finds, per trajectory, the first step ``[t_k, t_{k+1}]`` over which
   the sampled values ``g_k = g(x_k)`` cross zero in the event's direction:

   - ``direction = -1`` (falling): ``g_k > 0`` and ``g_{k+1} <= 0``;
   - ``direction = +1`` (rising): ``g_k < 0`` and ``g_{k+1} >= 0``;
   - ``direction = 0``: either.

   The strict inequality on the side the crossing leaves makes a ``g`` that touches zero at a
   grid point count once, at the step that reaches zero. NaN never counts as a crossing.

2. :func:`locate_crossings` finds the crossing inside that step on the cubic Hermite
   interpolant of the state through ``(x_k, f_k)`` and ``(x_{k+1}, f_{k+1})``, with ``f``
   the state derivatives at the step ends, by a bracketing root finder (Illinois, bisection
   as a safeguard) run to the resolution of a double. The Hermite cubic is accurate to
   ``O(dt^4)``, the order of the RK4 step, so the located time and state carry the
   integrator's error and the interpolation adds none of a lower order.

Both stages take plain NumPy arrays; :func:`event_function` turns an event of a model into
the batched function ``g(x, u, p)`` they need.
"""

from __future__ import annotations

import keyword
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from ..errors import EventError, ShapeError

if TYPE_CHECKING:  # the model imports this module; only the annotations need Model
    from .model import Model

__all__ = ["Event", "event_function", "crossing_steps", "locate_crossings"]

#: Width of the final bracket in the step fraction theta (a few ulps of 1).
_THETA_TOL = 4.0 * np.finfo(float).eps
#: Iterations of the root finder at most; bisection alone would need about 52.
_MAX_ITER = 200

EventFunction = Callable[[np.ndarray, np.ndarray, np.ndarray | None], np.ndarray]


@dataclass(frozen=True)
class Event:
    """A zero crossing of ``g(x, u, p)`` that a simulation watches for.

    Parameters
    ----------
    name : str
        Identifier of the event (``"deploy"``).
    expr : sympy expression
        ``g``, a scalar expression of states, inputs and parameters that is not constant.
    direction : {-1, 0, 1}
        -1: ``g`` falls through zero (``g_k > 0``, ``g_{k+1} <= 0``); +1: rises
        (``g_k < 0``, ``g_{k+1} >= 0``); 0: either.
    terminal : bool
        Whether the trajectory stops at the event.
    description : str
        One line: what happens there.

    Raises
    ------
    EventError
        A name that is not an identifier, a direction outside {-1, 0, 1}, a non-bool
        ``terminal``, or an ``expr`` that is not a sympy expression or is constant.

    Examples
    --------
    >>> import sympy as sp
    >>> h, h_deploy = sp.symbols("h h_deploy")
    >>> Event("deploy", h - h_deploy, direction=-1).terminal
    True
    """

    name: str
    expr: sp.Expr
    direction: int = 0
    terminal: bool = True
    description: str = ""

    def __post_init__(self) -> None:
        if (
            not isinstance(self.name, str)
            or not self.name.isidentifier()
            or keyword.iskeyword(self.name)
        ):
            raise EventError(f"event name must be a Python identifier, not {self.name!r}")
        where = f"event {self.name!r}"
        direction = self.direction
        if (
            isinstance(direction, bool | np.bool_)
            or not isinstance(direction, numbers.Integral)
            or direction not in (-1, 0, 1)
        ):
            raise EventError(
                f"{where}: direction must be -1 (falling), 0 (either) or +1 (rising), "
                f"not {direction!r}"
            )
        object.__setattr__(self, "direction", int(direction))
        if not isinstance(self.terminal, bool | np.bool_):
            raise EventError(f"{where}: terminal must be True or False, not {self.terminal!r}")
        object.__setattr__(self, "terminal", bool(self.terminal))
        # strings are refused rather than sympified: sympify would run them as code
        if not isinstance(self.expr, sp.Expr):
            raise EventError(
                f"{where}: expr must be a scalar sympy expression of states, inputs and "
                f"parameters, not {self.expr!r} ({type(self.expr).__name__})"
            )
        if not self.expr.free_symbols:
            raise EventError(f"{where}: expr {self.expr} is constant, so it never crosses zero")
        if not isinstance(self.description, str):
            raise EventError(f"{where}: description must be a string")

    def __str__(self) -> str:
        how = {-1: "falls through", 0: "crosses", 1: "rises through"}[self.direction]
        return f"{self.name}: {self.expr} {how} 0" + (" (terminal)" if self.terminal else "")


def _columns(value: ArrayLike | None, width: int, N: int, what: str) -> list[np.ndarray]:
    """The columns of a (N, width) array, or the entries of a shared (width,) vector."""
    if value is None and width == 0:
        return []
    arr = np.asarray(value, dtype=float)
    if arr.shape == (width,):
        return list(arr)
    if arr.shape == (N, width):
        return list(arr.T)
    raise ShapeError(f"{what} must have shape ({width},) or ({N}, {width}), got {arr.shape}")


def event_function(model: Model, event: Event | str) -> EventFunction:
    """The event function ``g`` of a model's event, evaluated row by row on a batch.

    Parameters
    ----------
    model : Model
    event : Event or str
        An event of the model, or its name.

    Returns
    -------
    callable
        ``g(x, u, p) -> ndarray, shape (N,)`` for ``x`` of shape (N, n), ``u`` of shape
        (N, m) or (m,) (``None`` for a model without inputs) and ``p`` of shape (N, np) or
        (np,) in ``model.param_names`` order (``None``: the model's default parameters).
        Always an (N,) float array, also where ``g`` does not depend on the states. An ``x``
        of shape (S, N, n), S grid points of N trajectories, gives (S, N), each trajectory's
        ``u`` and ``p`` serving all its points.
        Parameter values are not checked against the model's constraints.

    Raises
    ------
    EventError
        ``event`` names no event of the model, or its expression holds symbols that are not
        the model's states, inputs or parameters.

    Examples
    --------
    >>> import numpy as np
    >>> import sympy as sp
    >>> from symdyn import Model, State, Input, Parameter
    >>> x, v, u, x_wall = sp.symbols("x v u x_wall")
    >>> model = Model("di", [State("x"), State("v")], [Input("u")],
    ...               [Parameter("x_wall", 1.0)], [v, u], events=[Event("wall", x - x_wall)])
    >>> g = event_function(model, "wall")
    >>> g(np.array([[0.0, 1.0], [2.0, 0.0]]), np.zeros(1), None).tolist()
    [-1.0, 1.0]
    """
    if isinstance(event, str):
        event = model.event(event)
    if not isinstance(event, Event):
        raise EventError(f"event must be an Event or an event name, not {event!r}")
    extra = event.expr.free_symbols - (set(model.x) | set(model.u) | set(model.p))
    if extra:
        raise EventError(
            f"event {event.name!r} uses {', '.join(sorted(map(str, extra)))}, which model "
            f"{model.name!r} does not declare as states, inputs or parameters"
        )
    n, m, n_p = model.n_states, model.n_inputs, len(model.params)
    # one argument per column: lambdify's NumPy code then works on whole columns at once
    fn = sp.lambdify([*model.x, *model.u, *model.p], event.expr, modules="numpy", dummify=True)
    defaults = np.array([p.default for p in model.params], dtype=float)

    def g(x: np.ndarray, u: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        xa = np.asarray(x, dtype=float)
        if xa.ndim not in (2, 3) or xa.shape[-1] != n:
            raise ShapeError(f"x must have shape (N, {n}) or (S, N, {n}), got {xa.shape}")
        N = xa.shape[-2]
        u_cols = _columns(u, m, N, "u")
        p_cols = _columns(defaults if p is None else p, n_p, N, "p")
        # columns of x are (N,) or (S, N): u and p broadcast over the S grid points
        value = np.asarray(fn(*np.moveaxis(xa, -1, 0), *u_cols, *p_cols), dtype=float)
        return np.array(np.broadcast_to(value, xa.shape[:-1]))

    g.__doc__ = f"g = {event.expr} of event {event.name!r} of model {model.name!r}, row-wise."
    return g


def _check_direction(direction: object) -> int:
    if (
        isinstance(direction, bool | np.bool_)
        or not isinstance(direction, numbers.Integral)
        or direction not in (-1, 0, 1)
    ):
        raise EventError(f"direction must be -1, 0 or +1, not {direction!r}")
    return int(direction)


def crossing_steps(g: ArrayLike, direction: int) -> np.ndarray:
    """The first grid step of each trajectory over which ``g`` crosses zero.

    Parameters
    ----------
    g : array_like, shape (S, N)
        The event function at S consecutive grid points (rows) of N trajectories (columns).
    direction : {-1, 0, 1}
        -1: a crossing is ``g[k] > 0`` and ``g[k+1] <= 0``; +1: ``g[k] < 0`` and
        ``g[k+1] >= 0``; 0: either. A NaN on either side is no crossing.

    Returns
    -------
    ndarray of int, shape (N,)
        For each column the first ``k`` in ``0 .. S-2`` with a crossing between rows ``k``
        and ``k+1``; -1 where there is none (also when ``S < 2``).

    Raises
    ------
    ShapeError
        ``g`` is not two-dimensional.
    EventError
        ``direction`` is not -1, 0 or 1.

    Examples
    --------
    >>> import numpy as np
    >>> g = np.array([[3.0, 1.0, -1.0], [1.0, 2.0, -2.0], [-1.0, 3.0, 1.0]])
    >>> crossing_steps(g, -1).tolist(), crossing_steps(g, 1).tolist()
    ([1, -1, -1], [-1, -1, 1])
    """
    direction = _check_direction(direction)
    values = np.asarray(g, dtype=float)
    if values.ndim != 2:
        raise ShapeError(f"g must have shape (S, N): S grid points of N trajectories, "
                         f"got {values.shape}")  # fmt: skip
    before, after = values[:-1], values[1:]
    # comparisons with NaN are False, so a NaN on either side never makes a crossing
    falling = (before > 0) & (after <= 0)
    rising = (before < 0) & (after >= 0)
    hit = {-1: falling, 1: rising, 0: falling | rising}[direction]
    if hit.shape[0] == 0:
        return np.full(values.shape[1], -1, dtype=np.int64)
    return np.where(hit.any(axis=0), hit.argmax(axis=0), -1).astype(np.int64)


def _hermite(
    theta: np.ndarray,
    dt: np.ndarray,
    x0: np.ndarray,
    f0: np.ndarray,
    x1: np.ndarray,
    f1: np.ndarray,
) -> np.ndarray:
    """The cubic Hermite interpolant at step fractions ``theta`` (N,), rows of (N, n)."""
    th = theta[:, None]
    h = dt[:, None]
    # the basis in the form that gives exactly x0 at theta = 0 and exactly x1 at theta = 1
    h01 = th * th * (3.0 - 2.0 * th)
    h10 = th * (1.0 - th) ** 2
    h11 = th * th * (th - 1.0)
    return x0 + h01 * (x1 - x0) + h * (h10 * f0 + h11 * f1)


def locate_crossings(
    g: Callable[[np.ndarray], np.ndarray],
    t0: ArrayLike,
    dt: ArrayLike,
    x0: ArrayLike,
    f0: ArrayLike,
    x1: ArrayLike,
    f1: ArrayLike,
    direction: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The zero crossing of ``g`` within one step of each trajectory, on the Hermite cubic.

    The state over the step is the cubic Hermite interpolant ``x(theta)``, ``theta`` in
    [0, 1], with ``x(0) = x0``, ``x(1) = x1`` and derivatives ``dt f0``, ``dt f1`` there. The
    root ``g(x(theta)) = 0`` is bracketed by the step ends (as :func:`crossing_steps`
    guarantees) and found by the Illinois method, with bisection steps where it stalls,
    until the bracket is a few ulps of theta wide. The returned point is the bracket's end on
    the far side of the crossing, so ``g(x_star)`` has the sign the crossing leads to (e.g.
    ``g <= 0`` after a falling crossing) or is zero.

    Parameters
    ----------
    g : callable
        ``g(x) -> (N,)`` for ``x`` of shape (N, n), with the inputs and parameters of each row
        bound by the caller (see :func:`event_function`). It is always called with all N
        rows.
    t0 : float or array_like, shape (N,)
        The start of each row's step.
    dt : float or array_like, shape (N,)
        The step.
    x0, f0 : array_like, shape (N, n)
        The state and its derivative ``f(t0, x0, u)`` at the start of the step.
    x1, f1 : array_like, shape (N, n)
        The same at the end, ``t0 + dt``.
    direction : {-1, 0, 1}
        The event's direction, as in :func:`crossing_steps`; with 0 the sign of ``g(x0)``
        decides.

    Returns
    -------
    t_star : ndarray, shape (N,)
        ``t0 + theta dt`` at the crossing; NaN for rows whose step does not cross in the
        given direction (no valid bracket).
    x_star : ndarray, shape (N, n)
        The interpolated state there; NaN rows likewise.

    Raises
    ------
    ShapeError
        Arrays of inconsistent shapes, or ``g`` returning the wrong shape.
    EventError
        ``direction`` is not -1, 0 or 1.

    Examples
    --------
    A body falling from 10 m at rest, one step of 2 s: ``h = 10 - 9.81 t^2 / 2`` is a cubic
    (a quadratic), reproduced exactly by the interpolant.

    >>> import numpy as np
    >>> x0, f0 = np.array([[10.0, 0.0]]), np.array([[0.0, -9.81]])
    >>> x1, f1 = np.array([[10.0 - 2 * 9.81, -2 * 9.81]]), np.array([[-2 * 9.81, -9.81]])
    >>> t, x = locate_crossings(lambda x: x[:, 0], 0.0, 2.0, x0, f0, x1, f1, -1)
    >>> bool(abs(t[0] - np.sqrt(2 * 10 / 9.81)) < 1e-15)
    True
    """
    direction = _check_direction(direction)
    xa, fa, xb, fb = (np.asarray(a, dtype=float) for a in (x0, f0, x1, f1))
    if xa.ndim != 2 or any(a.shape != xa.shape for a in (fa, xb, fb)):
        raise ShapeError(
            "x0, f0, x1, f1 must all have the same shape (N, n), got "
            f"{xa.shape}, {fa.shape}, {xb.shape}, {fb.shape}"
        )
    N = xa.shape[0]
    try:
        start = np.broadcast_to(np.asarray(t0, dtype=float), (N,))
        step = np.broadcast_to(np.asarray(dt, dtype=float), (N,))
    except ValueError:
        raise ShapeError(f"t0 and dt must be numbers or arrays of shape ({N},)") from None

    def q_at(theta: np.ndarray) -> np.ndarray:
        value = np.asarray(g(_hermite(theta, step, xa, fa, xb, fb)), dtype=float)
        if value.shape != (N,):
            raise ShapeError(f"g(x) must return shape ({N},), got {value.shape}")
        return sign * value

    g0 = np.asarray(g(xa), dtype=float)
    if g0.shape != (N,):
        raise ShapeError(f"g(x) must return shape ({N},), got {g0.shape}")
    # Orient every row so that the crossing goes from q < 0 (before) to q >= 0 (after).
    sign = np.where(g0 < 0, 1.0, -1.0) if direction == 0 else np.full(N, float(direction))
    lo, hi = np.zeros(N), np.ones(N)
    q_lo, q_hi = sign * g0, q_at(hi)
    valid = (q_lo < 0) & (q_hi >= 0)
    # Illinois: the end kept twice in a row has its value halved, so both ends move in.
    w_lo, w_hi = q_lo.copy(), q_hi.copy()
    kept = np.zeros(N, dtype=np.int8)  # +1: lo was kept last time, -1: hi, 0: neither yet
    widths = [
        np.full(N, np.inf),
        np.full(N, np.inf),
    ]  # the bracket width one and two iterations ago
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(_MAX_ITER):
            width = hi - lo
            active = valid & (width > _THETA_TOL) & (q_hi != 0)
            if not active.any():
                break
            secant = hi - w_hi * width / (w_hi - w_lo)
            # bisect where the secant point leaves the bracket (or is NaN) or where the last
            # two iterations did not halve it
            bisect = ~((secant > lo) & (secant < hi)) | (width > 0.5 * widths[0])
            theta = np.where(active, np.where(bisect, 0.5 * (lo + hi), secant), hi)
            q = q_at(theta)
            after = active & ~(q < 0)  # NaN inside the step shrinks the bracket from above
            before = active & (q < 0)
            lo = np.where(before, theta, lo)
            hi = np.where(after, theta, hi)
            q_lo = np.where(before, q, q_lo)
            q_hi = np.where(after, q, q_hi)
            w_lo = np.where(before, q, np.where(after & (kept == 1), 0.5 * w_lo, w_lo))
            w_hi = np.where(after, q, np.where(before & (kept == -1), 0.5 * w_hi, w_hi))
            kept = np.where(after, 1, np.where(before, -1, kept)).astype(np.int8)
            widths = [widths[1], np.where(active, width, widths[1])]
    theta_star = np.where(valid, hi, np.nan)
    t_star = start + theta_star * step
    x_star = _hermite(np.where(valid, hi, 0.0), step, xa, fa, xb, fb)
    x_star[~valid] = np.nan
    return t_star, x_star
