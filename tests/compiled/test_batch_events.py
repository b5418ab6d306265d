"""The batch kernel run to a terminal event (BatchKernel.run_to_event): the event located in C.

References: closed forms (a body in free fall under constant acceleration, which RK4 and the
cubic Hermite interpolant both reproduce exactly, so the located time is the root of a
quadratic to rounding), and the NumPy location of the fixed-grid driver
(:func:`symdyn.simulation.event_location.locate_crossings`) on the same kernel's grid states.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symdyn import Input, Model, Parameter, State
from symdyn.compiled.compile import has_compiler
from symdyn.errors import BatchError, EventError
from symdyn.model.constraints import Singularity
from symdyn.model.events import Event
from symdyn.montecarlo.engines import KernelEngine, NumpyEngine
from symdyn.montecarlo.propagate import propagate

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

h, v, a, g, h_top = sp.symbols("h v a g h_top")
EVENTS = [
    Event("ground", h, direction=-1),
    Event("top", h - h_top, direction=1),
    Event("apex", v, direction=0),
]


def fall(singular: bool = False) -> Model:
    """h'' = a - g: quadratic in t, exact for RK4 and for the Hermite cubic."""
    return Model(
        "fall", [State("h"), State("v")], [Input("a")],
        [Parameter("g", 9.81), Parameter("h_top", 20.0)], [v, a - g], events=EVENTS,
        singularities=[Singularity(h - 3.0, "a test singularity at h = 3", 0.2)] if singular
        else (),
    )  # fmt: skip


@pytest.fixture(scope="module")
def kernel():
    return KernelEngine(fall()).kernel


def _first_root(h0, v0, acc):
    """The first t > 0 with h0 + v0 t + acc t^2 / 2 = 0 (acc < 0)."""
    root = np.sqrt(v0 * v0 - 2.0 * acc * h0)
    roots = np.array([(-v0 + root) / acc, (-v0 - root) / acc])
    return np.where(roots > 0, roots, np.inf).min(axis=0)


def test_free_fall_ground_is_the_root_of_the_quadratic(kernel):
    x0 = np.array([[10.0, 0.0], [10.0, 3.0], [2.0, -1.0], [50.0, 5.0]])
    acc = np.array([0.0, 1.0, -2.0, 4.0])
    P = np.array([[9.81, 20.0]] * 4)
    r = kernel.run_to_event(
        x0,
        P,
        event="ground",
        dt=0.01,
        n_steps=2000,
        feedback=(acc[:, None], np.zeros((1, 2)), np.zeros(2)),
        bounds=False,
    )
    t = _first_root(x0[:, 0], x0[:, 1], acc - 9.81)
    assert (r.status == 0).all()
    # the grid states carry only rounding (RK4 is exact on a quadratic), and so does the
    # interpolant: a few hundred steps of ~1e-16 relative error each
    np.testing.assert_allclose(r.t_end, t, rtol=1e-12)
    np.testing.assert_allclose(r.x_end[:, 0], 0.0, atol=1e-11)
    np.testing.assert_allclose(r.x_end[:, 1], x0[:, 1] + (acc - 9.81) * t, rtol=1e-12)


def test_directions_started_past_and_no_event(kernel):
    x0 = np.array([[10.0, 30.0], [25.0, 1.0], [10.0, 5.0], [10.0, -5.0], [10.0, 0.0]])
    P = np.array([[9.81, 20.0]] * 5)
    top = kernel.run_to_event(x0, P, event="top", dt=0.01, n_steps=300, bounds=False)
    # rising through 20 m: row 0 does; row 1 starts above (past); rows 2-4 never get there
    assert top.status.tolist() == [0, 3, 2, 2, 2]
    t = _first_root(x0[0, 0] - 20.0, x0[0, 1], -9.81)
    assert top.t_end[0] == pytest.approx(t, rel=1e-12)  # rounding, as above
    assert top.t_end[1] == 0.0 and (top.x_end[1] == x0[1]).all()
    assert (top.t_end[2:] == 300 * 0.01).all()
    apex = kernel.run_to_event(x0, P, event="apex", dt=0.01, n_steps=1000, bounds=False)
    # v crosses zero either way; a v that is zero at the start is past (direction 0)
    assert apex.status.tolist() == [0, 0, 0, 2, 3]
    np.testing.assert_allclose(apex.t_end[:3], x0[:3, 1] / 9.81, rtol=1e-12)
    assert apex.t_end[3] == 1000 * 0.01


@pytest.mark.parametrize("singular", [False, True])
def test_in_kernel_matches_the_numpy_location(singular):
    """The C location against the driver's NumPy one, from the NumPy engine's grid states."""
    model = fall(singular)
    rng = np.random.default_rng(5)
    N = 200
    x0 = np.column_stack([rng.uniform(1.0, 40.0, N), rng.uniform(-10.0, 20.0, N)])
    u = rng.uniform(-3.0, 3.0, (N, 1))
    p = np.column_stack([rng.uniform(5.0, 12.0, N), rng.uniform(10.0, 30.0, N)])
    c, py = KernelEngine(model), NumpyEngine(model)
    for event in model.events:
        new = propagate(c, x0, u, p, dt=0.01, n_steps=800, event=event)
        ref = propagate(py, x0, u, p, dt=0.01, n_steps=800, event=event)
        assert new.status.tolist() == ref.status.tolist(), event.name
        # two codes of the same steps (NumPy, the fast C build with FMA): the states agree to
        # about 1e-15 relative, the located times to the done-when's 1e-9 s with a wide margin
        np.testing.assert_allclose(new.t_end, ref.t_end, rtol=0, atol=1e-9)
        np.testing.assert_allclose(new.x_end, ref.x_end, rtol=1e-9, atol=1e-9)
    if singular:
        assert (ref.status == 5).any()


def test_bad_events_are_refused(kernel):
    with pytest.raises(EventError, match="ground"):
        kernel.run_to_event(np.zeros((1, 2)), event="grund", dt=0.1, n_steps=1)
    x = sp.Symbol("x")
    plain = Model("plain", [State("x")], [], [], [-x])
    with pytest.raises(BatchError, match="no events"):
        KernelEngine(plain).kernel.run_to_event(np.ones((1, 1)), event="e", dt=0.1, n_steps=1)


def test_strict_build_and_threads_agree_with_the_fast_build(kernel):
    rng = np.random.default_rng(11)
    N = 77  # two full blocks and a partial one
    x0 = np.column_stack([rng.uniform(1.0, 40.0, N), rng.uniform(-10.0, 20.0, N)])
    P = np.column_stack([rng.uniform(5.0, 12.0, N), rng.uniform(10.0, 30.0, N)])
    strict = KernelEngine(fall()).kernel.build(fall(), fast=False)
    runs = [k.run_to_event(x0, P, event="ground", dt=0.01, n_steps=1000, bounds=False,
                           n_threads=threads) for k, threads in ((kernel, 1), (kernel, 2),
                                                                 (strict, 1))]  # fmt: skip
    one, two, ref = runs
    assert one.t_end.tobytes() == two.t_end.tobytes()  # blocks are independent of threads
    assert one.x_end.tobytes() == two.x_end.tobytes()
    assert one.status.tolist() == ref.status.tolist() == [0] * N
    # FMA contraction and vector libm against the IEEE scalar build: rounding only
    np.testing.assert_allclose(one.t_end, ref.t_end, rtol=1e-12)
