"""The campaign's terminal event located inside the batch kernel against the segment path.

The old path (``KernelEngine(events_in_kernel=False)``: the kernel in 32-step segments, the
event found and located in NumPy by the fixed-grid driver) is the reference: the new one must
give every sample the same status, and its time and state to 1e-9 (the issue's done-when).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from symdyn import load_model
from symdyn.compiled.compile import has_compiler
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.chunk import ChunkContext, ChunkTask, bounds_check, compute_chunk
from symdyn.montecarlo.engines import KernelEngine
from symdyn.montecarlo.propagate import propagate

ROOT = Path(__file__).resolve().parents[2]


pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")


@pytest.fixture(scope="module")
def model():
    return load_model("mars_entry")


@pytest.fixture(scope="module")
def spec():
    return load_spec(ROOT / "models" / "mars_entry_edl.toml")


def _samples(model, spec, N):
    ctx = ChunkContext(model, spec, None, *spec.nominal(model, model.bind()),
                       model.bind().array.copy(), bounds_check(model, spec))  # fmt: skip
    x0, u, p = (np.tile(v, (N, 1)) for v in (ctx.x0, ctx.u0, ctx.p0))
    places = {"x0": (x0, model.state_names), "inputs": (u, model.input_names),
              "params": (p, model.param_names)}  # fmt: skip
    for target, values in spec.dispersion.sample(0, N).items():
        section, _, name = target.partition(".")
        array, names = places[section]
        array[:, names.index(name)] = values
    return x0, u, p


def test_old_and_new_engines_agree_sample_by_sample(model, spec):
    N = 300
    x0, u, p = _samples(model, spec, N)
    x0[:5, 0] = 9_000.0  # below the deployment altitude: started_past_event
    rejected = np.zeros(N, dtype=bool)
    rejected[5:8] = True
    event = model.event(spec.event)
    old = KernelEngine(model, events_in_kernel=False)
    new = KernelEngine(model)
    assert new.events_in_kernel and not old.events_in_kernel
    for n_steps in (6000, 2300):  # to the end, and a t_final that stops some before deploying
        a = propagate(old, x0, u, p, dt=spec.dt, n_steps=n_steps, event=event, rejected=rejected)
        b = propagate(new, x0, u, p, dt=spec.dt, n_steps=n_steps, event=event, rejected=rejected)
        assert a.status.tolist() == b.status.tolist()
        assert set(a.status.tolist()) >= {0, 3, 4} and (n_steps == 6000 or (a.status == 2).any())
        # the same kernel steps: the grid states are the same bits; only the event's g, f and
        # the root finder run in C instead of NumPy (rounding: measured 0 s and 1.4e-16)
        np.testing.assert_allclose(b.t_end, a.t_end, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.x_end, a.x_end, rtol=1e-9, atol=0)
        assert (np.isnan(a.x_end) == np.isnan(b.x_end)).all()


def test_campaign_bits_do_not_depend_on_the_chunk_size(model, spec, tmp_path):
    one = run_campaign(model, spec, 150, tmp_path / "one", chunk=150, backend="c", progress=False)
    many = run_campaign(model, spec, 150, tmp_path / "many", chunk=23, backend="c",
                        progress=False)  # fmt: skip
    assert (one.n_chunks, many.n_chunks) == (1, 7)
    a, b = load_campaign(tmp_path / "one").columns, load_campaign(tmp_path / "many").columns
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].tobytes() == b[k].tobytes(), k


def test_the_campaign_runs_the_kernel_once_per_chunk(model, spec, monkeypatch):
    task = ChunkTask(model.source, {}, spec.to_dict(), "batch-c", 0, 0, 64)
    ctx = ChunkContext(model, spec, KernelEngine(model), *spec.nominal(model, model.bind()),
                       model.bind().array.copy(), bounds_check(model, spec))  # fmt: skip
    calls = {"run": 0, "run_to_event": 0}
    kernel = ctx.engine.kernel
    for name in calls:
        original = getattr(kernel, name)

        def counted(*args, _name=name, _original=original, **kwargs):
            calls[_name] += 1
            return _original(*args, **kwargs)

        monkeypatch.setattr(kernel, name, counted)
    columns = compute_chunk(ctx, task)
    assert calls == {"run": 0, "run_to_event": 1}
    assert (columns["status"] == 0).all()


def test_a_model_without_inputs_or_parameters_runs_to_its_event():
    import sympy as sp

    from symdyn import Model, State
    from symdyn.model.events import Event
    from symdyn.montecarlo.engines import NumpyEngine

    x = sp.Symbol("x")
    decay = Model("halve", [State("x")], [], [], [-x], events=[Event("half", x - 0.5, -1)])
    x0 = np.array([[1.0], [2.0], [0.25]])
    u, p = np.empty((3, 0)), np.empty((3, 0))
    new = propagate(KernelEngine(decay), x0, u, p, dt=0.01, n_steps=500, event=decay.events[0])
    ref = propagate(NumpyEngine(decay), x0, u, p, dt=0.01, n_steps=500, event=decay.events[0])
    assert new.status.tolist() == ref.status.tolist() == [0, 0, 3]
    # x = x0 exp(-t): the crossing at log(2 x0), to RK4's error at dt = 0.01 (~1e-10 relative)
    np.testing.assert_allclose(new.t_end[:2], np.log(2 * x0[:2, 0]), rtol=1e-8)
    np.testing.assert_allclose(new.t_end, ref.t_end, rtol=0, atol=1e-9)  # NumPy's location
