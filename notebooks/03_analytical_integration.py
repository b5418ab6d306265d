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
# # Analytical integration
#
# Before reaching for a numerical integrator, note that a
# certain class of ODEs has closed-form solutions. This notebook follows the lecture's
# "Analytical integration" slides:
#
# 1. a **separable** ODE, solved by integrating both sides;
# 2. the **linear autonomous** system $\dot{\mathbf x} = A\mathbf x$ and its solution
#    $e^{At}\mathbf x_0$, with the **matrix** exponential (and the elementwise-`exp` pitfall);
# 3. the **LTI system with an input**, $\dot{\mathbf x} = A\mathbf x + B\mathbf u$;
# 4. the **bicycle** linearised about straight driving, under sinusoidal steering, in closed
#    form and against the nonlinear model;
# 5. where the small-angle approximation behind that linearisation stops being valid.
#
# Everything symbolic is exact (sympy); the derivations come from `symdyn`, never from
# hand-typed final equations. The lecture's own formulas appear only as the references the
# library's results are checked against.

# %%
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import display

import symdyn
from symdyn.linear.accuracy import linearization_accuracy

sp.init_printing()

# %% [markdown]
# ## 1. A separable ODE
#
# When the right-hand side factors into a function of $t$ over a function of $x$,
#
# $$\dot x(t) = f(x, t) = \frac{g(t)}{h(x)}
#   \quad\Longrightarrow\quad h(x)\,dx = g(t)\,dt
#   \quad\Longrightarrow\quad \int h(x)\,dx = \int g(t)\,dt + C .$$
#
# Example: $\dot x = t / x$, i.e. $h(x) = x$, $g(t) = t$. Integrate each side on its own:

# %%
t = sp.Symbol("t", nonnegative=True)
X, C = sp.symbols("X C")
lhs = sp.integrate(X, X)  # int h(x) dx
rhs = sp.integrate(t, t) + C  # int g(t) dt + C
implicit = sp.Eq(lhs, rhs)
display(implicit)

# %% [markdown]
# $x^2/2 = t^2/2 + C$, so $x(t) = \pm\sqrt{t^2 + 2C}$. The initial condition
# $x(0) = x_0 > 0$ picks the positive branch and $2C = x_0^2$:

# %%
x0 = sp.Symbol("x_0", positive=True)
branches = sp.solve(implicit, X)
constant = sp.solve(implicit.subs({X: x0, t: 0}), C)[0]
by_hand = [b.subs(C, constant) for b in branches if b.subs(C, constant).subs(t, 0) == x0][0]
display(by_hand)

# %% [markdown]
# sympy's `dsolve` recognises the equation as separable and gives the same solution;
# `checkodesol` confirms it satisfies the ODE.

# %%
x = sp.Function("x")
ode = sp.Eq(x(t).diff(t), t / x(t))
print("hint used first:", sp.classify_ode(ode)[0])
solution = sp.dsolve(ode, x(t), ics={x(0): x0})
display(solution)
assert sp.simplify(solution.rhs - by_hand) == 0
assert sp.checkodesol(ode, solution) == (True, 0)

# %% [markdown]
# ## 2. Linear autonomous systems and the matrix exponential
#
# $$\dot{\mathbf x}(t) = A\mathbf x(t),\quad \mathbf x(0) = \mathbf x_0
#   \quad\Longrightarrow\quad \mathbf x(t) = \exp(At)\,\mathbf x_0,
#   \qquad \exp(At) = I + At + \frac{(At)^2}{2!} + \frac{(At)^3}{3!} + \dots$$
#
# `symdyn.expm_symbolic` computes $e^{At}$ exactly. It first splits $A$ into independent
# blocks and picks, per block, the cheapest exact method that applies;
# `symdyn.expm_plan` says which:
#
# - `nilpotent`: $A^k = 0$ for some $k$, so the series stops (the lecture's bicycle,
#   $A^2 = O$);
# - `triangular`: triangular after reordering the states; the resolvent $(sI - A)^{-1}$ by
#   back substitution, inverted term by term after partial fractions;
# - `sympy`: the general case (diagonalisable or Jordan form), e.g. an oscillator.
#
# One matrix with one block of each kind:

# %%
v = sp.Symbol("v")
a, b, omega_n = sp.symbols("a b omega_n", positive=True)
A_bicycle = sp.Matrix([[0, v], [0, 0]])
A_lag = sp.Matrix([[-a, 1], [0, -b]])
A_oscillator = sp.Matrix([[0, 1], [-(omega_n**2), 0]])
A_demo = sp.diag(A_bicycle, A_lag, A_oscillator)
for block in symdyn.expm_plan(A_demo):
    print(f"states {block.indices}: {block.method}")
display(symdyn.expm_symbolic(A_demo, t))

# %% [markdown]
# The triangular block's off-diagonal entry, $(e^{-bt} - e^{-at})/(a - b)$, holds for
# $a \ne b$: results are generic in the symbols, so a repeated eigenvalue must be substituted
# *before* the call. The nilpotent block is $I + At$: the series truncated where
# $(At)^2 = O$. Checked against the series itself:

# %%
assert A_bicycle**2 == sp.zeros(2, 2)
series = sum(((A_bicycle * t) ** k / sp.factorial(k) for k in range(4)), sp.zeros(2, 2))
assert symdyn.expm_symbolic(A_bicycle, t) == series == sp.eye(2) + A_bicycle * t
display(series)

# %% [markdown]
# ### The pitfall: `exp` is elementwise
#
# MATLAB's `exp` applies the scalar exponential to each entry; `expm` is the matrix
# exponential. The lecture's example:
#
# ```
# >> syms a b c d; exp([a, b; c d])     ->  [exp(a), exp(b); exp(c), exp(d)]
# >> exp([0, 1; 0, 0])                  ->  [1.0000 2.7183; 1.0000 1.0000]
# >> expm([0, 1; 0, 0])                 ->  [1 1; 0 1]
# ```
#
# `numpy.exp` (and sympy's `exp` applied entry by entry) is elementwise too. symdyn's names
# say which is which: `expm_numeric` (floats, via scipy) and `expm_symbolic` (exact).

# %%
a_, b_, c_, d_ = sp.symbols("a b c d")
display(sp.Matrix([[a_, b_], [c_, d_]]).applyfunc(sp.exp))  # MATLAB: syms ...; exp([a b; c d])

N = np.array([[0.0, 1.0], [0.0, 0.0]])
print("numpy.exp(N)      =\n", np.exp(N))  # MATLAB exp: [1 e; 1 1]
print("expm_numeric(N)   =\n", symdyn.expm_numeric(N))  # MATLAB expm: I + N
display(symdyn.expm_symbolic(sp.Matrix(N.astype(int)), 1))  # exactly I + N

assert np.allclose(np.exp(N), [[1.0, np.e], [1.0, 1.0]])
assert np.array_equal(symdyn.expm_numeric(N), np.eye(2) + N)

# %% [markdown]
# Each function refuses the other's kind of matrix, with a message that names the right one,
# rather than silently doing something else:

# %%
for call in (
    lambda: symdyn.expm_numeric(A_bicycle),
    lambda: symdyn.expm_symbolic(N, t),
):
    try:
        call()
    except symdyn.SymbolicMatrixError as exc:
        print(f"{type(exc).__name__}: {exc}")

# %% [markdown]
# ## 3. LTI systems with an input
#
# $$\dot x(t) = a x(t) + b u(t),\quad x(0) = x_0 .$$
#
# For scalar $a$, $b$ and a given $u(t)$ the solution is
#
# $$x(t) = e^{at}x(0) + \int_0^t e^{a(t-\tau)}\,b\,u(\tau)\,d\tau
#        = e^{at}x(0) + e^{at}\int_0^t e^{-a\tau}\,b\,u(\tau)\,d\tau .$$
#
# Differentiating, as the lecture does (product rule on the second term):
#
# $$\dot x(t) = a e^{at}x(0) + a e^{at}\int_0^t e^{-a\tau}bu(\tau)\,d\tau + e^{at}e^{-at}bu(t)
#            = a x(t) + b u(t).$$
#
# sympy repeats that check for an arbitrary input function $u$:

# %%
tau = sp.Symbol("tau", nonnegative=True)
x_0, b_s = sp.symbols("x_0 b")
a_s = sp.Symbol("a", nonzero=True)
u = sp.Function("u")
convolution = sp.Integral(sp.exp(a_s * (t - tau)) * b_s * u(tau), (tau, 0, t))
x_formula = sp.exp(a_s * t) * x_0 + convolution
residual = sp.simplify(x_formula.diff(t) - (a_s * x_formula + b_s * u(t)))
print("x' - (a x + b u) =", residual, "   x(0) =", x_formula.subs(t, 0).doit())
assert residual == 0

# %% [markdown]
# `symdyn.lti_response(A, B, x0, u, t)` evaluates this formula exactly for a concrete input.
# A unit step and a sinusoid in the scalar case, each checked against the ODE and the
# initial condition:

# %%
w = sp.Symbol("omega", positive=True)
A1, B1 = sp.Matrix([[a_s]]), sp.Matrix([[b_s]])
for u_t in (sp.Integer(1), sp.sin(w * t)):
    x_t = symdyn.lti_response(A1, B1, [x_0], u_t, t)[0]
    display(sp.Eq(sp.Symbol("x(t)"), x_t))
    assert sp.simplify(x_t.diff(t) - (a_s * x_t + b_s * u_t)) == 0
    assert sp.simplify(x_t.subs(t, 0) - x_0) == 0

# %% [markdown]
# The same holds with matrices $A$, $B$:
# $\mathbf x(t) = e^{At}\mathbf x(0) + \int_0^t e^{A(t-\tau)}B\mathbf u(\tau)\,d\tau$.
#
# ## 4. The bicycle under sinusoidal steering
#
# The kinematic bicycle, steered by the angle $\delta$, and its linearisation about driving
# straight (constant speed, $\theta, \delta \ll 1$: $\cos\theta \simeq 1$,
# $\sin\theta \simeq \theta$, $\tan\delta \simeq \delta$):
#
# $$\begin{cases} \dot x = v\cos\theta \\ \dot y = v\sin\theta \\
#   \dot\theta = \frac{v}{L}\tan\delta \end{cases}
#   \quad\Rightarrow\quad
#   \begin{cases} \dot x = v \\ \dot y = v\theta \\ \dot\theta = \frac{v}{L}\delta \end{cases}$$
#
# symdyn derives the Jacobians from the model's $f$:

# %%
bicycle = symdyn.load_model("bicycle")
display(bicycle.f)
lin_full = symdyn.linearize_symbolic(bicycle, "straight")
display(lin_full.A, lin_full.B, lin_full.f0.T)

# %% [markdown]
# Straight driving is not an equilibrium ($\dot x = v$: the offset $f_0 = [v, 0, 0]^T$ is
# kept), but $(y, \theta)$ do not depend on $x$, so they form the lecture's LTI sub-system
#
# $$\frac{d}{dt}\begin{bmatrix} y \\ \theta \end{bmatrix} =
#   \underbrace{\begin{bmatrix} 0 & v \\ 0 & 0 \end{bmatrix}}_{A}
#   \begin{bmatrix} y \\ \theta \end{bmatrix} +
#   \underbrace{\begin{bmatrix} 0 \\ v/L \end{bmatrix}}_{B}\delta,
#   \qquad A^2 = O,\quad e^{At} = I + At = \begin{bmatrix} 1 & vt \\ 0 & 1 \end{bmatrix}.$$

# %%
lin = lin_full.reduce(["y", "theta"])
v_, L_ = bicycle.symbol("v"), bicycle.symbol("L")
assert lin.A == sp.Matrix([[0, v_], [0, 0]]) and lin.B == sp.Matrix([0, v_ / L_])
assert lin.A**2 == sp.zeros(2, 2)
print("plan:", symdyn.expm_plan(lin.A))
Phi = symdyn.expm_symbolic(lin.A, t)
assert Phi == sp.Matrix([[1, v_ * t], [0, 1]])
display(Phi)

# %% [markdown]
# With $\delta(t) = \delta_{\max}\sin\omega t$ the lecture writes the solution as
#
# $$\begin{bmatrix} y(t) \\ \theta(t) \end{bmatrix} =
#   \begin{bmatrix} 1 & vt \\ 0 & 1 \end{bmatrix}\begin{bmatrix} y_0 \\ \theta_0 \end{bmatrix}
#   + \begin{bmatrix} 1 & vt \\ 0 & 1 \end{bmatrix}
#     \int_0^t \begin{bmatrix} -v^2\tau/L \\ v/L \end{bmatrix}\delta(\tau)\,d\tau,$$
#
# $$\int_0^t \delta(\tau)\,d\tau = \frac{\delta_{\max}}{\omega}(1 - \cos\omega t),\qquad
#   \int_0^t \tau\,\delta(\tau)\,d\tau =
#   \frac{\delta_{\max}}{\omega^2}(\sin\omega t - \omega t\cos\omega t).$$
#
# `symdyn.lti_response_of` takes the linearisation, the initial state and the input (in the
# model's coordinates) and returns $\mathbf x(t)$ exactly:

# %%
y0, theta0, delta_max = sp.symbols("y_0 theta_0 delta_max", real=True)
delta_t = delta_max * sp.sin(w * t)
closed_form = symdyn.lti_response_of(lin, [y0, theta0], delta_t, t)
display(closed_form)

# %% [markdown]
# It equals the lecture's formula, with both of the lecture's integrals checked too:

# %%
int_delta = delta_max / w * (1 - sp.cos(w * t))
int_tau_delta = delta_max / w**2 * (sp.sin(w * t) - w * t * sp.cos(w * t))
assert sp.simplify(sp.integrate(delta_t.subs(t, tau), (tau, 0, t)) - int_delta) == 0
assert sp.simplify(sp.integrate(tau * delta_t.subs(t, tau), (tau, 0, t)) - int_tau_delta) == 0

lecture = Phi * sp.Matrix([y0, theta0]) + Phi * sp.Matrix(
    [-(v_**2) / L_ * int_tau_delta, v_ / L_ * int_delta]
)
assert sp.simplify(closed_form - lecture) == sp.zeros(2, 1)
# the generic formula from A and B gives the same
generic = symdyn.lti_response(lin.A, lin.B, [y0, theta0], delta_t, t)
assert sp.simplify(generic - lecture) == sp.zeros(2, 1)
print("lti_response_of == lecture's formula")

# %% [markdown]
# On the full three-state linearisation the offset $f_0$ is integrated like a constant
# input, giving $x(t) = vt$ alongside the same $y(t)$, $\theta(t)$:

# %%
closed_form_full = symdyn.lti_response_of(lin_full, [0, y0, theta0], delta_t, t)
assert closed_form_full[0] == v_ * t
assert sp.simplify(closed_form_full[1:, 0] - closed_form) == sp.zeros(2, 1)
display(closed_form_full)

# %% [markdown]
# ### Linearised and analytical vs nonlinear
#
# The lecture's scenario: $x_0 = 0$, $y_0 = 1$, $\theta_0 = 0.1$, $\omega = 0.5$,
# $\delta_{\max} = 0.1$, with the model's default $v = 1$ m/s, $L = 1$ m. The nonlinear model
# is integrated with RK4 at $\Delta t = 0.01$ s, fine enough that its own error is
# negligible here.

# %%
scenario = {y0: 1.0, theta0: 0.1, w: 0.5, delta_max: 0.1}
params = {bicycle.symbol(k): val for k, val in bicycle.defaults.items()}
analytic = sp.lambdify(t, closed_form_full.xreplace({**scenario, **params}), "numpy")

t_final, dt = 10.0, 0.01
nonlinear = symdyn.simulate(
    bicycle, {"y": 1.0, "theta": 0.1}, {"delta": "0.1*sin(0.5*t)"},
    t_final=t_final, dt=dt, method="rk4",
)  # fmt: skip
times = nonlinear.t
linear = np.array(analytic(times), dtype=float).reshape(3, -1)
gap = np.abs(linear - nonlinear.x.T)
for name, row in zip(bicycle.state_names, gap):
    print(f"max |linear - nonlinear| in {name}: {row.max():.3f}")

# %%
theta_limit = {d.name: d.envelope for d in linearization_accuracy(bicycle, "straight").directions}
outside = times[np.abs(linear[2]) > theta_limit["theta"]]

fig, (ax_path, ax_theta) = plt.subplots(1, 2, figsize=(11, 4))
ax_path.plot(linear[0], linear[1], label="linearised, analytical")
ax_path.plot(nonlinear.state("x"), nonlinear.state("y"), "--", label="nonlinear, RK4")
ax_path.set(title="Bicycle path, δ = 0.1 sin(0.5 t)", xlabel="x [m]", ylabel="y [m]")
ax_path.legend()
ax_theta.plot(times, linear[2], label="linearised, analytical")
ax_theta.plot(times, nonlinear.state("theta"), "--", label="nonlinear, RK4")
ax_theta.axhline(theta_limit["theta"], color="grey", lw=0.8, ls=":",
                 label=f"1 % envelope, θ = {theta_limit['theta']:.4f} rad")  # fmt: skip
if outside.size:
    print(f"the linear heading leaves the theta envelope at t = {outside[0]:.2f} s")
    ax_theta.axvspan(outside[0], outside[-1], color="grey", alpha=0.15, label="outside envelope")
ax_theta.set(title="Heading", xlabel="t [s]", ylabel="θ [rad]")
ax_theta.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# The two agree while $\theta$ stays small and part as it grows: the linear model's
# $\dot x = v$ and $\dot y = v\theta$ overestimate $v\cos\theta$ and $v\sin\theta$, so its
# path runs ahead. The heading itself stays almost exact here, because $\tan\delta \simeq
# \delta$ is only third-order wrong and $|\delta| \le 0.1$ rad.
#
# ## 5. Where the small-angle approximation stops being valid
#
# "$\theta, \delta \ll 1$" becomes a number with `symdyn.linear.accuracy.linearization_accuracy`:
# along each state and input direction it finds the largest perturbation at which every
# component of the linear model is within a relative error (here 1 %) of the nonlinear
# $f$, $|f_i - f_{\mathrm{lin},i}| \le 0.01\,|f_i|$. It also reports the order of the
# linearisation error (exact Taylor order and fitted slope) and the error of the linear
# response over 1 s.

# %%
report = linearization_accuracy(bicycle, "straight", threshold=0.01)
print(report.table())
envelope = {d.name: d.envelope for d in report.directions}
assert round(envelope["theta"], 4) == 0.1408 and round(envelope["delta"], 4) == 0.1730

# %% [markdown]
# For the bicycle the envelope is set by the scalar approximations themselves:
#
# - $\theta$: limited by $\dot x = v\cos\theta \simeq v$; the relative error
#   $(1 - \cos\theta)/\cos\theta$ reaches 1 % at $\cos\theta = 1/1.01$, i.e.
#   $\theta = \arccos(1/1.01)$. ($\sin\theta \simeq \theta$ would hold further out.)
# - $\delta$: limited by $\tan\delta \simeq \delta$, where $(\tan\delta - \delta)/\tan\delta
#   = 0.01$.

# %%
theta_s = sp.Symbol("theta")
theta_closed = sp.acos(sp.Rational(100, 101))
one_percent = sp.Rational(1, 100)
delta_closed = sp.nsolve((sp.tan(theta_s) - theta_s) / sp.tan(theta_s) - one_percent, theta_s, 0.2)
sin_limit = sp.nsolve((theta_s - sp.sin(theta_s)) / sp.sin(theta_s) - one_percent, theta_s, 0.2)
print(f"theta: arccos(1/1.01) = {float(theta_closed):.6f} rad  (envelope {envelope['theta']:.6f})")
print(f"delta: tan root       = {float(delta_closed):.6f} rad  (envelope {envelope['delta']:.6f})")
print(f"sin(theta) ~ theta holds to 1 % up to {float(sin_limit):.6f} rad")
assert abs(float(theta_closed) - envelope["theta"]) < 1e-9
assert abs(float(delta_closed) - envelope["delta"]) < 1e-9

# %%
angle = np.linspace(1e-3, 0.6, 600)
relative_error = {
    r"$\cos\theta \simeq 1$": np.abs(np.cos(angle) - 1.0) / np.abs(np.cos(angle)),
    r"$\sin\theta \simeq \theta$": np.abs(np.sin(angle) - angle) / np.abs(np.sin(angle)),
    r"$\tan\delta \simeq \delta$": np.abs(np.tan(angle) - angle) / np.abs(np.tan(angle)),
}

fig, ax = plt.subplots(figsize=(7, 4.5))
for label, err in relative_error.items():
    ax.semilogy(angle, 100 * err, label=label)
ax.axhline(100 * report.threshold, color="k", lw=0.8, ls=":", label="threshold 1 %")
for name, symbol, colour in (("theta", "θ", "C0"), ("delta", "δ", "C2")):
    ax.axvline(envelope[name], color=colour, ls="--", lw=1,
               label=f"envelope {symbol} = {envelope[name]:.4f} rad")  # fmt: skip
ax.set(title="Small-angle approximations: relative error and the bicycle's validity envelope",
       xlabel="angle [rad]", ylabel="relative error [%]", ylim=(1e-4, 50))  # fmt: skip
ax.legend()
fig.tight_layout()
plt.show()

# %% [markdown]
# In the sinusoidal-steering scenario above, $|\delta| \le 0.1$ rad stays inside its
# envelope throughout, but the heading $\theta(t) = \theta_0 + \frac{v\delta_{\max}}{L\omega}
# (1 - \cos\omega t)$ climbs to $0.5$ rad and leaves its envelope of 0.1408 rad after about
# 1.3 s (the shaded band in the heading plot): that is where the linear and nonlinear
# paths begin to separate.
