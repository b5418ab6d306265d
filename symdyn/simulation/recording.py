"""The inputs of a simulated path at its grid times, and where they were saturated."""

from __future__ import annotations

import numpy as np

from .inputs import AbstractInput, Saturated

__all__ = ["record_inputs"]


def record_inputs(
    law: AbstractInput, grid: np.ndarray, X: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``law(t_k, x_k)`` at every grid point, shape (K, m) (or (K, N, m) for a batch), and the
    mask of the saturated inputs (all False unless ``law`` is :class:`Saturated`)."""
    U = np.stack([law(t, x) for t, x in zip(grid, X)])
    if isinstance(law, Saturated):
        mask = np.stack([law.mask(t, x) for t, x in zip(grid, X)])
    else:
        mask = np.zeros(U.shape, dtype=bool)
    return U, mask
