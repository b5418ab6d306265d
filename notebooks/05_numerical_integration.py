# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     name: python3
# ---

# %% [markdown]
# # Numerical integration
#
# Most vehicle models have no closed-form solution, so we integrate
# $\dot{\mathbf{x}}(t) = \mathbf{f}(\mathbf{x}(t), \mathbf{u}(t))$ numerically. Starting from
# $\mathbf{x}(0) = \mathbf{x}_0$ we break time into steps $\Delta t$ and iterate
#
# $$\mathbf{x}(t_{k+1}) = \mathbf{x}(t_k)
#   + \int_{t_k}^{t_{k+1}} \mathbf{f}(\mathbf{x}(t), \mathbf{u}(t))\,dt
#   \approx \mathbf{x}(t_k) + \bar{\mathbf{f}}\,\Delta t .$$
#
# The schemes differ only in how the slope $\bar{\mathbf{f}}$ is approximated:
#
# - **forward Euler**: the slope at $t_k$,
#   $\bar{\mathbf{f}} = \mathbf{f}(\mathbf{x}_k, \mathbf{u}(t_k))$;
# - **backward Euler**: the slope at $t_{k+1}$,
#   $\mathbf{x}_{k+1} = \mathbf{x}_k + \Delta t\,\mathbf{f}(\mathbf{x}_{k+1}, \mathbf{u}(t_{k+1}))$,
#   an implicit equation (symdyn solves it with Newton's method and the exact Jacobian);
# - **RK2 (Heun)**: the average of the slope at $t_k$ and the slope at $t_{k+1}$ estimated
#   with an Euler step,
#   $\mathbf{x}_{k+1} = \mathbf{x}_k + \tfrac{\Delta t}{2}(\mathbf{w}_1 + \mathbf{w}_2)$;
# - **RK4**: four slopes, at $t_k$, twice at $t_k + \Delta t/2$ and at $t_k + \Delta t$,
#   $\mathbf{x}_{k+1} = \mathbf{x}_k +
#   \tfrac{\Delta t}{6}(\mathbf{w}_1 + 2\mathbf{w}_2 + 2\mathbf{w}_3 + \mathbf{w}_4)$.
#
# All four live in one registry, `symdyn.simulation.integrators`, and are run through
# `symdyn.simulate`.

# %%
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import symdyn

METHODS = ["euler", "backward-euler", "rk2", "rk4"]
for name in METHODS:
    stepper = symdyn.get_stepper(name)
    print(f"{name:15s} order {stepper.order}  implicit {stepper.implicit}")

# %% [markdown]
# ## Order of accuracy: the forced double integrator
#
# The lecture's double integrator $m\ddot{x} = u$ with $u(t) = \sin 3t$ is an LTI system,
#
# $$\frac{d}{dt}\begin{bmatrix} x \\ v \end{bmatrix} =
#   \begin{bmatrix} 0 & 1 \\ 0 & 0 \end{bmatrix}\begin{bmatrix} x \\ v \end{bmatrix} +
#   \begin{bmatrix} 0 \\ 1/m \end{bmatrix} u(t),$$
#
# so it has the closed form
# $\mathbf{x}(t) = e^{At}\mathbf{x}_0 + \int_0^t e^{A(t-\tau)} B\, u(\tau)\, d\tau$, which
# `symdyn.lti_response` evaluates exactly. From rest it is
# $x(t) = (3t - \sin 3t)/(9m)$, $v(t) = (1 - \cos 3t)/(3m)$.

# %%
di = symdyn.load_model("double_integrator")
lin_di = symdyn.linearize_symbolic(di, "rest")
t = sp.Symbol("t", positive=True)
exact = symdyn.lti_response(lin_di.A, lin_di.B, [0, 0], sp.sin(3 * t), t)
exact  # noqa: B018 (displayed)

# %%
exact_fn = sp.lambdify(t, exact.subs(sp.Symbol("m"), di.defaults["m"]), "numpy")


def closed_form(times):
    return np.column_stack([np.broadcast_to(row, times.shape) for row in exact_fn(times)[:, 0]])


T_FINAL = 2.0
DTS = np.array([0.1, 0.05, 0.025, 0.0125])
errors = {}
for name in METHODS:
    errors[name] = []
    for dt in DTS:
        traj = symdyn.simulate(
            di, {"x": 0.0, "v": 0.0}, {"u": "sin(3*t)"}, t_final=T_FINAL, dt=float(dt), method=name
        )
        errors[name].append(np.max(np.abs(traj.x - closed_form(traj.t))))

# %% [markdown]
# The lecture counts the *local* error of one step: $O(\Delta t^2)$ for Euler (forward and
# backward), $O(\Delta t^3)$ for RK2, $O(\Delta t^5)$ for RK4. Over a fixed horizon $t_f$ there
# are $t_f / \Delta t$ steps, so the *global* error, the one we measure, is one power lower:
# $O(\Delta t^p)$ with $p = 1$ for both Euler methods, $2$ for RK2 and $4$ for RK4. On log-log
# axes the error is a line of slope $p$; fitting $\log e = p \log \Delta t + c$ recovers each
# method's order.

# %%
fig, ax = plt.subplots(figsize=(6.5, 4.5))
print(f"{'method':15s} {'fitted order':>12s} {'declared':>9s}")
for name in METHODS:
    slope, _ = np.polyfit(np.log(DTS), np.log(errors[name]), 1)
    ax.loglog(DTS, errors[name], "o-", label=f"{name} (fitted order {slope:.2f})")
    print(f"{name:15s} {slope:12.2f} {symdyn.get_stepper(name).order:9d}")
ax.set_xlabel("time step $\\Delta t$ [s]")
ax.set_ylabel("max error against closed form [m, m/s]")
ax.set_title("Double integrator $\\ddot{x} = \\sin 3t$: global error against step size")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
plt.show()

# %% [markdown]
# ## The bicycle: linearised and analytic vs nonlinear and numerical
#
# The kinematic bicycle
#
# $$\dot{x} = v\cos\theta, \qquad \dot{y} = v\sin\theta,
#   \qquad \dot{\theta} = \frac{v}{L}\tan\delta$$
#
# linearised about driving straight ($\theta, \delta \ll 1$) is the LTI system
# $\frac{d}{dt}[y\ \theta]^T = \begin{bmatrix} 0 & v \\ 0 & 0\end{bmatrix}[y\ \theta]^T +
# [0\ \ v/L]^T\delta$ with $x(t) = vt$, whose matrix exponential is exactly $I + At$. With the
# lecture's scenario ($y_0 = 1$, $\theta_0 = 0.1$, $\delta(t) = 0.1 \sin 0.5t$)
# `symdyn.compare` puts the exact solution of the linearisation next to the nonlinear model
# integrated with Euler and RK4, all against a tight DOP853 reference. The linearisation's
# error is a *model* error: no step size removes it.

# %%
bike = symdyn.load_model("bicycle")
scenario = dict(x0={"y": 1.0, "theta": 0.1}, u={"delta": "0.1*sin(0.5*t)"}, t_final=10.0)
bicycle = symdyn.compare(
    bike, **scenario, dt=[0.25, 0.05], methods=["euler", "rk4"], linearized_at="straight"
)
print(bicycle.table())

# %%
# Comparison's plots select matplotlib's Agg backend; switch back so later figures still show.
backend = plt.get_backend()
fig, ax = plt.subplots(figsize=(7.5, 4.5))
bicycle.plot_trajectories("x", "y", dt=0.25, ax=ax)
plt.switch_backend(backend)
ax.set_title("Bicycle, $\\delta = 0.1 \\sin 0.5t$: linearised analytic vs nonlinear Euler vs RK4")
plt.show()

# %% [markdown]
# ## CasADi's integrators against the hand-written RK4
#
# The same model goes, through an exact sympy $\to$ CasADi translation, to CasADi's
# integrators: `casadi-rk` (the same classical RK4 on the same grid, so it must agree with
# symdyn's `rk4` to rounding), the adaptive BDF solvers `cvodes` and `idas` (tolerance
# $10^{-10}$), and `collocation`. The table gives the accuracy against the reference and the
# cost: right-hand-side evaluations and wall time.

# %%
methods = ["rk4", "casadi-rk", "cvodes", "idas", "collocation"]
casadi_cmp = symdyn.compare(bike, **scenario, dt=0.1, methods=methods, linearized_at="straight")
print(casadi_cmp.table())
gap = np.max(
    np.abs(casadi_cmp.trajectories["rk4", 0.1] - casadi_cmp.trajectories["casadi-rk", 0.1])
)
print(f"max |rk4 - casadi-rk| over the trajectory: {gap:.2e}")

# %% [markdown]
# ## Stiffness: when explicit methods blow up
#
# One step of any of these methods applied to $\dot{x} = \lambda x$ multiplies the state by
# its stability function $R(\lambda\Delta t)$: $R(z) = 1 + z$ for Euler, the degree-4 Taylor
# polynomial of $e^z$ for RK4, $R(z) = 1/(1 - z)$ for backward Euler. The numerical solution
# decays only where $|R(\lambda \Delta t)| < 1$. For explicit methods that is a bounded
# interval ($\lambda\Delta t > -2$ for Euler and RK2, $> -2.785$ for RK4); backward Euler is
# stable for every $\lambda < 0$ (A-stable).

# %%
z = np.linspace(-4.0, 0.0, 401)
fig, ax = plt.subplots(figsize=(6.5, 4))
for name in METHODS:
    stepper = symdyn.get_stepper(name)
    limit = "" if stepper.stability_limit is None else f", limit {stepper.stability_limit:.3f}"
    ax.plot(z, np.abs(stepper.stability_polynomial(z)), label=f"{name}{limit}")
ax.axhline(1.0, color="k", lw=0.8, ls="--")
ax.set_ylim(0, 3)
ax.set_xlabel("$\\lambda \\Delta t$ [-]")
ax.set_ylabel("$|R(\\lambda \\Delta t)|$ [-]")
ax.set_title("Growth factor per step on the negative real axis")
ax.grid(True, alpha=0.3)
ax.legend()
plt.show()

# %% [markdown]
# A stiff example: $\dot{x} = -kx$ with $k = 1000\ \mathrm{s^{-1}}$, whose solution
# $x(t) = x_0 e^{-kt}$ is gone after a few milliseconds. Building a model of one's own is what
# the library is for: name the state and the parameter, give $f$.

# %%
x_sym, k_sym = sp.symbols("x k")
decay = symdyn.Model(
    "stiff_decay",
    [symdyn.State("x", "m", "decaying state")],
    [],
    [symdyn.Parameter("k", 1000.0, "1/s", "decay rate", positive=True)],
    [-k_sym * x_sym],
    description="x' = -k x, a stiff linear decay",
)
decay  # noqa: B018 (displayed)

# %% [markdown]
# With $\Delta t = 10\ \mathrm{ms}$, $\lambda\Delta t = -10$: far outside the explicit
# methods' intervals. `simulate` checks the fastest mode of the Jacobian at the start
# against the method's stability polynomial and refuses the step before running, with an
# `UnstableStepError` that names the mode and the largest stable $\Delta t$, instead of
# returning $10^{95}$ (`allow_unstable=True` runs it anyway).

# %%
for name in ["euler", "rk4"]:
    try:
        symdyn.simulate(decay, {"x": 1.0}, t_final=0.1, dt=0.01, method=name)
    except symdyn.errors.UnstableStepError as exc:
        print(f"{name}: refused (largest stable dt = {exc.dt_max:.4g} s)")
        print(f"  {exc}\n")

implicit = symdyn.simulate(decay, {"x": 1.0}, t_final=0.1, dt=0.01, method="backward-euler")
print(
    "backward-euler, dt = 0.01 s: x(t_k) =", np.array2string(implicit.x[:5, 0], precision=3), "..."
)

# %% [markdown]
# Just inside the limit ($\Delta t = 1.5$ ms, $R = -0.5$) explicit Euler decays, with a
# sign flip every step; just outside ($\Delta t = 2.5$ ms, $R = -1.5$) it grows
# geometrically; backward Euler decays monotonically even at $\Delta t = 10$ ms
# ($R = 1/11$), although it is only first-order accurate there. The unstable run needs
# `allow_unstable=True`.

# %%
fine = np.linspace(0.0, 0.03, 301)
runs = [
    ("backward-euler", 0.01, 0.03),
    ("euler", 0.0015, 0.03),
    ("euler", 0.0025, 0.03),
]
fig, ax = plt.subplots(figsize=(7, 4.5))
ax.semilogy(fine, np.exp(-decay.defaults["k"] * fine), "k-", lw=2, label="exact $e^{-kt}$")
for name, dt, t_final in runs:
    traj = symdyn.simulate(
        decay, {"x": 1.0}, t_final=t_final, dt=dt, method=name, allow_unstable=True
    )
    ax.semilogy(traj.t, np.abs(traj.state("x")), "o-", ms=3, label=f"{name}, dt = {dt * 1e3:g} ms")
ax.set_ylim(1e-16, 1e4)
ax.set_xlabel("t [s]")
ax.set_ylabel("|x| [m]")
ax.set_title("Stiff decay $\\dot{x} = -1000\\,x$: explicit vs implicit")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
plt.show()
