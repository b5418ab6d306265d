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
# # The point-mass spacecraft
#
# This notebook follows the first vehicle of the lecture on motion simulation. The spacecraft
# is treated as a point (LaValle's $q$ is its configuration), and Newton's law is all the
# dynamics there is:
#
# $$\mathbf{F} = m\mathbf{a} = m\ddot{\mathbf{q}} .$$
#
# Six thrusters, one on each face, push along $\pm X$, $\pm Y$ and $\pm Z$. Each one can only
# push: $f_{x+}, f_{x-}, f_{y+}, f_{y-}, f_{z+}, f_{z-} \ge 0$. Gravity acts along $-Z$ (here
# the inertial frame has $z$ up). The net force is
#
# $$\mathbf{F} = \begin{bmatrix} f_{x+} - f_{x-} \\ f_{y+} - f_{y-} \\
#   f_{z+} - f_{z-} - mg \end{bmatrix} .$$
#
# In symdyn you do not type this force in. You list the thrusters and the gravity load, and
# the core adds up their forces. The notebook then checks that the result is the lecture's
# state-space model. It looks at what one-sided thrusters mean for trim, and at the lecture's
# side note on superposition.

# %%
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import Math, display

import symdyn

sp.init_printing()

# %% [markdown]
# ## Assembling the model from the core's pieces
#
# `models/point_mass_spacecraft.py` builds the model from three pieces of the core:
#
# - a `symdyn.Thruster` per face. It is a one-sided force $f\,\mathbf{d}$ along a fixed
#   direction $\mathbf{d}$, and it declares its input $f$ with the bound $f \ge 0$;
# - `symdyn.Gravity(g, direction=(0, 0, -1))`, the load $m g\,\mathbf{e}$ for a $z$-up frame;
# - `symdyn.point_mass`, which adds up the loads with `total_wrench`. It returns the
#   translational equations $\dot{\mathbf{q}} = \mathbf{v}$,
#   $\dot{\mathbf{v}} = \mathbf{F}/m$.
#
# The cell below builds the model the same way. It uses the model file's own parameters, so
# the two results can be compared.

# %%
# Plain symbols, as the model's parameters are: a symbol with assumptions (positive=True)
# would be a different symbol to sympy. Positivity is checked on the values instead.
m, g = sp.symbols("m g")

thrusters = [
    symdyn.Thruster("f_xp", (1, 0, 0), latex="f_{x+}"),
    symdyn.Thruster("f_xm", (-1, 0, 0), latex="f_{x-}"),
    symdyn.Thruster("f_yp", (0, 1, 0), latex="f_{y+}"),
    symdyn.Thruster("f_ym", (0, -1, 0), latex="f_{y-}"),
    symdyn.Thruster("f_zp", (0, 0, 1), latex="f_{z+}"),
    symdyn.Thruster("f_zm", (0, 0, -1), latex="f_{z-}"),
]
eom = symdyn.point_mass(m, [*thrusters, symdyn.Gravity(g, direction=(0, 0, -1))])

print("states:", [s.name for s in eom.states])
print("inputs:", [i.name for i in eom.inputs])
display(eom.f)

# %% [markdown]
# The built-in model is made the same way, and it also carries parameter defaults, units and
# a hover operating point. Its right-hand side is the one assembled above.

# %%
model = symdyn.load_model("point_mass_spacecraft")
assert sp.simplify(model.f - eom.f) == sp.zeros(6, 1)
print(model)
display(
    Math(
        r"\mathbf{f}(\mathbf{x}, \mathbf{u}) = " + sp.latex(model.f, symbol_names=model.latex_names)
    )
)

# %% [markdown]
# ## The lecture's state-space form
#
# With state $\mathbf{x} = [x, y, z, \dot x, \dot y, \dot z]^T$ and control
# $\mathbf{u} = [f_{x+}, f_{x-}, f_{y+}, f_{y-}, f_{z+}, f_{z-}]^T$, the lecture writes the
# dynamics as
#
# $$\dot{\mathbf{x}} = \begin{bmatrix} \dot{x} \\ \dot{y} \\ \dot{z} \\ 0 \\ 0 \\ 0
#   \end{bmatrix} + \frac{1}{m} \begin{bmatrix} 0 \\ 0 \\ 0 \\ f_{x+} - f_{x-} \\
#   f_{y+} - f_{y-} \\ f_{z+} - f_{z-} - mg \end{bmatrix} .$$
#
# Below, this equation is typed in from the slide and compared exactly with what the
# thruster sum gave.

# %%
ns = model.namespace
xdot, ydot, zdot = (ns[n] for n in ("xdot", "ydot", "zdot"))
f_xp, f_xm, f_yp, f_ym, f_zp, f_zm = (ns[n] for n in model.input_names)
m_, g_ = ns["m"], ns["g"]

lecture_f = (
    sp.Matrix([xdot, ydot, zdot, 0, 0, 0])
    + sp.Matrix([0, 0, 0, f_xp - f_xm, f_yp - f_ym, f_zp - f_zm - m_ * g_]) / m_
)

assert sp.simplify(model.f - lecture_f) == sp.zeros(6, 1)
print("model.f equals the lecture's state-space model exactly")

# %% [markdown]
# The model is linear in $\mathbf{x}$ and $\mathbf{u}$, apart from the constant gravity
# term. The exact Jacobians at the hover point give it the form
# $\dot{\mathbf{x}} = A\mathbf{x} + B\mathbf{u} + \mathbf{c}$, with
# $\mathbf{c} = [0, 0, 0, 0, 0, -g]^T$. Deviations from hover, $\delta\mathbf{x}$ and
# $\delta\mathbf{u}$, obey $\dot{\delta\mathbf{x}} = A\,\delta\mathbf{x} + B\,\delta\mathbf{u}$
# exactly. For this model that is not an approximation.

# %%
lin = symdyn.linearize_symbolic(model, "hover")
display(Math(r"A = " + sp.latex(lin.A)), Math(r"B = " + sp.latex(lin.B)))

x_vec, u_vec = sp.Matrix(model.x), sp.Matrix(model.u)
c = sp.simplify(model.f - lin.A * x_vec - lin.B * u_vec)
assert c == sp.Matrix([0, 0, 0, 0, 0, -g_])
display(Math(r"\mathbf{c} = \mathbf{f} - A\mathbf{x} - B\mathbf{u} = " + sp.latex(c)))

# %% [markdown]
# ## One-sided thrusters
#
# Every thruster declared its input with a lower bound of 0 and no upper bound (the model
# option `max_thrust` sets one). Simulations clip inputs to these bounds, and trim respects
# them.

# %%
lower, upper = model.input_bounds()
for inp, lo, hi in zip(model.inputs, lower, upper):
    print(f"{inp.name:5s} ({inp.latex:7s}) in [{lo:g}, {hi:g}] {inp.unit}: {inp.description}")

# %% [markdown]
# **Trim** solves $\mathbf{f}(\mathbf{x}, \mathbf{u}) = 0$ for the inputs, with the states at
# rest at the origin. The solution is a family: only the differences
# $f_{x+} - f_{x-}$, ... enter $\mathbf{f}$, so any equal pair of opposing thrusts gives the
# same force. `symdyn.trim` sets the inputs the equations leave free to their lower bound,
# which is the least actuation. The result is the hover point $f_{z+} = mg$, solved
# symbolically.

# %%
hover = symdyn.trim(model)
print("method:", hover.method, "| residual:", hover.residual)
print("set to their lower bound:", hover.at_lower_bound)
display(hover.expressions)

# %% [markdown]
# Now let only the $-Z$ thruster balance gravity, with the others held at 0. The equation
# $f_{z+} - f_{z-} - mg = 0$ then needs $f_{z-} = -mg < 0$, so the thruster would have to
# pull. That is not a numerical failure. No trim exists, and `TrimError` says which bound
# the solution would violate.

# %%
try:
    symdyn.trim(model, free_inputs=["f_zm"])
except symdyn.TrimError as err:
    print(f"TrimError: {err}")

# %% [markdown]
# An upper bound can rule out a trim in the same way. With thrusters limited to 5 N, a 1 kg
# spacecraft cannot hover under $g = 9.81\ \mathrm{m/s^2}$.

# %%
try:
    symdyn.trim(symdyn.load_model("point_mass_spacecraft", max_thrust=5.0))
except symdyn.TrimError as err:
    print(f"TrimError: {err}")

# %% [markdown]
# ## Superposition
#
# The lecture's side note defines a linear time-invariant system by superposition. Suppose
# $\mathbf{u}_1(t)$ from $\mathbf{x}_1(0)$ gives $\mathbf{x}_1(t)$, and $\mathbf{u}_2(t)$
# from $\mathbf{x}_2(0)$ gives $\mathbf{x}_2(t)$. Then
# $\alpha\mathbf{u}_1 + \beta\mathbf{u}_2$ from $\alpha\mathbf{x}_1(0) + \beta\mathbf{x}_2(0)$
# gives $\alpha\mathbf{x}_1(t) + \beta\mathbf{x}_2(t)$.
#
# Gravity is a constant input that nobody scales, so superposition holds for the deviations
# from hover, $\mathbf{u} = \mathbf{u}_\text{hover} + \delta\mathbf{u}$. (It also holds for
# the raw thrusts when $\alpha + \beta = 1$.) The hover state is the origin at rest, so the
# state deviation is the state itself.
#
# Below are two thrust profiles that keep every thruster at or above zero: a forward pulse
# with a vertical sinusoid, and a sideways ramp-up with a pulse along $-X$.
# `symdyn.superposition_gap` runs the three simulations (`symdyn.simulate`, RK4) and returns
# $\max_t \lvert\mathbf{x}_{\alpha u_1 + \beta u_2} - (\alpha\mathbf{x}_1 +
# \beta\mathbf{x}_2)\rvert$.

# %%
u_hover = np.array(list(hover.u.values()))
T_FINAL, DT = 6.0, 0.01
index = {name: i for i, name in enumerate(model.input_names)}


def thrust(**components):
    """A 6-vector of thrust deviations [N] from named components."""
    du = np.zeros(model.n_inputs)
    for name, value in components.items():
        du[index[name]] = value
    return du


def du_1(t):
    return thrust(f_xp=0.5 * (t < 2.0), f_zp=0.3 * np.sin(t))


def du_2(t):
    return thrust(f_yp=0.4 * (1.0 - np.cos(t)), f_xm=0.3 * (3.0 <= t < 5.0))


# states [x, y, z, xdot, ydot, zdot]: drifting along +x, and 1 m up drifting along +y
x0_1 = np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0])
x0_2 = np.array([0.0, 0.0, 1.0, 0.0, 0.2, 0.0])


def run(du, x0):
    """Simulate hover thrust plus the deviation du(t) from x0."""
    return symdyn.simulate(
        model, x0, lambda t: u_hover + du(t), t_final=T_FINAL, dt=DT, method="rk4"
    )


def states(du, x0):
    return run(du, x0).x


alpha, beta = 0.8, 0.5
gap = symdyn.superposition_gap(states, [du_1, du_2], [x0_1, x0_2], [alpha, beta])
print(f"superposition gap (alpha={alpha}, beta={beta}): {gap:.2e} (positions of order 1 m)")
assert gap < 1e-12

# %% [markdown]
# The gap is at rounding level. This is not luck of the integrator: RK4 applied to a linear
# ODE is itself a linear map of $(\mathbf{x}_0, \mathbf{u})$, so the discrete trajectories
# superpose exactly.
#
# The raw thrusts, gravity included, make an *affine* system. Take
# $\alpha + \beta = 1$. Then the constant $\mathbf{c}$ is weighted by 1 on both sides, and
# superposition holds again. With $\alpha = \beta = 1$, the sum
# $\mathbf{x}_1 + \mathbf{x}_2$ counts gravity twice. The gap is then exactly the free fall
# $g t_f^2 / 2$ of one extra $g$.


# %%
def u_1(t):
    return u_hover + du_1(t)  # the raw thrust profiles [N]


def u_2(t):
    return u_hover + du_2(t)


def raw_states(u, x0):
    return symdyn.simulate(model, x0, u, t_final=T_FINAL, dt=DT, method="rk4").x


g_value = model.defaults["g"]
gap_affine = symdyn.superposition_gap(raw_states, [u_1, u_2], [x0_1, x0_2], [0.3, 0.7])
gap_double = symdyn.superposition_gap(raw_states, [u_1, u_2], [x0_1, x0_2], [1.0, 1.0])
print(f"raw thrusts, alpha + beta = 1: gap {gap_affine:.2e}")
free_fall = g_value * T_FINAL**2 / 2
print(f"raw thrusts, alpha = beta = 1: gap {gap_double:.6f} m; g t_f^2 / 2 = {free_fall:.6f} m")
assert gap_affine < 1e-12
assert abs(gap_double - free_fall) < 1e-9

# %% [markdown]
# The one-sided thrusters are the exception. If $\beta < 0$, the combined command asks
# $f_{y+}$ and $f_{x-}$ to pull. The simulation clips those inputs at 0 (and reports it),
# and superposition fails. The plant is linear, but the bounded actuators are not.

# %%
beta_neg = -0.5
gap_neg = symdyn.superposition_gap(states, [du_1, du_2], [x0_1, x0_2], [alpha, beta_neg])


def combined(a, b):
    return (lambda t: a * du_1(t) + b * du_2(t)), a * x0_1 + b * x0_2


clipped = run(*combined(alpha, beta_neg))
print(f"superposition gap (alpha={alpha}, beta={beta_neg}): {gap_neg:.3f} m")
print("input samples clipped to the bounds:", clipped.u_saturated)
assert gap_neg > 1e-2

# %% [markdown]
# The figure shows the two trajectories and the trajectory of the combined input. The
# combination $\alpha\mathbf{x}_1 + \beta\mathbf{x}_2$ (dashed) lies on top of it. The
# lower panel shows the gap over time, within bounds and with clipping.

# %%
traj_1, traj_2 = run(du_1, x0_1), run(du_2, x0_2)
traj_12 = run(*combined(alpha, beta))
superposed = alpha * traj_1.x + beta * traj_2.x
superposed_neg = alpha * traj_1.x + beta_neg * traj_2.x

fig, (ax_path, ax_gap) = plt.subplots(2, 1, figsize=(7, 8))
ix, iy, iz = (model.state_names.index(n) for n in "xyz")
for traj, label in (
    (traj_1, r"$\mathbf{x}_1$: $u_1$ from $x_1(0)$"),
    (traj_2, r"$\mathbf{x}_2$: $u_2$ from $x_2(0)$"),
    (traj_12, rf"$\alpha u_1 + \beta u_2$ ($\alpha$={alpha}, $\beta$={beta})"),
):
    ax_path.plot(traj.x[:, ix], traj.x[:, iy], label=label)
ax_path.plot(
    superposed[:, ix], superposed[:, iy], "k--", label=r"$\alpha\mathbf{x}_1 + \beta\mathbf{x}_2$"
)
ax_path.set(
    title="Point-mass spacecraft: trajectories superpose (deviations from hover)",
    xlabel="x [m]",
    ylabel="y [m]",
)
ax_path.legend(fontsize="small")
ax_path.grid(True, alpha=0.3)

tiny = 1e-18  # keep exact zeros visible on the log axis
for traj, sup, color, label in (
    (traj_12, superposed, "C2", rf"$\beta$ = {beta}: thrusts within bounds"),
    (clipped, superposed_neg, "C3", rf"$\beta$ = {beta_neg}: negative thrust clipped to 0"),
):
    ax_gap.semilogy(traj.t, np.max(np.abs(traj.x - sup), axis=1) + tiny, color=color, label=label)
ax_gap.set(
    title=r"Superposition gap $|\mathbf{x}_{\alpha u_1 + \beta u_2} - "
    r"(\alpha\mathbf{x}_1 + \beta\mathbf{x}_2)|_\infty$ over time",
    xlabel="t [s]",
    ylabel="largest state gap [m or m/s]",
)
ax_gap.legend(fontsize="small")
ax_gap.grid(True, alpha=0.3)
fig.tight_layout()
plt.show()

# %% [markdown]
# The vertical motion superposes too. The $z$ trajectories of the three runs and the
# combination are plotted against time below.

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for traj, label in ((traj_1, "run 1"), (traj_2, "run 2"), (traj_12, "combined input")):
    ax.plot(traj.t, traj.x[:, iz], label=label)
ax.plot(traj_12.t, superposed[:, iz], "k--", label=r"$\alpha z_1 + \beta z_2$")
ax.set(title="Point-mass spacecraft: altitude z(t)", xlabel="t [s]", ylabel="z [m]")
ax.legend(fontsize="small")
ax.grid(True, alpha=0.3)
plt.show()
