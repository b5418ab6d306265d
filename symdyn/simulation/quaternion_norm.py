"""Keeping a model's attitude quaternions of unit norm: the projection after each step.

The kinematics ``q' = 1/2 q (x) [0, omega]`` keep ``|q|`` constant exactly, a numerical
integrator only to its own error (RK4 drifts by about 1e-11 in a tumbling 5 s flight at
``dt = 0.01``). So the fixed-step methods of :func:`symdyn.simulate` and both engines of
campaigns (NumPy here, the batch kernel in C, in the same order of operations) divide each
declared quaternion (:attr:`symdyn.Model.quaternions`) by its norm after every step: the
projection onto the unit sphere, which changes the state by the drift alone (of the order
of the method's local error) and leaves ``|q| = 1`` to rounding. The order of the method is
unchanged (the projection's correction is of the order of the error it removes). The C
simulator (``simulate(..., backend="c")``, the ``sim-c`` target) projects in the same order
of operations. CasADi's adaptive methods keep the norm to their own tolerance, unprojected.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..model.model import Model

__all__ = ["normalize_quaternions", "quaternion_indices", "quaternion_projection"]


def quaternion_indices(model: Model) -> tuple[tuple[int, int, int, int], ...]:
    """The state indices of each declared quaternion, scalar first."""
    names = model.state_names
    return tuple(tuple(names.index(c) for c in group) for group in model.quaternions)  # type: ignore[misc]


def normalize_quaternions(
    x: np.ndarray, groups: tuple[tuple[int, ...], ...], axis: int = -1
) -> np.ndarray:
    """``x`` with each quaternion (its indices ``groups`` along ``axis``) divided by its
    norm, in place; returns ``x``. The norm is ``sqrt`` of the sum of squares taken in the
    components' order, so each row's result is its own whatever the batch."""
    x = np.moveaxis(x, axis, 0)
    for group in groups:
        norm = np.sqrt(x[group[0]] ** 2 + x[group[1]] ** 2 + x[group[2]] ** 2 + x[group[3]] ** 2)
        for i in group:
            x[i] = x[i] / norm
    return np.moveaxis(x, 0, axis)


def quaternion_projection(
    model: Model, post_step: Callable[[float, np.ndarray], np.ndarray] | None = None
) -> Callable[[float, np.ndarray], np.ndarray] | None:
    """The ``post_step`` hook that normalises ``model``'s quaternions, then calls
    ``post_step`` (if given); ``post_step`` itself for a model without quaternions."""
    groups = quaternion_indices(model)
    if not groups:
        return post_step

    def project(t: float, x: np.ndarray) -> np.ndarray:
        y = normalize_quaternions(np.array(x, dtype=float), groups)
        return y if post_step is None else post_step(t, y)

    return project
