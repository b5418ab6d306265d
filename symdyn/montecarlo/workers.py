"""Local worker processes of a campaign, and the signals that stop a run.

The pool (:func:`local_pool`) is a :class:`~concurrent.futures.ProcessPoolExecutor` of
``spawn``-ed processes whose initializer (:func:`_worker_setup`) makes each worker

- ignore SIGINT: Ctrl-C reaches the whole process group, and the parent, which cancels the
  pending chunks and stops the workers (:func:`stop_pool`), decides what happens (a worker is
  spawned with SIGINT blocked, :func:`sigint_blocked`, so this holds while it starts too);
- die with its parent, however the parent ends (SIGKILL included): a watchdog thread polls
  the parent's process id every :data:`WATCHDOG_PERIOD` seconds and ends the worker
  (``os._exit``) once it changes (the worker was handed to another process). With the workers
  gone, multiprocessing's resource tracker sees the end of its pipe and exits too.

In the parent, :func:`sigterm_as_interrupt` turns SIGTERM into :class:`Terminated` (a
``KeyboardInterrupt``), so that ``kill`` stops a run as Ctrl-C does: pending chunks
cancelled, workers stopped, finished chunks kept; :func:`deferred_signals` holds SIGINT and
SIGTERM back while a chunk and its record are renamed into place.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor

__all__ = [
    "WATCHDOG_PERIOD", "Terminated", "deferred_signals", "local_pool", "sigint_blocked",
    "sigterm_as_interrupt", "stop_pool",
]  # fmt: skip

#: Seconds between a worker's checks that its parent still runs.
WATCHDOG_PERIOD = 0.2


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread of a running campaign."""


def _watch_parent(parent: int) -> None:
    # os._exit: no cleanup handlers, which could wait on the dead parent's queues
    while True:
        if os.getppid() != parent:
            os._exit(1)
        threading.Event().wait(WATCHDOG_PERIOD)


def _worker_setup(parent: int) -> None:
    """A worker's initializer: ignore Ctrl-C, and die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if os.getppid() != parent:  # the parent died while this worker started
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="symdyn-watchdog",
                     daemon=True).start()  # fmt: skip


def local_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that ignore Ctrl-C and die with this one."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_setup, initargs=(os.getpid(),))  # fmt: skip


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a local pool's workers now (their running chunks are lost, never written)."""
    # concurrent.futures has no public way to stop running tasks; its workers are processes
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            process.join(timeout=5)


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` in the main thread for the ``with`` block (nothing
    changes in another thread, where Python cannot install handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def sigint_blocked() -> Iterator[None]:
    """Block SIGINT in this thread for the ``with`` block (delivered at its end): a worker
    spawned meanwhile inherits the blocked signal, so that a Ctrl-C reaching the whole group
    while the worker still imports symdyn (before its initializer runs) cannot kill it and
    break the pool."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the ``with`` block (delivered at its end), so that a
    chunk and its record are written together or not at all."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    before = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)
