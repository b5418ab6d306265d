"""The planar Mars entry model: derived equations, invariants, the trajectory to deploy.

References, each test saying which: the textbook planar entry equations (exact symbolic
equality with the equations the model derives with the transport theorem); the invariants of
a vacuum (rho0 -> 0) Kepler arc, specific orbital energy and angular momentum, and the energy
rate -V D/m with an atmosphere (symbolic, along f); scipy's ``solve_ivp`` (DOP853, rtol 1e-11,
an event on h - h_deploy) for the whole entry to parachute deployment; symdyn's NumPy RK4 for
the compiled batch kernel.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

import symdyn
from symdyn import NonEquilibriumWarning, SingularityError, linearize, load_model
from symdyn.compiled import CompilerNotFoundError, find_compiler
from symdyn.model.events import event_function
from symdyn.numeric.numpy import numpy_rhs
from symdyn.simulation.event_location import crossing_steps, locate_crossings
from symdyn.simulation.integrators import get_stepper, integrate_fixed

try:
    find_compiler()
    NO_COMPILER = ""
except CompilerNotFoundError as exc:
    NO_COMPILER = str(exc)

DT = 0.1  # s: the RK4 step of the trajectory tests
T_MAX = 400.0  # s: longer than any entry here lasts


@pytest.fixture(scope="module")
def model():
    return load_model("mars_entry")


@pytest.fixture(scope="module")
def sym(model):
    return {name: model.symbol(name) for name in (*model.state_names, *model.input_names,
                                                  *model.param_names)}  # fmt: skip


def textbook(sym):
    """The planar entry equations as printed in entry-dynamics texts (non-rotating planet)."""
    h, V, gamma, sigma = sym["h"], sym["V"], sym["gamma"], sym["sigma"]
    beta, LD, rho0, H, k_rho, R, mu = (sym[n] for n in ("beta", "LD", "rho0", "H", "k_rho",
                                                        "R", "mu"))  # fmt: skip
    rho = k_rho * rho0 * sp.exp(-h / H)
    D = rho * V**2 / (2 * beta)
    L = LD * D
    g = mu / (R + h) ** 2
    return sp.Matrix([
        V * sp.sin(gamma),
        -D - g * sp.sin(gamma),
        L * sp.cos(sigma) / V - (g / V - V / (R + h)) * sp.cos(gamma),
        R * V * sp.cos(gamma) / (R + h),
    ])  # fmt: skip


def rate_along_f(model, quantity, f=None):
    """d(quantity)/dt = grad(quantity) . f."""
    f = model.f if f is None else f
    return sum(sp.diff(quantity, s) * fi for s, fi in zip(model.x, f))


def energy(sym):
    return sym["V"] ** 2 / 2 - sym["mu"] / (sym["R"] + sym["h"])


def angular_momentum(sym):
    return (sym["R"] + sym["h"]) * sym["V"] * sp.cos(sym["gamma"])


# --- the equations --------------------------------------------------------------------------


def test_derived_equations_equal_the_textbook_ones(model, sym):
    difference = model.f - textbook(sym)
    assert [sp.simplify(e) for e in difference] == [0, 0, 0, 0]


def test_declarations(model):
    assert model.state_names == ("h", "V", "gamma", "s")
    assert model.input_names == ("sigma",)
    assert model.param_names == ("beta", "LD", "rho0", "H", "k_rho", "R", "mu", "h_deploy")
    lower, upper = model.input_bounds()
    assert (lower[0], upper[0]) == (-math.pi, math.pi)
    deploy = model.event("deploy")
    assert (deploy.direction, deploy.terminal) == (-1, True)
    assert deploy.expr == model.symbol("h") - model.symbol("h_deploy")
    x0, u0 = model.operating_point_values("entry")
    np.testing.assert_allclose(x0, [125e3, 5.8e3, math.radians(-15.5), 0.0], rtol=1e-15)
    np.testing.assert_allclose(u0, [math.radians(60.0)], rtol=1e-15)


def test_speed_zero_is_a_declared_singularity(model):
    with pytest.raises(SingularityError, match="V = 0"):
        model.evaluate([50e3, 0.0, -0.1, 0.0], [0.0])


def test_lift_to_drag_ratio_may_be_zero_but_not_negative(model):
    assert model.param_values({"LD": 0.0})["LD"] == 0.0
    with pytest.raises(symdyn.ParameterError, match="LD"):
        model.param_values({"LD": -0.1})


def test_entry_is_not_an_equilibrium(model):
    with pytest.warns(NonEquilibriumWarning):
        lin = linearize(model, "entry")
    x0, u0 = model.operating_point_values("entry")
    np.testing.assert_allclose(lin.f0, model.evaluate(x0, u0), rtol=1e-14)
    assert lin.f0[0] == pytest.approx(5.8e3 * math.sin(math.radians(-15.5)), rel=1e-14)


# --- invariants -----------------------------------------------------------------------------


def test_vacuum_energy_and_angular_momentum_are_exact_invariants(model, sym):
    vacuum = model.f.xreplace({sym["rho0"]: 0})
    for quantity in (energy(sym), angular_momentum(sym)):
        assert sp.simplify(rate_along_f(model, quantity, vacuum)) == 0


def test_energy_rate_is_minus_speed_times_drag(model, sym):
    drag = (
        sym["k_rho"]
        * sym["rho0"]
        * sp.exp(-sym["h"] / sym["H"])
        * sym["V"] ** 2
        / (2 * sym["beta"])
    )
    assert sp.simplify(rate_along_f(model, energy(sym)) + sym["V"] * drag) == 0


def test_vacuum_arc_conserves_the_invariants_under_rk4(model, sym):
    """A 60 s Kepler arc from the entry state (h 125 -> 42 km): RK4's drift is round-off.

    The orbit's time scale (its period is hours) is far above dt = 0.1 s, so RK4's truncation
    error per step is ~1e-17 relative, below the unit roundoff; measured drifts are 1.4e-14
    (energy) and 1.7e-15 (angular momentum) relative.
    """
    values = {sym[k]: v for k, v in model.defaults.items() if k != "rho0"}
    vacuum = model.f.xreplace({sym["rho0"]: 0}).xreplace(values)
    fn = sp.lambdify([model.x, model.u], list(vacuum), modules="numpy")
    x0, u0 = model.operating_point_values("entry")
    _, X, _ = integrate_fixed(get_stepper("rk4"), lambda t, x: np.array(fn(x, u0)), 0.0, x0,
                              DT, 600)  # fmt: skip
    numeric = {s: values[sym[s]] for s in ("mu", "R")}
    E = X[:, 1] ** 2 / 2 - numeric["mu"] / (numeric["R"] + X[:, 0])
    Hm = (numeric["R"] + X[:, 0]) * X[:, 1] * np.cos(X[:, 2])
    assert X[-1, 0] < 0.5 * x0[0]  # a real arc, not a few metres
    assert np.abs(E / E[0] - 1).max() < 1e-12
    assert np.abs(Hm / Hm[0] - 1).max() < 1e-12


# --- the trajectory to parachute deployment -------------------------------------------------


@pytest.fixture(scope="module")
def reference(model):
    """solve_ivp's deploy point: DOP853, rtol 1e-11, event h - h_deploy falling."""
    x0, u0 = model.operating_point_values("entry")
    f = numpy_rhs(model)
    h_deploy = model.defaults["h_deploy"]

    def deploy(t, x):
        return x[0] - h_deploy

    deploy.terminal, deploy.direction = True, -1
    sol = solve_ivp(lambda t, x: f(t, x, u0), (0.0, T_MAX), x0, method="DOP853", rtol=1e-11,
                    atol=1e-9, events=deploy)  # fmt: skip
    assert sol.status == 1  # stopped by the event
    return sol.t_events[0][0], sol.y_events[0][0]


def deploy_by_rk4(model, dt):
    """RK4 on a fixed grid, then the deploy event found with symdyn.model.events."""
    x0, u0 = model.operating_point_values("entry")
    f = numpy_rhs(model)

    def rhs(t, x):
        return f(t, x, u0)

    t, X, _ = integrate_fixed(get_stepper("rk4"), rhs, 0.0, x0[None, :], dt, int(T_MAX / dt))
    g = event_function(model, "deploy")
    p = np.array(list(model.defaults.values()))
    G = np.stack([g(X_k, u0, p) for X_k in X])
    (k,) = crossing_steps(G, -1)
    assert k >= 0
    xa, xb = X[k], X[k + 1]
    t_star, x_star = locate_crossings(lambda x: g(x, u0, p), t[k], dt, xa, rhs(t[k], xa), xb,
                                      rhs(t[k + 1], xb), -1)  # fmt: skip
    return t_star[0], x_star[0]


def test_rk4_and_event_location_agree_with_solve_ivp(model, reference):
    """Deploy time and state from RK4 (dt = 0.1 s) + Hermite location vs DOP853 at 1e-11.

    Measured: |dt_deploy| = 2e-10 s, |dV| = 1.7e-9 m/s, |ds| = 2.6e-7 m at dt = 0.1 s, and
    the downrange error falls 16x from dt = 0.2 s (4.2e-6 m): RK4's fourth order. The
    reference itself moves by 9e-11 s and 7e-9 m when tightened to rtol 1e-13. The tolerances
    are about 10x the measured gaps: tight enough to catch an interpolation of lower order
    (linear interpolation between the grid points is off by 1e-5 s here).
    """
    t_ref, x_ref = reference
    t_star, x_star = deploy_by_rk4(model, DT)
    assert abs(t_star - t_ref) < 2e-9
    assert x_star[0] == pytest.approx(model.defaults["h_deploy"], rel=1e-14)
    assert abs(x_star[1] - x_ref[1]) < 2e-8
    assert abs(x_star[2] - x_ref[2]) < 2e-11
    assert abs(x_star[3] - x_ref[3]) < 3e-6
    _, coarse = deploy_by_rk4(model, 2 * DT)
    assert abs(coarse[3] - x_ref[3]) / abs(x_star[3] - x_ref[3]) > 10  # 2^4 = 16


def test_deploy_happens_at_msl_like_conditions(model, reference):
    """Measured: 191.4 s after entry, 474.6 m/s, gamma = -15.4 deg, 571.7 km downrange.

    MSL deployed its parachute at about 400-450 m/s near 10-11 km, some 260 s after entry
    (its bank was guided, not constant): the model's numbers are of that class.
    """
    t_ref, x_ref = reference
    h, V, gamma, s = x_ref
    assert 100.0 < t_ref < 400.0
    assert 300.0 < V < 1000.0
    assert -math.radians(30) < gamma < 0.0
    assert 300e3 < s < 1000e3


# --- the batch kernel -----------------------------------------------------------------------


@pytest.mark.skipif(bool(NO_COMPILER), reason=f"the batch kernel is compiled C: {NO_COMPILER}")
def test_batch_kernel_agrees_with_numpy_rk4(model):
    """Seven dispersed entries (density, ballistic coefficient, L/D, entry angle) over 100 s,
    through the deceleration peak: the compiled kernel vs symdyn's RK4 on numpy_rhs, row by
    row, to 1e-12 of each state's size (measured: 5e-16 fast build, 2e-16 strict)."""
    from symdyn.compiled.batch import BatchKernel

    rng = np.random.default_rng(3)
    N, steps = 7, 1000
    params = {
        "k_rho": rng.uniform(0.8, 1.2, N),
        "beta": 146.0 * rng.uniform(0.95, 1.05, N),
        "LD": rng.uniform(0.2, 0.28, N),
    }
    x0, u0 = model.operating_point_values("entry")
    X0 = np.tile(x0, (N, 1))
    X0[:, 2] += np.radians(rng.uniform(-0.2, 0.2, N))
    kernel = BatchKernel.build(model)
    result = kernel.run(X0, params, dt=DT, n_steps=steps, u_table=np.tile(u0, (steps, 1)))
    assert not result.diverged.any()
    rk4 = get_stepper("rk4")
    for i in range(N):
        f = numpy_rhs(model, {k: float(v[i]) for k, v in params.items()})
        _, X, _ = integrate_fixed(rk4, lambda t, x, f=f: f(t, x, u0), 0.0, X0[i], DT, steps)
        scale = np.abs(X).max(axis=0)
        assert (np.abs(result.final[i] - X[-1]) <= 1e-12 * scale).all(), i


# --- the downrange wind (build option wind_input) ---------------------------------------------


@pytest.fixture(scope="module")
def windy():
    return load_model("mars_entry", wind_input=True)


def test_calm_air_gives_the_model_without_wind(model, windy):
    """With w_d = 0 the air-relative speed sqrt(V^2) is V (V > 0): the same equations."""
    V, speed = model.symbol("V"), sp.Symbol("V", positive=True)
    calm = windy.f.xreplace({windy.symbol("w_d"): 0, V: speed})
    assert [sp.simplify(e) for e in calm - model.f.xreplace({V: speed})] == [0, 0, 0, 0]
    assert windy.input_names == ("sigma", "w_d")
    assert windy.options == {"wind_input": True}
    assert windy.operating_point_values("entry")[1][1] == 0.0


def test_wind_equations_against_the_forces_written_as_vectors(windy):
    """Reference: the aerodynamic acceleration assembled as vectors in (e_r, e_d) from the
    air-relative velocity v - w e_d (drag against it, lift it turned +90 deg towards e_r,
    both of size rho V_a^2 / (2 beta) times 1 and L/D cos(sigma)), projected on the velocity
    and its normal, with gravity and the frame's turn rate. Random states, winds and banks;
    the tolerance is 1e-13 of each rate's largest term: the two sides add the same few terms
    in other orders (rounding at 1e-16 each), far below a wrong sign or factor (O(1))."""
    rng = np.random.default_rng(17)
    p = windy.param_values()
    for _ in range(50):
        h, V = rng.uniform(10e3, 120e3), rng.uniform(300.0, 6000.0)
        gamma, s = rng.uniform(-0.5, 0.2), rng.uniform(0.0, 6e5)
        sigma, wind = rng.uniform(-math.pi, math.pi), rng.uniform(-80.0, 80.0)
        rho = p["k_rho"] * p["rho0"] * math.exp(-h / p["H"])
        air = np.array([V * math.sin(gamma), V * math.cos(gamma) - wind])
        speed = np.linalg.norm(air)
        q = rho * speed**2 / (2 * p["beta"])
        aero = (
            -q * air / speed + p["LD"] * q * math.cos(sigma) * np.array([air[1], -air[0]]) / speed
        )
        g = p["mu"] / (p["R"] + h) ** 2
        along = np.array([math.sin(gamma), math.cos(gamma)])
        normal = np.array([math.cos(gamma), -math.sin(gamma)])
        expected = [
            V * math.sin(gamma),
            aero @ along - g * math.sin(gamma),
            (aero @ normal - g * math.cos(gamma)) / V + V * math.cos(gamma) / (p["R"] + h),
            p["R"] * V * math.cos(gamma) / (p["R"] + h),
        ]
        got = windy.evaluate([h, V, gamma, s], [sigma, wind])
        scale = np.array([V, q + g, (q + g) / V + V / p["R"], V])
        np.testing.assert_array_less(np.abs(got - expected), 1e-13 * scale)


def test_a_zero_airspeed_is_a_declared_singularity(windy):
    with pytest.raises(SingularityError, match="air-relative speed"):
        windy.evaluate([50e3, 40.0, 0.0, 0.0], [0.0, 40.0])


def test_a_tailwind_carries_the_capsule_further(windy):
    """A steady 30 m/s tailwind against a 30 m/s headwind: lower airspeed, less drag, a
    longer flight; the deployment is further downrange (RK4, 0.1 s, to the deploy event)."""
    reach = {}
    for wind in (-30.0, 30.0):
        traj = symdyn.simulate(windy, at="entry", u={"sigma": math.pi / 3, "w_d": wind},
                               t_final=T_MAX, dt=DT, event="deploy")  # fmt: skip
        reach[wind] = traj.x[-1, 3]
    assert reach[30.0] > reach[-30.0] + 1e3  # metres: the wind acts for minutes
