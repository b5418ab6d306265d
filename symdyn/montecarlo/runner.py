"""Running a campaign: N samples in chunks, on any executor, resumable, bit-reproducible.

:func:`run_campaign` cuts the samples ``0 .. n-1`` into chunks of ``chunk`` consecutive
samples, computes each chunk (:func:`run_chunk`: draw the chunk's samples from the spec,
propagate them, collect the columns) in this process, on local worker processes or on any
``concurrent.futures``-style executor (Dask distributed's included, see
:mod:`symdyn.montecarlo.scaleout`), and writes each finished chunk atomically into the output
folder (:mod:`symdyn.montecarlo.storage`) as soon as it arrives, whatever the order. The folder
is checked before any work (:mod:`symdyn.montecarlo.folder`: ``force`` deletes only a symdyn
campaign, never a folder of other files).

Reproducibility: a sample's dispersed values are a pure function of the spec's seed, its index
and the quantity's name (:mod:`symdyn.montecarlo.seeds`), and its trajectory depends only on
them (:mod:`symdyn.montecarlo.engines`); so the table is the same, bit for bit, for every
chunk size, number of workers and order of execution, and a resumed run equals an
uninterrupted one. Only the backend changes the bits (the batch kernel and NumPy agree to
rounding, not exactly): a resumed run keeps the backend the manifest records.

Interruption: Ctrl-C (SIGINT) stops the run after cancelling the pending chunks; finished
chunks are on disk, a chunk being written is either complete or absent, and
:class:`~symdyn.errors.CampaignInterrupted` says how many are done. ``resume=True`` computes
the missing chunks only.
"""

from __future__ import annotations

import itertools
import json
import multiprocessing
import signal
import sys
import time
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from ..checks import count
from ..codegen.header import model_hash
from ..errors import CampaignError, CampaignInterrupted
from ..model.constraints import check_param_rows
from ..model.model import Model
from ..model.params import BoundParams
from ..model.registry import load_model
from ..simulation.simulate import time_grid
from .engines import AbstractEngine, Backend, select_engine
from .folder import new_manifest, prepare_folder, resumed_settings
from .propagate import propagate
from .spec import Spec, load_spec
from .storage import (
    finished_chunks,
    remove_campaign,
    remove_temporaries,
    write_chunk,
    write_manifest,
)

__all__ = ["CampaignRun", "ChunkTask", "model_fingerprint", "run_campaign", "run_chunk"]

#: The default number of samples per chunk (a multiple of the kernel's block of 32).
DEFAULT_CHUNK = 4096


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
    """

    model_source: str | None
    model_options: dict[str, Any]
    spec: dict[str, Any]
    backend: str
    index: int
    start: int
    stop: int
    n_threads: int = 1

    @property
    def key(self) -> str:
        """What identifies the model, spec and backend of the task (the cache key)."""
        return json.dumps([self.model_source, self.model_options, self.spec, self.backend,
                           self.n_threads], sort_keys=True, default=repr)  # fmt: skip


@dataclass(eq=False)
class _Context:
    """What a process builds once per campaign: model, spec, engine, nominal point."""

    model: Model
    spec: Spec
    engine: AbstractEngine
    x0: np.ndarray
    u0: np.ndarray
    p0: np.ndarray


# Per process: campaigns' contexts by ChunkTask.key (a worker serves many chunks of one run).
_CONTEXTS: dict[str, _Context] = {}


def _context(task: ChunkTask, model: Model | None = None) -> _Context:
    ctx = _CONTEXTS.get(task.key)
    if ctx is None:
        if model is None:
            if task.model_source is None:
                raise CampaignError("a model built in Python runs in this process only")
            model = load_model(task.model_source, **task.model_options)
        spec = load_spec(task.spec)
        backend: Backend = "c" if task.backend == "batch-c" else "numpy"
        params = model.bind()  # the defaults, checked once per process
        engine = select_engine(model, backend, n_threads=task.n_threads, params=params)
        x0, u0 = spec.nominal(model, params)
        ctx = _Context(model, spec, engine, x0, u0, params.array.copy())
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
    return _compute(ctx, task)


def _compute(ctx: _Context, task: ChunkTask) -> dict[str, np.ndarray]:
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
    _, n_steps = time_grid(spec.t_final, spec.dt)
    event = model.event(spec.event) if spec.event else None
    outcome = propagate(ctx.engine, x0, u, p, dt=spec.dt, n_steps=n_steps, event=event,
                        rejected=rejected if refused else None)  # fmt: skip
    columns: dict[str, np.ndarray] = {
        "index": np.arange(task.start, task.stop, dtype=np.int64),
        "status": outcome.status,
        "t_end": outcome.t_end,
    }
    for j, name in enumerate(model.state_names):
        columns[name] = np.ascontiguousarray(outcome.x_end[:, j])
    columns.update(samples)
    return columns


def model_fingerprint(model: Model, params: BoundParams | None = None) -> str:
    """A hash of what determines a model's numbers: names, f, defaults, options, bounds, events.

    :func:`symdyn.codegen.header.model_hash` (the hash of generated files' headers) for the
    target ``"montecarlo"`` at the default parameters (``params``: the model's ``bind()`` of
    them, when the caller has it), with the input bounds and the events.
    """
    bounds = repr([(i.name, str(i.lower), str(i.upper)) for i in model.inputs])
    events = repr([(e.name, sp.srepr(e.expr), e.direction) for e in model.events])
    values = dict(model.bind(params).values)
    return model_hash(model, "montecarlo", values, extra=(bounds, events))


@dataclass(frozen=True)
class CampaignRun:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    out : pathlib.Path
    n, chunk, n_chunks : int
    computed : int
        Chunks computed by this call (the others were on disk already).
    backend : str
        ``"batch-c"`` or ``"numpy"``; ``backend_description`` says more (and why NumPy).
    wall_time : float
        Seconds of this call.
    """

    out: Path
    n: int
    chunk: int
    n_chunks: int
    computed: int
    backend: str
    backend_description: str
    wall_time: float
    samples_computed: int = field(default=0)

    @property
    def samples_per_second(self) -> float:
        """Samples computed by this call per second of it."""
        return self.samples_computed / self.wall_time if self.wall_time > 0 else float("nan")


def _ignore_sigint() -> None:
    # Workers leave Ctrl-C to the parent, which cancels and stops them.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _checked_arguments(
    model: Model, spec: Spec, n: int, chunk: int | None, workers: int, max_pending: int,
    executor: Executor | None, params: BoundParams,
) -> tuple[int, int | None, int, int]:  # fmt: skip
    """``n``, ``chunk``, ``workers`` and ``max_pending`` checked; the spec and the executor
    checked against the model (all before any work)."""
    n = count(n, "n", error=CampaignError)
    workers = count(workers, "workers", error=CampaignError)
    max_pending = count(max_pending, "max_pending", error=CampaignError)
    if chunk is not None:
        chunk = count(chunk, "chunk", error=CampaignError)
    if not isinstance(spec, Spec):
        raise CampaignError(f"spec must be a Spec (see load_spec), not {type(spec).__name__}")
    spec.validate(model, params)
    time_grid(spec.t_final, spec.dt)
    if executor is not None and model.source is None:
        raise CampaignError(
            f"model {model.name!r} was built in Python: workers cannot rebuild it; load it "
            "from a model file (symdyn.load_model(path)) or run without an executor"
        )
    return n, chunk, workers, max_pending


@dataclass(eq=False)
class _Writer:
    """Writes each chunk as it arrives (:func:`write_chunk`), counts it, moves the bar."""

    out: Path
    bar: Any
    on_chunk: Callable[[int], None] | None
    computed: int = 0
    samples_computed: int = 0

    def __call__(self, i: int, columns: Mapping[str, np.ndarray]) -> None:
        write_chunk(self.out, i, columns)
        self.computed += 1
        self.samples_computed += len(columns["index"])
        self.bar.update(len(columns["index"]))
        if self.on_chunk is not None:
            self.on_chunk(i)


def _submit_all(
    pool: Executor,
    todo: list[int],
    task: Callable[[int], ChunkTask],
    window: int,
    finish: _Writer,
    futures: dict[Future[dict[str, np.ndarray]], int],
) -> None:
    """Run the chunks ``todo`` on ``pool``, at most ``window`` in flight, each written as it
    finishes; ``futures`` holds those in flight (for the caller to cancel on Ctrl-C)."""
    # A bounded window of chunks in flight: memory stays independent of n (a finished
    # future holds its chunk until it is written and dropped), and Ctrl-C has little
    # to cancel.
    queue = iter(todo)
    for i in itertools.islice(queue, window):
        futures[pool.submit(run_chunk, task(i))] = i
    while futures:
        done_now, _ = wait(futures, return_when=FIRST_COMPLETED)
        for fut in done_now:
            finish(futures.pop(fut), fut.result())
            for j in itertools.islice(queue, 1):
                futures[pool.submit(run_chunk, task(j))] = j
        del done_now, fut


def _compute_chunks(
    model: Model, spec: Spec, engine: AbstractEngine, params: BoundParams, out: Path,
    todo: list[int], task: Callable[[int], ChunkTask], n_chunks: int, finish: _Writer, *,
    workers: int, executor: Executor | None, max_pending: int,
) -> None:  # fmt: skip
    """Compute and write the chunks ``todo``: here, on ``workers`` local processes, or on
    ``executor``; on Ctrl-C cancel the rest and raise :class:`CampaignInterrupted`."""
    owned: ProcessPoolExecutor | None = None
    futures: dict[Future[dict[str, np.ndarray]], int] = {}
    try:
        if executor is None and workers == 1:
            ctx = _Context(model, spec, engine, *spec.nominal(model, params),
                           params.array.copy())  # fmt: skip
            for i in todo:
                finish(i, _compute(ctx, task(i)))
        else:
            if executor is None:
                owned = ProcessPoolExecutor(max_workers=workers,
                                            mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_ignore_sigint)  # fmt: skip
            pool = executor or owned
            assert pool is not None
            window = 2 * workers if executor is None else max_pending
            _submit_all(pool, todo, task, window, finish, futures)
    except KeyboardInterrupt:
        for fut in futures:
            fut.cancel()
        if owned is not None:
            _stop_pool(owned)
        finish.bar.close()
        remove_temporaries(out)
        have = len(finished_chunks(out, n_chunks))
        raise CampaignInterrupted(
            f"interrupted: {have} of {n_chunks} chunks are in {out}; finish with --resume",
            done=have,
            total=n_chunks,
        ) from None
    finally:
        finish.bar.close()
        if owned is not None:
            owned.shutdown(wait=True, cancel_futures=True)


def run_campaign(
    model: Model,
    spec: Spec,
    n: int,
    out: Path | str,
    *,
    chunk: int | None = None,
    workers: int = 1,
    executor: Executor | None = None,
    backend: Backend = "auto",
    resume: bool = False,
    force: bool = False,
    progress: bool | None = None,
    on_chunk: Callable[[int], None] | None = None,
    max_pending: int = 16,
) -> CampaignRun:
    """Run ``n`` samples of a dispersion campaign into the folder ``out``.

    Parameters
    ----------
    model : Model
    spec : Spec
        The dispersion and simulation settings (:func:`~symdyn.montecarlo.spec.load_spec`).
    n : int
        Number of samples, >= 1.
    out : path
        The output folder (created). It must be empty or not exist, unless it holds a
        campaign and ``resume`` (finish it) or ``force`` (delete its manifest and chunks and
        start again) is given.
    chunk : int, optional
        Samples per chunk (default 4096, or the manifest's when resuming).
    workers : int
        Local worker processes when no ``executor`` is given; 1 runs in this process.
    executor : concurrent.futures.Executor, optional
        Where chunks run (e.g. :func:`~symdyn.montecarlo.scaleout.dask_executor`); not shut
        down here. The model must come from a file (``Model.source``) for workers to rebuild it.
    backend : {"auto", "c", "numpy"}
        The engine; ``"auto"`` takes the batch kernel where it can be built. A resumed run
        keeps the backend of its manifest.
    resume, force : bool
        ``force`` replaces only symdyn's own outputs: a folder that is not empty and holds
        no symdyn manifest is refused (nothing in it is deleted); in a campaign's folder
        only the manifest and the chunk files are deleted, other files are kept.
    progress : bool, optional
        Show a progress bar; default: only on a terminal.
    on_chunk : callable, optional
        Called with each chunk's number after it is written (for tests and logging).
    max_pending : int
        Chunks submitted to an ``executor`` and not yet written, at most (local pools keep
        twice their workers busy): what bounds the memory of a distributed run.

    Returns
    -------
    CampaignRun

    Raises
    ------
    CampaignError
        Bad ``n``, ``chunk``, ``workers``, an unusable output folder (before any work), or a
        resume that does not match the manifest.
    DispersionError
        A spec that does not fit the model.
    CampaignInterrupted
        On Ctrl-C, after the finished chunks are safely written.
    """
    started = time.perf_counter()
    params = model.bind()  # the defaults, checked once per call (the samples: by rows)
    n, chunk, workers, max_pending = _checked_arguments(
        model, spec, n, chunk, workers, max_pending, executor, params
    )
    out = Path(out)
    resuming = prepare_folder(out, resume, force)
    fingerprint = model_fingerprint(model, params)
    if resuming:
        chunk, engine_backend = resumed_settings(out, fingerprint, spec, n, chunk, backend)
    else:
        if force:
            remove_campaign(out)
            (out / "chunks").mkdir(parents=True, exist_ok=True)
        chunk = min(chunk or DEFAULT_CHUNK, n)
        engine_backend = backend
    n_chunks = -(-n // chunk)
    # One kernel thread per process: OpenMP's barriers cost more than they give on the short
    # segments of event detection (and on busy cores); parallelism comes from processes.
    n_threads = 1
    engine = select_engine(model, engine_backend, n_threads=n_threads, params=params)
    if not resuming:
        write_manifest(out, new_manifest(model, spec, n, chunk, engine, fingerprint))
    remove_temporaries(out)
    done = set(finished_chunks(out, n_chunks))
    todo = [i for i in range(n_chunks) if i not in done]

    def task(i: int) -> ChunkTask:
        return ChunkTask(model_source=model.source, model_options=dict(model.options),
                         spec=spec.to_dict(), backend=engine.name, index=i, start=i * chunk,
                         stop=min(n, (i + 1) * chunk), n_threads=n_threads)  # fmt: skip

    from tqdm import tqdm  # the text bar on stderr (tqdm.auto wants ipywidgets in Jupyter)

    bar = tqdm(total=n, initial=sum(min(chunk, n - i * chunk) for i in done), unit="sample",
               disable=None if progress is None else not progress, file=sys.stderr,
               desc=f"{model.name} [{engine.name}]", dynamic_ncols=True)  # fmt: skip
    finish = _Writer(out, bar, on_chunk)
    _compute_chunks(model, spec, engine, params, out, todo, task, n_chunks, finish,
                    workers=workers, executor=executor, max_pending=max_pending)  # fmt: skip
    return CampaignRun(
        out=out,
        n=n,
        chunk=chunk,
        n_chunks=n_chunks,
        computed=finish.computed,
        backend=engine.name,
        backend_description=engine.description,
        wall_time=time.perf_counter() - started,
        samples_computed=finish.samples_computed,
    )


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a local pool's workers now (their running chunks are lost, never written)."""
    # concurrent.futures has no public way to stop running tasks; its workers are processes
    for process in list(getattr(pool, "_processes", {}).values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
