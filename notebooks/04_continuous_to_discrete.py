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
# # Continuous to discrete time
#
# The lecture's side note *Continuous → Discrete*: on a digital computer it is often convenient
# to use a discrete form; a Kalman filter's dynamics equation, for instance, is
#
# $$\mathbf x_{k+1} = A_d\,\mathbf x_k + B_d\,\mathbf u_k .$$
#
# How do $A_d$, $B_d$ relate to the matrices of the continuous form
# $\dot{\mathbf x}(t) = A\mathbf x(t) + B\mathbf u(t)$? This notebook derives the answer for
# a zero-order hold, checks it on the lecture's double integrator and on the quadrotor
# linearised at hover, compares it with python-control's `c2d`, and sets it beside the other
# common discretisations (first-order hold, Tustin, forward and backward Euler).

# %%
import time

import control
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import display

import symdyn

sp.init_printing()

# %% [markdown]
# ## 1. Zero-order hold: the derivation
#
# The solution of the LTI system from the analytical-integration slides, over one step
# $\Delta t$:
#
# $$\mathbf x(\Delta t) = e^{A\Delta t}\mathbf x(0)
#   + \int_0^{\Delta t} e^{A(\Delta t - \tau)} B\,\mathbf u(\tau)\,d\tau .$$
#
# If the control input is constant over $0 \le t \le \Delta t$ (a *zero-order hold*,
# $\mathbf u(\tau) = \mathbf u(0)$), it comes out of the integral:
#
# $$\mathbf x(\Delta t) = \underbrace{e^{A\Delta t}}_{A_d}\mathbf x(0)
#   + \underbrace{\left(e^{A\Delta t}\int_0^{\Delta t} e^{-A\tau}\,d\tau\, B\right)}_{B_d}
#   \mathbf u(0),
#   \qquad B_d = \int_0^{\Delta t} e^{As}\,ds\; B .$$
#
# The same holds for every step $[t_k, t_{k+1}]$, since the system is time-invariant. Both
# matrices can be read off **one** matrix exponential (Van Loan): with the input appended to
# the state as $\dot{\mathbf u} = 0$,
#
# $$\exp\!\left(\begin{bmatrix} A & B \\ 0 & 0 \end{bmatrix}\Delta t\right)
#   = \begin{bmatrix} A_d & B_d \\ 0 & I \end{bmatrix},$$
#
# which needs no $A^{-1}$ and so works for singular $A$ (every integrator), where the
# textbook shortcut $B_d = A^{-1}(A_d - I)B$ fails. This is what `symdyn.discretize` (floats)
# and `symdyn.discretize_symbolic` (exact) do for `method="zoh"`.
#
# ## 2. The double integrator
#
# The lecture's example: a 1-D double integrator with force as the input, $m\ddot x = u$:
#
# $$\frac{d}{dt}\begin{bmatrix} r \\ v \end{bmatrix} =
#   \begin{bmatrix} 0 & 1 \\ 0 & 0 \end{bmatrix}\begin{bmatrix} r \\ v \end{bmatrix}
#   + \begin{bmatrix} 0 \\ 1/m \end{bmatrix} u(t)
#   \quad\longrightarrow\quad
#   \begin{bmatrix} r_{k+1} \\ v_{k+1} \end{bmatrix} =
#   \begin{bmatrix} 1 & \Delta t \\ 0 & 1 \end{bmatrix}\begin{bmatrix} r_k \\ v_k \end{bmatrix}
#   + \begin{bmatrix} \Delta t^2/(2m) \\ \Delta t/m \end{bmatrix} u_k .$$
#
# (The model names the position `x` and the velocity `v`.)

# %%
double_integrator = symdyn.load_model("double_integrator")
lin_di = symdyn.linearize_symbolic(double_integrator, "rest")
m = double_integrator.symbol("m")
dt = sp.Symbol("dt", positive=True)
display(lin_di.A, lin_di.B)

zoh = symdyn.discretize_symbolic(lin_di.A, lin_di.B, dt, "zoh")
display(zoh.Ad, zoh.Bd)
assert zoh.Ad == sp.Matrix([[1, dt], [0, 1]])
assert zoh.Bd == sp.Matrix([dt**2 / (2 * m), dt / m])
print("Ad, Bd == the lecture's [[1, dt], [0, 1]], [dt^2/(2m), dt/m]")

# %% [markdown]
# The lecture's integral form gives the same, and so does the augmented exponential
# (computed exactly with `symdyn.expm_symbolic`):

# %%
tau = sp.Symbol("tau", nonnegative=True)
Ad = symdyn.expm_symbolic(lin_di.A, dt)
Bd_integral = Ad * sp.integrate(symdyn.expm_symbolic(-lin_di.A, tau), (tau, 0, dt)) * lin_di.B
augmented = sp.zeros(3, 3)
augmented[:2, :2], augmented[:2, 2] = lin_di.A, lin_di.B
van_loan = symdyn.expm_symbolic(augmented, dt)
display(van_loan)
assert Ad == zoh.Ad and sp.simplify(Bd_integral - zoh.Bd) == sp.zeros(2, 1)
assert van_loan[:2, :2] == zoh.Ad and van_loan[:2, 2] == zoh.Bd and van_loan[2, 2] == 1

# %% [markdown]
# `discretize_linearization` discretises a `Linearization` directly (and would carry its
# offset $f_0$ as a discrete offset if the point were not an equilibrium; here it is one):

# %%
from_lin = symdyn.discretize_linearization(lin_di, dt)
assert from_lin.Ad == zoh.Ad and from_lin.Bd == zoh.Bd and from_lin.offset is None

# %% [markdown]
# ## 3. The quadrotor at hover, exactly
#
# The quadrotor linearised at hover ($T_i = mg/4$, level, at rest) has the 12 states
# $[x\ y\ z\ v_x\ v_y\ v_z\ \phi\ \theta\ \psi\ p\ q\ r]$ and the four rotor thrusts as
# inputs. With linear drag $D$ the translational block is no longer nilpotent
# ($\dot v_x = -\frac{D}{m}v_x - g\theta$, ...), so $A_d(\Delta t)$ holds exponentials
# $e^{-D\Delta t/m}$. symdyn derives $A$, $B$ from the equations of motion and then
# $A_d(\Delta t, p)$, $B_d(\Delta t, p)$ in closed form:

# %%
quad = symdyn.load_model("quadrotor")
lin_quad = symdyn.linearize_symbolic(quad, "hover")
start = time.perf_counter()
quad_zoh = symdyn.discretize_linearization(lin_quad, dt)
print(f"exact ZOH of the 12-state hover model in {time.perf_counter() - start:.2f} s")
display(lin_quad.A[3:6, :], lin_quad.B[5, :], lin_quad.B[9:, :])

# %% [markdown]
# A few entries, indexed by name: position on velocity, position on pitch (through gravity
# tilting the thrust), velocity on pitch, and the vertical velocity and pitch rate on rotor 1.

# %%
s = {name: i for i, name in enumerate(quad.state_names)}
i_T1 = quad.input_names.index("T1")
entries = {
    "Ad[x, vx]": quad_zoh.Ad[s["x"], s["vx"]],
    "Ad[x, theta]": quad_zoh.Ad[s["x"], s["theta"]],
    "Ad[vx, theta]": quad_zoh.Ad[s["vx"], s["theta"]],
    "Bd[vz, T1]": quad_zoh.Bd[s["vz"], i_T1],
    "Bd[q, T1]": quad_zoh.Bd[s["q"], i_T1],
}
for name, entry in entries.items():
    display(sp.Eq(sp.Symbol(name), entry))

# %% [markdown]
# Without drag they reduce to the double integrator's pattern: $A_d[x, v_x] \to \Delta t$,
# $A_d[x, \theta] \to -g\Delta t^2/2$ and $B_d[v_z, T_1] \to -\Delta t/m$ (thrust along
# $-z$, NED frame). And for any $D$, the first terms in $\Delta t$ are those of $I + A\Delta t$:

# %%
D, g = quad.symbol("D"), quad.symbol("g")
no_drag = {name: sp.limit(entry, D, 0) for name, entry in entries.items()}
display(no_drag)
assert no_drag["Ad[x, vx]"] == dt and no_drag["Bd[vz, T1]"] == -dt / m
assert sp.simplify(no_drag["Ad[x, theta]"] + g * dt**2 / 2) == 0
print("Ad[x, vx] =", sp.series(entries["Ad[x, vx]"], dt, 0, 3))

# %% [markdown]
# ## 4. Agreement with `control.c2d`
#
# At the default parameters and $\Delta t = 0.02$ s, the exact matrices evaluated at numbers,
# symdyn's numeric Van Loan ZOH and python-control's `c2d` must agree to rounding. The other
# methods are compared too (python-control calls backward Euler `backward_diff`); their
# $A_d$, $B_d$ are the same in both libraries (see section 5 for the output convention).

# %%
step = 0.02
lin_num = symdyn.linearize(quad, "hover")
continuous = control.ss(lin_num.A, lin_num.B, np.eye(12), np.zeros((12, 4)))

exact_at_numbers = quad_zoh.evaluate({**quad.defaults, "dt": step})
reference = control.c2d(continuous, step, method="zoh")
worst = max(np.max(np.abs(exact_at_numbers.Ad - reference.A)),
            np.max(np.abs(exact_at_numbers.Bd - reference.B)))  # fmt: skip
print(f"zoh, exact Ad(dt), Bd(dt) at numbers vs control.c2d: max |difference| = {worst:.2e}")
assert worst < 1e-12

control_name = {"zoh": "zoh", "foh": "foh", "tustin": "tustin", "euler": "euler",
                "backward-euler": "backward_diff"}  # fmt: skip
for method, name in control_name.items():
    ours = symdyn.discretize(lin_num.A, lin_num.B, step, method)
    theirs = control.c2d(continuous, step, method=name)
    worst = max(np.max(np.abs(ours.Ad - theirs.A)), np.max(np.abs(ours.Bd - theirs.B)))
    print(f"{method:>15}, symdyn.discretize vs control.c2d: max |difference| = {worst:.2e}")
    assert worst < 1e-12

# %% [markdown]
# ## 5. Other discretisations
#
# ZOH is exact when the input really is held over each step. Other rules assume something
# else about $\mathbf u$ between samples, or approximate $e^{A\Delta t}$:
#
# - `zoh`: $A_d = e^{A\Delta t}$, $B_d = \Gamma_1 = \int_0^{\Delta t} e^{As}ds\,B$;
#   $\mathbf u$ held over the step (exact for such an input).
# - `foh`: $A_d = e^{A\Delta t}$, $B_d = \Gamma_1 - \Gamma_2 + e^{A\Delta t}\Gamma_2$;
#   $\mathbf u$ linear between samples (exact for such an input).
# - `tustin`: $A_d = (I - \tfrac{A\Delta t}{2})^{-1}(I + \tfrac{A\Delta t}{2})$,
#   $B_d = (I - \tfrac{A\Delta t}{2})^{-1}B\Delta t$; the trapezoidal rule.
# - `euler`: $A_d = I + A\Delta t$, $B_d = B\Delta t$; the slope at $t_k$.
# - `backward-euler`: $A_d = (I - A\Delta t)^{-1}$, $B_d = (I - A\Delta t)^{-1}B\Delta t$;
#   the slope at $t_{k+1}$.
#
# Here $\Gamma_2 = \frac{1}{\Delta t}\int_0^{\Delta t} e^{As}(\Delta t - s)\,ds\,B$. First-order
# hold (scipy's convention) propagates the shifted state $\boldsymbol\xi_k = \mathbf x_k -
# \Gamma_2\mathbf u_k$; symdyn returns $\Gamma_2$ as `Bd1`, so $\mathbf x_k =
# \boldsymbol\xi_k + B_{d1}\mathbf u_k$. For the double integrator, exactly:

# %%
methods = ("zoh", "foh", "tustin", "euler", "backward-euler")
exact_methods = {name: symdyn.discretize_symbolic(lin_di.A, lin_di.B, dt, name)
                 for name in methods}  # fmt: skip
for name, d in exact_methods.items():
    shown = [sp.Symbol("A_d"), d.Ad, sp.Symbol("B_d"), d.Bd]
    if d.Bd1 is not None:
        shown += [sp.Symbol("B_d1"), d.Bd1]
    print(name)
    display(tuple(shown))

# %% [markdown]
# Because $A^2 = O$, Tustin's $A_d = (I + \tfrac{A\Delta t}{2})^2 = I + A\Delta t$ and its
# $B_d$ equal ZOH's: for the double integrator with a held input, the trapezoidal rule is
# exact. Euler drops the $\Delta t^2/(2m)$ term of the position; backward Euler doubles it.
#
# ### Step responses against the exact continuous response
#
# A unit force from rest, $m = 1$ kg, sampled at a deliberately coarse $\Delta t = 0.5$ s,
# and, for contrast, a sinusoidal force $u = \sin t$ that is **not** constant over a step.
# The exact continuous responses come from `symdyn.lti_response_of`; the discrete ones from
# the recursion $\mathbf x_{k+1} = A_d\mathbf x_k + B_d\mathbf u_k$, run by python-control
# as a discrete `StateSpace` with $C = I$ (and $D = B_{d1}$ for `foh`, whose state is
# $\boldsymbol\xi_k$).

# %%
t = sp.Symbol("t", nonnegative=True)
values = {m: double_integrator.defaults["m"]}
inputs = {"unit step u = 1 N": sp.Integer(1), "sinusoid u = sin(t) N": sp.sin(t)}
exact_response = {
    label: sp.lambdify(t, symdyn.lti_response_of(lin_di, [0, 0], u_t, t).xreplace(values))
    for label, u_t in inputs.items()
}
display(symdyn.lti_response_of(lin_di, [0, 0], 1, t))

sample, t_final = 0.5, 5.0
t_k = np.arange(round(t_final / sample) + 1) * sample
t_fine = np.linspace(0.0, t_final, 401)
discrete = {name: d.evaluate({"m": values[m], "dt": sample}) for name, d in exact_methods.items()}


fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
for ax, (label, u_t) in zip(axes, inputs.items()):
    u_k = np.array([float(u_t.subs(t, tk)) for tk in t_k])
    r_exact = np.asarray(exact_response[label](t_fine), dtype=float).reshape(2, -1)[0]
    ax.plot(t_fine, r_exact, "k", lw=1.5, label="continuous (exact)")
    print(label)
    r_exact_k = np.asarray(exact_response[label](t_k), dtype=float).reshape(2, -1)[0]
    for (name, d), marker in zip(discrete.items(), "os^vD"):
        # foh propagates xi_k = x_k - Bd1 u_k: read x_k out through D = Bd1, start at xi_0
        Dd = np.zeros((2, 1)) if d.Bd1 is None else d.Bd1
        system = control.ss(d.Ad, d.Bd, np.eye(2), Dd, sample)
        r_k = control.forced_response(system, t_k, u_k, X0=-Dd @ u_k[:1]).outputs[0]
        gap = np.max(np.abs(r_k - r_exact_k))
        print(f"  {name:>15}: max |r_k - r(t_k)| = {gap:.3e} m")
        ax.plot(t_k, r_k, marker, ls="--", lw=0.8, ms=5, fillstyle="none", label=name)
    ax.set(title=f"Double integrator, {label}, Δt = {sample} s",
           xlabel="t [s]", ylabel="position x [m]")  # fmt: skip
    ax.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# With the step, ZOH, FOH and Tustin all land on the exact curve at the samples: the input
# *is* held (and linear) over every step, and the trapezoidal rule is exact here.
# Forward Euler lags by $\Delta t^2 k / 2m$ and backward Euler leads by the same amount.
#
# With the sinusoid, ZOH is no longer exact: it assumes $u$ held at $\sin t_k$ over each
# step. FOH, which interpolates the input linearly between samples, is much closer;
# Tustin with a held input coincides with ZOH for this system. Backward Euler's good showing
# here is luck, not a property: its two errors (the held input lags, the implicit position
# update leads) happen to cancel in part. (python-control's Tustin
# output equation, $C_d = C(I - A\Delta t/2)^{-1}$, $D_d = D + C B_d/2$, instead takes the
# input as the average $(u_k + u_{k+1})/2$; see `symdyn.Discretization`'s notes.)
# Which discretisation is "right" is thus a statement about the input between samples.
