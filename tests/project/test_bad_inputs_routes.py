"""The standard bad inputs on every numeric route: the same refusal, or the same flag, each.

Rows (issue 13, item 1): a start point at gimbal lock (the quadrotor's declared singularity,
``theta = pi/2``), a NaN state, an input outside the model's bounds (negative rotor thrust: a
rotor cannot pull), and unphysical parameters (a negative mass). Routes: NumPy ``simulate``
(``rk4``), CasADi's ``casadi-rk`` and ``cvodes``, :class:`CompiledModel` (C through CasADi's
code generation), the batch kernel and the campaign engines (propagation's status codes).

What each route must do is written once, in :mod:`symdyn.model.bounds` (inputs outside the
bounds) and in the routes' docstrings (singularities: an error naming the point or the time on
single-trajectory routes, a per-trajectory flag in the batch kernel and a status in campaigns).
The compiled routes are built once per module (a C compiler is needed: skipped cleanly
without one).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn import load_model
from symdyn.errors import (
    GimbalLockError,
    InfeasiblePointError,
    ModelError,
    NonFiniteError,
    ParameterError,
)
from symdyn.model.bounds import InputBoundsWarning
from symdyn.montecarlo.engines import KernelEngine, NumpyEngine
from symdyn.montecarlo.propagate import SINGULAR, STATUS, propagate

try:
    from symdyn.compiled.compile import find_compiler

    find_compiler()
    HAVE_COMPILER = True
except Exception:  # CompilerNotFoundError: no C compiler on this machine
    HAVE_COMPILER = False

needs_compiler = pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler")

DT, STEPS = 0.01, 10
HOVER_T = 9.81 / 4  # m g / 4 at the defaults (m = 1 kg)
SIMULATE_ROUTES = ("rk4", "casadi-rk", "cvodes")
CAMPAIGN_ROUTES = ("numpy", "batch-c")


@pytest.fixture(scope="module")
def quad():
    return load_model("quadrotor")


@pytest.fixture(scope="module")
def compiled(quad):
    if not HAVE_COMPILER:
        pytest.skip("no C compiler")
    from symdyn.compiled.casadi_c import CompiledModel

    return CompiledModel.build(quad)


@pytest.fixture(scope="module")
def kernel_engine(quad):
    if not HAVE_COMPILER:
        pytest.skip("no C compiler")
    return KernelEngine(quad)  # the fast batch kernel, from the campaigns' cache


@pytest.fixture(scope="module")
def kernel(kernel_engine):
    return kernel_engine.kernel


def hover_table(value=HOVER_T):
    return np.full((STEPS, 4), value)


def gimbal_lock_state():
    x = np.zeros(12)
    x[7] = math.pi / 2  # theta
    return x


# ---------------------------------------------------------------------------- gimbal lock
@pytest.mark.parametrize("method", SIMULATE_ROUTES)
def test_simulate_at_gimbal_lock_raises_naming_theta(quad, method):
    with pytest.raises(GimbalLockError, match="theta"):
        symdyn.simulate(quad, {"theta": math.pi / 2}, at="hover", t_final=STEPS * DT, dt=DT,
                        method=method)  # fmt: skip


def test_casadi_routes_name_the_time_of_the_singular_grid_point(quad):
    """cvodes has no stability pre-check: the start point's guard refuses it, at t = 0."""
    with pytest.raises(GimbalLockError, match=r"cvodes: at t = 0 s"):
        symdyn.simulate(quad, {"theta": math.pi / 2}, at="hover", t_final=STEPS * DT, dt=DT,
                        method="cvodes")  # fmt: skip


@needs_compiler
@pytest.mark.parametrize("call", ["f", "jacobians", "rk4_step", "trajectory"])
def test_compiled_model_at_gimbal_lock_raises_naming_theta(compiled, call):
    x, u = gimbal_lock_state(), np.full(4, HOVER_T)
    with pytest.raises(GimbalLockError, match="theta = 1.5707963267948966"):
        if call == "f":
            compiled.f(0.0, x, u)
        elif call == "jacobians":
            compiled.jacobians(0.0, x, u)
        elif call == "rk4_step":
            compiled.rk4_step(0.0, x, u, dt=DT)
        else:
            compiled.trajectory(x, np.full((4, compiled.n_steps), HOVER_T), dt=DT)


@needs_compiler
def test_batch_kernel_flags_the_singular_trajectory_only(kernel):
    """Row 1 starts at gimbal lock: flagged singular (not diverged), frozen at NaN from t = 0."""
    x0 = np.zeros((3, 12))
    x0[1] = gimbal_lock_state()
    result = kernel.run(x0, dt=DT, n_steps=STEPS, u_table=hover_table(), every=1)
    assert result.singular.tolist() == [False, True, False]
    assert not result.diverged.any()
    assert np.isnan(result.final[1]).all() and np.isnan(result.samples[0, 1]).all()
    # hover is an equilibrium: the other rows stay at rest (to rounding of g m / 4 sums)
    assert np.abs(result.final[[0, 2]]).max() < 1e-12


@pytest.mark.parametrize("engine_name", CAMPAIGN_ROUTES)
def test_campaign_engines_give_the_singular_status(quad, engine_name, request):
    if engine_name == "batch-c":
        engine = request.getfixturevalue("kernel_engine")
    else:
        engine = NumpyEngine(quad)
    x0 = np.zeros((3, 12))
    x0[2] = gimbal_lock_state()
    u = np.full((3, 4), HOVER_T)
    p = np.tile(quad.bind().array, (3, 1))
    outcome = propagate(engine, x0, u, p, dt=DT, n_steps=STEPS)
    assert STATUS[SINGULAR] == "singular"
    assert outcome.status.tolist() == [2, 2, SINGULAR]  # no_event, no_event, singular
    # as for a diverged sample: without an event no path is kept, the time is not known
    assert np.isnan(outcome.t_end[2])
    assert np.isnan(outcome.x_end[2]).all()


# ---------------------------------------------------------------------------- NaN inputs
@pytest.mark.parametrize("method", SIMULATE_ROUTES)
def test_simulate_refuses_a_nan_state_naming_it(quad, method):
    with pytest.raises(NonFiniteError, match="theta"):
        symdyn.simulate(quad, {"theta": float("nan")}, at="hover", t_final=STEPS * DT, dt=DT,
                        method=method)  # fmt: skip


@needs_compiler
@pytest.mark.parametrize(
    "args, error, named",
    [
        ((0.0, "x_nan", "u"), NonFiniteError, "theta=nan"),
        ((0.0, "x", "u_nan"), NonFiniteError, "T2=nan"),
        ((float("nan"), "x", "u"), NonFiniteError, "t must be finite"),
        ((0.0, "x", "u", "p_nan"), ParameterError, "'m'"),
        ((0.0, "x", "u", {"m": float("nan")}), ParameterError, "'m'"),
    ],
)
def test_compiled_model_refuses_non_finite_arguments(compiled, args, error, named):
    x, u = np.zeros(12), np.full(4, HOVER_T)
    x_nan, u_nan = x.copy(), u.copy()
    x_nan[7], u_nan[1] = np.nan, np.nan
    p_nan = compiled.default_p.copy()
    p_nan[0] = np.nan
    values = {"x": x, "u": u, "x_nan": x_nan, "u_nan": u_nan, "p_nan": p_nan}
    call = [values.get(a, a) if isinstance(a, str) else a for a in args]
    with pytest.raises(error, match=named):
        compiled.f(*call)


@needs_compiler
def test_batch_kernel_refuses_a_nan_state(kernel):
    x0 = np.zeros((2, 12))
    x0[1, 7] = np.nan
    with pytest.raises(NonFiniteError, match="x0"):
        kernel.run(x0, dt=DT, n_steps=STEPS, u_table=hover_table())


# ---------------------------------------------------------------------------- input bounds
def test_evaluate_warns_about_negative_thrust_and_evaluates_it(quad):
    """Rule 1 (symdyn.model.bounds): warned, evaluated as given: vz' = g - sum(T)/m."""
    with pytest.warns(InputBoundsWarning, match=r"T1 = -1 is below its lower bound 0"):
        f = quad.evaluate(np.zeros(12), [-1.0, HOVER_T, HOVER_T, HOVER_T])
    assert f[5] == pytest.approx(9.81 - (3 * HOVER_T - 1.0), rel=1e-15)  # exact up to rounding


def test_linearize_warns_at_an_explicit_off_bounds_input(quad):
    with pytest.warns(InputBoundsWarning, match="T1 = -1"):
        symdyn.linearize(quad, "hover", u={"T1": -1.0}, warn=False)


def test_linearize_refuses_an_infeasible_named_point():
    """hover needs T = m g / 4 = 2.4525 N; max_thrust = 2 N cannot give it."""
    quad2 = load_model("quadrotor", max_thrust=2.0)
    with pytest.raises(
        InfeasiblePointError, match=r"'hover'.*T1 = 2\.4525 is above its upper bound 2"
    ):
        symdyn.linearize(quad2, "hover")
    # at parameters where it is feasible (m g / 4 = 1.23 N), it is accepted
    symdyn.linearize(quad2, "hover", params={"m": 0.5})


@pytest.mark.parametrize("method", SIMULATE_ROUTES)
def test_simulate_clips_and_reports_negative_thrust(quad, method):
    with pytest.warns(symdyn.SaturationWarning, match="T1"):
        traj = symdyn.simulate(quad, {}, u=[-1.0, HOVER_T, HOVER_T, HOVER_T],
                               t_final=STEPS * DT, dt=DT, method=method)  # fmt: skip
    assert traj.saturated[:, 0].all() and not traj.saturated[:, 1:].any()


@needs_compiler
def test_compiled_model_warns_about_negative_thrust(compiled):
    with pytest.warns(InputBoundsWarning, match=r"CompiledModel.f: .*T1 = -1"):
        compiled.f(0.0, np.zeros(12), [-1.0, HOVER_T, HOVER_T, HOVER_T])
    U = np.full((4, compiled.n_steps), HOVER_T)
    U[2, 3] = -0.5
    with pytest.warns(InputBoundsWarning, match=r"U column 3 .*T3 = -0.5"):
        compiled.trajectory(np.zeros(12), U, dt=DT)


@needs_compiler
def test_batch_kernel_reports_clipping(kernel):
    table = np.broadcast_to(hover_table(), (3, STEPS, 4)).copy()
    table[2, 4, 0] = -1.0  # one step of one row
    result = kernel.run(np.zeros((3, 12)), dt=DT, n_steps=STEPS, u_table=table)
    assert result.clipped.tolist() == [False, False, True]
    unclipped = kernel.run(np.zeros((3, 12)), dt=DT, n_steps=STEPS, u_table=table, bounds=False)
    assert not unclipped.clipped.any()  # nothing to clip to


# ---------------------------------------------------------------------------- parameters
@pytest.mark.parametrize("method", SIMULATE_ROUTES)
def test_simulate_refuses_a_negative_mass(quad, method):
    with pytest.raises(ParameterError, match="'m'"):
        symdyn.simulate(quad, {}, at="hover", t_final=STEPS * DT, dt=DT, method=method,
                        params={"m": -1.0})  # fmt: skip


@needs_compiler
def test_compiled_and_batch_refuse_a_negative_mass(compiled, kernel):
    with pytest.raises(ParameterError, match="'m'"):
        compiled.f(0.0, np.zeros(12), np.full(4, HOVER_T), {"m": -1.0})
    P = np.tile(kernel.defaults, (2, 1))
    P[1, 0] = -1.0
    with pytest.raises(ParameterError, match=r"trajectory 1.*'m'"):
        kernel.run(np.zeros((2, 12)), P, dt=DT, n_steps=STEPS, u_table=hover_table())


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: symdyn.RigidBody(-1), "mass must be positive"),
        (lambda: symdyn.RigidBody(1, sp.diag(1, -1, 1)), "positive definite"),
        (lambda: symdyn.RigidBody(1, sp.diag(1, 1, 3)), "triangle inequality"),
        (lambda: symdyn.Rotor("T1", (1, 0, 0), 1, 0.02, max_thrust=-1), "T1: max_thrust"),
        (lambda: symdyn.Rotor("T1", (1, 0, 0), 1, -0.02), "T1: torque_coefficient"),
        (lambda: symdyn.Thruster("f", (1, 0, 0), max_thrust=0), "f: max_thrust"),
        (lambda: symdyn.LinearDrag(-0.1), "LinearDrag coefficient"),
    ],
)
def test_building_blocks_refuse_unphysical_numbers(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_building_blocks_refuse_an_asymmetric_inertia():
    with pytest.raises(ModelError, match="symmetric"):
        symdyn.RigidBody(1, sp.Matrix([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]))


def test_symbolic_max_thrust_is_a_declared_constraint():
    """A symbolic bound is accepted when built and refused when a bad value is bound."""
    m, t_max = sp.symbols("m T_max")
    eom = symdyn.point_mass(m, [symdyn.Thruster("f", (0, 0, 1), max_thrust=t_max)], axes="z")
    params = [symdyn.Parameter("m", 1.0, positive=True), symdyn.Parameter("T_max", 5.0)]
    model = symdyn.Model.from_eom("hop", eom, params)
    assert model.bind({"T_max": 2.0}).values["T_max"] == 2.0
    with pytest.raises(ParameterError, match="f: max_thrust must be positive"):
        model.bind({"T_max": -1.0})


def test_no_warning_on_a_clean_evaluation(quad):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quad.evaluate(np.zeros(12), np.full(4, HOVER_T))


# ---------------------------------------------------------------------------- CasADi failures
@pytest.fixture(scope="module")
def blowup():
    """x' = x^2 from x(0) = 1: x = 1 / (1 - t), infinite at t = 1 (no declared singularity)."""
    x = sp.Symbol("x")
    return symdyn.Model("blowup", [symdyn.State("x")], [], [], [x**2])


def test_cvodes_failure_is_a_symdyn_error_keeping_casadis_message(blowup):
    with pytest.raises(symdyn.IntegratorError, match="CV_TOO_MUCH_WORK") as caught:
        symdyn.simulate(blowup, {"x": 1.0}, t_final=2.0, dt=0.1, method="cvodes")
    assert isinstance(caught.value, RuntimeError)  # what CasADi raised, still catchable as such


def test_casadi_rk_non_finite_state_is_a_divergence_naming_the_time(blowup):
    with pytest.raises(symdyn.DivergenceError, match=r"casadi-rk: .* by t = \d"):
        symdyn.simulate(blowup, {"x": 1.0}, t_final=2.0, dt=0.1, method="casadi-rk")
