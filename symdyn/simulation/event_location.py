"""Locating a terminal event on a fixed grid: the crossing step, then the crossing inside it.

The event function ``g(x, u, p)`` of an :class:`~symdyn.model.events.Event` (see
:func:`~symdyn.model.events.event_function`) is sampled on the grid ``t_k``; the crossing is
found in two vectorised stages, for a whole batch of N trajectories at once:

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

Both stages take plain NumPy arrays; :func:`symdyn.simulation.driver.run_fixed_grid` runs
them after every segment of steps, for :func:`~symdyn.simulation.simulate.simulate` and the
Monte-Carlo propagation alike.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..errors import EventError, ShapeError

__all__ = ["crossing_steps", "locate_crossings", "past_event"]

#: Width of the final bracket in the step fraction theta (a few ulps of 1).
_THETA_TOL = 4.0 * np.finfo(float).eps
#: Iterations of the root finder at most; bisection alone would need about 52.
_MAX_ITER = 200


def past_event(g: np.ndarray, direction: int) -> np.ndarray:
    """Where an event of ``direction`` can no longer happen from its value ``g`` at the start.

    Parameters
    ----------
    g : ndarray
        The event function at the initial states.
    direction : {-1, 0, 1}
        -1: past unless ``g > 0``; +1: past unless ``g < 0``; 0: past where ``g == 0``
        (a NaN is past for a direction of -1 or +1, not for 0).

    Returns
    -------
    ndarray of bool, the shape of ``g``

    Raises
    ------
    EventError
        ``direction`` is not -1, 0 or 1.

    Examples
    --------
    >>> import numpy as np
    >>> past_event(np.array([2.0, 0.0, -1.0]), -1).tolist()
    [False, True, True]
    """
    direction = _check_direction(direction)
    if direction < 0:
        return ~(g > 0.0)
    if direction > 0:
        return ~(g < 0.0)
    return g == 0.0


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
    if direction < 0:
        hit = (before > 0) & (after <= 0)
    elif direction > 0:
        hit = (before < 0) & (after >= 0)
    else:
        hit = ((before > 0) & (after <= 0)) | ((before < 0) & (after >= 0))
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
        bound by the caller (see :func:`symdyn.model.events.event_function`). It is always
        called with all N rows.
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
