"""The fixed-grid driver with terminal events, and that simulate and propagate both run on it.

References, each test saying which: closed-form trajectories (free fall, a throw, exponential
decay) whose crossing times are known exactly; an ``advance`` that returns the exact states, so
that the only error left is the cubic Hermite interpolant's, whose bound
``max|x''''| dt^4 / 384`` is known; and the driver itself, run on one trajectory at a time,
which a batch must reproduce to the bit.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import sympy as sp

from symdyn import Event, Model, State, simulate
from symdyn.errors import EventError, ShapeError, TimeStepError
from symdyn.montecarlo import propagate
from symdyn.montecarlo.engines import NumpyEngine
from symdyn.simulation import driver
from symdyn.simulation.driver import (
    DIVERGED,
    EVENT,
    NO_EVENT,
    SKIPPED,
    STARTED_PAST_EVENT,
    StepperAdvance,
    TerminalEvent,
    run_fixed_grid,
)
from symdyn.simulation.integrators import get_stepper

GRAVITY = 9.81  # m/s^2
DRAG = 0.005  # 1/m: quadratic drag of the batch tests (terminal speed 44 m/s)
EPS = np.finfo(float).eps


def free_fall(t, X):
    """h' = v, v' = -g, batched over rows."""
    return np.stack([X[..., 1], np.full(X.shape[:-1], -GRAVITY)], axis=-1)


def dragged_fall(t, X):
    """h' = v, v' = -g + k v^2 (falling: the drag pushes up), batched over rows."""
    return np.stack([X[..., 1], -GRAVITY + DRAG * X[..., 1] ** 2], axis=-1)


def height_event(rhs, level=0.0, direction=-1):
    """g = h - level, with f for the Hermite interpolant."""
    return TerminalEvent(
        g=lambda rows, t, X: X[..., 0] - level,
        rhs=lambda rows, t, X: rhs(t, X),
        direction=direction,
    )


def exact_tolerance(t_star, dt):
    """Where RK4 and the Hermite cubic are exact (a quadratic h(t)), what is left of the
    located time: the root finder's final bracket (4 eps of the step fraction, times dt) and
    the rounding of the states and of t0 + theta dt (8 eps of t*)."""
    return 4 * EPS * dt + 8 * EPS * t_star


class Spy:
    """Wraps an advance function and records each call's rows, start index and steps."""

    def __init__(self, advance):
        self.advance, self.calls = advance, []

    def __call__(self, rows, x, k, steps, path):
        self.calls.append((rows.copy(), k, steps, path))
        return self.advance(rows, x, k, steps, path)


def exact_advance(solution, dt):
    """An advance that returns the exact states ``solution(t, x_start_row)`` on the grid."""
    starts = {}

    def advance(rows, x, k, steps, path):
        for row, x_row in zip(rows, x):
            starts.setdefault(int(row), (k * dt, x_row.copy()))
        t = np.arange(k, k + steps + 1) * dt
        states = np.stack(
            [solution(t - starts[int(r)][0], starts[int(r)][1]) for r in rows], axis=1
        )  # (steps + 1, Na, n)
        return (states if path else states[-1:]), np.zeros(rows.size, dtype=bool)

    return advance


# --- a crossing located to the interpolant's error bound -------------------------------------


def test_free_fall_crossing_is_exact_to_rounding():
    # h = h0 - g t^2 / 2: RK4 integrates the quadratic exactly and the Hermite cubic reproduces
    # it, so the crossing at sqrt(2 h0 / g) carries only the root finder's bracket (4 eps of
    # the step fraction, times dt) and the rounding of t0 + theta dt (a few eps of t)
    h0, dt = 10.0, 0.1
    advance = StepperAdvance(get_stepper("rk4"), free_fall, dt)
    run = run_fixed_grid(advance, np.array([[h0, 0.0]]), dt=dt, n_steps=100, segment=1,
                         event=height_event(free_fall))  # fmt: skip
    exact = np.sqrt(2 * h0 / GRAVITY)
    assert run.status.tolist() == [EVENT]
    assert abs(run.t_end[0] - exact) <= exact_tolerance(exact, dt)
    assert run.end_step[0] == int(np.ceil(exact / dt))  # the end of the step that crossed
    # the state at the crossing: h = 0 (to rounding of h0) and v = -g t*
    assert abs(run.x_end[0, 0]) <= 64 * EPS * h0
    assert run.x_end[0, 1] == pytest.approx(-GRAVITY * exact, rel=1e-13)  # rounding only
    assert advance.n_evals == 4 * run.end_step[0]  # RK4: 4 calls a step, none past the step


@pytest.mark.parametrize("dt", [0.4, 0.2, 0.1])
def test_crossing_within_the_hermite_error_bound(dt):
    # x' = -x exactly, x(t) = x0 e^-t falls through c at t* = ln(x0 / c). With exact states
    # and derivatives at the step ends, the located state is off by at most the Hermite
    # bound max|x''''| dt^4 / 384 (x'''' = x, at most x(t_k) in the step), and the time by
    # that over |x'| at the crossing (= c), plus the root finder's few ulps.
    x0, c = 2.0, 0.3
    exact = np.log(x0 / c)
    k = int(exact // dt)
    bound = x0 * np.exp(-k * dt) * dt**4 / 384 / c
    event = TerminalEvent(g=lambda rows, t, X: X[..., 0] - c, rhs=lambda rows, t, X: -X,
                          direction=-1)  # fmt: skip
    advance = exact_advance(lambda t, x: x * np.exp(-t)[:, None], dt)
    run = run_fixed_grid(advance, np.array([[x0]]), dt=dt, n_steps=int(3 / dt), segment=4,
                         event=event)  # fmt: skip
    assert run.status.tolist() == [EVENT]
    error = abs(run.t_end[0] - exact)
    assert error <= bound + 8 * EPS * exact, (error, bound)
    assert abs(run.x_end[0, 0] - c) <= c * bound + 8 * EPS  # |x'| = c at the crossing


# --- batch and single trajectories agree to the bit -----------------------------------------

BATCH_X0 = np.array([
    [100.0, 0.0],  # falls through 0
    [150.0, 3.0],  # thrown up first
    [-1.0, 0.0],  # starts past the event
    [5000.0, 0.0],  # does not land before the end
    [220.0, -10.0],
    [0.5, -20.0],  # lands within the first step
])  # fmt: skip


@pytest.mark.parametrize("segment", [1, 7, 32])
def test_batch_and_single_runs_agree_bit_for_bit(segment):
    dt, n_steps = 0.05, 300
    event = height_event(dragged_fall)

    def run(x0, seg):
        advance = StepperAdvance(get_stepper("rk4"), dragged_fall, dt)
        return run_fixed_grid(advance, x0, dt=dt, n_steps=n_steps, segment=seg, event=event)

    batch = run(BATCH_X0, segment)
    assert batch.status.tolist() == [EVENT, EVENT, STARTED_PAST_EVENT, NO_EVENT, EVENT, EVENT]
    for i, x0 in enumerate(BATCH_X0):
        alone = run(x0[None], segment)
        for name in ("status", "t_end", "x_end", "end_step"):
            np.testing.assert_array_equal(getattr(alone, name)[0], getattr(batch, name)[i])
    # and the segment length changes nothing: the event is tested at every grid point
    one_step = run(BATCH_X0, 1)
    for name in ("status", "t_end", "x_end", "end_step"):
        np.testing.assert_array_equal(getattr(one_step, name), getattr(batch, name))


def test_path_of_a_batch_ends_at_each_trajectory_s_end():
    dt = 0.05
    advance = StepperAdvance(get_stepper("rk4"), dragged_fall, dt)
    run = run_fixed_grid(advance, BATCH_X0, dt=dt, n_steps=300, segment=32,
                         event=height_event(dragged_fall), keep_path=True)  # fmt: skip
    assert run.path.shape == (301, len(BATCH_X0), 2)  # one trajectory runs to the end
    for i, end in enumerate(run.end_step):
        assert np.isfinite(run.path[: end + 1, i]).all()
        assert np.isnan(run.path[end + 1 :, i]).all()
    assert run.end_step[2] == 0 and run.t_end[2] == 0.0  # started past: nothing integrated
    np.testing.assert_array_equal(run.x_end[2], BATCH_X0[2])
    np.testing.assert_array_equal(run.x_end[3], run.path[-1, 3])


# --- no event, direction, first step, start past, skipped, diverged -------------------------


def test_without_an_event_every_trajectory_runs_to_the_end():
    dt, n_steps = 0.1, 40
    spy = Spy(StepperAdvance(get_stepper("rk4"), free_fall, dt))
    x0 = np.array([[10.0, 0.0], [-5.0, 1.0]])
    run = run_fixed_grid(spy, x0, dt=dt, n_steps=n_steps, segment=32, keep_path=True)
    assert run.status.tolist() == [NO_EVENT, NO_EVENT]
    assert run.t_end.tolist() == [n_steps * dt] * 2
    assert run.end_step.tolist() == [n_steps] * 2
    assert run.path.shape == (n_steps + 1, 2, 2)
    np.testing.assert_array_equal(run.x_end, run.path[-1])
    t = n_steps * dt  # RK4 is exact on the quadratic (to rounding, 1e-12 of 10 m)
    np.testing.assert_allclose(run.x_end[:, 0], x0[:, 0] + x0[:, 1] * t - GRAVITY * t**2 / 2,
                               rtol=1e-12)  # fmt: skip
    # segments end at multiples of 32 steps from t = 0
    assert [(k, steps) for _, k, steps, _ in spy.calls] == [(0, 32), (32, 8)]
    # an event that does not happen within the horizon: the same end
    late = run_fixed_grid(StepperAdvance(get_stepper("rk4"), free_fall, dt), x0, dt=dt,
                          n_steps=n_steps, segment=32,
                          event=height_event(free_fall, level=-1e6))  # fmt: skip
    assert late.status.tolist() == [NO_EVENT, NO_EVENT]
    np.testing.assert_array_equal(late.x_end, run.x_end)


def test_no_path_is_asked_for_without_an_event():
    spy = Spy(StepperAdvance(get_stepper("euler"), free_fall, 0.1))
    run = run_fixed_grid(spy, np.array([[1.0, 0.0]]), dt=0.1, n_steps=5, segment=32)
    assert [path for *_, path in spy.calls] == [False]
    assert run.path is None


def throw_crossing_time(h0, v0, level):
    """The first t > 0 with h0 + v0 t - g t^2 / 2 = level, by the root formula free of
    cancellation (a difference of nearly equal terms would cost ~1e-16 s here)."""
    root = np.sqrt(v0**2 - 2 * GRAVITY * (level - h0))
    if level > h0:  # both roots positive, the first is the smaller: 2 c / (v0 + root)
        return 2 * (level - h0) / (v0 + root)
    return (v0 + root) / GRAVITY if v0 >= 0 else 2 * (level - h0) / (v0 - root)


# thrown up through level 15 m: from below it rises through it first; from above it falls
THROWS = [
    (0.0, 20.0, 1, EVENT), (0.0, 20.0, 0, EVENT), (0.0, 20.0, -1, STARTED_PAST_EVENT),
    (20.0, 10.0, -1, EVENT), (20.0, 10.0, 0, EVENT), (20.0, 10.0, 1, STARTED_PAST_EVENT),
]  # fmt: skip


@pytest.mark.parametrize(("h0", "v0", "direction", "status"), THROWS)
def test_direction_selects_the_crossing(h0, v0, direction, status):
    # a falling event cannot happen from below its level (g < 0 at the start), a rising one
    # from above; direction 0 takes the first crossing either way
    level, dt = 15.0, 0.05
    advance = StepperAdvance(get_stepper("rk4"), free_fall, dt)
    run = run_fixed_grid(advance, np.array([[h0, v0]]), dt=dt, n_steps=100, segment=1,
                         event=height_event(free_fall, level, direction))  # fmt: skip
    assert run.status.tolist() == [status]
    if status == EVENT:
        exact = throw_crossing_time(h0, v0, level)
        assert abs(run.t_end[0] - exact) <= exact_tolerance(exact, dt)
        assert np.sign(run.x_end[0, 1]) == (1.0 if h0 < level else -1.0)  # rising or falling


def test_event_in_the_first_step():
    h0, v0, dt = 0.5, -20.0, 0.05  # lands at t = 0.0249...: inside [0, dt]
    exact = throw_crossing_time(h0, v0, 0.0)
    spy = Spy(StepperAdvance(get_stepper("rk4"), free_fall, dt))
    run = run_fixed_grid(spy, np.array([[h0, v0]]), dt=dt, n_steps=100, segment=1,
                         event=height_event(free_fall), keep_path=True)  # fmt: skip
    assert 0 < exact < dt
    assert run.status.tolist() == [EVENT] and run.end_step.tolist() == [1]
    assert abs(run.t_end[0] - exact) <= exact_tolerance(exact, dt)
    assert len(spy.calls) == 1 and run.path.shape == (2, 1, 2)


def test_start_past_the_event_or_on_it():
    spy = Spy(StepperAdvance(get_stepper("rk4"), free_fall, 0.1))
    x0 = np.array([[-1.0, 0.0], [0.0, 1.0], [2.0, 0.0]])
    run = run_fixed_grid(spy, x0, dt=0.1, n_steps=10, segment=32,
                         event=height_event(free_fall, direction=0))  # fmt: skip
    # g = 0 at the start is past for any direction; g < 0 is not past for direction 0
    assert run.status.tolist() == [NO_EVENT, STARTED_PAST_EVENT, EVENT]
    assert run.t_end[1] == 0.0 and run.end_step[1] == 0
    np.testing.assert_array_equal(run.x_end[1], x0[1])
    assert all(1 not in rows for rows, *_ in spy.calls)  # never advanced


def test_skipped_rows_are_not_advanced():
    spy = Spy(StepperAdvance(get_stepper("rk4"), free_fall, 0.1))
    x0 = np.array([[10.0, 0.0], [20.0, 0.0], [30.0, 0.0]])
    run = run_fixed_grid(spy, x0, dt=0.1, n_steps=10, segment=32,
                         skip=np.array([False, True, False]))  # fmt: skip
    assert run.status.tolist() == [NO_EVENT, SKIPPED, NO_EVENT]
    assert np.isnan(run.t_end[1]) and np.isnan(run.x_end[1]).all()
    assert all(rows.tolist() == [0, 2] for rows, *_ in spy.calls)


def test_flagged_divergence_ends_a_trajectory_at_its_first_non_finite_point():
    # x' = x^2 from x0 blows up at t = 1 / x0; an advance that flags and freezes it at NaN
    dt = 0.01
    rk4 = get_stepper("rk4")

    def advance(rows, x, k, steps, path):
        states = [x]
        with np.errstate(over="ignore", invalid="ignore"):
            for j in range(k, k + steps):
                y, _ = rk4.step(lambda t, X: X**2, j * dt, states[-1], dt)
                states.append(np.where(np.isfinite(y), y, np.nan))
        S = np.stack(states)
        bad = ~np.isfinite(S[-1]).all(axis=1)
        return (S if path else S[-1:]), bad

    x0 = np.array([[0.5], [5.0]])  # 5.0 blows up at t = 0.2, 0.5 not before t = 1
    never = TerminalEvent(g=lambda rows, t, X: X[..., 0] + 1.0, rhs=lambda rows, t, X: X**2,
                          direction=-1)  # x rises: x = -1 is not crossed  # fmt: skip
    run = run_fixed_grid(advance, x0, dt=dt, n_steps=100, segment=32, event=never)
    assert run.status.tolist() == [NO_EVENT, DIVERGED]
    # RK4 overflows a few steps after the exact blow-up at t = 0.2; the row starting at 0.5
    # blows up at t = 2 only
    assert 0.2 <= run.t_end[1] < 0.5 and np.isnan(run.x_end[1]).all()
    S, _ = advance(np.array([1]), x0[1:], 0, 100, True)
    assert run.end_step[1] == np.flatnonzero(np.isnan(S[:, 0, 0]))[0]  # the first NaN point
    assert run.t_end[1] == run.end_step[1] * dt
    no_path = run_fixed_grid(advance, x0, dt=dt, n_steps=100, segment=32)
    assert no_path.status.tolist() == [NO_EVENT, DIVERGED]
    assert np.isnan(no_path.t_end[1])  # only known to lie within its segment


def test_bad_arguments_are_refused():
    advance = StepperAdvance(get_stepper("rk4"), free_fall, 0.1)
    with pytest.raises(ShapeError, match=r"\(N, n\)"):
        run_fixed_grid(advance, np.zeros(2), dt=0.1, n_steps=3, segment=1)
    with pytest.raises(ShapeError, match="skip"):
        run_fixed_grid(advance, np.zeros((2, 2)), dt=0.1, n_steps=3, segment=1,
                       skip=np.zeros(3, dtype=bool))  # fmt: skip
    with pytest.raises(TimeStepError, match="n_steps"):
        run_fixed_grid(advance, np.zeros((1, 2)), dt=0.1, n_steps=0, segment=1)
    with pytest.raises(TimeStepError, match="segment"):
        run_fixed_grid(advance, np.zeros((1, 2)), dt=0.1, n_steps=3, segment=0)
    with pytest.raises(TimeStepError, match="dt"):
        run_fixed_grid(advance, np.zeros((1, 2)), dt=-0.1, n_steps=3, segment=1)
    with pytest.raises(EventError, match="direction"):
        TerminalEvent(g=lambda rows, t, X: X[..., 0], rhs=free_fall, direction=2)
    scalar = TerminalEvent(g=lambda rows, t, X: 1.0, rhs=free_fall, direction=-1)
    with pytest.raises(EventError, match="shape"):
        run_fixed_grid(advance, np.ones((2, 2)), dt=0.1, n_steps=3, segment=1, event=scalar)
    with pytest.raises(TypeError, match="AbstractStepper"):
        StepperAdvance("rk4", free_fall, 0.1)


# --- simulate and propagate both run on the driver ------------------------------------------


@pytest.fixture
def fall_model():
    h, v = sp.symbols("h v")
    return Model("fall", [State("h", "m"), State("v", "m/s")], [], [], [v, -GRAVITY + 0 * h],
                 events=[Event("ground", h, direction=-1)])  # fmt: skip


def _spy_on_driver(monkeypatch, module_name):
    module = importlib.import_module(module_name)
    calls = []

    def spy(advance, x0, **kwargs):
        calls.append(kwargs)
        return driver.run_fixed_grid(advance, x0, **kwargs)

    monkeypatch.setattr(module, "run_fixed_grid", spy)
    return calls


def test_simulate_runs_on_the_driver(monkeypatch, fall_model):
    calls = _spy_on_driver(monkeypatch, "symdyn.simulation.simulate")
    traj = simulate(fall_model, {"h": 10.0}, t_final=5.0, dt=0.1, event="ground")
    assert len(calls) == 1 and calls[0]["segment"] == 1 and calls[0]["event"] is not None
    assert traj.t[-1] == pytest.approx(np.sqrt(20 / GRAVITY), abs=1e-12)  # exact: see above
    simulate(fall_model, {"h": 10.0}, t_final=1.0, dt=0.1)
    assert len(calls) == 2 and calls[1]["event"] is None and calls[1]["segment"] == 10


def test_propagate_runs_on_the_driver(monkeypatch, fall_model):
    calls = _spy_on_driver(monkeypatch, "symdyn.montecarlo.propagate")
    engine = NumpyEngine(fall_model)
    x0 = np.array([[10.0, 0.0], [20.0, 0.0]])
    out = propagate(engine, x0, np.zeros((2, 0)), np.zeros((2, 0)), dt=0.1, n_steps=50,
                    event=fall_model.event("ground"))  # fmt: skip
    assert len(calls) == 1 and calls[0]["segment"] == 32 and calls[0]["event"] is not None
    np.testing.assert_allclose(out.t_end, np.sqrt(2 * x0[:, 0] / GRAVITY), atol=1e-12)
    assert out.status.tolist() == [EVENT, EVENT]
