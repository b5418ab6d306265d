"""The memory a campaign's chunks need, checked against this machine's before any work.

A chunk of N samples holds, at its peak, arrays of N rows (8 bytes a number): the samples'
initial states, inputs and parameters (and the engine's contiguous copies of them), RK4's
stages, the temporaries of the right-hand side (at most one per operation of ``f``), the
driver's end states, the chunk's columns with the bytes of its file, and, with a terminal
event located between segments (NumPy, or ``KernelEngine(events_in_kernel=False)``), the
segment of :data:`~symdyn.montecarlo.propagate.SEGMENT` + 1 states that the event check needs
with the work of locating crossings on it. An engine that runs the chunk to its event in one
call of the batch kernel (``engine.events_in_kernel``, the kernel's default) holds neither
stages nor segment for N samples (it steps BLOCK lanes at a time): only the samples' rows
(and, where some are rejected, copies of the others), the kernel's structure-of-arrays copies
of them (the constant inputs as per-sample feedback of zero gain: an m x n gain and a
reference state a sample), the end states and times; the columns and the file's bytes come
after the kernel's arrays are gone. :func:`chunk_bytes` adds these up, a deterministic
function of the model, the spec, the engine's kind and N (the interpreter's own overheads are
not counted: they do not grow with N). Measured (``tracemalloc`` over ``compute_chunk`` and
the chunk file's bytes, N = 20000), the peaks of mars_entry with and without its event,
quadrotor and a one-state decay on the NumPy backend were 0.68 to 0.82 of it (mars_entry's
EDL campaign 0.75 again on 2026-12-25, on NumPy and on the kernel's segments); on the kernel
with the event located in it, 0.66 of it (361 of 544 bytes a sample; 0.89 with a tenth of
the samples rejected, whose other rows are copied). A run on ``workers`` local processes
needs that per worker, and the parent holds up to twice as many finished chunks' columns as
it has workers.
:func:`check_chunk_memory` refuses a chunk size whose need exceeds the memory available
(:func:`available_memory`: ``MemAvailable`` of ``/proc/meminfo``, bounded by a cgroup's
limit, else the physical memory), and suggests one that fits.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import sympy as sp

from ..errors import CampaignError
from ..model.model import Model
from .propagate import SEGMENT
from .spec import Spec

__all__ = ["available_memory", "check_chunk_memory", "chunk_bytes", "required_memory"]

#: Chunk sizes are suggested in multiples of the batch kernel's block.
BLOCK = 32


def _sizes(model: Model, spec: Spec) -> tuple[int, int, int, int]:
    return (len(model.state_names), len(model.input_names), len(model.param_names),
            len(spec.dispersion.targets))  # fmt: skip


def _column_numbers(model: Model, spec: Spec) -> int:
    n, _, _, d = _sizes(model, spec)
    return 3 + n + d  # index, status, t_end, the end states, the dispersed values


def _noise_numbers(model: Model, spec: Spec) -> int:
    """Numbers a sample holds for ``[noise]``: its offsets (m a step, kept for the run), and
    one source's normals and path (two a step), with the finite check's bytes (1/8 of m)."""
    if spec.noise is None:
        return 0
    from ..simulation.simulate import time_grid

    _, n_steps = time_grid(spec.t_final, spec.dt)
    m = len(model.input_names)
    return n_steps * (m + 2) + -(-n_steps * m // 8)


def chunk_bytes(model: Model, spec: Spec, samples: int, *, in_kernel: bool = False) -> int:
    """The bytes of the arrays one chunk of ``samples`` samples holds at its peak.

    Parameters
    ----------
    model, spec
    samples : int
        The chunk's samples.
    in_kernel : bool, optional
        Whether the engine runs the chunk to the spec's event in one call of the batch kernel
        (:attr:`~symdyn.montecarlo.engines.AbstractEngine.events_in_kernel`): no segment of
        states and no RK4 stages are held for the samples. Without an event it changes
        nothing. Default False, the segments' count (the larger one).

    With ``[noise]`` a sample also holds its inputs' offsets over every step (8 m bytes a
    step) for the whole run.

    Returns
    -------
    int

    Examples
    --------
    >>> from symdyn import load_model
    >>> from symdyn.montecarlo import load_spec
    >>> spec = load_spec({"seed": 1, "simulation": {"dt": 0.1, "t_final": 1.0}})
    >>> chunk_bytes(load_model("mars_entry"), spec, 1000)
    960000
    >>> edl = load_spec({"seed": 1, "simulation": {"dt": 0.1, "t_final": 1.0, "event": "deploy"}})
    >>> chunk_bytes(load_model("mars_entry"), edl, 1000)
    4128000
    >>> chunk_bytes(load_model("mars_entry"), edl, 1000, in_kernel=True)
    496000
    """
    n, m, q, d = _sizes(model, spec)
    rows = 2 * (n + m + q)  # initial states, inputs, parameters, and the engine's copies
    noise = _noise_numbers(model, spec)
    rows += noise
    columns = 2 * _column_numbers(model, spec)  # the chunk's columns, and its file's bytes
    if spec.event and in_kernel:
        during_call = (
            rows  # (the copies: of the rows integrated, where some samples are rejected)
            + (n + m + q)  # the kernel's structure-of-arrays copies of them
            + (2 * m * n + n)  # the zero-gain feedback holding the inputs: gain (made twice), x_ref
            + (2 * (n + 1) + 1)  # the kernel's end states and times, the outcome's, its rows
            + d  # the dispersed values, kept for the columns
        )
        after_call = (n + m + q) + columns  # the kernel's arrays are gone when these are made
        return 8 * max(during_call, after_call) * samples
    operations = sum(int(sp.count_ops(expr)) for expr in model.f)
    numbers = (
        rows
        + 6 * n  # RK4's four stages and two temporaries
        + operations
        + n  # the right-hand side's temporaries, and its result
        + 2 * n  # the driver's end states and the running rows' states
        + columns
    )
    if spec.event:  # the segment's states, and the event function and crossings on them
        numbers += (SEGMENT + 1) * (2 * n + 4)
    return 8 * numbers * samples


def required_memory(
    model: Model, spec: Spec, chunk: int, workers: int, *, in_kernel: bool = False
) -> int:
    """The bytes a run needs: a chunk per worker (:func:`chunk_bytes`, ``in_kernel`` as
    there), and in a pool's parent the columns of the chunks in flight (twice the workers)."""
    per_chunk = chunk_bytes(model, spec, chunk, in_kernel=in_kernel)
    if workers <= 1:
        return per_chunk
    in_flight = 2 * workers * 8 * _column_numbers(model, spec) * chunk
    return workers * per_chunk + in_flight


def _cgroup_room() -> int | None:
    """What the cgroup (v2) still allows this process, if it sets a limit."""
    base = Path("/sys/fs/cgroup")
    with contextlib.suppress(OSError, ValueError):
        limit = (base / "memory.max").read_text().strip()
        if limit != "max":
            return int(limit) - int((base / "memory.current").read_text())
    return None


def available_memory() -> int | None:
    """The bytes this machine can give a run now; None where it cannot be known."""
    found: list[int] = []
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found.append(int(line.split()[1]) * 1024)
    if not found:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            found.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    room = _cgroup_room()
    if room is not None:
        found.append(max(room, 0))
    return min(found) if found else None


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def check_chunk_memory(
    model: Model,
    spec: Spec,
    chunk: int,
    workers: int,
    available: int | None = None,
    *,
    in_kernel: bool = False,
) -> None:
    """Refuse a chunk size whose run needs more memory than is available.

    Parameters
    ----------
    model, spec
    chunk : int
        Samples per chunk.
    workers : int
        Local processes computing chunks at once (1: this process).
    available : int, optional
        The bytes available; default :func:`available_memory` (no check where unknown).
    in_kernel : bool, optional
        Whether the engine locates the event inside the batch kernel (see
        :func:`chunk_bytes`).

    Raises
    ------
    CampaignError
        Saying what the run needs, what is available, and a ``--chunk`` that needs at most
        half of it (a multiple of 32).
    """
    if available is None:
        available = available_memory()
    if available is None:
        return
    need = required_memory(model, spec, chunk, workers, in_kernel=in_kernel)
    if need <= available:
        return
    per_sample = required_memory(model, spec, 1, workers, in_kernel=in_kernel)
    fits = int(available // 2 // per_sample)
    suggest = max(fits // BLOCK * BLOCK, min(fits, BLOCK), 1)
    who = "a chunk" if workers <= 1 else f"{workers} workers, a chunk each,"
    raise CampaignError(
        f"chunk = {chunk} samples is too large: {who} would need about {_gib(need)} of memory "
        f"({per_sample} bytes a sample), and {_gib(available)} is available; pass a smaller "
        f"--chunk, e.g. --chunk {suggest} (needs {_gib(suggest * per_sample)})"
    )
