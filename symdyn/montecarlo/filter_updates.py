"""The discrete measurement updates of a closed-loop campaign's filter: a jump map at readings.

Under ``[navigation] updates = "discrete"`` (:mod:`symdyn.montecarlo.navigation`) the closed-loop
model (:mod:`symdyn.montecarlo.closed_loop`) only predicts the filter between readings, and
its spec's ``[simulation] updates = { reading = k }`` says that reading ``r`` is taken every
``k`` steps. :class:`FilterUpdates` is that schedule with the update map of each reading, on
the closed loop's states (the truth ``x``, the errors ``e = xh - x``, the covariance ``P``)::

    H = dh/dx (xh),  s = H P H' + sigma^2,  K = P H' / s
    e <- e + K (h(x) + v - h(xh)),  P <- P - K s K'

``v`` the closed model's input ``v_<r>``, the reading's noise held over the step that ends at
the update. The readings due at a grid point are taken in the spec's order, each at the
estimate and covariance the previous one left (sequential scalar updates: for readings with
independent noise, the batch update of all of them). The truth is unchanged.

The map is written symbolically, from the model's measurement, and lowered: :meth:`apply`
evaluates it over a batch in NumPy, elementwise, so each sample's bits are its own whatever
the batch and whatever engine advanced it; :meth:`jump` gives it at one point with its exact
Jacobian (for LinCov, :mod:`symdyn.montecarlo.lincov`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ..errors import DispersionError
from ..model.model import TIME, Model

__all__ = ["FilterUpdates", "check_updates", "filter_updates"]


@dataclass(frozen=True, eq=False)
class FilterUpdates:
    """The readings a closed-loop filter takes at grid points, and their update maps.

    Attributes
    ----------
    readings : tuple of str
    every : tuple of int
        Each reading's steps between updates: reading ``i`` is taken at the grid points
        ``t_k``, ``k`` a multiple of ``every[i]`` (not at ``t = 0``: the filter starts
        there from its prior).
    rows : ndarray of int
        The closed model's states the updates write (the errors, then ``P``).
    """

    readings: tuple[str, ...]
    every: tuple[int, ...]
    rows: np.ndarray
    lowered: Any
    values: tuple[Any, ...]
    jacobians: tuple[Any, ...]
    batched: tuple[Any, ...]  # each reading's map as NumPy code, compiled once

    def due(self, k: int) -> tuple[int, ...]:
        """The readings (their indices) taken at grid point ``k``, in order."""
        return tuple(i for i, e in enumerate(self.every) if k >= 1 and k % e == 0)

    def next_after(self, k: int) -> int:
        """The first grid point after ``k`` at which a reading is taken."""
        return min((k // e + 1) * e for e in self.every)

    def apply(self, k: int, X: np.ndarray, U: np.ndarray, P: np.ndarray) -> np.ndarray:
        """The states ``X`` (N, n) after the updates of grid point ``k`` (a new array), with
        ``U`` (N, m) the inputs of the step that ends there and ``P`` (N, np) the
        parameters."""
        X = np.array(X, dtype=float)
        with np.errstate(all="ignore"):
            for i in self.due(k):
                out = self.batched[i](*X.T, *U.T, *P.T)
                for row, value in zip(self.rows, out):
                    X[:, row] = value
        return X

    def jump(
        self, k: int, x: np.ndarray, u: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(x+, dx+/dx, dx+/du, dx+/dp)`` of the updates of grid point ``k`` at one point
        (the identity where none is due)."""
        n, m, q = len(x), len(u), len(p)
        x = np.array(x, dtype=float)
        Jx, Ju, Jp = np.eye(n), np.zeros((n, m)), np.zeros((n, q))
        for i in self.due(k):
            args = [*x, *u, *p]
            new = self.lowered.point(self.values[i], "xup", args)
            D = np.array(self.lowered.point(self.jacobians[i], "xup", args))
            D = D.reshape(len(self.rows), n + m + q)
            step = np.eye(n)
            step[self.rows] = D[:, :n]
            # chain rule: this reading's map after the earlier ones
            Jx, Ju = step @ Jx, step @ Ju
            Ju[self.rows] += D[:, n : n + m]
            Jp = step @ Jp
            Jp[self.rows] += D[:, n + m :]
            x[self.rows] = new
        return x, Jx, Ju, Jp


def _closed_parts(model: Model) -> tuple[list[sp.Symbol], list[sp.Symbol], list[list[sp.Symbol]]]:
    """The truth, its errors and the covariance's symbols of a closed-loop model."""
    names = set(model.state_names)
    truth = [x for x in model.x if f"{x}_err" in names]
    n = len(truth)
    missing = [f"P_{i}_{j}" for i in range(n) for j in range(i, n) if f"P_{i}_{j}" not in names]
    if not truth or missing:
        raise DispersionError(
            f"simulation.updates: model {model.name!r} is not a closed loop with an EKF (its "
            "estimation errors <state>_err and covariance P_<i>_<j>): discrete updates are "
            'written by [navigation] updates = "discrete"'
        )
    errors = [sp.Symbol(f"{x}_err") for x in truth]
    P = [[sp.Symbol(f"P_{min(i, j)}_{max(i, j)}") for j in range(n)] for i in range(n)]
    return truth, errors, P


def _update_map(
    measurement: Any, noise: sp.Symbol, truth: list[sp.Symbol], errors: list[sp.Symbol],
    P: list[list[sp.Symbol]],
) -> list[sp.Expr]:  # fmt: skip
    """The new errors and upper covariance of one scalar reading's Kalman update."""
    n = len(truth)
    to_estimate = {x: x + e for x, e in zip(truth, errors)}
    h = sp.sympify(measurement.expr)
    H = [sp.diff(h, x).xreplace(to_estimate) for x in truth]
    PH = [sp.Add(*[P[i][j] * H[j] for j in range(n)]) for i in range(n)]
    s = sp.Add(*[H[i] * PH[i] for i in range(n)]) + sp.sympify(measurement.sigma) ** 2
    innovation = h + noise - h.xreplace(to_estimate)
    new = [errors[i] + PH[i] / s * innovation for i in range(n)]
    return new + [P[i][j] - PH[i] * PH[j] / s for i in range(n) for j in range(i, n)]


def check_updates(model: Model, updates: Mapping[str, int]) -> None:
    """Refuse updates that ``model`` cannot take (see :func:`filter_updates`), cheaply: no
    map is written."""
    _closed_parts(model)
    known = {m.name: m for m in model.measurements}
    for name in updates:
        if name not in known or f"v_{name}" not in model.input_names:
            raise DispersionError(
                f"simulation.updates: model {model.name!r} has no reading {name!r} with its "
                f"noise input v_{name}; its readings are {', '.join(known) or 'none'}"
            )
        if sp.sympify(known[name].expr).free_symbols & {*model.u, TIME}:
            raise DispersionError(
                f"simulation.updates: reading {name!r} depends on the inputs or t; a discrete "
                'update reads the states and parameters only (use updates = "continuous")'
            )


def filter_updates(model: Model, updates: Mapping[str, int] | None) -> FilterUpdates | None:
    """The discrete updates ``updates`` (reading -> steps) of the closed-loop ``model``, or
    None without any.

    Raises
    ------
    DispersionError
        A model that is not a closed loop with an EKF, a reading it does not declare, one
        without its noise input ``v_<reading>``, or one that depends on the inputs or ``t``.
    """
    if not updates:
        return None
    from ..model.lowering import lower
    from ..model.passes import jacobian_entries

    check_updates(model, updates)
    truth, errors, P = _closed_parts(model)
    by_name = {m.name: m for m in model.measurements}
    n = len(truth)
    rows = [model.state_names.index(e.name) for e in errors]
    rows += [model.state_names.index(f"P_{i}_{j}") for i in range(n) for j in range(i, n)]
    lowered = lower(model)
    wrt = sp.Matrix([*model.x, *model.u, *model.p])
    values, jacobians = [], []
    for name in updates:
        new = sp.Matrix(_update_map(by_name[name], sp.Symbol(f"v_{name}"), truth, errors, P))
        values.append(lowered.expression(f"update {name}", new))
        D = sp.Matrix(len(new), len(wrt), jacobian_entries(list(new), list(wrt)))
        jacobians.append(lowered.expression(f"update {name} jacobian", D))
    batched = tuple(lowered.function(v, "numpy", "xup") for v in values)
    return FilterUpdates(tuple(updates), tuple(int(k) for k in updates.values()),
                         np.array(rows), lowered, tuple(values), tuple(jacobians),
                         batched)  # fmt: skip
