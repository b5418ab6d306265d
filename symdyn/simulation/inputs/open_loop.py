"""Open-loop input laws: a function of time or constants, and samples held or interpolated.

:class:`OpenLoop` is ``u = fn(t)`` (or constants, :meth:`OpenLoop.constant`); :class:`Sampled`
holds samples at given times (zero-order hold) or interpolates them linearly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np

from ...errors import InputSpecError, NonFiniteError, ShapeError, UnknownMethodError
from .base import AbstractInput, checked_inputs, finite_time, finite_vector, state_array

__all__ = ["OpenLoop", "Sampled"]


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
        value = finite_vector(u0, "constant input u0")
        law = cls(lambda t: value, value.size)
        law.constant_value = value
        return law

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        tv = finite_time(t)
        u = checked_inputs(self.fn(tv), self.m, tv, "the open-loop input function")
        xa = state_array(x)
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
        tv = finite_time(t)
        if self.hold == "zoh":
            # side="right": at exactly a sample time, take that sample rather than the one before
            k = int(np.searchsorted(self.times, tv, side="right")) - 1
            u = self.values[min(max(k, 0), self.times.size - 1)].copy()
        else:
            u = np.array([np.interp(tv, self.times, col) for col in self.values.T])
        xa = state_array(x)
        return np.tile(u, (xa.shape[0], 1)) if xa.ndim == 2 else u

    def jacobian(self, t: float, x: np.ndarray) -> None:
        """``None``: an open-loop law does not depend on ``x``."""
        return None
