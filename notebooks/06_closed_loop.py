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
# # Closed-loop simulation: LQR on the nonlinear quadrotor
#
# So far the input was a pre-determined profile $\mathbf{u}(t)$: the controller applies it
# blindly, whatever happens (*open-loop simulation*). A **control law** instead computes the
# input from the state, $\mathbf{u}(t) = \pi(\mathbf{x}(t), t)$, and can reject disturbances.
# The simulation problem becomes: compute $\mathbf{x}(t)$, $t \in [0, t_f]$, given
# $\mathbf{x}(0) = \mathbf{x}_0$ and the law,
#
# $$\dot{\mathbf{x}}(t) = \mathbf{f}\big(\mathbf{x}(t), \pi(\mathbf{x}(t), t)\big).$$
#
# A linear law about an operating point $(\mathbf{x}_0, \mathbf{u}_0)$ is
# $\mathbf{u} = \mathbf{u}_0 - K(\mathbf{x} - \mathbf{x}_0)$, with $K$ the *feedback gain*. Here
# $K$ is designed by LQR on the linearisation at hover and then simulated on the full
# nonlinear model, where the rotors can only pull: $0 \le T_i \le T_{\max}$.

# %%
import matplotlib.pyplot as plt
import numpy as np

import symdyn

quad = symdyn.load_model("quadrotor", max_thrust=5.0)
print(quad.state_names, quad.input_names)
lower, upper = quad.input_bounds()
print("thrust bounds [N]:", lower, upper)

# %% [markdown]
# ## Linearisation at hover
#
# At hover every thrust balances a quarter of the weight, $T_i = mg/4$, and the model is
# linearised exactly (sympy Jacobians) into
# $\delta\dot{\mathbf{x}} = A\,\delta\mathbf{x} + B\,\delta\mathbf{u}$ with
# $\delta\mathbf{x} = \mathbf{x} - \mathbf{x}_0$, $\delta\mathbf{u} = \mathbf{u} - \mathbf{u}_0$.
# Its open-loop eigenvalues are zeros (position, attitude: integrators) and $-D/m$ (drag on
# the velocities): hover is not asymptotically stable on its own.

# %%
lin = symdyn.linearize(quad, "hover")
print("u0 =", lin.u0, "N")
print("open-loop eigenvalues:", np.round(np.linalg.eigvals(lin.A).real, 4))

# %% [markdown]
# ## LQR design
#
# LQR chooses $K$ to minimise
# $J = \int_0^\infty \left(\delta\mathbf{x}^T Q\, \delta\mathbf{x} +
#   \delta\mathbf{u}^T R\, \delta\mathbf{u}\right) dt$
# for the linear model; $K = R^{-1}B^T S$ with $S$ the stabilising solution of the algebraic
# Riccati equation $A^T S + S A - S B R^{-1} B^T S + Q = 0$. We weight position errors ten
# times more than the rest.

# %%
Q = np.diag([10.0] * 3 + [1.0] * 3 + [1.0] * 3 + [0.1] * 3)
R = np.eye(4)
K, S, E = symdyn.lqr(lin, Q, R)
print("K shape:", K.shape)
print("closed-loop eigenvalues of A - BK:")
print(np.array2string(np.sort_complex(E), precision=3))
controller = symdyn.LinearFeedback(lin.u0, K, lin.x0)

# %% [markdown]
# ## The LQR law on the nonlinear quadrotor, with thrust saturation
#
# A large initial error: 2 m north, 1 m below the target (NED: $z$ positive is down) and
# rolled by 0.4 rad. The linear law alone would ask for thrusts outside $[0, 5]$ N at the
# start; `simulate` clips every evaluation to the model's bounds (one-sided rotors never push)
# and records where it did so. RK4 with $\Delta t = 10$ ms.

# %%
disturbed = {"x": 2.0, "z": 1.0, "phi": 0.4}
closed = symdyn.simulate(
    quad, disturbed, controller, at="hover", t_final=6.0, dt=0.01, method="rk4"
)
unclipped = symdyn.simulate(
    quad, disturbed, controller, at="hover", t_final=6.0, dt=0.01, method="rk4", saturate=False
)
print("grid times with a saturated thrust:", closed.u_saturated, "of", closed.t.size)
print(
    "saturated samples per rotor:",
    dict(zip(quad.input_names, closed.saturated.sum(axis=0).tolist())),
)
print(f"applied thrusts:    min {closed.u.min():.3f} N, max {closed.u.max():.3f} N")
print(f"unclipped law asks: min {unclipped.u.min():.3f} N, max {unclipped.u.max():.3f} N")
assert closed.u.min() >= 0.0, "a rotor pushed"
print("final state:", np.round(closed.x_final, 4))

# %%
axes = closed.plot(states=["x", "y", "z"], inputs=list(quad.input_names))
axes[0].set_title("LQR recovery: position")
axes[1].axhline(lin.u0[0], color="k", lw=0.8, ls="--")
axes[1].set_title("rotor thrusts, clipped to [0, 5] N (dashed: hover thrust)")
axes[0].figure.suptitle("Quadrotor, nonlinear RK4, LQR from the hover linearisation")
axes[0].figure.tight_layout()
plt.show()

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
early = closed.t <= 0.3
for i, name in enumerate(quad.input_names):
    (line,) = ax.plot(closed.t[early], unclipped.u[early, i], ls=":")
    ax.plot(closed.t[early], closed.u[early, i], color=line.get_color(), label=name)
ax.axhspan(lower[0], upper[0], color="0.9", zorder=0, label="allowed thrust")
ax.set_xlabel("t [s]")
ax.set_ylabel("thrust [N]")
ax.set_title("First 0.3 s: clipped (solid) vs the same law without bounds (dotted)")
ax.grid(True, alpha=0.3)
ax.legend(ncol=5, fontsize="small")
plt.show()

# %% [markdown]
# ## Open loop vs closed loop under a disturbance
#
# The same quadrotor, disturbed by an initial roll of 0.2 rad. *Open loop*: the hover thrust
# $T_i = mg/4$ is held, as if nothing had happened. The thrust vector stays tilted, so the
# vehicle accelerates sideways (east, $+y$) and, its vertical thrust now $mg\cos\phi < mg$,
# sinks ($z$ grows). *Closed loop*: the LQR law levels the vehicle and brings it back.

# %%
roll = {"phi": 0.2}
open_loop = symdyn.simulate(quad, roll, None, at="hover", t_final=4.0, dt=0.01, method="rk4")
closed_loop = symdyn.simulate(
    quad, roll, controller, at="hover", t_final=4.0, dt=0.01, method="rk4"
)

fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
runs = [(open_loop, "open loop (hover thrust held)"), (closed_loop, "closed loop (LQR)")]
for traj, label in runs:
    axes[0].plot(traj.t, traj.state("y"), label=label)
    axes[1].plot(traj.t, traj.state("z"), label=label)
    axes[2].plot(traj.t, traj.state("phi"), label=label)
axes[0].set_ylabel("y (east) [m]")
axes[1].set_ylabel("z (down) [m]")
axes[2].set_ylabel("roll $\\phi$ [rad]")
axes[2].set_xlabel("t [s]")
axes[0].set_title("Initial roll of 0.2 rad: open loop vs closed loop")
for ax in axes:
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
fig.tight_layout()
plt.show()
for traj, label in runs:
    y_end, z_end = traj.state("y")[-1], traj.state("z")[-1]
    print(f"after 4 s, {label:30s} y = {y_end:7.3f} m, z = {z_end:7.3f} m")
