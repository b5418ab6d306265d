"""Closed-loop input laws: linear state feedback and a user function of ``t`` and ``x``.

:class:`LinearFeedback` is ``u = u0 - K (x - x0)`` with its exact Jacobian ``-K``;
:class:`ClosedLoop` wraps ``fn(t, x)`` (and optionally its Jacobian), batched or row by row.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ...errors import InputSpecError, NonFiniteError, ShapeError
from .base import AbstractInput, checked_inputs, finite_time, finite_vector, state_array

__all__ = ["ClosedLoop", "LinearFeedback"]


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
        self.u0 = finite_vector(u0, "u0")
        self.x0 = finite_vector(x0, "x0")
        self.K = np.asarray(K, dtype=float)
        m, n = self.u0.size, self.x0.size
        if self.K.shape != (m, n):
            raise ShapeError(f"K must have shape (m, n) = ({m}, {n}), got {self.K.shape}")
        if not np.all(np.isfinite(self.K)):
            raise NonFiniteError("K holds non-finite values")
        self.m = m

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        finite_time(t)
        xa = state_array(x, self.x0.size)
        return self.u0 - (xa - self.x0) @ self.K.T

    def jacobian(self, t: float, x: np.ndarray) -> np.ndarray:
        """``-K``, shape (m, n), or (N, m, n) for a batch."""
        xa = state_array(x, self.x0.size)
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
        tv, xa = finite_time(t), state_array(x)
        what = "the closed-loop input function"
        if xa.ndim == 1:
            return checked_inputs(self.fn(tv, xa), self.m, tv, what)
        if not self.vectorized:
            return np.array([checked_inputs(self.fn(tv, row), self.m, tv, what) for row in xa])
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
        tv, xa = finite_time(t), state_array(x)
        n = xa.shape[-1]
        if xa.ndim == 2 and not self.vectorized:
            J = np.array([np.asarray(self.jac(tv, row), dtype=float) for row in xa])
        else:
            J = np.asarray(self.jac(tv, xa), dtype=float)
        if J.shape != (*xa.shape[:-1], self.m, n):
            raise ShapeError(f"the input Jacobian must have shape (m, n) = ({self.m}, {n})")
        return J
