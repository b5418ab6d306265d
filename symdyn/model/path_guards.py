"""A model's declared singularities checked numerically: at a point, and along a path.

:func:`check_point_singularities` is ``Model.check_singularities``: the guards of the one
lowering at one point, the declared error where ``|g| < tolerance``.

Routes that integrate without evaluating ``f`` in Python (CasADi's integrators, the compiled C
of ``CompiledModel.trajectory``) cannot stop at a singularity inside a step; they check the
guards of the one lowering (:attr:`Lowered.guards <symdyn.model.lowering.Lowered.guards>`, the
expressions ``Model.check_singularities`` and the batch kernel test) at the start point and at
every grid point of the result, vectorised, and refuse the first point that lies at one with
the singularity's own error (:class:`~symdyn.errors.GimbalLockError`), naming the time. The
words are ``Model.check_singularities``'s, prefixed with the route and the time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import SingularityError
from .lowering import lower

if TYPE_CHECKING:  # the model imports the lowering: an annotation only here
    from .model import Model

__all__ = ["PointLike", "check_path_singularities", "check_point_singularities", "first_singular"]

#: One point's states, inputs or parameter values, in declaration order.
PointLike = Sequence[float] | np.ndarray


def check_point_singularities(
    model: Model,
    x: PointLike,
    u: PointLike,
    p: PointLike,
) -> None:
    """Raise the declared error if ``(x, u, p)`` lies at one of the model's singularities.

    The guards are evaluated by the lowering (Python's ``math``, NumPy where it refuses); a
    hit is confirmed and worded by :meth:`Singularity.check
    <symdyn.model.constraints.Singularity.check>` (e.g. a
    :class:`~symdyn.errors.GimbalLockError` naming ``theta``).
    """
    if not model.singularities:
        return
    lowered = lower(model)
    point = [*map(float, x), *map(float, u), *map(float, p)]
    values = lowered.point(lowered.guards, "xup", point)
    for sing, value in zip(model.singularities, values):
        if abs(value) < sing.tolerance:
            sing.check(dict(zip((*model.x, *model.u, *model.p), point)))


def first_singular(
    model: Model, X: np.ndarray, U: np.ndarray, p: Sequence[float] | np.ndarray
) -> int | None:
    """The first row of ``X`` (K, n), with inputs ``U`` (K, m), at a declared singularity.

    ``p`` (np,) are the parameters in the model's order. None when no row is, or the model
    declares no singularity. Rows that are not finite are not at a singularity.
    """
    if not model.singularities or X.shape[0] == 0:
        return None
    lowered = lower(model)
    fn = lowered.function(lowered.guards, "numpy", "xup")
    with np.errstate(all="ignore"):
        values = fn(*np.asarray(X, dtype=float).T, *np.asarray(U, dtype=float).T,
                    *map(float, p))  # fmt: skip
    hit = np.zeros(X.shape[0], dtype=bool)
    for value, sing in zip(values, model.singularities):
        hit |= np.broadcast_to(np.abs(np.asarray(value, dtype=float)) < sing.tolerance, hit.shape)
    rows = np.flatnonzero(hit)
    return int(rows[0]) if rows.size else None


def check_path_singularities(
    model: Model,
    t: np.ndarray,
    X: np.ndarray,
    U: np.ndarray,
    p: Sequence[float] | np.ndarray,
    where: str,
) -> None:
    """Raise the declared error at the first grid point of a path at a singularity.

    Parameters
    ----------
    model : Model
    t : ndarray, shape (K,)
        The time of each row.
    X, U : ndarray, shape (K, n) and (K, m)
        The states and the inputs at those times.
    p : sequence of float, shape (np,)
    where : str
        The route, for the message (``"casadi-rk"``, ``"CompiledModel.trajectory"``).

    Raises
    ------
    SingularityError
        The singularity's own subclass (e.g. :class:`~symdyn.errors.GimbalLockError`).
    """
    k = first_singular(model, X, U, p)
    if k is None:
        return
    try:
        model.check_singularities(X[k], U[k], p)
    except SingularityError as exc:
        raise type(exc)(f"{where}: at t = {float(t[k]):.9g} s (grid point {k}): {exc}") from None
    # the vectorised screen and the point check disagree only at the tolerance itself
