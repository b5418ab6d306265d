"""Input bounds: :func:`saturate` clips inputs and :class:`Saturated` clips any law.

One-sided thrusters stay >= 0; the Jacobian of a clipped input is zero.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import InputSpecError, ModelError, ShapeError
from .base import AbstractInput

if TYPE_CHECKING:
    from ...model.model import Model

__all__ = ["Saturated", "saturate"]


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
    >>> from symdyn.simulation.inputs import OpenLoop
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
        >>> from symdyn.simulation.inputs import OpenLoop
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
