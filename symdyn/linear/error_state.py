"""Linearisation of a model with attitude quaternions in the multiplicative error state.

A unit quaternion has four components and three degrees of freedom: the Jacobian ``A`` of
``f`` in ``q`` has a direction (the norm) that the motion never takes, and the pair (A, B)
is not controllable in it, so LQR and Kalman designs on the raw 13 states fail. Flight
software linearises in the *error* of the attitude instead. About the reference ``q*`` of
the operating point,

    q = q* (x) dq,    dq = [sqrt(1 - |dtheta|^2 / 4), dtheta / 2],
    dtheta = 2 vec(q*^-1 (x) q)    (linear in q),

``dtheta`` the small rotation (rad) from the reference attitude, in body axes. The chart's
inverse is linear in ``q``, so the error state's rate is ``T f(phi(z))`` with the constant
``T = dtheta/dq``, and its Jacobian is exactly ``T A S`` with ``S = dq/dtheta`` at the
reference (``T S = I``); ``B`` becomes ``T B``. :func:`error_state` maps a
:class:`~symdyn.linear.linearize.Linearization` so, :func:`linearize_error_state` linearises
a model directly, and :func:`attitude_error` is the chart itself, for a feedback that acts on
``dtheta`` (the sign of ``dq0`` taken so that ``q`` and ``-q``, one attitude, give one error).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model.model import Model
from ..model.params import BoundParams
from .linearize import Linearization, PointValues, linearize

__all__ = [
    "attitude_error", "error_maps", "error_state", "linearize_error_state",
    "quaternion_left_matrix",
]  # fmt: skip

#: How far from 1 the reference quaternion's norm may be (it is then a unit quaternion to
#: rounding; the chart assumes one).
UNIT_TOLERANCE = 1e-9


def quaternion_left_matrix(q: Sequence[float] | np.ndarray) -> np.ndarray:
    """``L(q)``, the 4x4 matrix of ``p -> q (x) p`` (scalar-first Hamilton product)."""
    q0, q1, q2, q3 = (float(c) for c in q)
    return np.array([[q0, -q1, -q2, -q3], [q1, q0, -q3, q2], [q2, q3, q0, -q1],
                     [q3, -q2, q1, q0]])  # fmt: skip


def attitude_error(q: np.ndarray, q_ref: Sequence[float] | np.ndarray) -> np.ndarray:
    """``dtheta = 2 sign(dq0) vec(q_ref^-1 (x) q)`` of quaternions ``q`` (..., 4): the small
    rotation from ``q_ref`` (unit) to ``q``, in body axes, rad (shape (..., 3))."""
    dq = np.asarray(q, dtype=float) @ quaternion_left_matrix(q_ref)  # L(q_ref)^T q, row-wise
    sign = np.where(dq[..., :1] < 0.0, -1.0, 1.0)
    return 2.0 * sign * dq[..., 1:]


def _maps(names: Sequence[str], x0: np.ndarray, quaternions: Sequence[Sequence[str]]
          ) -> tuple[np.ndarray, np.ndarray, list[str], list[int]]:  # fmt: skip
    """``E`` (n_err, n), ``S`` (n, n_err), the error state's names and where its attitude
    errors are."""
    rows: dict[int, int] = {}  # first index of each quaternion -> its group number
    if len({c for group in quaternions for c in group}) != 4 * len(quaternions):
        raise ModelError(f"the quaternions {list(map(tuple, quaternions))} share states")
    for g, group in enumerate(quaternions):
        idx = [names.index(c) for c in group]
        if idx != list(range(idx[0], idx[0] + 4)):
            raise ModelError(f"quaternion {tuple(group)} must be four consecutive states")
        rows[idx[0]] = g
    n = len(names)
    E, S = np.zeros((n - len(quaternions), n)), np.zeros((n, n - len(quaternions)))
    out: list[str] = []
    attitude: list[int] = []
    i = 0
    while i < n:
        r = len(out)
        if i in rows:
            q = x0[i : i + 4]
            if abs(float(np.linalg.norm(q)) - 1.0) > UNIT_TOLERANCE:
                raise ModelError(f"the reference quaternion {tuple(quaternions[rows[i]])} = "
                                 f"{q.tolist()} is not of unit norm: normalise the operating "
                                 "point")  # fmt: skip
            L = quaternion_left_matrix(q)
            E[r : r + 3, i : i + 4] = 2.0 * L.T[1:]
            S[i : i + 4, r : r + 3] = 0.5 * L[:, 1:]
            tag = "" if len(quaternions) == 1 else str(rows[i])
            out += [f"dtheta{tag}_{axis}" for axis in "xyz"]
            attitude += [r, r + 1, r + 2]
            i += 4
        else:
            E[r, i] = S[i, r] = 1.0
            out.append(names[i])
            i += 1
    if len(set(out)) != len(out):
        raise ModelError(f"the error state's names {out} clash with the model's states")
    return E, S, out, attitude


def error_maps(
    state_names: Sequence[str], x0: np.ndarray, quaternions: Sequence[Sequence[str]]
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``(E, S, names)``: the error state ``E (x - x0)`` of a state near ``x0`` (to first
    order; exactly, for the attitude, ``2 vec(q0^-1 (x) q)``), the tangent map ``S`` back
    (``E S = I``) and the error state's names. A gain ``K`` designed on the error state is
    the gain ``K E`` on the full state.

    Raises
    ------
    ModelError
        As :func:`error_state`.
    """
    E, S, names, _ = _maps(list(state_names), np.asarray(x0, dtype=float), quaternions)
    return E, S, tuple(names)


def error_state(lin: Linearization, quaternions: Sequence[Sequence[str]]) -> Linearization:
    """``lin`` in the multiplicative error state of ``quaternions`` (groups of four state
    names, scalar first, consecutive): ``A -> T A S``, ``B -> T B``, ``f0 -> T f0``, the
    quaternion's entries of ``x0`` replaced by the zero error (see the module docstring).

    Raises
    ------
    ModelError
        A reference quaternion not of unit norm, or a group that is not four consecutive
        states of ``lin``.
    """
    if lin.symbolic:
        raise ModelError("the error state is of a numeric linearisation (use linearize)")
    names = list(lin.state_names)
    missing = [c for group in quaternions for c in group if c not in names]
    if missing:
        raise ModelError(f"the quaternion states {missing} are not states of {lin.model!r}")
    x0 = np.asarray(lin.x0, dtype=float)
    E, S, out, attitude = _maps(names, x0, quaternions)
    x0_error = E @ x0
    x0_error[attitude] = 0.0  # the reference itself: 2 vec(q*^-1 (x) q*) = 0, exactly
    return replace(
        lin,
        state_names=tuple(out),
        A=E @ np.asarray(lin.A) @ S,
        B=E @ np.asarray(lin.B),
        f0=E @ np.asarray(lin.f0),
        x0=x0_error,
    )


def linearize_error_state(
    model: Model,
    at: str | None = None,
    *,
    x: PointValues | None = None,
    u: PointValues | None = None,
    params: Mapping[str, Any] | BoundParams | None = None,
    t: float = 0.0,
    warn: bool = True,
) -> Linearization:
    """:func:`~symdyn.linear.linearize.linearize` of a model with attitude quaternions
    (:attr:`symdyn.Model.quaternions`), in their multiplicative error state: 12 states for a
    rigid body (``dtheta_x, dtheta_y, dtheta_z`` in place of ``q0..q3``).

    The arguments are :func:`~symdyn.linear.linearize.linearize`'s.

    Raises
    ------
    ModelError
        A model without quaternions, or a reference quaternion not of unit norm.

    Examples
    --------
    >>> from symdyn import load_model
    >>> lin = linearize_error_state(load_model("quadrotor", attitude="quaternion"), "hover")
    >>> lin.A.shape, float(lin.A[3, 7]), float(lin.A[4, 6])  # the Euler model's, at hover
    ((12, 12), -9.81, 9.81)
    """
    if not model.quaternions:
        raise ModelError(f"model {model.name!r} declares no quaternion: use linearize")
    lin = linearize(model, at, x=x, u=u, params=params, t=t, warn=warn)
    return error_state(lin, model.quaternions)
