"""The engines that advance a batch of trajectories for a campaign: the C batch kernel or NumPy.

Both advance N trajectories, each with its own constant inputs and parameters, by the classical
RK4 of :mod:`symdyn.simulation.integrators` on the grid ``t_k = k dt`` (a model's quaternions
normalised after each step, :mod:`symdyn.simulation.quaternion_norm`), and return every state
of a segment of steps (for event location) or only the last. A trajectory whose state becomes NaN
or infinite is flagged and frozen at NaN, in both; so is one that reaches a singularity the
model declares (gimbal lock: the lowering's guards, tested at the segment's start and at every
new grid state), flagged ``singular`` instead of ``diverged``. Each trajectory's numbers depend
only on its own data, never on the other rows of the batch (the kernel computes whole blocks in
the same vector code; NumPy's ufuncs give the same bits for every array length on contiguous
rows), so a sample's result is the same whatever chunk it is run in.

The batch kernel also runs a whole chunk to a terminal event in one call
(:meth:`KernelEngine.run_to_event`: the event located in C, see
:meth:`symdyn.compiled.batch.BatchKernel.run_to_event`); :func:`symdyn.montecarlo.propagate`
uses it where the engine's ``events_in_kernel`` is true (the default), the segments of the
fixed-grid driver otherwise (NumPy, or ``events_in_kernel=False``).

:func:`select_engine` picks the fastest available: the batch kernel where a C compiler exists
and the model does not depend on ``t`` (the kernel's clock restarts with each call), NumPy
otherwise, and says why.
"""

from __future__ import annotations

import getpass
import os
import tempfile
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..errors import CampaignError
from ..model.events import Event
from ..model.lowering import lower
from ..model.model import TIME, Model
from ..model.params import BoundParams
from ..numeric.numpy import ParametricRHS, parametric_rhs
from ..numeric.streams import normals
from ..simulation.integrators import get_stepper
from ..simulation.quaternion_norm import normalize_quaternions, quaternion_indices
from ..suggest import with_hint

__all__ = [
    "AbstractEngine", "KernelEngine", "LinearLaw", "NumpyEngine", "Segment", "kernel_cache",
    "select_engine",
]  # fmt: skip

Backend = Literal["auto", "c", "numpy"]


@dataclass(frozen=True, eq=False)
class LinearLaw:
    """The linear state feedback every sample of a closed-loop campaign runs under.

    At every stage of every step, ``u = clip(u0 - K (x - x_ref), lower, upper)`` with the
    sample's own ``u0`` (its row of the inputs); the sum ``K (x - x_ref)`` is taken over the
    states in order, as the batch kernel takes it, so a sample's numbers never depend on its
    batch. A sample whose raw input left the bounds at any stage is flagged ``clipped``.

    Attributes
    ----------
    K : ndarray, shape (m, n)
    x_ref : ndarray, shape (n,)
    lower, upper : ndarray, shape (m,)
        The saturation (``-inf``, ``inf`` where an input is unbounded).
    """

    K: np.ndarray
    x_ref: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def soa(self, X: np.ndarray, U0: np.ndarray, clipped: np.ndarray) -> np.ndarray:
        """The inputs (m, N) at the states ``X`` (n, N), structure of arrays; ``clipped`` (N,)
        is or-ed with the samples whose raw input was outside the bounds."""
        U = np.empty_like(U0)
        for j in range(U0.shape[0]):
            dot = np.zeros(X.shape[1])
            for l in range(X.shape[0]):  # noqa: E741 (the kernel's name for the state index)
                dot = dot + self.K[j, l] * (X[l] - self.x_ref[l])
            raw = U0[j] - dot
            clipped |= (raw < self.lower[j]) | (raw > self.upper[j])
            U[j] = np.clip(raw, self.lower[j], self.upper[j])
        return U

    def at(self, X: np.ndarray, U0: np.ndarray) -> np.ndarray:
        """The inputs (..., m) at the states ``X`` (..., n), rows broadcast against ``U0``
        (..., m): what :meth:`soa` computes, for the event function and its interpolant."""
        X = np.asarray(X, dtype=float)
        lead, m = X.shape[:-1], U0.shape[-1]
        rows = np.broadcast_to(U0, (*lead, m)).reshape(-1, m)
        U = self.soa(X.reshape(-1, X.shape[-1]).T, rows.T, np.zeros(len(rows), dtype=bool))
        return U.T.reshape(*lead, m)


@dataclass(frozen=True, eq=False)
class Segment:
    """What an engine returns for a segment of steps.

    Attributes
    ----------
    states : ndarray, shape (S, N, n)
        The states at the segment's grid points, its start included (``S = steps + 1``), or
        only its last state (``S = 1``) when no path was asked for.
    diverged : ndarray of bool, shape (N,)
        Trajectories that became non-finite (frozen at NaN).
    singular : ndarray of bool, shape (N,)
        Trajectories that reached a declared singularity (frozen at NaN from that grid
        point); never also ``diverged``.
    clipped : ndarray of bool, shape (N,)
        Trajectories whose feedback (a :class:`LinearLaw`) was clipped at some stage; all
        False without one.
    """

    states: np.ndarray
    diverged: np.ndarray
    singular: np.ndarray
    clipped: np.ndarray


class AbstractEngine(ABC):
    """Advances N trajectories with per-trajectory constant inputs and parameters by RK4.

    A subclass sets ``name`` (``"batch-c"`` or ``"numpy"``) and ``description`` and
    implements :meth:`advance`.
    """

    name: str
    description: str
    model: Model
    rhs: ParametricRHS
    #: Whether :meth:`run_to_event` runs a batch to a terminal event in one call.
    events_in_kernel: bool = False

    def run_to_event(
        self, x: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float, n_steps: int,
        event: Event, law: LinearLaw | None = None, offsets: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """``(t_end, x_end, status, clipped)`` of every trajectory run to ``event``
        (``events_in_kernel``); ``offsets`` as for :meth:`advance`, ``(N, n_steps, m)``.

        The statuses are those of :data:`symdyn.montecarlo.propagate.STATUS`, ``rejected``
        excepted (the caller leaves such rows out).
        """
        raise CampaignError(f"the {self.name} engine does not run to events in one call")

    @abstractmethod
    def advance(
        self, x: np.ndarray, u: np.ndarray, p: np.ndarray, t0: float, dt: float, steps: int,
        path: bool, law: LinearLaw | None = None, offsets: np.ndarray | None = None,
    ) -> Segment:  # fmt: skip
        """Advance ``x`` (N, n) from ``t0`` by ``steps`` steps of ``dt``.

        ``u`` (N, m) and ``p`` (N, np) are held over the whole segment (with ``law``, ``u`` is
        each sample's ``u0`` of the feedback); ``path`` asks for every state of the segment
        instead of the last one only. ``offsets`` (N, steps, m), only with ``law``: added to
        ``u0`` over each step (noise, :mod:`symdyn.montecarlo.noise`).
        """

    @abstractmethod
    def normals(self, key: tuple[int, int], samples: np.ndarray, steps: int) -> np.ndarray:
        """The standard normal draws of a noise source (:func:`symdyn.numeric.streams.normals`,
        the same bits in every engine)."""


class NumpyEngine(AbstractEngine):
    """RK4 on NumPy arrays, structure of arrays, with :func:`~symdyn.numeric.parametric_rhs`."""

    name = "numpy"

    def __init__(self, model: Model) -> None:
        self.model = model
        self.rhs = parametric_rhs(model)
        self.description = "NumPy RK4 (vectorised over the batch)"
        self._rk4 = get_stepper("rk4")
        lowered = lower(model)  # the guards the batch kernel prints, as NumPy code
        self._guards = (
            lowered.function(lowered.guards, "numpy", "xup") if model.singularities else None
        )
        self._tolerances = [s.tolerance for s in model.singularities]
        self._quaternions = quaternion_indices(model)  # normalised after every step

    def normals(self, key: tuple[int, int], samples: np.ndarray, steps: int) -> np.ndarray:
        return normals(key, samples, steps)

    def advance(
        self, x: np.ndarray, u: np.ndarray, p: np.ndarray, t0: float, dt: float, steps: int,
        path: bool, law: LinearLaw | None = None, offsets: np.ndarray | None = None,
    ) -> Segment:  # fmt: skip
        X = np.ascontiguousarray(x.T)
        U0 = U = np.ascontiguousarray(u.T)
        P = np.ascontiguousarray(p.T)
        N = X.shape[1]
        # structure of arrays, handed out as an (S, N, n) view (columns stay contiguous)
        out = np.empty((X.shape[0], steps + 1 if path else 1, N))
        bad = ~np.isfinite(X).all(axis=0)
        singular = np.zeros(N, dtype=bool)
        clipped = np.zeros(N, dtype=bool)
        scratch = np.zeros(N, dtype=bool)  # the guards' inputs: at grid states, not stages
        soa = self.rhs.soa

        def f(t: float, state: np.ndarray) -> np.ndarray:
            return soa(t, state, U if law is None else law.soa(state, U0, clipped), P)

        def step_u0(k: int) -> np.ndarray:  # the feedback's u0 over step k (kernel: offset_block)
            return U if offsets is None else U + np.ascontiguousarray(offsets[:, k].T)

        with np.errstate(all="ignore"):
            U0 = step_u0(0) if steps else U
            self._singular(X, U if law is None else law.soa(X, U0, scratch), P, bad, singular)
            if path:
                out[:, 0] = X
            for k in range(steps):
                U0 = step_u0(k)
                # the grid time as simulate() forms it, k dt, not an accumulated sum
                X, _ = self._rk4.step(f, t0 + k * dt, X, dt)
                if self._quaternions:
                    normalize_quaternions(X, self._quaternions, axis=0)
                bad |= ~np.isfinite(X).all(axis=0)
                X[:, bad] = np.nan
                self._singular(X, U if law is None else law.soa(X, U0, scratch), P, bad, singular)
                if path:
                    out[:, k + 1] = X
        if not path:
            out[:, 0] = X
        return Segment(states=out.transpose(1, 2, 0), diverged=bad & ~singular, singular=singular,
                       clipped=clipped)  # fmt: skip

    def _singular(
        self, X: np.ndarray, U: np.ndarray, P: np.ndarray, bad: np.ndarray, singular: np.ndarray
    ) -> None:
        """Flag, and freeze at NaN, the live columns of ``X`` at a declared singularity."""
        if self._guards is None:
            return
        hit = np.zeros(X.shape[1], dtype=bool)
        for value, tolerance in zip(self._guards(*X, *U, *P), self._tolerances):
            hit |= np.abs(np.asarray(value, dtype=float)) < tolerance
        hit &= ~bad
        if hit.any():
            singular |= hit
            bad |= hit  # frozen like a diverged trajectory; told apart by `singular`
            X[:, hit] = np.nan


class KernelEngine(AbstractEngine):
    """The compiled batch kernel (:class:`~symdyn.compiled.batch.BatchKernel`, fast build)."""

    name = "batch-c"

    def __init__(
        self,
        model: Model,
        n_threads: int = 1,
        params: BoundParams | None = None,
        events_in_kernel: bool = True,
    ) -> None:
        from ..compiled.batch import BatchKernel

        if TIME in model.f.free_symbols:
            raise CampaignError(
                f"model {model.name!r} depends on t; the batch kernel restarts its clock at "
                "every call: use the numpy backend"
            )
        self.model = model
        self.rhs = parametric_rhs(model)
        # params (the caller's bound defaults) are the kernel's recorded defaults
        self.kernel = BatchKernel.build(model, params, cache=kernel_cache())
        self.n_threads = n_threads
        # False: the events are located between 32-step segments, in NumPy (the old path)
        self.events_in_kernel = bool(events_in_kernel) and bool(model.events)
        self.description = f"C batch kernel, RK4 ({' '.join(self.kernel.flags)})"

    def _feedback(self, u: np.ndarray, law: LinearLaw | None) -> tuple[Any, Any]:
        """The kernel's ``feedback`` and ``bounds`` for constant inputs or ``law``. Constant
        inputs are the feedback with zero gain, ``u = u0 - 0 (x - x)``: exactly ``u0`` at every
        stage, without a table of ``n_steps`` rows per trajectory."""
        m, n = u.shape[1], self.model.n_states
        if law is not None:
            return (u, law.K, law.x_ref), (law.lower, law.upper)
        return ((u, np.zeros((m, n)), np.zeros(n)) if m else None), False

    def normals(self, key: tuple[int, int], samples: np.ndarray, steps: int) -> np.ndarray:
        from ..compiled.batch_normals import kernel_normals

        return kernel_normals(self.kernel, key, samples, steps, n_threads=self.n_threads)

    def run_to_event(
        self, x: np.ndarray, u: np.ndarray, p: np.ndarray, dt: float, n_steps: int,
        event: Event, law: LinearLaw | None = None, offsets: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """One call of the kernel to ``event``: ``(t_end, x_end, status, clipped)`` (see the
        base class)."""
        feedback, bounds = self._feedback(u, law)
        result = self.kernel.run_to_event(
            x, p, event=event.name, dt=dt, n_steps=n_steps, feedback=feedback, bounds=bounds,
            n_threads=self.n_threads, allow_unstable=True, u_table=offsets,
        )  # fmt: skip
        return result.t_end, result.x_end, result.status, result.clipped

    def advance(
        self, x: np.ndarray, u: np.ndarray, p: np.ndarray, t0: float, dt: float, steps: int,
        path: bool, law: LinearLaw | None = None, offsets: np.ndarray | None = None,
    ) -> Segment:  # fmt: skip
        N, m = u.shape
        if law is None:  # constant inputs: a table (its rows are views of u, no copies)
            inputs: dict[str, Any] = {"u_table": np.broadcast_to(u[:, None, :], (N, steps, m))
                                      if m else None, "bounds": False}  # fmt: skip
        else:
            feedback, bounds = self._feedback(u, law)
            inputs = {"feedback": feedback, "bounds": bounds, "u_table": offsets}
        # allow_unstable: a campaign checks dt once, at its nominal (montecarlo.preflight),
        # not at the start of every segment of every chunk
        result = self.kernel.run(
            x, p, dt=dt, n_steps=steps, every=1 if path else None, n_threads=self.n_threads,
            views=True, allow_unstable=True, **inputs,
        )  # fmt: skip
        if path:
            assert result.samples is not None  # every=1 records them
            states = result.samples
        else:
            states = result.final[None]
        clipped = result.clipped if law is not None else np.zeros(len(x), dtype=bool)
        return Segment(states=states, diverged=result.diverged, singular=result.singular,
                       clipped=clipped)  # fmt: skip


def kernel_cache() -> Path:
    """Where campaigns keep compiled kernels: ``$SYMDYN_KERNEL_CACHE``, else a folder of the
    system's temporary directory (one per user). Every worker process of a campaign loads the
    same library from it instead of compiling its own."""
    folder = os.environ.get("SYMDYN_KERNEL_CACHE")
    if folder:
        return Path(folder)
    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no login name in some containers
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"symdyn-kernels-{user}"


def select_engine(
    model: Model,
    backend: Backend = "auto",
    n_threads: int = 1,
    params: BoundParams | None = None,
) -> AbstractEngine:
    """The engine a campaign runs on: ``"c"``, ``"numpy"``, or ``"auto"``, the fastest available.

    ``"auto"`` takes the batch kernel where a C compiler is found and the model does not
    depend on ``t``, and NumPy otherwise; the engine's ``description`` (and, for a fallback,
    ``fallback_reason``) say which and why. ``params`` (from :meth:`symdyn.Model.bind`, the
    defaults when None) are the defaults the batch kernel records; every run passes its own.

    Raises
    ------
    CampaignError
        An unknown backend, or ``"c"`` where the kernel cannot be built.
    """
    if backend not in ("auto", "c", "numpy"):
        message = f"backend must be 'auto', 'c' or 'numpy', not {backend!r}"
        raise CampaignError(with_hint(message, str(backend), ("auto", "c", "numpy")))
    if backend == "numpy":
        return NumpyEngine(model)
    from ..compiled.compile import CompileError, CompilerNotFoundError

    try:
        return KernelEngine(model, n_threads=n_threads, params=params)
    except (CompilerNotFoundError, CompileError, CampaignError) as exc:
        if backend == "c":
            raise CampaignError(f"the batch kernel is not available: {exc}") from None
        engine = NumpyEngine(model)
        engine.description += f" (no batch kernel: {exc})"
        return engine
