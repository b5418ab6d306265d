"""Events: declaration checks, a model's events, and locating zero crossings on a fixed grid.

References, each test saying which: hand-made sign sequences for :func:`crossing_steps`;
cubic trajectories with a known root, which the cubic Hermite interpolant reproduces exactly,
so :func:`locate_crossings` must find the root to round-off; the closed-form fall with
quadratic drag and scipy's ``solve_ivp`` (DOP853, rtol = atol = 1e-12, with events) for the
order of the whole chain RK4 + Hermite + root finding, whose fitted log-log slope must be 4.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from symdyn import Input, Model, ModelError, Parameter, State
from symdyn.errors import EventError, ShapeError, UndeclaredSymbolError
from symdyn.model.events import Event, event_function
from symdyn.simulation.event_location import crossing_steps, locate_crossings
from symdyn.simulation.integrators import get_stepper, integrate_fixed

x, v, u, x_wall, c = sp.symbols("x v u x_wall c")


def cart(events=(), **kwargs) -> Model:
    """x' = v, v' = u - c v with a wall at x_wall."""
    return Model(
        "cart",
        [State("x", "m"), State("v", "m/s")],
        [Input("u", "N")],
        [Parameter("x_wall", 1.0, "m"), Parameter("c", 0.5, "1/s", positive=True)],
        [v, u - c * v],
        events=events,
        **kwargs,
    )


# --- Event ----------------------------------------------------------------------------------


def test_event_holds_its_declaration():
    event = Event("wall", x - x_wall, direction=1, terminal=False, description="hits the wall")
    assert (event.name, event.direction, event.terminal) == ("wall", 1, False)
    assert str(event) == "wall: x - x_wall rises through 0"
    assert Event("wall", x - x_wall).direction == 0
    assert Event("wall", x - x_wall, direction=np.int64(-1)).direction == -1


@pytest.mark.parametrize("name", ["", "1x", "has space", "class", "x-y", 3, None])
def test_event_name_must_be_an_identifier(name):
    with pytest.raises(EventError, match="identifier"):
        Event(name, x - x_wall)


@pytest.mark.parametrize("direction", [2, -2, 0.5, 1.0, "1", True, None])
def test_event_direction_must_be_minus_one_zero_or_one(direction):
    with pytest.raises(EventError, match="direction"):
        Event("wall", x - x_wall, direction=direction)


@pytest.mark.parametrize("expr", ["x - 1", 1.5, 3, sp.Matrix([x]), sp.Eq(x, 1), None])
def test_event_expression_must_be_a_sympy_expression(expr):
    with pytest.raises(EventError, match="sympy expression"):
        Event("wall", expr)


@pytest.mark.parametrize("expr", [sp.Integer(3), sp.pi - 3, sp.Float(0.0)])
def test_constant_event_expression_is_refused(expr):
    with pytest.raises(EventError, match="constant"):
        Event("wall", expr)


def test_event_terminal_must_be_a_bool():
    with pytest.raises(EventError, match="terminal"):
        Event("wall", x - x_wall, terminal="yes")


def test_event_error_is_a_model_error_and_a_value_error():
    with pytest.raises(ModelError):
        Event("1x", x)
    with pytest.raises(ValueError):
        Event("1x", x)


# --- Model.events ---------------------------------------------------------------------------


def test_model_event_lookup():
    wall = Event("wall", x - x_wall, direction=1)
    stop = Event("stop", v, direction=-1, terminal=False)
    model = cart([wall, stop])
    assert model.events == (wall, stop)
    assert model.event("stop") is stop
    with pytest.raises(EventError, match=r"no event 'crash'; its events are: wall, stop"):
        model.event("crash")
    with pytest.raises(EventError, match="declares no events"):
        cart().event("wall")


def test_model_events_from_a_list_become_a_tuple():
    assert isinstance(cart([Event("wall", x - x_wall)]).events, tuple)


def test_model_refuses_undeclared_symbols_in_an_event():
    with pytest.raises(UndeclaredSymbolError, match="event 'wall'.*x_floor"):
        cart([Event("wall", x - sp.Symbol("x_floor"))])


def test_model_refuses_time_in_an_event():
    with pytest.raises(UndeclaredSymbolError, match="event 'late'"):
        cart([Event("late", sp.Symbol("t") - 3)])


def test_model_refuses_duplicate_event_names():
    with pytest.raises(EventError, match="'wall' is declared twice"):
        cart([Event("wall", x - x_wall), Event("wall", v)])


def test_model_refuses_events_that_are_not_events():
    with pytest.raises(EventError, match="Event objects"):
        cart([x - x_wall])


def test_event_name_clash_with_a_sympy_constant_is_refused():
    pi = sp.Symbol("pi")
    with pytest.raises(ModelError, match="pi names both"):
        Model("m", [State("x")], [], [Parameter("pi", 3.0)], [pi * x],
              events=[Event("turn", x - sp.pi)])  # fmt: skip


def test_from_eom_keeps_the_events():
    from symdyn import ForceInput, point_mass

    m = sp.Symbol("m")
    eom = point_mass(m, [ForceInput("F")], axes="x", velocity_names=["v"])
    event = Event("far", sp.Symbol("x") - 10)
    model = Model.from_eom("di", eom, [Parameter("m", 1.0, positive=True)], events=[event])
    assert model.events == (event,)


# --- event_function -------------------------------------------------------------------------


def test_event_function_is_row_wise():
    model = cart([Event("wall", x - x_wall * (1 + u))])
    g = event_function(model, "wall")
    X = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, 5.0]])
    assert g(X, np.zeros(1), None).tolist() == [-1.0, 1.0, 0.0]  # default x_wall = 1
    U = np.array([[0.0], [1.0], [2.0]])
    P = np.array([[1.0, 0.5], [2.0, 0.5], [0.5, 0.5]])
    assert g(X, U, P).tolist() == [-1.0, -2.0, -0.5]
    assert g(X, U, np.array([2.0, 0.5])).tolist() == [-2.0, -2.0, -5.0]


def test_event_function_on_a_grid_of_points_per_trajectory():
    # (S, N, n): each trajectory's u and p serve all of its S points
    model = cart([Event("wall", x - x_wall * (1 + u))])
    g = event_function(model, "wall")
    rng = np.random.default_rng(4)
    S = rng.normal(size=(5, 3, 2))
    U, P = rng.normal(size=(3, 1)), rng.normal(size=(3, 2))
    grid = g(S, U, P)
    assert grid.shape == (5, 3)
    for k in range(5):
        assert grid[k].tolist() == g(S[k], U, P).tolist()
    assert event_function(model, "wall")(S, np.zeros(1), None).shape == (5, 3)


def test_event_function_of_inputs_and_parameters_only_is_still_one_value_per_row():
    model = cart([Event("pushing", u - x_wall)])
    g = event_function(model, model.event("pushing"))
    out = g(np.zeros((4, 2)), np.array([3.0]), None)
    assert out.shape == (4,) and out.dtype == float
    assert out.tolist() == [2.0] * 4


def test_event_function_shapes_are_checked():
    g = event_function(cart([Event("wall", x - x_wall)]), "wall")
    with pytest.raises(ShapeError, match=r"x must have shape \(N, 2\) or \(S, N, 2\)"):
        g(np.zeros(2), np.zeros(1), None)
    with pytest.raises(ShapeError, match="u must have shape"):
        g(np.zeros((3, 2)), np.zeros((2, 1)), None)
    with pytest.raises(ShapeError, match="p must have shape"):
        g(np.zeros((3, 2)), np.zeros(1), np.zeros(3))


def test_event_function_refuses_a_foreign_event():
    with pytest.raises(EventError, match="does not declare"):
        event_function(cart(), Event("floor", sp.Symbol("y")))
    with pytest.raises(EventError, match="no event"):
        event_function(cart(), "wall")


# --- crossing_steps -------------------------------------------------------------------------


def test_crossing_steps_by_direction():
    g = np.array([
        [3.0, -1.0, 1.0, -1.0],
        [1.0, -0.5, 2.0, 1.0],
        [-1.0, 0.5, 1.0, -1.0],
        [-2.0, 1.0, -1.0, 1.0],
    ])  # fmt: skip
    assert crossing_steps(g, -1).tolist() == [1, -1, 2, 1]
    assert crossing_steps(g, 1).tolist() == [-1, 1, -1, 0]
    assert crossing_steps(g, 0).tolist() == [1, 1, 2, 0]


def test_crossing_steps_returns_the_first_of_several():
    g = np.array([[1.0], [-1.0], [1.0], [-1.0]])
    assert crossing_steps(g, -1).tolist() == [0]
    assert crossing_steps(g, 1).tolist() == [1]


def test_crossing_steps_none():
    g = np.array([[1.0, -1.0], [2.0, -2.0], [3.0, -3.0]])
    assert crossing_steps(g, 0).tolist() == [-1, -1]
    assert crossing_steps(g[:1], 0).tolist() == [-1, -1]  # one grid point: no step


def test_touching_zero_counts_once_at_the_step_that_reaches_it():
    g = np.array([[1.0], [0.0], [-1.0], [0.0], [1.0]])
    assert crossing_steps(g, -1).tolist() == [0]  # 1 -> 0, not 0 -> -1 as well
    assert crossing_steps(g, 1).tolist() == [2]  # -1 -> 0
    touch = np.array([[1.0], [0.0], [1.0]])
    assert crossing_steps(touch, -1).tolist() == [0]
    assert crossing_steps(touch, 1).tolist() == [-1]


def test_nan_is_never_a_crossing():
    g = np.array([[1.0, np.nan, 1.0], [np.nan, -1.0, -1.0], [-1.0, -2.0, np.nan]])
    assert crossing_steps(g, -1).tolist() == [-1, -1, 0]
    assert crossing_steps(g, 0).tolist() == [-1, -1, 0]


def test_crossing_steps_arguments_are_checked():
    with pytest.raises(ShapeError, match=r"\(S, N\)"):
        crossing_steps(np.zeros(3), -1)
    with pytest.raises(EventError, match="direction"):
        crossing_steps(np.zeros((3, 2)), 2)


# --- locate_crossings: exact on cubics ------------------------------------------------------


def cubic_rows(roots, t0, dt, scale):
    """Rows x(t) = [scale (t - r)(1 + (t - r)^2 / 4), t]: one real root r, x' > 0 everywhere."""

    def state(t):
        d = t - roots
        return np.stack([scale * d * (1 + d**2 / 4), t], axis=1)

    def rate(t):
        d = t - roots
        return np.stack([scale * (1 + 3 * d**2 / 4), np.ones_like(t)], axis=1)

    return state(t0), rate(t0), state(t0 + dt), rate(t0 + dt)


def test_locate_crossings_is_exact_on_cubics():
    roots = np.array([0.375, 1.0 + 2.0**-20, 10.5, -3.25, 100.0 + 1 / 3])
    t0 = np.array([0.0, 1.0, 10.25, -3.5, 100.0])
    dt = np.array([0.5, 2.0**-10, 0.5, 1.0, 0.75])
    scale = np.array([1.0, -2.0, 3e3, -1e-3, 1.0])  # negative: falling crossings
    x0, f0, x1, f1 = cubic_rows(roots, t0, dt, scale)
    rising = scale > 0
    for direction in (0, 1, -1):
        t_star, x_star = locate_crossings(lambda X: X[:, 0], t0, dt, x0, f0, x1, f1, direction)
        found = rising if direction == 1 else ~rising if direction == -1 else np.ones(5, bool)
        assert np.isnan(t_star[~found]).all() and np.isnan(x_star[~found]).all()
        err = np.abs(t_star[found] - roots[found])
        assert (err <= 4 * np.spacing(np.abs(roots[found]) + dt[found])).all(), err
        # the second component is t itself: the state is interpolated at t_star too
        np.testing.assert_allclose(x_star[found, 1], t_star[found], rtol=1e-15, atol=1e-15)
        # the point returned is on the side the crossing leads to
        after = np.sign(scale[found]) * x_star[found, 0]
        assert (after >= 0).all()


def test_locate_crossings_with_a_shared_step_and_a_crossing_at_a_step_end():
    roots = np.array([0.25, 0.5])
    x0, f0, x1, f1 = cubic_rows(roots, np.zeros(2), 0.5, np.ones(2))
    t_star, x_star = locate_crossings(lambda X: X[:, 0], 0.0, 0.5, x0, f0, x1, f1, 1)
    assert t_star.tolist() == [0.25, 0.5]
    assert x_star[1].tolist() == x1[1].tolist()


def test_locate_crossings_without_a_bracket_gives_nan():
    roots = np.array([2.0])  # outside [0, 1]
    x0, f0, x1, f1 = cubic_rows(roots, np.zeros(1), 1.0, np.ones(1))
    t_star, x_star = locate_crossings(lambda X: X[:, 0], 0.0, 1.0, x0, f0, x1, f1, 0)
    assert np.isnan(t_star).all() and np.isnan(x_star).all()


def test_locate_crossings_calls_g_with_every_row():
    roots = np.array([0.3, 0.7, 5.0])
    x0, f0, x1, f1 = cubic_rows(roots, np.zeros(3), 1.0, np.ones(3))
    offsets = np.array([0.0, 0.0, 0.0])  # a per-row "parameter" bound by the caller
    calls = []

    def g(X):
        calls.append(X.shape)
        return X[:, 0] - offsets

    t_star, _ = locate_crossings(g, 0.0, 1.0, x0, f0, x1, f1, 1)
    assert set(calls) == {(3, 2)}
    assert len(calls) < 20  # Illinois: far fewer evaluations than bisection's ~52
    np.testing.assert_allclose(t_star[:2], roots[:2], rtol=0, atol=1e-15)
    assert np.isnan(t_star[2])


def test_locate_crossings_arguments_are_checked():
    x0 = np.zeros((2, 1))
    with pytest.raises(ShapeError, match="same shape"):
        locate_crossings(lambda X: X[:, 0], 0.0, 1.0, x0, x0, x0, np.zeros((3, 1)), 1)
    with pytest.raises(ShapeError, match="t0 and dt"):
        locate_crossings(lambda X: X[:, 0], np.zeros(3), 1.0, x0, x0, x0, x0, 1)
    with pytest.raises(ShapeError, match=r"g\(x\) must return shape \(2,\)"):
        locate_crossings(lambda X: X[0], 0.0, 1.0, x0, x0, x0, x0, 1)
    with pytest.raises(EventError, match="direction"):
        locate_crossings(lambda X: X[:, 0], 0.0, 1.0, x0, x0, x0, x0, 3)


# --- locate_crossings: the order of the whole chain -----------------------------------------

GRAVITY, DRAG = 9.81, 0.005  # m/s^2, 1/m: terminal speed sqrt(g/k) = 44 m/s
HEIGHTS = np.array([100.0, 150.0, 220.0])


def falling(t, X):
    """h' = v, v' = -g + k v^2 (falling: quadratic drag pushes up), batched."""
    return np.stack([X[..., 1], -GRAVITY + DRAG * X[..., 1] ** 2], axis=-1)


def fall_time(h0):
    """h(t) = h0 - ln(cosh(sqrt(g k) t)) / k from rest, so h = 0 at acosh(e^(k h0)) / sqrt(g k)."""
    return np.arccosh(np.exp(DRAG * h0)) / np.sqrt(GRAVITY * DRAG)


def forced_pendulum(t, X):
    """theta'' = -sin(theta) - 0.1 theta' + 0.8 cos(1.3 t), batched."""
    return np.stack([X[..., 1], -np.sin(X[..., 0]) - 0.1 * X[..., 1] + 0.8 * np.cos(1.3 * t)],
                    axis=-1)  # fmt: skip


PENDULUM_X0 = np.array([[0.0, 0.1], [0.2, -0.3], [-0.5, 0.0]])
PENDULUM_LEVEL = 1.0  # theta rises through 1 rad


def pendulum_reference():
    """The first rising crossing of theta = 1 by solve_ivp's event location at 1e-12."""

    def event(t, y):
        return y[0] - PENDULUM_LEVEL

    event.direction = 1
    times = []
    for x0 in PENDULUM_X0:
        sol = solve_ivp(forced_pendulum, (0.0, 30.0), x0, method="DOP853", rtol=1e-12,
                        atol=1e-12, events=event)  # fmt: skip
        times.append(sol.t_events[0][0])
    return np.array(times)


def located_by_rk4(rhs, x0, g, direction, dt, t_end):
    """Every row on RK4's grid, crossing step, then the crossing on the Hermite cubic."""
    t, X, _ = integrate_fixed(get_stepper("rk4"), rhs, 0.0, x0, dt, int(np.ceil(t_end / dt)))
    G = np.stack([g(X_k) for X_k in X])  # (S, N)
    k = crossing_steps(G, direction)
    assert (k >= 0).all()
    rows = np.arange(X.shape[1])
    xa, xb = X[k, rows], X[k + 1, rows]
    fa = rhs(t[k], xa)
    fb = rhs(t[k + 1], xb)
    return locate_crossings(g, t[k], dt, xa, fa, xb, fb, direction)


@pytest.mark.parametrize("problem", ["quadratic-drag fall", "forced pendulum"])
def test_crossing_time_converges_at_fourth_order(problem):
    if problem == "quadratic-drag fall":
        x0 = np.stack([HEIGHTS, np.zeros_like(HEIGHTS)], axis=1)
        exact = fall_time(HEIGHTS)
        run = {"rhs": falling, "x0": x0, "g": lambda X: X[:, 0], "direction": -1,
               "t_end": 1.2 * exact.max()}  # fmt: skip
        dts = 0.4 / 2.0 ** np.arange(4)
    else:
        exact = pendulum_reference()
        run = {"rhs": forced_pendulum, "x0": PENDULUM_X0, "direction": 1,
               "g": lambda X: X[:, 0] - PENDULUM_LEVEL, "t_end": 1.2 * exact.max()}  # fmt: skip
        dts = 0.2 / 2.0 ** np.arange(4)
    errors = []
    for dt in dts:
        t_star, _ = located_by_rk4(dt=dt, **run)
        errors.append(np.abs(t_star - exact).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert slope > 3.5, (slope, errors)
    assert errors[-1] < 1e-7, errors
