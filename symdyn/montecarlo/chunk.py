"""One chunk of a campaign: what a worker needs to compute it, and the computation.

A :class:`ChunkTask` is picklable: a worker process (local or Dask's) rebuilds the model from
its file, the spec from its dict and the engine once per campaign (:func:`_context`, kept per
process), and :func:`run_chunk` draws the chunk's samples, propagates them and returns its
columns. :mod:`symdyn.montecarlo.runner` cuts a campaign into such tasks.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ..errors import CampaignError
from ..model.constraints import check_param_rows
from ..model.lowering import numeric_function
from ..model.model import Model
from ..model.params import BoundParams
from ..model.registry import load_model
from ..simulation.simulate import time_grid
from .closed_loop import closed_loop
from .control import campaign_law
from .engines import AbstractEngine, Backend, LinearLaw, select_engine
from .filter_updates import FilterUpdates, filter_updates
from .propagate import propagate
from .spec import Spec, load_spec

__all__ = ["ChunkContext", "ChunkTask", "bounds_check", "compute_chunk", "run_chunk"]


@dataclass(frozen=True)
class ChunkTask:
    """One chunk's work, picklable: what a worker needs to rebuild the model and compute it.

    Attributes
    ----------
    model_source : str or None
        The model's file (``Model.source``), rebuilt with ``model_options`` in a worker; None
        for a model built in Python, which only this process can run.
    model_options : dict
    spec : dict
        :meth:`Spec.to_dict` of the spec.
    backend : str
        ``"batch-c"`` or ``"numpy"``.
    index, start, stop : int
        The chunk's number and its samples ``start .. stop-1``.
    n_threads : int
        Threads of the batch kernel in this task.
    closed_loop : dict or None
        The spec as given (its ``to_dict``) when the campaign runs on its closed-loop model
        (:mod:`symdyn.montecarlo.closed_loop`): the worker builds that model from the
        vehicle's, and runs ``spec``, the closed-loop spec, on it.
    """

    model_source: str | None
    model_options: dict[str, Any]
    spec: dict[str, Any]
    backend: str
    index: int
    start: int
    stop: int
    n_threads: int = 1
    closed_loop: dict[str, Any] | None = None

    @property
    def key(self) -> str:
        """What identifies the model, spec and backend of the task (the cache key)."""
        return json.dumps([self.model_source, self.model_options, self.spec, self.backend,
                           self.n_threads, self.closed_loop], sort_keys=True,
                          default=repr)  # fmt: skip


@dataclass(eq=False)
class ChunkContext:
    """What a process builds once per campaign: model, spec, engine, nominal point."""

    model: Model
    spec: Spec
    engine: AbstractEngine
    x0: np.ndarray
    u0: np.ndarray
    p0: np.ndarray
    outside_bounds: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    law: LinearLaw | None = None
    updates: FilterUpdates | None = None

    @classmethod
    def build(
        cls, model: Model, spec: Spec, engine: AbstractEngine, params: BoundParams
    ) -> ChunkContext:
        """The context of a campaign at its nominal parameters ``params`` (bound): the nominal
        point, the bounds check and, under ``[control]``, the feedback (designed here). With
        ``[noise]`` and no ``[control]``, the law is the zero gain: ``u0`` plus the noise,
        clipped to the input bounds, the same code in both engines. With ``[simulation]
        updates``, the filter's update maps (:mod:`symdyn.montecarlo.filter_updates`)."""
        x0, u0 = spec.nominal(model, params)
        law, u0 = campaign_law(model, spec.control, spec.noise, params, u0)
        return cls(model, spec, engine, x0, u0, params.array.copy(), bounds_check(model, spec),
                   law, filter_updates(model, spec.updates))  # fmt: skip


# Per process: campaigns' contexts by ChunkTask.key (a worker serves many chunks of one run).
_CONTEXTS: dict[str, ChunkContext] = {}


def _context(task: ChunkTask, model: Model | None = None) -> ChunkContext:
    ctx = _CONTEXTS.get(task.key)
    if ctx is None:
        if model is None:
            if task.model_source is None:
                raise CampaignError("a model built in Python runs in this process only")
            model = load_model(task.model_source, **task.model_options)
            if task.closed_loop is not None:
                model = closed_loop(model, load_spec(task.closed_loop), model.bind())[0]
        spec = load_spec(task.spec)
        backend: Backend = "c" if task.backend == "batch-c" else "numpy"
        params = model.bind()  # the defaults, checked once per process
        engine = select_engine(model, backend, n_threads=task.n_threads, params=params)
        ctx = ChunkContext.build(model, spec, engine, params)  # once per process
        _CONTEXTS.clear()  # one campaign at a time: compiled kernels are not kept forever
        _CONTEXTS[task.key] = ctx
    return ctx


def run_chunk(task: ChunkTask) -> dict[str, np.ndarray]:
    """Compute one chunk: its samples' dispersed values and outcomes, as columns.

    Returns
    -------
    dict of str to ndarray, each shape (stop - start,)
        ``index``, ``status``, ``t_end``, the end state by state name, and the dispersed
        quantities by target name.
    """
    ctx = _context(task)
    return compute_chunk(ctx, task)


def compute_chunk(ctx: ChunkContext, task: ChunkTask) -> dict[str, np.ndarray]:
    model, spec = ctx.model, ctx.spec
    N = task.stop - task.start
    samples = spec.dispersion.sample(task.start, task.stop)
    x0 = np.tile(ctx.x0, (N, 1))
    u = np.tile(ctx.u0, (N, 1))
    p = np.tile(ctx.p0, (N, 1))
    places = {"x0": (x0, model.state_names), "inputs": (u, model.input_names),
              "params": (p, model.param_names)}  # fmt: skip
    for target, values in samples.items():
        section, _, name = target.partition(".")
        array, names = places[section]
        array[:, names.index(name)] = values
    refused = check_param_rows(model, p.T, collect=True)
    rejected = np.zeros(N, dtype=bool)
    rejected[list(refused)] = True
    if ctx.outside_bounds is not None:
        rejected |= ctx.outside_bounds(u, p)
    _, n_steps = time_grid(spec.t_final, spec.dt)
    event = model.event(spec.event) if spec.event else None
    offsets = None
    if spec.noise is not None:
        indices = np.arange(task.start, task.stop)
        offsets = spec.noise.offsets(ctx.engine, spec.dispersion.seed, indices, n_steps, spec.dt,
                                     model)  # fmt: skip
    outcome = propagate(ctx.engine, x0, u, p, dt=spec.dt, n_steps=n_steps, event=event,
                        rejected=rejected if rejected.any() else None, law=ctx.law,
                        offsets=offsets, updates=ctx.updates)  # fmt: skip
    columns: dict[str, np.ndarray] = {
        "index": np.arange(task.start, task.stop, dtype=np.int64),
        "status": outcome.status,
        "t_end": outcome.t_end,
    }
    for j, name in enumerate(model.state_names):
        columns[name] = np.ascontiguousarray(outcome.x_end[:, j])
    if outcome.clipped is not None:
        columns["clipped"] = outcome.clipped.astype(np.int8)
    columns.update(samples)
    return columns


def bounds_check(model: Model, spec: Spec) -> Callable[[np.ndarray, np.ndarray], np.ndarray] | None:
    """The samples whose inputs leave their bounds at the sample's own parameters, or None.

    :meth:`Dispersion.validate <symdyn.montecarlo.dispersion.Dispersion.validate>` checks the
    inputs' distributions against the bounds at the default parameters, before any work. A
    bound that is an expression of a dispersed parameter (a thruster's ``T_max``) moves with
    each sample, so a sample's constant input can leave it: such a sample is not physical (a
    one-sided thruster cannot push back, a rotor cannot exceed its maximum) and is
    ``rejected`` like one whose parameters break the model's constraints, never integrated
    with an input beyond its actuator. Returns None when no bound can move (the check
    before the run covers everything), so most campaigns pay nothing.

    The returned function takes ``u`` (N, m) and ``p`` (N, np) and returns (N,) bool.
    """
    dispersed = {name.partition(".")[2] for name in spec.dispersion.targets
                 if name.startswith("params.")}  # fmt: skip
    checks: list[tuple[int, int, sp.Expr]] = []  # (input column, -1 lower / +1 upper, bound)
    for j, var in enumerate(model.inputs):
        for side, bound in ((-1, var.lower), (1, var.upper)):
            expr = None if bound is None else sp.sympify(bound)
            if expr is not None and {s.name for s in expr.free_symbols} & dispersed:
                checks.append((j, side, expr))
    if not checks:
        return None
    symbols = [sp.Symbol(name) for name in model.param_names]
    values = numeric_function(symbols, [expr for _, _, expr in checks])

    def outside(u: np.ndarray, p: np.ndarray) -> np.ndarray:
        bad = np.zeros(u.shape[0], dtype=bool)
        for (j, side, _), bound in zip(checks, values(*p.T)):
            bad |= u[:, j] < bound if side < 0 else u[:, j] > bound
        return bad

    return outside
