"""The interface every input law implements, and the checks of ``t``, ``x`` and ``u`` they share.

:class:`AbstractInput` is called with ``(t, x)`` for one state ``x`` of shape (n,) or a batch of
shape (N, n); the helpers here check those arguments and a user function's ``u`` the same way
for every law.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from ...errors import NonFiniteError, ShapeError

__all__ = ["AbstractInput", "checked_inputs", "finite_time", "finite_vector", "state_array"]


def finite_time(t: float) -> float:
    """``t`` as a float, checked finite."""
    value = float(t)
    if not np.isfinite(value):
        raise NonFiniteError(f"time t must be finite, got {t!r}")
    return value


def state_array(x: np.ndarray, n: int | None = None) -> np.ndarray:
    """``x`` as a float array of shape (n,) or (N, n), ``n`` checked when given."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim not in (1, 2) or (n is not None and arr.shape[-1] != n):
        want = "(n,) or (N, n)" if n is None else f"({n},) or (N, {n})"
        raise ShapeError(f"x must have shape {want}, got {arr.shape}")
    return arr


def checked_inputs(value: Any, m: int, t: float, what: str) -> np.ndarray:
    """What the user function ``what`` returned at ``t``: ``m`` finite inputs, shape (m,)."""
    u = np.asarray(value, dtype=float)
    if u.ndim == 0 and m == 1:
        u = u.reshape(1)
    if u.shape != (m,):
        raise ShapeError(f"{what} must return {m} input values, got shape {u.shape} at t={t}")
    if not np.all(np.isfinite(u)):
        raise NonFiniteError(f"{what} returned non-finite inputs {u.tolist()} at t={t}")
    return u


def finite_vector(value: Any, what: str, length: int | None = None) -> np.ndarray:
    """``value`` as a finite 1-D float array (of ``length`` entries when given)."""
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
