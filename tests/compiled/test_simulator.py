"""The single-trajectory C simulator (issue 14 item 1): ``simulate(..., backend="c")``.

References are the NumPy path of :func:`symdyn.simulate` (the same lowering, the same tableau,
the same order of operations) and closed forms. Tolerances:

- strict build against NumPy, open loop: bit-equal (IEEE, no contraction, libm called as the
  ``math`` code of the NumPy path calls it: the same operations in the same order); with
  feedback 1e-14: NumPy's ``@`` sums the gain's dot products in another order than the C loop;
- fast build (what ``backend="c"`` runs) against NumPy, 1e-12 relative (each state against its
  own largest magnitude over the run), every built-in model and every fixed-step method: the
  fast build contracts products into FMAs and may merge ``sin``/``cos`` into ``sincos``,
  which changes roundings (about 1e-16 per operation, ~1e-14 after 1000 steps of these
  well-conditioned runs), never the method;
- backward Euler, the same 1e-12: both stop Newton's iteration by the same rule
  (``max|dy| <= 1e-12 (1 + max|y|)``) from the same predictor, so they take the same
  iterations (``n_evals`` is asserted equal: a different count would be a different stopping
  decision, not rounding) and end at the same iterate up to rounding; the C solves
  ``(I - dt J) dy = -G`` by its own LU with partial pivoting, NumPy by LAPACK's ``dgesv``
  (another order of operations). Were an iteration to stop one step apart, the states would
  differ by at most the last update, bounded by the tolerance 1e-12 (1 + max|y|);
- event times, 1e-9 s (the issue's bound), against the NumPy path and, for the double
  integrator, the closed form.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import symdyn
from symdyn.compiled import CompilerNotFoundError, find_compiler
from symdyn.errors import (
    DivergenceError,
    EventError,
    GimbalLockError,
    InputSpecError,
    ModelError,
    ShapeError,
    UnknownMethodError,
    UnstableStepError,
)
from symdyn.simulation.backends import backend_names
from symdyn.simulation.inputs import LinearFeedback, Sampled

try:
    find_compiler()
    NO_COMPILER = ""
except CompilerNotFoundError as exc:
    NO_COMPILER = str(exc)

#: The mark of every test that runs the C simulator (the other test_sim_c files share it).
NEEDS_COMPILER = pytest.mark.skipif(
    bool(NO_COMPILER), reason=f"the C simulator is compiled C: {NO_COMPILER}"
)
pytestmark = NEEDS_COMPILER

METHODS = ("euler", "rk2", "rk4")
#: Every fixed-step method the C simulator runs.
ALL_METHODS = (*METHODS, "backward-euler")
STEPS = 1000


@pytest.fixture(autouse=True, scope="module")
def private_cache(tmp_path_factory):
    """Compiled simulators go to a temporary cache, not the user's (autouse, module scope:
    the other test_sim_c files import it, and each module gets its own)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SYMDYN_CACHE", str(tmp_path_factory.mktemp("sim-c-cache")))
        yield


def assert_agrees(x: np.ndarray, reference: np.ndarray, rtol: float) -> None:
    """|x - ref| <= rtol max_t |ref_j| + 1e-15 max |ref|, per state j and time.

    The absolute term is a few roundings of the largest state: what a state that is exactly
    0 in exact arithmetic picks up (the yaw rate of the symmetric quadrotor under symmetric
    feedback is 0.0 on one path and 1e-17 on the other); relative to its own scale that noise
    would read as 1.
    """
    scale = np.abs(reference).max(axis=0)
    bound = rtol * scale + 1e-15 * np.abs(reference).max()
    worst = np.abs(x - reference).max(axis=0)
    assert (worst <= bound).all(), f"worst |x - ref| per state {worst}, allowed {bound}"


def _quadrotor_feedback(model):
    """Attitude feedback about a thrust near 0: the one-sided thrusters clip at 0."""
    x0, _ = model.operating_point_values("hover")
    K = np.zeros((4, 12))
    K[0, 6], K[2, 6], K[1, 7], K[3, 7] = 1.0, -1.0, 1.0, -1.0
    return LinearFeedback(np.full(4, 0.005), K, x0)


@functools.cache
def scenarios():
    """(model, x0, u, dt) per built-in model: constants, a sampled law and feedback."""
    quad = symdyn.load_model("quadrotor")
    xh, uh = quad.operating_point_values("hover")
    x_quad = xh + np.r_[np.zeros(6), 0.01, -0.01, 0.02, 0.1, 0.0, 0.0]
    grid = np.arange(STEPS + 1) * 1e-2
    craft = symdyn.load_model("point_mass_spacecraft")
    xc, uc = craft.operating_point_values("hover")
    mars = symdyn.load_model("mars_entry")
    xm, um = mars.operating_point_values("entry")
    return {
        "bicycle": (symdyn.load_model("bicycle"), [0.0, 0.0, 0.1], [0.2], 1e-2),
        # samples off the grid, interpolated: every stage time reads its own value
        "bicycle-linear": (symdyn.load_model("bicycle"), [0.0, 0.0, 0.1],
                           Sampled([0.0, 3.3, 7.1], [0.3, -0.2, 0.1], hold="linear"), 1e-2),
        "double_integrator": (symdyn.load_model("double_integrator"), [0.0, 1.0],
                              Sampled(grid, np.sin(grid)), 1e-2),
        "mars_entry": (mars, xm, um, 0.05),
        "point_mass_spacecraft": (craft, xc + 0.1, LinearFeedback(uc, np.eye(6), xc), 1e-2),
        "quadrotor": (quad, x_quad, uh * np.array([1.001, 0.999, 1.0005, 0.9995]), 1e-3),
        "quadrotor-feedback": (quad, x_quad, _quadrotor_feedback(quad), 1e-3),
        # tumbling, wheels spun, motors driving: the quaternion normalised after each step
        "reaction_wheel_spacecraft": (symdyn.load_model("reaction_wheel_spacecraft"),
                                      [1.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.5, 0.5, 1.0, -0.3],
                                      [0.05, -0.02, 0.01, 0.0, 0.1, 0.0], 1e-2),
    }  # fmt: skip


def test_every_built_in_model_has_a_scenario():
    names = {name.split("-")[0] for name in scenarios()}
    assert names == {info.name for info in symdyn.list_models()}


@pytest.mark.filterwarnings("ignore::symdyn.SaturationWarning")  # the same on both paths
@pytest.mark.parametrize("method", ALL_METHODS)
@pytest.mark.parametrize("name", list(scenarios()))
def test_c_backend_agrees_with_numpy(name, method):
    """Every built-in model (and a sampled and a feedback law), every method, 1000 steps."""
    model, x0, u, dt = scenarios()[name]
    kwargs = dict(t_final=STEPS * dt, dt=dt, method=method)
    with np.errstate(all="ignore"):
        ref = symdyn.simulate(model, x0, u, **kwargs)
    got = symdyn.simulate(model, x0, u, backend="c", **kwargs)
    assert got.x.shape == ref.x.shape == (STEPS + 1, model.n_states)
    np.testing.assert_array_equal(got.t, ref.t)
    assert_agrees(got.x, ref.x, 1e-12)
    assert_agrees(got.u, ref.u, 1e-12)
    np.testing.assert_array_equal(got.saturated, ref.saturated)
    assert (got.method, got.n_evals) == (ref.method, ref.n_evals)


def test_feedback_scenarios_saturate():
    """The feedback scenarios exercise the clipping (else they would test less than they say)."""
    for name in ("point_mass_spacecraft", "quadrotor-feedback"):
        model, x0, u, dt = scenarios()[name]
        with pytest.warns(symdyn.SaturationWarning):
            traj = symdyn.simulate(model, x0, u, t_final=STEPS * dt, dt=dt, backend="c")
        assert traj.saturated.any()


@pytest.mark.filterwarnings("ignore::symdyn.SaturationWarning")
@pytest.mark.parametrize("method", METHODS)
def test_strict_build_is_bit_equal_to_numpy_open_loop(method):
    from symdyn.compiled.simulator import CSimulator

    model, x0, u, dt = scenarios()["quadrotor"]
    sim = CSimulator.build(model, fast=False)
    ref = symdyn.simulate(model, x0, u, t_final=STEPS * dt, dt=dt, method=method,
                          saturate=False)  # fmt: skip
    got = sim.run(x0, dt, STEPS, u_table=np.tile(u, (STEPS, 1)), method=method, bounds=False)
    np.testing.assert_array_equal(got.x, ref.x)
    model, x0, law, dt = scenarios()["quadrotor-feedback"]
    ref = symdyn.simulate(model, x0, law, t_final=STEPS * dt, dt=dt, method=method)
    got = sim.run(x0, dt, STEPS, feedback=law, method=method)
    assert_agrees(got.x, ref.x, 1e-14)


def test_held_table_and_every_against_closed_form():
    """x'' = u with u held over each step: RK4 (and RK2) are exact for the piecewise
    quadratic, so the samples are the closed form to rounding."""
    from symdyn.compiled.simulator import CSimulator

    sim = CSimulator.build(scenarios()["double_integrator"][0])
    dt, n, every = 0.1, 40, 4
    u = np.where(np.arange(n) < 20, 1.0, -1.0)[:, None]
    for method in ("rk2", "rk4"):
        result = sim.run([0.0, 0.0], dt, n, u_table=u, every=every, method=method)
        v = np.concatenate([[0.0], np.cumsum(u[:, 0] * dt)])
        x = np.concatenate([[0.0], np.cumsum(v[:-1] * dt + u[:, 0] * dt**2 / 2)])
        np.testing.assert_allclose(result.x, np.c_[x, v][::every], rtol=0, atol=1e-13)
        np.testing.assert_allclose(result.t, np.arange(n // every + 1) * every * dt)
    with pytest.raises(UnknownMethodError, match="rk4"):
        sim.run([0.0, 0.0], dt, n, u_table=u, method="rk45")
    with pytest.raises(ShapeError):
        sim.run([0.0, 0.0], dt, n, u_table=u[:-1])


def test_divergence_and_gimbal_lock_stop_with_the_numpy_errors():
    model = symdyn.load_model("double_integrator")
    run = dict(t_final=1.0, dt=1e-2, method="euler")
    errors = []
    for backend in ("numpy", "c"):
        with np.errstate(over="ignore"), pytest.raises(DivergenceError) as info:
            symdyn.simulate(model, [1.7e308, 1.7e308], [0.0], backend=backend, **run)
        errors.append(info.value)
    assert str(errors[1]) == str(errors[0])  # the same step, time and advice
    assert (errors[1].step, errors[1].t) == (errors[0].step, errors[0].t)
    quad, *_ = scenarios()["quadrotor"]
    x = np.zeros(12)
    # pitching up slowly (1e-7 rad a step) from 1e-5 below theta = pi/2: a stage lands within
    # the guard's tolerance (|cos theta| < 1e-6) after about 90 steps, on both paths
    x[7], x[10] = np.pi / 2 - 1e-5, 1e-4
    hover = quad.operating_point_values("hover")[1]
    for backend in ("numpy", "c"):
        with pytest.raises(GimbalLockError, match="backend 'c'" if backend == "c" else None):
            symdyn.simulate(quad, x, hover, t_final=1.0, dt=1e-3, backend=backend)


def test_unstable_step_is_refused_as_on_numpy():
    model = scenarios()["point_mass_spacecraft"][0]
    xc, uc = model.operating_point_values("hover")
    law = LinearFeedback(uc, 1e4 * np.eye(6), xc)
    with pytest.raises(UnstableStepError):
        symdyn.simulate(model, xc, law, t_final=1.0, dt=0.1, backend="c")


def test_what_the_c_backend_refuses():
    model, x0, u, dt = scenarios()["quadrotor"]
    run = dict(t_final=0.01, dt=dt, backend="c")
    with pytest.raises(InputSpecError, match="LinearFeedback and Expression"):
        symdyn.simulate(model, x0, lambda t: u, **run)
    for method in ("casadi-rk", "cvodes"):
        with pytest.raises(
            UnknownMethodError, match=f"euler, rk2, rk4, backward-euler, not '{method}'"
        ):
            symdyn.simulate(model, x0, u, method=method, **run)
    with pytest.raises(ModelError, match="post_step"):
        symdyn.simulate(model, x0, u, post_step=lambda t, x: x, **run)
    with pytest.raises(ModelError, match="one trajectory"):
        symdyn.simulate(model, np.tile(x0, (2, 1)), u, **run)
    with pytest.raises(UnknownMethodError, match="did you mean 'c'|'c'"):
        symdyn.simulate(model, x0, u, t_final=0.01, dt=dt, backend="cc")
    assert backend_names() == ("numpy", "c", "auto")


@pytest.mark.parametrize("method", ALL_METHODS)
def test_terminal_event_detected_in_c_agrees_with_numpy(method):
    """mars_entry's parachute deployment: C stops after the crossing step, which the NumPy
    driver's Hermite location then places; the time agrees to 1e-9 s (the issue's bound; it
    is ~1e-13 here, the fast build's roundings over ~3800 steps)."""
    mars, xm, um, dt = scenarios()["mars_entry"]
    run = dict(t_final=600.0, dt=dt, method=method, event="deploy")
    ref = symdyn.simulate(mars, xm, um, **run)
    got = symdyn.simulate(mars, xm, um, backend="c", **run)
    assert got.x.shape == ref.x.shape and got.notes == ref.notes
    assert abs(got.t[-1] - ref.t[-1]) <= 1e-9
    np.testing.assert_array_equal(got.t[:-1], ref.t[:-1])
    assert_agrees(got.x, ref.x, 1e-12)
    assert got.n_evals == ref.n_evals


@pytest.mark.parametrize("method", ALL_METHODS)
def test_event_of_a_pushed_double_integrator(method):
    """A terminal event added to the double integrator: x rises through 1 under u = 0.3 from
    rest. RK2 and RK4 are exact for the quadratic x = u t^2 / 2 and the Hermite location is
    exact for it, so the time is the closed form sqrt(2 / u) to rounding (1e-12 s: a few
    roundings of t ~ 2.6 through the location's iteration); every method agrees with the
    NumPy path's location to the issue's 1e-9 s (it is bit-equal here)."""
    import dataclasses

    from symdyn.model.events import Event

    base = symdyn.load_model("double_integrator")
    model = dataclasses.replace(
        base, events=(Event("mark", base.symbol("x") - 1, direction=1, terminal=True),)
    )
    run = dict(t_final=5.0, dt=1e-2, method=method, event="mark")
    ref = symdyn.simulate(model, [0.0, 0.0], [0.3], **run)
    got = symdyn.simulate(model, [0.0, 0.0], [0.3], backend="c", **run)
    assert got.notes == ref.notes and got.x.shape == ref.x.shape
    assert abs(got.t[-1] - ref.t[-1]) <= 1e-9
    assert_agrees(got.x, ref.x, 1e-12)
    if method in ("rk2", "rk4"):
        assert abs(got.t[-1] - np.sqrt(2 / 0.3)) <= 1e-12


def test_event_that_does_not_happen_and_one_already_past():
    mars, xm, um, dt = scenarios()["mars_entry"]
    short = dict(t_final=10.0, dt=dt, event="deploy")
    ref = symdyn.simulate(mars, xm, um, **short)
    got = symdyn.simulate(mars, xm, um, backend="c", **short)
    assert got.notes == ref.notes == ("event 'deploy' did not happen before t_final",)
    assert_agrees(got.x, ref.x, 1e-12)
    low = np.array(xm, dtype=float)
    low[0] = 1000.0  # below the deployment altitude
    messages = []
    for backend in ("numpy", "c"):
        with pytest.raises(EventError) as info:
            symdyn.simulate(mars, low, um, backend=backend, **short)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_second_build_is_a_cache_hit(tmp_path):
    from symdyn.compiled import library_cache
    from symdyn.compiled.simulator import CSimulator

    model = scenarios()["bicycle"][0]
    first = CSimulator.build(model, cache=tmp_path)
    calls = []
    real = library_cache.compile_library
    try:
        library_cache.compile_library = lambda *a, **k: calls.append(a) or real(*a, **k)
        second = CSimulator.build(model, cache=tmp_path)
    finally:
        library_cache.compile_library = real
    assert second.library == first.library and not calls
