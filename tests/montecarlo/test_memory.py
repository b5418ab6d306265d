"""What a chunk holds depends on where its event is located: segments, or inside the kernel.

References: the counts are closed forms of the model's and spec's sizes (written out here);
the peaks are ``tracemalloc``'s over ``compute_chunk`` and the chunk file's bytes, plus what
Apache Arrow's own allocator (which tracemalloc does not see) holds while the Parquet bytes are
made, the measure the module's docstring quotes.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

import symdyn.montecarlo.runner as runner_module
from symdyn import load_model
from symdyn.compiled.compile import has_compiler
from symdyn.errors import CampaignError
from symdyn.montecarlo import load_spec, run_campaign
from symdyn.montecarlo.chunk import ChunkContext, ChunkTask, bounds_check, compute_chunk
from symdyn.montecarlo.chunkfile import encode_chunk
from symdyn.montecarlo.engines import KernelEngine
from symdyn.montecarlo.memory import check_chunk_memory, chunk_bytes, required_memory

ROOT = Path(__file__).resolve().parents[2]
needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")


@pytest.fixture(scope="module")
def low_spec():
    """decay_fast_spec with its event: x falls through 0.1 (no sample does within 1 s)."""
    return load_spec({"seed": 5, "simulation": {"dt": 0.01, "t_final": 1.0, "event": "low"},
                      "x0": {"x": {"dist": "uniform", "low": 0.5, "high": 2.0}},
                      "params": {"k": {"dist": "normal", "mean": 1.0, "std": 0.05}}})  # fmt: skip


def test_the_in_kernel_count_holds_no_segment(decay, low_spec):
    # decay: n = 1 state, m = 0 inputs, q = 1 parameter, d = 2 dispersed values, so 6 columns
    n, m, q, d, columns = 1, 0, 1, 2, 6
    during = 3 * (n + m + q) + 2 * m * n + n + 2 * (n + 1) + 1 + d
    after = (n + m + q) + 2 * columns
    assert chunk_bytes(decay, low_spec, 1000, in_kernel=True) == 8 * max(during, after) * 1000
    segments = chunk_bytes(decay, low_spec, 1000)
    assert segments > 8 * 33 * (2 * n + 4) * 1000  # the 33 states of a 32-step segment
    # without an event the engine's kind changes nothing
    plain = load_spec({**low_spec.to_dict(), "simulation": {"dt": 0.01, "t_final": 1.0}})
    assert chunk_bytes(decay, plain, 1000, in_kernel=True) == chunk_bytes(decay, plain, 1000)
    # a chunk that fits with the event in the kernel, and not with the segments
    available = (segments + 8 * max(during, after) * 1000) // 2
    check_chunk_memory(decay, low_spec, 1000, 1, available, in_kernel=True)
    with pytest.raises(CampaignError, match="chunk = 1000 samples is too large"):
        check_chunk_memory(decay, low_spec, 1000, 1, available)
    assert required_memory(decay, low_spec, 1000, 2, in_kernel=True) < required_memory(
        decay, low_spec, 1000, 2
    )


@needs_cc
@pytest.mark.parametrize(("backend", "in_kernel"), [("c", True), ("numpy", False)])
def test_the_runner_counts_for_its_engine(decay, low_spec, tmp_path, monkeypatch, backend,
                                          in_kernel):  # fmt: skip
    seen = []

    def check(*args, **kwargs):
        seen.append(kwargs.get("in_kernel"))

    monkeypatch.setattr(runner_module, "check_chunk_memory", check)
    run_campaign(decay, low_spec, 16, tmp_path / "c", chunk=16, backend=backend, progress=False)
    assert seen == [in_kernel]


@needs_cc
def test_the_measured_peak_of_an_edl_chunk_lies_below_its_count():
    """mars_entry's EDL chunk on the kernel, the event located in it: tracemalloc's peak is
    0.66 of the count at N = 20000 (the docstring); here at N = 4000, between a half (the
    count is not grossly high) and 1 (it is not low)."""
    model, spec = load_model("mars_entry"), load_spec(ROOT / "models" / "mars_entry_edl.toml")
    params = model.bind()
    engine = KernelEngine(model)
    ctx = ChunkContext(model, spec, engine, *spec.nominal(model, params), params.array.copy(),
                       bounds_check(model, spec))  # fmt: skip
    N = 4000
    task = ChunkTask(model.source, {}, spec.to_dict(), engine.name, 0, 0, N)
    warm = compute_chunk(ctx, ChunkTask(model.source, {}, spec.to_dict(), engine.name, 0, 0, 64))
    encode_chunk(warm, "", 0)  # pyarrow's import and first-use allocations: not the chunk's
    default = pa.default_memory_pool()
    arrow = pa.proxy_memory_pool(default)  # Arrow's allocations, counted apart
    pa.set_memory_pool(arrow)
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        columns = compute_chunk(ctx, task)
        computing = tracemalloc.get_traced_memory()[1] - base
        tracemalloc.reset_peak()
        encode_chunk(columns, "", 0)
        # the columns and the file's bytes in Python, Arrow's buffers beside them
        writing = tracemalloc.get_traced_memory()[1] - base + arrow.max_memory()
        peak = max(computing, writing)
    finally:
        tracemalloc.stop()
        pa.set_memory_pool(default)
    assert (columns["status"] == 0).all() and np.isfinite(columns["t_end"]).all()
    ratio = peak / chunk_bytes(model, spec, N, in_kernel=True)
    assert 0.5 < ratio <= 1.0, ratio
