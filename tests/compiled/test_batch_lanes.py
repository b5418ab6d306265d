"""The lane pool of the batch kernel's event runs: a sample's numbers are its own.

``BatchKernel.run_to_event`` keeps BLOCK lanes per thread, each carrying one trajectory to its
end and then the next one not taken yet. Which lane carries a sample, and beside which others,
depends on the order of the samples, their number and the threads; none of that may change a
bit of a sample's result (in the strict build and in the fast one, whose vector sin, cos and
exp could differ from the scalar ones in the last ulp if a lane ever took another code path).
References: the same samples run alone, shuffled, in subsets and on two threads (bit for bit);
closed forms for the located times (a cubic for the time-dependent model, which the pool runs
with its lanes filled together); and the kernel's fixed-step grid states for a table input
read at each lane's own step.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symdyn import Input, Model, Parameter, State
from symdyn.compiled.batch import BatchKernel
from symdyn.compiled.compile import has_compiler
from symdyn.model.constraints import Singularity
from symdyn.model.events import Event
from symdyn.model.model import TIME

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

h, v, a, g, c = sp.symbols("h v a g c")


def fall(time_dependent: bool = False) -> Model:
    """h'' = a - g + c t (a cubic h(t)), or h'' = a - g + c (sin h + exp(h / 100)): vector
    sin and exp in the fast build, and an overflow (divergence) for h near 10^5. A singularity
    at h = 3 (at v = 1000 for the cubic, which must not stop the falls it is checked on)."""
    drive = c * TIME if time_dependent else c * (sp.sin(h) + sp.exp(h / 100))
    guard = v - 1000.0 if time_dependent else h - 3.0
    return Model(
        "lanes_t" if time_dependent else "lanes", [State("h"), State("v")], [Input("a")],
        [Parameter("g", 9.81), Parameter("c", 0.0)], [v, a - g + drive],
        events=[Event("ground", h, direction=-1), Event("apex", v, direction=0)],
        singularities=[Singularity(guard, "a test singularity", 0.005)],
    )  # fmt: skip


@pytest.fixture(scope="module", params=[True, False], ids=["fast", "strict"])
def kernel(request):
    return BatchKernel.build(fall(), fast=request.param)


@pytest.fixture(scope="module")
def kernel_t():
    return BatchKernel.build(fall(time_dependent=True))


def _cases(N: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial states, accelerations and parameters whose ends spread from step 0 to never:
    events after a few to hundreds of steps, started past the event, singular, diverging."""
    rng = np.random.default_rng(seed)
    x0 = np.column_stack([rng.uniform(4.0, 400.0, N), rng.uniform(-30.0, 40.0, N)])
    acc = rng.uniform(-3.0, 3.0, N)
    P = np.column_stack([rng.uniform(1.0, 12.0, N), rng.uniform(-2.0, 2.0, N)])
    x0[::17, 0] = -1.0  # below the ground: started past the ground event
    x0[3::19, 1] = 0.0  # at rest: started past the apex event
    x0[5::23, 0] = 3.001  # at the singularity at h = 3
    x0[7::29, 0] = 8e4  # exp(h / 100) overflows in the first step: diverged
    return x0, acc, P


def _run(kernel, x0, acc, P, threads=1, event="ground", n_steps=600):
    r = kernel.run_to_event(
        x0, P, event=event, dt=0.01, n_steps=n_steps, bounds=False, n_threads=threads,
        feedback=(acc[:, None], np.zeros((1, 2)), np.zeros(2)), allow_unstable=True,
    )  # fmt: skip
    return r


def _same_bits(r, s, rows=slice(None)):
    assert r.status[rows].tolist() == s.status.tolist()
    assert r.t_end[rows].tobytes() == s.t_end.tobytes()
    assert r.x_end[rows].tobytes() == s.x_end.tobytes()
    assert r.clipped[rows].tolist() == s.clipped.tolist()


@pytest.mark.parametrize("event", ["ground", "apex"])
def test_a_sample_does_not_depend_on_its_neighbours_or_the_threads(kernel, event):
    N = 301  # nine full blocks and a partial one
    x0, acc, P = _cases(N)
    whole = _run(kernel, x0, acc, P, event=event)
    # every kind of end happens, at times spread over the run
    assert set(whole.status.tolist()) == {0, 1, 2, 3, 5}
    assert np.ptp(whole.t_end[whole.status == 0]) > 1.0
    rng = np.random.default_rng(8)
    order = rng.permutation(N)
    _same_bits(whole, _run(kernel, x0[order], acc[order], P[order], event=event), order)
    for rows in (np.arange(37), np.arange(N)[::3], np.arange(N)[::-1], np.array([200])):
        _same_bits(whole, _run(kernel, x0[rows], acc[rows], P[rows], event=event), rows)
    _same_bits(whole, _run(kernel, x0, acc, P, threads=2, event=event))
    _same_bits(whole, _run(kernel, x0[order], acc[order], P[order], threads=2, event=event),
               order)  # fmt: skip


def test_one_step(kernel):
    x0, acc, P = _cases(40)
    r = _run(kernel, x0, acc, P, n_steps=1)
    # ended at the start (t = 0), after the one step (diverged, or t_final first: no event)
    assert r.status.tolist() == [3 if i % 17 == 0 else 5 if i % 23 == 5 else
                                 1 if i % 29 == 7 else 2 for i in range(40)]  # fmt: skip
    assert (r.t_end == np.where(np.isin(r.status, (3, 5)), 0.0, 0.01)).all()
    assert (r.x_end[r.status == 3] == x0[r.status == 3]).all()
    assert np.isnan(r.x_end[np.isin(r.status, (1, 5))]).all()


def test_a_table_is_read_at_each_lanes_own_step(kernel):
    """Each sample's table row k drives its step k, wherever the pool is: the event falls in
    the step where the fixed-step kernel's grid states (the same table) cross zero."""
    N, n_steps, dt = 90, 400, 0.01
    rng = np.random.default_rng(4)
    x0 = np.column_stack([rng.uniform(5.0, 60.0, N), rng.uniform(-5.0, 5.0, N)])
    P = np.column_stack([np.full(N, 9.81), np.zeros(N)])
    table = rng.uniform(-40.0, 40.0, (N, n_steps, 1))  # a different push at every step
    ev = kernel.run_to_event(x0, P, event="ground", dt=dt, n_steps=n_steps, u_table=table,
                             bounds=False, allow_unstable=True)  # fmt: skip
    grid = kernel.run(x0, P, dt=dt, n_steps=n_steps, u_table=table, bounds=False, every=1,
                      allow_unstable=True).samples  # fmt: skip
    hits = ev.status == 0
    assert hits.sum() > N // 2
    h_grid = grid[:, :, 0].T  # (N, n_steps + 1)
    first = np.argmax(h_grid <= 0.0, axis=1)  # the first grid point at or below the ground
    assert (first[hits] > 0).all()
    assert not (h_grid[ev.status == 2] <= 0.0).any()
    # the located time lies in that step (the interpolant's bracket, a few ulp of the grid)
    k = first[hits]
    assert (ev.t_end[hits] > (k - 1) * dt - 1e-12).all()
    assert (ev.t_end[hits] <= k * dt + 1e-12).all()
    order = rng.permutation(N)
    again = kernel.run_to_event(x0[order], P[order], event="ground", dt=dt, n_steps=n_steps,
                                u_table=table[order], bounds=False, n_threads=2,
                                allow_unstable=True)  # fmt: skip
    _same_bits(ev, again, order)


def test_a_time_dependent_model_fills_its_lanes_together(kernel_t):
    """f depends on t: the pool runs blocks of trajectories that share t. h = h0 + v0 t
    + (a - g) t^2 / 2 + c t^3 / 6 is a cubic, which RK4 and the Hermite cubic reproduce to
    rounding, so the located time is the cubic's first positive root."""
    N = 70
    rng = np.random.default_rng(6)
    x0 = np.column_stack([rng.uniform(5.0, 50.0, N), rng.uniform(-5.0, 10.0, N)])
    acc = rng.uniform(-2.0, 2.0, N)
    P = np.column_stack([rng.uniform(5.0, 12.0, N), rng.uniform(-1.0, 1.0, N)])
    x0[:4, 1] = 1000.001  # at the singularity (status 5)
    r = _run(kernel_t, x0, acc, P, n_steps=2000)
    for i in range(4, N):
        roots = np.roots([P[i, 1] / 6.0, (acc[i] - P[i, 0]) / 2.0, x0[i, 1], x0[i, 0]])
        real = roots[np.abs(roots.imag) < 1e-9].real
        t = real[real > 0].min()
        # ~2000 steps of rounding on h ~ 50 m; the root's conditioning |h'| > 1 m/s here
        assert r.status[i] == 0 and r.t_end[i] == pytest.approx(t, rel=1e-10), i
    assert (r.status[:4] == 5).all()
    order = rng.permutation(N)
    _same_bits(r, _run(kernel_t, x0[order], acc[order], P[order], threads=2, n_steps=2000),
               order)  # fmt: skip
