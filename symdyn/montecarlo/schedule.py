"""Computing a campaign's chunks: here, on local workers or on an executor; each one written as
it arrives; and how a run stops.

:func:`compute_chunks` takes the chunks to do as an iterator (never a list: a campaign of
10^12 samples starts at once) and keeps a bounded window of them in flight. It ends in one
of four ways:

- every chunk written;
- Ctrl-C or SIGTERM (:func:`~symdyn.montecarlo.workers.sigterm_as_interrupt`): the pending
  chunks are cancelled, the workers stopped, the finished chunks kept, and
  :class:`~symdyn.errors.CampaignInterrupted` says how many there are and which signal;
- a chunk that cannot be written (disk full, a read-only folder): the same stop, then
  :class:`~symdyn.errors.CampaignWriteError` naming the file and the system's error;
- any other error (a worker's, MemoryError): the same stop, and the error.

In every case no temporary file is left, and ``--resume`` continues from the finished chunks.
"""

from __future__ import annotations

import errno
import itertools
import signal
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CampaignError, CampaignInterrupted, CampaignWriteError, OutputError
from .chunk import ChunkContext, ChunkTask, compute_chunk, run_chunk
from .storage import chunk_path, finished_chunks, remove_temporaries, write_chunk
from .workers import (
    Terminated,
    deferred_signals,
    local_pool,
    sigint_blocked,
    sigterm_as_interrupt,
    stop_pool,
)

__all__ = ["ChunkWriter", "compute_chunks"]


@dataclass(eq=False)
class ChunkWriter:
    """Writes each chunk and its record as it arrives (:func:`write_chunk`), counts it, moves
    the bar; a failed write becomes a :class:`CampaignWriteError`."""

    out: Path
    key: str
    bar: Any
    on_chunk: Callable[[int], None] | None
    computed: int = 0
    samples_computed: int = 0

    def __call__(self, i: int, columns: Mapping[str, np.ndarray]) -> None:
        try:
            with deferred_signals():  # a chunk and its record together, or neither
                write_chunk(self.out, i, columns, self.key)
        except OutputError:
            raise
        except OSError as exc:
            raise self._failed(i, exc) from exc
        self.computed += 1
        self.samples_computed += len(columns["index"])
        self.bar.update(len(columns["index"]))
        if self.on_chunk is not None:
            self.on_chunk(i)

    def _failed(self, i: int, exc: OSError) -> CampaignWriteError:
        path = chunk_path(self.out, i)
        code = errno.errorcode.get(exc.errno or 0, "error")
        why = f"{exc.strerror or exc} ({code})"
        hint = {errno.ENOSPC: "free some space", errno.EDQUOT: "free some space"}.get(
            exc.errno or 0, "make the folder writable"
        )
        error = CampaignWriteError(
            f"cannot write chunk {i} to {path}: {why}; the run stopped, every chunk finished "
            f"before it is kept; {hint} and run `symdyn montecarlo run ... --resume` to "
            "continue"
        )
        error.errno, error.filename = exc.errno, str(path)
        return error


def _submit_all(
    pool: Executor,
    todo: Iterator[int],
    task: Callable[[int], ChunkTask],
    window: int,
    finish: ChunkWriter,
    futures: dict[Future[dict[str, np.ndarray]], int],
) -> None:
    """Run the chunks ``todo`` on ``pool``, at most ``window`` in flight, each written as it
    finishes; ``futures`` holds those in flight (for the caller to cancel on Ctrl-C)."""
    # A bounded window of chunks in flight, submitted lazily from the iterator: memory and
    # start-up stay independent of n (a finished future holds its chunk until it is written
    # and dropped), and Ctrl-C has little to cancel.
    for i in itertools.islice(todo, window):
        _submit(pool, task(i), futures)
    while futures:
        done_now, _ = wait(futures, return_when=FIRST_COMPLETED)
        for fut in done_now:
            finish(futures.pop(fut), fut.result())
            for j in itertools.islice(todo, 1):
                _submit(pool, task(j), futures)
        del done_now, fut


def _submit(pool: Executor, task: ChunkTask, futures: dict[Future[Any], int]) -> None:
    with sigint_blocked():  # a local pool may spawn a worker here: it starts deaf to Ctrl-C
        futures[pool.submit(run_chunk, task)] = task.index


def _abandon(futures: Iterable[Future[Any]], owned: ProcessPoolExecutor | None, out: Path) -> None:
    """Cancel what is pending, stop our workers, remove the temporaries of a write."""
    for fut in futures:
        fut.cancel()
    if owned is not None:
        stop_pool(owned)
    remove_temporaries(out)


def compute_chunks(
    ctx: ChunkContext, out: Path, todo: Iterator[int], task: Callable[[int], ChunkTask],
    n_chunks: int, finish: ChunkWriter, *, workers: int, executor: Executor | None,
    max_pending: int,
) -> None:  # fmt: skip
    """Compute and write the chunks ``todo``: here (with ``ctx``), on ``workers`` local
    processes, or on ``executor``; stop as the module says on a signal or an error."""
    owned: ProcessPoolExecutor | None = None
    futures: dict[Future[dict[str, np.ndarray]], int] = {}
    try:
        with sigterm_as_interrupt():
            if executor is None and workers == 1:
                for i in todo:
                    finish(i, compute_chunk(ctx, task(i)))
            else:
                owned = local_pool(workers) if executor is None else None
                pool = executor or owned
                assert pool is not None
                window = 2 * workers if executor is None else max_pending
                _submit_all(pool, todo, task, window, finish, futures)
    except KeyboardInterrupt as exc:
        _abandon(futures, owned, out)
        have = len(finished_chunks(out, n_chunks))
        signum = signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT
        name = "SIGTERM" if signum == signal.SIGTERM else "interrupted"
        raise CampaignInterrupted(
            f"{name}: {have} of {n_chunks} chunks are in {out}; finish with --resume",
            done=have, total=n_chunks, signum=int(signum),
        ) from None  # fmt: skip
    except MemoryError:
        _abandon(futures, owned, out)
        raise CampaignError(
            f"out of memory while computing a chunk; the finished chunks in {out} are kept; "
            "start again with --force and a smaller --chunk (a resumed run keeps its chunk "
            "size)"
        ) from None
    except BaseException:
        _abandon(futures, owned, out)
        raise
    finally:
        finish.bar.close()
        if owned is not None:
            owned.shutdown(wait=True, cancel_futures=True)
