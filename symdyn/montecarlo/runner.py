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

Interruption and faults (:mod:`symdyn.montecarlo.schedule`): Ctrl-C (SIGINT) or SIGTERM
stops the run after cancelling the pending chunks and stopping the workers (which also die
with this process if it is killed: :mod:`symdyn.montecarlo.workers`); finished chunks are on
disk, a chunk being written is either complete or absent, and
:class:`~symdyn.errors.CampaignInterrupted` says how many are done. A chunk that cannot be
written (disk full, read-only folder) stops the run the same way with a
:class:`~symdyn.errors.CampaignWriteError`. ``resume=True`` verifies the chunks on disk
(:mod:`symdyn.montecarlo.integrity`), removes damaged ones, and computes the missing ones.

One writer at a time: the run holds the folder's lock (:mod:`symdyn.montecarlo.lock`).
Start-up does no work per chunk of ``n`` (the chunks to do are an iterator, the finished ones
are listed from the folder), and the memory a chunk needs is checked before any work
(:mod:`symdyn.montecarlo.memory`).
"""

from __future__ import annotations

import signal
import time
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp

from ..checks import count
from ..codegen.header import model_hash
from ..errors import CampaignError, CampaignInterrupted
from ..model.model import Model
from ..model.params import BoundParams
from ..progress import progress_bar
from ..simulation.simulate import time_grid
from .chunk import ChunkContext, ChunkTask, run_chunk
from .closed_loop import closed_loop, needs_closed_loop
from .engines import AbstractEngine, Backend, select_engine
from .folder import new_manifest, prepare_folder, resumed_settings
from .lock import campaign_lock
from .memory import check_chunk_memory
from .preflight import check_campaign_step
from .schedule import ChunkWriter, compute_chunks
from .spec import Spec
from .storage import (
    MANIFEST,
    chunk_files,
    read_manifest,
    remove_campaign,
    remove_chunk,
    remove_temporaries,
    verified_chunks,
    write_manifest,
)
from .workers import Terminated, sigterm_as_interrupt

__all__ = ["CampaignRun", "ChunkTask", "model_fingerprint", "run_campaign", "run_chunk"]

#: The default number of samples per chunk (a multiple of the kernel's block of 32).
DEFAULT_CHUNK = 4096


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
    if (executor is not None or workers > 1) and model.source is None:
        how = "without an executor" if executor is not None else "with workers=1"
        raise CampaignError(
            f"model {model.name!r} was built in Python: workers cannot rebuild it; load it "
            f"from a model file (symdyn.load_model(path)) or run {how}"
        )
    return n, chunk, workers, max_pending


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
    allow_unstable: bool = False,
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
        Show a progress bar (:func:`symdyn.progress.progress_bar`); default: only where
        somebody watches (a terminal or a Jupyter kernel, not CI).
    on_chunk : callable, optional
        Called with each chunk's number after it is written (for tests and logging).
    max_pending : int
        Chunks submitted to an ``executor`` and not yet written, at most (local pools keep
        twice their workers busy): what bounds the memory of a distributed run.
    allow_unstable : bool
        Run even when the spec's ``dt`` is outside RK4's stability region along the nominal
        trajectory (:func:`~symdyn.montecarlo.preflight.check_campaign_step`); by default
        such a campaign is refused before any work, with the largest stable ``dt``.

    Returns
    -------
    CampaignRun

    Raises
    ------
    CampaignError
        Bad ``n``, ``chunk``, ``workers``, an unusable output folder, a chunk size whose
        memory exceeds what is available (all before any work), or a resume that does not
        match the manifest.
    UnstableStepError
        The spec's ``dt`` is unstable for RK4 along the nominal trajectory (before any work;
        the message gives the largest stable ``dt``), unless ``allow_unstable``.
    CampaignLockedError
        Another live process is writing ``out`` (its lock names it).
    CampaignDataError
        Resuming a campaign whose manifest was edited or damaged.
    DispersionError
        A spec that does not fit the model.
    CampaignWriteError
        A chunk could not be written (disk full, read-only folder): the run stopped, the
        finished chunks are kept, ``resume`` continues.
    CampaignInterrupted
        On Ctrl-C or SIGTERM (its ``signum``), after the finished chunks are safely written.

    Warns
    -----
    UserWarning
        Resuming: for each damaged chunk removed to be computed again; taking over the stale
        lock of a run that no longer runs.
    """
    started = time.perf_counter()
    closed = None  # the spec as given, when it runs on a closed-loop model the workers rebuild
    if needs_closed_loop(spec):
        closed = spec.to_dict()
        model, spec = closed_loop(model, spec, model.bind())
    params = model.bind()  # the defaults, checked once per call (the samples: by rows)
    n, chunk, workers, max_pending = _checked_arguments(
        model, spec, n, chunk, workers, max_pending, executor, params
    )
    check_campaign_step(model, spec, params, allow_unstable=allow_unstable)
    out = Path(out)
    resuming = prepare_folder(out, resume, force)
    with campaign_lock(out), sigterm_as_interrupt():
        try:
            chunk, engine = _settle(model, spec, params, out, n, chunk, backend, resuming,
                                    workers=workers if executor is None else 0)  # fmt: skip
            if not resuming:
                if force:
                    remove_campaign(out)
                    (out / "chunks").mkdir(parents=True, exist_ok=True)
                write_manifest(out, new_manifest(model, spec, n, chunk, engine,
                                                 model_fingerprint(model, params)))  # fmt: skip
            manifest = read_manifest(out)
            remove_temporaries(out)
            done = _finished(out, manifest) if resuming else set()
            finish = _run_chunks(model, spec, params, engine, out, n, chunk, manifest["key"],
                                 done, progress=progress, on_chunk=on_chunk, workers=workers,
                                 executor=executor, max_pending=max_pending,
                                 closed=closed)  # fmt: skip
        except KeyboardInterrupt as exc:
            if isinstance(exc, CampaignInterrupted):
                raise
            raise _interrupted(out, exc, -(-n // (chunk or DEFAULT_CHUNK))) from None
    return CampaignRun(
        out=out,
        n=n,
        chunk=chunk,
        n_chunks=-(-n // chunk),
        computed=finish.computed,
        backend=engine.name,
        backend_description=engine.description,
        wall_time=time.perf_counter() - started,
        samples_computed=finish.samples_computed,
    )


def _settle(
    model: Model, spec: Spec, params: BoundParams, out: Path, n: int, chunk: int | None,
    backend: Backend, resuming: bool, *, workers: int,
) -> tuple[int, AbstractEngine]:  # fmt: skip
    """The chunk size and the engine (the manifest's when resuming), the memory of a chunk
    checked (``workers`` local processes; 0: a remote executor, not checked here)."""
    if resuming:
        fingerprint = model_fingerprint(model, params)
        chunk, backend = resumed_settings(out, fingerprint, spec, n, chunk, backend)
    else:
        chunk = min(chunk or DEFAULT_CHUNK, n)
    # One kernel thread per process: OpenMP's barriers cost more than they give on the short
    # segments of event detection (and on busy cores); parallelism comes from processes.
    engine = select_engine(model, backend, n_threads=1, params=params)
    if workers:  # the engine first: what a chunk holds depends on where the event is located
        in_kernel = engine.events_in_kernel and spec.updates is None  # see propagate
        check_chunk_memory(model, spec, chunk, workers, in_kernel=in_kernel)
    return chunk, engine


def _finished(out: Path, manifest: dict[str, Any]) -> set[int]:
    """The chunks on disk that verify; damaged ones, and files beyond the campaign's chunks,
    are removed (with a warning) to be computed again."""
    n_chunks = int(manifest["n_chunks"])
    for i, path in chunk_files(out).items():
        if i >= n_chunks:
            warnings.warn(f"{path} lies beyond the campaign's {n_chunks} chunks: removed",
                          stacklevel=4)  # fmt: skip
            remove_chunk(out, i)
    done: set[int] = set()
    for i, problem in verified_chunks(out, manifest):
        if problem is None:
            done.add(i)
        else:
            warnings.warn(f"{problem.path} is damaged ({_why(problem)}): removed, computing "
                          "it again", stacklevel=4)  # fmt: skip
            remove_chunk(out, i)
    return done


def _why(problem: Exception) -> str:
    return str(problem).partition(" is damaged: ")[2].partition("; run `symdyn")[0] or str(problem)


def _run_chunks(
    model: Model, spec: Spec, params: BoundParams, engine: AbstractEngine, out: Path, n: int,
    chunk: int, key: str, done: set[int], *, progress: bool | None,
    on_chunk: Callable[[int], None] | None, workers: int, executor: Executor | None,
    max_pending: int, closed: dict[str, Any] | None = None,
) -> ChunkWriter:  # fmt: skip
    """Compute and write the chunks not in ``done``; returns the writer (what it counted)."""
    n_chunks = -(-n // chunk)
    todo: Iterator[int] = (i for i in range(n_chunks) if i not in done)  # lazily: n may be 1e12
    source, options, spec_dict = model.source, dict(model.options), spec.to_dict()

    def task(i: int) -> ChunkTask:
        return ChunkTask(model_source=source, model_options=options, spec=spec_dict,
                         backend=engine.name, index=i, start=i * chunk,
                         stop=min(n, (i + 1) * chunk), n_threads=1,
                         closed_loop=closed)  # fmt: skip

    bar = progress_bar(total=n, initial=sum(min(chunk, n - i * chunk) for i in done),
                       unit="sample", enabled=progress,
                       desc=f"{model.name} [{engine.name}]")  # fmt: skip
    finish = ChunkWriter(out, key, bar, on_chunk)
    ctx = None
    if executor is None and workers == 1:
        ctx = ChunkContext.build(model, spec, engine, params)
    compute_chunks(ctx, out, todo, task, n_chunks, finish, workers=workers,  # type: ignore[arg-type]
                   executor=executor, max_pending=max_pending)  # fmt: skip
    return finish


def _interrupted(out: Path, exc: KeyboardInterrupt, n_chunks: int) -> CampaignInterrupted:
    """Ctrl-C or SIGTERM before the chunks were being computed (the engine's build, the
    verification of a resumed run's chunks)."""
    signum = signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT
    have = len(chunk_files(out))
    then = ("finish with --resume" if (out / MANIFEST).is_file()
            else "nothing was written; run it again")  # fmt: skip
    return CampaignInterrupted(f"interrupted: {have} of {n_chunks} chunks are in {out}; {then}",
                               done=have, total=n_chunks, signum=int(signum))  # fmt: skip
