"""The nonlinear model along one direction, at many perturbations in one batched call.

:func:`~symdyn.linear.accuracy.linearization_accuracy` compares ``f(x0 + eps d)`` with the
linear prediction ``f0 + eps A d`` at hundreds of perturbations ``eps`` per direction ``d``: the
points of the error-scaling fit, a scan of 80 sizes on either side, and the bisection of the
validity envelope. A :class:`Sweep` evaluates a whole array of perturbations with one call of
the model's batched NumPy code (:class:`~symdyn.numeric.numpy.NumpyRHS`, the same lowering that
:meth:`Model.evaluate <symdyn.model.model.Model.evaluate>` prints, so the values are the same to
the last bit where NumPy's ufuncs and libm agree), and keeps :meth:`Model.evaluate`'s rules
for each point: a point at a declared singularity is marked (the envelope skips it, or counts
it as an infinite error), a point where ``f`` is not finite raises the same
:class:`~symdyn.errors.NonFiniteError`, and an input outside its bounds warns the same
:class:`~symdyn.model.bounds.InputBoundsWarning` - for the points the scalar algorithm would
have evaluated, no more.

The bisection of the envelope is evaluated speculatively: :func:`envelope` computes the
midpoints of the next :data:`DEPTH` levels of the bisection tree in one batch and then walks the
tree with the scalar algorithm's own decisions, so the result is the one sixty scalar halvings
give, in a tenth of the calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import SingularityError
from ..model.model import Model
from ..model.params import BoundParams
from ..numeric.numpy import NumpyRHS
from .linearize import Linearization

__all__ = ["Sweep", "Evaluated", "envelope", "uncaptured", "HALVINGS", "DEPTH"]

#: Halvings of the bracket of the envelope (the scalar algorithm's count; it stops sooner when
#: the bracket holds no float between its ends, where further halvings change nothing).
HALVINGS = 60
#: Levels of the bisection tree evaluated per batch: 2**DEPTH - 1 midpoints, per side.
DEPTH = 6


@dataclass(frozen=True)
class Evaluated:
    """``f`` and its linear prediction at ``N`` perturbations of one direction.

    Attributes
    ----------
    eps : ndarray, shape (N,)
    nonlinear, linear : ndarray, shape (N, n)
        ``f(x0 + eps d)`` (rows at a singularity hold NaN) and ``f0 + eps A d``.
    singular : ndarray of bool, shape (N,)
        At a declared singularity (:meth:`Model.evaluate` would raise its error).
    bad : ndarray of bool, shape (N,)
        Not singular but ``f`` is not finite (:meth:`Model.evaluate` would raise
        :class:`~symdyn.errors.NonFiniteError`); :meth:`Sweep.raise_bad` raises it.
    """

    eps: np.ndarray
    nonlinear: np.ndarray
    linear: np.ndarray
    singular: np.ndarray
    bad: np.ndarray


@dataclass(frozen=True)
class Sweep:
    """One state or input direction of an operating point, evaluated in batches.

    Parameters
    ----------
    model : Model
    lin : Linearization
        The linearisation at the operating point.
    rhs : NumpyRHS
        The model's batched code at ``params`` (with its singularity checks).
    params : BoundParams
    index : int
        Index of the state or input.
    kind : {"state", "input"}
    bounds : tuple of ndarray
        The input bounds ``(lower, upper)`` at ``params``.
    """

    model: Model
    lin: Linearization
    rhs: NumpyRHS
    params: BoundParams
    index: int
    kind: str
    bounds: tuple[np.ndarray, np.ndarray]

    @cached_property
    def column(self) -> np.ndarray:
        """``A d`` (or ``B d``): the linear model's first-order change along the direction."""
        return (self.lin.A if self.kind == "state" else self.lin.B)[:, self.index]

    def points(self, eps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The perturbed states (N, n) and inputs (N, m), C-contiguous."""
        x = np.tile(np.asarray(self.lin.x0, dtype=float), (eps.size, 1))
        u = np.tile(np.asarray(self.lin.u0, dtype=float), (eps.size, 1))
        target = x if self.kind == "state" else u
        target[:, self.index] += eps  # x0[index] + eps, as the scalar x[index] += eps
        return x, u

    def raise_at(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """:meth:`Model.evaluate` at one point: its errors and warnings, and its value."""
        return self.model.evaluate(x, u, self.params, t=self.lin.t0)

    def evaluate(self, eps: Sequence[float] | np.ndarray) -> Evaluated:
        """``f`` and the linear prediction at every perturbation, in one batched call.

        Points outside the input bounds are evaluated by :meth:`Model.evaluate` instead, for
        its warning (the scalar algorithm evaluated every such point: they are the
        error-scaling points of an input at its bound).
        """
        eps = np.asarray(eps, dtype=float)
        x, u = self.points(eps)
        singular, doubtful = self._singular(x, u)
        nonlinear = np.full(x.shape, np.nan)
        batch = ~singular & ~doubtful
        if batch.any():
            with np.errstate(all="ignore"):  # a point that is not finite raises in raise_bad
                nonlinear[batch] = self.rhs(self.lin.t0, x[batch], u[batch])
        outside = np.zeros(eps.size, dtype=bool)
        if self.kind == "input":
            lower, upper = self.bounds
            outside = batch & ((u < lower) | (u > upper)).any(axis=1)
        for k in np.flatnonzero(doubtful | outside):
            nonlinear[k] = self.raise_at(x[k], u[k])
        bad = ~singular & ~np.isfinite(nonlinear).all(axis=1)
        linear = self.lin.f0 + eps[:, None] * self.column
        return Evaluated(eps, nonlinear, linear, singular, bad)

    def _singular(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows at a declared singularity as :meth:`Model.evaluate` decides it, and rows the
        batched screen flags but the model's point check clears (evaluated one by one).

        The batched screen (:meth:`NumpyRHS.check`) names the rows of one singularity at a
        time; each is confirmed by the model's own point check.
        """
        singular = np.zeros(x.shape[0], dtype=bool)
        doubtful = np.zeros(x.shape[0], dtype=bool)
        if not self.model.singularities:
            return singular, doubtful
        left = np.arange(x.shape[0])
        p = self.params.array.tolist()
        while left.size:
            try:
                self.rhs.check(x[left], u[left])
                break
            except SingularityError as exc:
                hit = left[list(getattr(exc, "rows", ()))]
            if not hit.size:
                break
            left = np.setdiff1d(left, hit)
            for k in hit.tolist():
                try:
                    self.model.check_singularities(x[k], u[k], p)
                    doubtful[k] = True
                except SingularityError:
                    singular[k] = True
        return singular, doubtful

    def relative_errors(
        self, eps: np.ndarray, sides: Sequence[float], judged: np.ndarray
    ) -> tuple[np.ndarray, list[int | None], np.ndarray]:
        """The worst relative error over ``sides`` at each ``eps`` and the component that has it.

        ``|f_i - f_lin,i| / |f_i|`` over the ``judged`` components (0 where both vanish,
        ``inf`` where only ``f_i`` does, ``inf`` at a singularity), the first largest one
        (strictly larger than 0) and the first side that reaches it, as the scalar loop picks
        them. Returns ``(worst (K,), where, bad (K, len(sides)))``.
        """
        signed = np.array([sign * e for e in eps.tolist() for sign in sides])
        ev = self.evaluate(signed)
        columns = np.flatnonzero(judged)
        err = np.abs(ev.nonlinear[:, columns] - ev.linear[:, columns])
        ref = np.abs(ev.nonlinear[:, columns])
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(ref > 0, err / ref, np.where(err == 0, 0.0, math.inf))
        worst = rel.max(axis=1, initial=0.0)
        first = rel.argmax(axis=1) if columns.size else np.zeros(len(signed), dtype=int)
        worst[ev.singular] = math.inf
        shape = (eps.size, len(sides))
        worst, first = worst.reshape(shape), first.reshape(shape)
        singular = ev.singular.reshape(shape)
        best = worst.max(axis=1)
        where: list[int | None] = []
        for k, side in enumerate(worst.argmax(axis=1).tolist()):
            hit = best[k] > 0 and not singular[k, side]
            where.append(int(columns[first[k, side]]) if hit else None)
        return np.where(best > 0, best, 0.0), where, ev.bad.reshape(shape)

    def raise_bad(self, signed: Sequence[float]) -> None:
        """Raise :meth:`Model.evaluate`'s error at the first of the perturbations that has one
        (one at a singularity is skipped, as the scalar algorithm skips it)."""
        for eps in signed:
            x, u = self.points(np.array([eps]))
            try:
                self.raise_at(x[0], u[0])
            except SingularityError:
                continue


def uncaptured(sweep: Sweep, eps: np.ndarray, sides: Sequence[float]) -> set[int]:
    """Components the linear model does not move along the direction but ``f`` does, at any
    of the perturbations (the points at a singularity are skipped)."""
    moves = (sweep.column != 0) | (sweep.lin.f0 != 0)
    ev = sweep.evaluate(np.array([sign * e for e in eps.tolist() for sign in sides]))
    if ev.bad.any():
        sweep.raise_bad(ev.eps[ev.bad].tolist())
    rows = ev.nonlinear[~ev.singular]
    return {int(i) for i in np.flatnonzero((~moves & (rows != 0)).any(axis=0))}


def envelope(
    sweep: Sweep, threshold: float, sides: Sequence[float], eps_max: float
) -> tuple[float, int | None, set[int]]:
    """The validity envelope of the direction: ``(envelope, limiting component, uncaptured)``.

    Scans 80 sizes from 1e-6 to ``eps_max`` (geometric) on every side for the first whose
    relative error exceeds ``threshold``, then bisects between it and the size before it.
    """
    moves = (sweep.column != 0) | (sweep.lin.f0 != 0)
    grid = np.geomspace(1e-6, eps_max, 80)
    missed = uncaptured(sweep, grid[::8], sides)
    values, where, bad = sweep.relative_errors(grid, sides, moves)
    for k, eps in enumerate(grid.tolist()):
        if bad[k].any():
            sweep.raise_bad([sign * eps for sign in sides])
        if values[k] > threshold:
            previous = 0.0 if k == 0 else float(grid[k - 1])
            return _bisect(sweep, threshold, sides, moves, previous, eps), where[k], missed
    return math.inf, None, missed


def _bisect(
    sweep: Sweep,
    threshold: float,
    sides: Sequence[float],
    moves: np.ndarray,
    lo: float,
    hi: float,
) -> float:
    """``lo`` after :data:`HALVINGS` halvings of ``[lo, hi]`` (error above ``threshold``:
    ``hi = mid``, else ``lo = mid``), evaluated :data:`DEPTH` levels of the tree at a time.

    Once the midpoint is ``lo`` or ``hi`` itself no float lies between them and every further
    halving repeats a decision already taken, so the walk stops there.
    """
    done = 0
    while done < HALVINGS:
        depth = min(DEPTH, HALVINGS - done)
        mids, nodes = [], [(lo, hi)]
        for _ in range(depth):  # breadth first: node k's halves are nodes 2k + 1 and 2k + 2
            mids += [0.5 * (a + b) for a, b in nodes]
            nodes = [half for a, b in nodes for half in ((a, 0.5 * (a + b)), (0.5 * (a + b), b))]
        values, _, bad = sweep.relative_errors(np.array(mids), sides, moves)
        k = 0
        for _ in range(depth):
            mid = 0.5 * (lo + hi)
            if not lo < mid < hi:
                return float(lo)
            if bad[k].any():
                sweep.raise_bad([sign * mid for sign in sides])
            if values[k] > threshold:
                hi, k = mid, 2 * k + 1
            else:
                lo, k = mid, 2 * k + 2
            done += 1
    return float(lo)
