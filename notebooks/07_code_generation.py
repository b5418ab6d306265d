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
# # Code generation: from the symbolic model to compiled C
#
# The lecture's motivation for simulation includes running *numerous test instances*:
# Monte-Carlo dispersion studies (Mars EDL), planners that simulate many candidate
# trajectories, hundreds of simulations in parallel. For that the right-hand side
# $\mathbf{f}(t, \mathbf{x}, \mathbf{u}, \mathbf{p})$ must be cheap. symdyn generates code from
# the same symbolic model that the derivation produced:
#
# - the **`c` target**: CasADi's C for $\mathbf{f}$, the Jacobians
#   $A = \partial\mathbf{f}/\partial\mathbf{x}$, $B = \partial\mathbf{f}/\partial\mathbf{u}$, an
#   RK4 step and trajectory and the zero-order hold $A_d = e^{A\Delta t}$,
#   $B_d = \int_0^{\Delta t} e^{A\tau}d\tau\, B$ at the operating point,
#   compiled and loaded back with `CompiledModel`;
# - the **`batch-c` target**: symdyn's own kernel that advances $N$ trajectories at once
#   (structure of arrays, vector `sin`/`cos`, OpenMP), each with its own parameters, under
#   open-loop tables or linear feedback with saturation: `BatchKernel`.
#
# Both need a C compiler. Without one this notebook still runs: it says why and skips the
# compiled parts.

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

import symdyn
from symdyn.codegen import render_files
from symdyn.compiled import BatchKernel, CompiledModel, CompilerNotFoundError, find_compiler

try:
    print("C compiler:", find_compiler())
    HAVE_COMPILER = True
except CompilerNotFoundError as exc:
    print(f"skipping the compiled parts: {exc}")
    HAVE_COMPILER = False

quad = symdyn.load_model("quadrotor")
x0, u0 = quad.operating_point_values("hover")
lin = symdyn.linearize(quad, "hover")
numpy_f = symdyn.numpy_rhs(quad)

# %% [markdown]
# ## Generating the code
#
# Rendering needs no compiler: each target is a config, a printer and Jinja templates, and
# every file is headed with its source model, the model's hash and the tool versions (the
# committed copies in `generated/` are checked against a fresh rendering by the tests).

# %%
for target in ("c", "batch-c"):
    for file in render_files(quad, target):
        print(f"{target:8s} {file.name:20s} {len(file.text.splitlines()):5d} lines")
batch_c_file = next(f for f in render_files(quad, "batch-c") if f.name.endswith(".c"))
print()
print("\n".join(batch_c_file.text.splitlines()[:14]))

# %% [markdown]
# ## The `c` target: f, Jacobians and ZOH, compiled
#
# `CompiledModel.build` renders the C, compiles it with the strict IEEE flags (warnings are
# errors) and loads every function with `casadi.external`. We check it against the NumPy
# backend at a state away from hover, where every term of $\mathbf{f}$ matters.

# %%
rng = np.random.default_rng(0)
x_test = x0 + 0.3 * rng.standard_normal(quad.n_states)
u_test = u0 * (1 + 0.1 * rng.standard_normal(quad.n_inputs))

if HAVE_COMPILER:
    start = time.perf_counter()
    compiled = CompiledModel.build(quad)
    print(f"generated and compiled in {time.perf_counter() - start:.2f} s: {compiled}")
    f_gap = np.max(np.abs(compiled.f(0.0, x_test, u_test) - numpy_f(0.0, x_test, u_test)))
    A_c, B_c = compiled.jacobians(0.0, x_test, u_test)
    A_gap = np.max(np.abs(A_c - numpy_f.jacobian_x(0.0, x_test, u_test)))
    B_gap = np.max(np.abs(B_c - numpy_f.jacobian_u(0.0, x_test, u_test)))
    zoh_c = compiled.zoh(dt=0.01)
    zoh_py = symdyn.discretize_linearization(lin, 0.01)
    Ad_gap = np.max(np.abs(zoh_c.Ad - zoh_py.Ad))
    Bd_gap = np.max(np.abs(zoh_c.Bd - zoh_py.Bd))
    print("max |compiled C - NumPy backend|:")
    for name, gap in [
        ("f", f_gap),
        ("A = df/dx", A_gap),
        ("B = df/du", B_gap),
        ("Ad (ZOH, dt = 10 ms)", Ad_gap),
        ("Bd (ZOH, dt = 10 ms)", Bd_gap),
    ]:
        print(f"  {name:22s} {gap:.1e}")
else:
    print("no compiler: f, Jacobians and ZOH from the NumPy backend only")
    print("f =", np.round(numpy_f(0.0, x_test, u_test), 4))

# %% [markdown]
# ## The batch kernel: a Monte-Carlo dispersion study
#
# $N = 2000$ quadrotors, each with its own mass $m \sim \mathcal{N}(1, 0.05^2)$ kg and a random
# initial roll and pitch ($\sigma = 0.1$ rad), under the LQR hover controller
# $\mathbf{u} = \mathbf{u}_0 - K(\mathbf{x} - \mathbf{x}_0)$ designed for the nominal mass
# $m_0$, with the thrusts clipped at zero: 1000 RK4 steps of 5 ms, to $t = 5$ s. The law holds
# the nominal hover thrust $\mathbf{u}_0 = m_0 g/4$ and has no integral action, so a vehicle of
# another mass settles where its position error pays for the difference in weight. With
# $k_z = -\sum_i K_{i,z}$ the total thrust the law adds per metre below the target (NED: $z$
# down), the steady state is
#
# $$z_\infty = \frac{(m - m_0)\, g}{k_z}.$$

# %%
N, N_STEPS, DT_MC = 2000, 1000, 5e-3
Q = np.diag([10.0] * 3 + [1.0] * 3 + [1.0] * 3 + [0.1] * 3)  # as in 06_closed_loop
K, _, _ = symdyn.lqr(lin, Q, np.eye(4))
Z = quad.state_names.index("z")
k_z = -K[:, Z].sum()
print(f"k_z = {k_z:.3f} N/m")
X0 = np.tile(x0, (N, 1))
X0[:, 6:8] += 0.1 * rng.standard_normal((N, 2))
masses = quad.defaults["m"] * (1 + 0.05 * rng.standard_normal(N))

if HAVE_COMPILER:
    start = time.perf_counter()
    kernel = BatchKernel.build(quad)
    print(f"batch kernel built in {time.perf_counter() - start:.2f} s")
    print("flags:", " ".join(kernel.flags))
    monte_carlo = kernel.run(
        X0, {"m": masses}, dt=DT_MC, n_steps=N_STEPS, feedback=(u0, K, x0), every=10, reduce=True
    )
    print(
        f"{N} trajectories x {N_STEPS} steps in {1e3 * monte_carlo.wall_time:.1f} ms; "
        f"diverged: {int(monte_carlo.diverged.sum())}"
    )
    print("samples:", monte_carlo.samples.shape, "(times, trajectories, states)")
    PHI = quad.state_names.index("phi")
    worst_roll = np.maximum(-monte_carlo.x_min[:, PHI], monte_carlo.x_max[:, PHI])
    print(
        f"running extremes: largest |phi| {worst_roll.max():.3f} rad, "
        f"lowest point z = {monte_carlo.x_max[:, Z].max():.3f} m"
    )

# %% [markdown]
# The fast build adds vectorisation and threads to strict IEEE arithmetic but never
# `-ffast-math`, which would let the compiler assume that `isfinite()` is always true and hide
# diverged trajectories. The strict scalar build is the reference; the two agree to rounding.

# %%
if HAVE_COMPILER:
    strict = BatchKernel.build(quad, fast=False)
    print("strict flags:", " ".join(strict.flags))
    reference = strict.run(X0, {"m": masses}, dt=DT_MC, n_steps=N_STEPS, feedback=(u0, K, x0))
    print(
        f"max |fast - strict| after {N_STEPS} steps: "
        f"{np.max(np.abs(monte_carlo.final - reference.final)):.1e}"
    )

# %%
if HAVE_COMPILER:
    z_final = monte_carlo.final[:, Z]
    z_predicted = (masses - quad.defaults["m"]) * quad.defaults["g"] / k_z
    print(f"max |z(5 s) - z_inf| = {1e3 * np.max(np.abs(z_final - z_predicted)):.2f} mm")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].hist(1e3 * z_final, bins=40, color="C0", alpha=0.8)
    axes[0].set_xlabel("final position z(5 s) [mm] (NED, down positive)")
    axes[0].set_ylabel("trajectories [-]")
    axes[0].set_title(f"Final z of {N} dispersed quadrotors")
    order = np.argsort(masses)
    axes[1].scatter(masses, 1e3 * z_final, s=4, alpha=0.5, label="batch kernel, z(5 s)")
    axes[1].plot(masses[order], 1e3 * z_predicted[order], "k--", label="$(m - m_0) g / k_z$")
    axes[1].set_xlabel("mass m [kg]")
    axes[1].set_ylabel("z(5 s) [mm]")
    axes[1].set_title("Heavier vehicles sink: no integral action")
    axes[1].legend()
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    plt.show()

    phi = monte_carlo.samples[:, :, PHI]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(monte_carlo.sample_times, phi[:, :200], color="C0", alpha=0.15, lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("roll $\\phi$ [rad]")
    ax.set_title("Roll of 200 of the trajectories (sampled every 10th step, 50 ms)")
    ax.grid(True, alpha=0.3)
    plt.show()

# %% [markdown]
# ## Speed: batch kernel vs NumPy vs CasADi
#
# The same work for every row: the quadrotor at hover thrust from a perturbed attitude, RK4,
# $\Delta t = 1$ ms, 1000 steps. The slow rows run fewer trajectories (to keep this notebook
# short), so the table compares the cost per trajectory-step. Each also reports its largest
# difference to the strict kernel's final states (NumPy's when there is no compiler): all
# compute the same RK4, so only rounding separates them.


# %%
def best_of(run, repeats):
    """The shortest wall time of ``repeats`` calls of ``run`` and its last result."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return min(times), result


N_STEPS, DT = 1000, 1e-3
X_speed = np.tile(x0, (N, 1))
X_speed[:, 6:8] += 0.01 * rng.standard_normal((N, 2))
T_FINAL = N_STEPS * DT
rows = []  # (name, trajectories, seconds, final states)


def numpy_batch(n):
    return symdyn.simulate(quad, X_speed[:n], u0, t_final=T_FINAL, dt=DT, method="rk4").x_final


def casadi_rk(n):  # simulate builds CasADi's integrator on every call
    return np.stack([
        symdyn.simulate(quad, X_speed[i], u0, t_final=T_FINAL, dt=DT, method="casadi-rk").x_final
        for i in range(n)
    ])  # fmt: skip


if HAVE_COMPILER:
    table = np.tile(u0, (N_STEPS, 1))

    def kernel_run(k, threads):
        return k.run(X_speed, dt=DT, n_steps=N_STEPS, u_table=table, n_threads=threads).final

    seconds, final = best_of(lambda: kernel_run(kernel, 2), 3)
    rows.append(("symdyn batch kernel, fast, 2 threads", N, seconds, final))
    seconds, final = best_of(lambda: kernel_run(strict, 1), 3)
    rows.append(("symdyn batch kernel, strict, 1 thread", N, seconds, final))
    # CasADi's generated trajectory function has its step count fixed at generation
    assert compiled.n_steps == N_STEPS
    n_map = 100
    mapped = compiled.functions["trajectory"].map(n_map, "thread", 2)
    P = np.tile(compiled.default_p[:, None], (1, n_map))
    U = np.tile(u0[:, None], (1, N_STEPS))
    seconds, out = best_of(lambda: mapped(X_speed[:n_map].T, U, P, DT).full(), 2)
    final = out.reshape(quad.n_states, n_map, N_STEPS)[:, :, -1].T  # blocks of steps per run
    rows.append(("CasADi generated C, .map(N, 'thread', 2)", n_map, seconds, final))
n_casadi, n_numpy = 10, 100
seconds, final = best_of(lambda: casadi_rk(n_casadi), 1)
rows.append(("CasADi integrator('rk') via simulate, built per call", n_casadi, seconds, final))
seconds, final = best_of(lambda: numpy_batch(n_numpy), 1)
rows.append(("NumPy vectorised over the batch (simulate rk4)", n_numpy, seconds, final))

truth = rows[1][3] if HAVE_COMPILER else rows[-1][3]
base = rows[0][2] / rows[0][1]
print(
    f"{'implementation':52s} {'N':>5s} {'wall [ms]':>10s} {'ns/traj-step':>13s} "
    f"{'x slower':>9s} {'max diff':>9s}"
)
for name, n, seconds, final in rows:
    per = seconds / n
    diff = np.max(np.abs(final - truth[: len(final)]))
    print(
        f"{name:52s} {n:5d} {1e3 * seconds:10.1f} {1e9 * per / N_STEPS:13.1f} "
        f"{per / base:9.1f} {diff:9.1e}"
    )
