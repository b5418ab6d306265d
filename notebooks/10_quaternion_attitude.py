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
# # Attitude without singularities: quaternions, a flip, and a reaction-wheel spacecraft
#
# The 3-2-1 Euler angles of the course describe an attitude with three numbers, and pay
# for it at $\theta = \pm 90°$: there the Euler-rate matrix $W(\phi, \theta)$ has
# $1/\cos\theta$ in it, and roll and yaw can no longer be told apart. A unit quaternion
# uses four numbers with one constraint, $|q| = 1$, and has no such point. This notebook
#
# 1. writes the quaternion kinematics and checks them against the Euler-angle ones;
# 2. flies the quadrotor through a flip, which the Euler model cannot describe near the
#    pole, with the integrator keeping $|q| = 1$;
# 3. linearises in the three-dimensional *error* of the attitude, where LQR works;
# 4. builds a spacecraft with three reaction wheels (a gyrostat), checks its invariants and
#    slews it with its wheels.

# %%
import control
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import Math, display
from scipy.integrate import solve_ivp

import symdyn
from symdyn.numeric import numpy_rhs

sp.init_printing()

# %% [markdown]
# ## 1. The kinematics
#
# symdyn's quaternions are scalar first, $q = [q_0, q_1, q_2, q_3]$, multiplied by
# Hamilton's rule, and rotate body coordinates into inertial ones. With the body rates
# $\omega = [p, q, r]$ the kinematics are $\dot q = \tfrac12\, q \otimes [0, \omega]$:

# %%
Q = sp.Matrix(sp.symbols("q0:4"))
omega = sp.Matrix(sp.symbols("p q r"))
display(Math(r"\dot q = " + sp.latex(symdyn.quaternion_rate(Q, omega))))

# %% [markdown]
# Written in the Euler angles, $q(\phi, \theta, \psi)$ moves along the Euler kinematics
# $[\dot\phi, \dot\theta, \dot\psi] = W \omega$ exactly as $\tfrac12 q \otimes [0, \omega]$
# says, and both give the same direction-cosine matrix. And $|q|^2$ is a first integral:

# %%
angles = sp.symbols("phi theta psi")
q_e = symdyn.quaternion_from_euler_321(*angles)
chain = q_e.jacobian(angles) * symdyn.euler_rate_matrix(angles[0], angles[1]) * omega
point = {**dict(zip(angles, (0.3, -0.7, 1.9))), **dict(zip(omega, (0.4, -1.1, 0.25)))}
gap = chain - symdyn.quaternion_rate(q_e, omega)
print("rate gap at a point:", max(abs(float(e.xreplace(point))) for e in gap))
dcm_gap = symdyn.dcm_from_quaternion(q_e) - symdyn.dcm_321(*angles)
print("DCM gap at the point:", max(abs(float(e.xreplace(point))) for e in dcm_gap))
print("d|q|^2/dt =", sp.expand((Q.T * symdyn.quaternion_rate(Q, omega))[0] * 2))

# %% [markdown]
# ## 2. A flip
#
# The quadrotor's `attitude="quaternion"` option replaces the three angles by the
# quaternion: 13 states and no singularity. Started level with a pitch rate of 2 rad/s and
# the hover thrusts (no moment, so the rate stays), it turns about its $y$ axis through
# $90°$ at 0.79 s and is upside down at 1.57 s. The closed form is
# $q(t) = [\cos t, 0, \sin t, 0]$. RK4 stays on it to its own error, and the simulation
# divides $q$ by its norm after each step, so $|q| = 1$ to rounding:

# %%
quad = symdyn.load_model("quadrotor", attitude="quaternion")
print(quad.state_names, quad.quaternions)
start = {**{s: 0.0 for s in quad.state_names}, "q0": 1.0, "q": 2.0}
flip = symdyn.simulate(quad, x0=start, u=[9.81 / 4] * 4, t_final=2.0, dt=0.01, method="rk4")
q = flip.x[:, 6:10]
exact = np.column_stack([np.cos(flip.t), 0 * flip.t, np.sin(flip.t), 0 * flip.t])
print(f"largest | |q| - 1 |: {np.max(np.abs(np.linalg.norm(q, axis=1) - 1)):.1e}")
print(f"largest distance from the closed form: {np.max(np.abs(q - exact)):.1e}")
euler = np.array([np.ravel(np.array(symdyn.euler_321_from_quaternion(row), dtype=float))
                  for row in q])  # fmt: skip
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(flip.t, np.degrees(np.unwrap(2 * np.arctan2(q[:, 2], q[:, 0]))),
        label="rotation about $y_B$")  # fmt: skip
ax.plot(flip.t, np.degrees(euler[:, 1]), label=r"Euler pitch $\theta$ (derived)")
ax.axhline(90, color="grey", lw=0.5)
ax.set_xlabel("t [s]")
ax.set_ylabel("deg")
ax.legend()
ax.set_title("Through the pole: the quaternion turns on, the Euler pitch folds back")

# %% [markdown]
# The Euler angles are still available as derived outputs
# (`symdyn.euler_321_from_quaternion`). Past $90°$ the pitch folds back and roll and yaw
# jump by $180°$: the same attitude, described by other angles.
#
# ## 3. Linearising in the error of the attitude
#
# The Jacobian of $f$ in $q$ has a direction the motion never takes (the norm), and the
# 13-state pair $(A, B)$ is not controllable along it. Flight software linearises in the
# small rotation $\delta\theta = 2\,\mathrm{vec}(q_*^{-1} \otimes q)$ from the reference
# attitude $q_*$ instead. That is linear in $q$, so the error state's Jacobian is exactly
# $T A S$. At level hover it is the Euler model's:

# %%
lin = symdyn.linearize_error_state(quad, "hover")
lin_euler = symdyn.linearize(symdyn.load_model("quadrotor"), "hover")
print(lin.state_names)
print("largest |A - A_euler|:", np.max(np.abs(lin.A - lin_euler.A)))
K, _, E = symdyn.lqr(lin, np.eye(12), np.eye(4))
print("closed-loop eigenvalues, slowest:", np.round(sorted(E, key=lambda e: e.real)[-2:], 3))

# %% [markdown]
# The gain acts on $[x - x_*, \delta\theta(q), \omega]$. From $30°$ of roll and $60°$ of
# yaw and a metre off, the nonlinear quaternion quadrotor comes back to hover:

# %%
f_quad = numpy_rhs(quad)
q_ref = np.array([1.0, 0.0, 0.0, 0.0])


def hover_law(x):
    e = np.concatenate([x[:6], symdyn.attitude_error(x[6:10], q_ref), x[10:]])
    return lin.u0 - K @ e


x0 = np.zeros(13)
x0[:3] = [1.0, -1.0, 0.5]
x0[6:10] = np.ravel(
    np.array(symdyn.quaternion_from_euler_321(np.pi / 6, 0, np.pi / 3), dtype=float)
)
back = solve_ivp(lambda t, x: f_quad(t, x, hover_law(x)), (0, 10), x0, method="DOP853",
                 rtol=1e-10, atol=1e-12, dense_output=True)  # fmt: skip
t = np.linspace(0, 10, 400)
X = back.sol(t).T
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(t, X[:, :3], label=["x", "y", "z"])
ax.plot(t, np.degrees(np.linalg.norm(symdyn.attitude_error(X[:, 6:10], q_ref), axis=1)),
        label="attitude error [deg]")  # fmt: skip
ax.set_xlabel("t [s]")
ax.legend()
ax.set_title("LQR on the error state, on the nonlinear quaternion model")

# %% [markdown]
# ## 4. A spacecraft with reaction wheels
#
# `reaction_wheel_spacecraft` is a gyrostat: a rigid body with three wheels along its
# axes. The wheels' absolute momenta $h$ are states, their motor torques $\tau$ inputs
# ($\dot h = \tau$), and the vehicle's angular momentum is $H = J_s \omega + h$. Euler's
# equation comes from the transport theorem, $\dot H|_\mathrm{inertial} = n$, the
# thruster couples:

# %%
craft = symdyn.load_model("reaction_wheel_spacecraft")
display(Math(r"\dot p = " + sp.latex(craft.f[4])))

# %% [markdown]
# Without thrusters the inertial angular momentum $R(q) H$ cannot change, whatever the
# wheels do; with the motors off the kinetic energy is constant too. RK4 keeps both to
# its own error, which falls as $dt^4$:

# %%
J_s = np.array([10.0, 12.0, 8.0]) - 0.01


def momentum(x):
    R = [np.array(symdyn.dcm_from_quaternion(row[:4]), dtype=float).T for row in x]
    return np.array([r @ (J_s * row[4:7] + row[7:]) for r, row in zip(R, x)])


def energy(x):
    return 0.5 * np.sum(J_s * x[:, 4:7] ** 2, 1) + 0.5 * np.sum(x[:, 7:] ** 2, 1) / 0.01


tumble = [1.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.5, 0.5, 1.0, -0.3]
for dt in (0.2, 0.1, 0.05):
    run = symdyn.simulate(craft, x0=tumble, u=np.zeros(6), t_final=20.0, dt=dt, method="rk4")
    H, T = momentum(run.x), energy(run.x)
    print(f"dt = {dt:4}: momentum drift {np.max(np.linalg.norm(H - H[0], axis=1)):.2e}, "
          f"energy drift {np.max(np.abs(T - T[0])):.2e}")  # fmt: skip

# %% [markdown]
# A slew with the wheels: LQR on the error state's attitude and rates, the wheel torques
# clipped at 0.1 N m. The spacecraft starts 0.55 rad off and tumbling slowly. It ends at
# rest on the reference attitude, and all the angular momentum the body had is then in the
# wheels: $h = H_\mathrm{inertial}$, the invariant.

# %%
lin_c = symdyn.linearize_error_state(craft, "rest")
K_c, _, _ = control.lqr(lin_c.A[:6, :6], lin_c.B[:6, :3], np.diag([1.0] * 3 + [100.0] * 3),
                        10 * np.eye(3))  # fmt: skip
f_craft = numpy_rhs(craft)


def slew_law(x):
    e = np.concatenate([symdyn.attitude_error(x[:4], q_ref), x[4:7]])
    return np.concatenate([np.clip(-K_c @ e, -0.1, 0.1), np.zeros(3)])


x0 = np.zeros(10)
x0[:4] = np.ravel(np.array(symdyn.quaternion_from_euler_321(0.2, -0.1, 0.5), dtype=float))
x0[4:7] = [0.01, -0.02, 0.01]
slew = solve_ivp(lambda t, x: f_craft(t, x, slew_law(x)), (0, 300), x0, method="DOP853",
                 rtol=1e-10, atol=1e-12, dense_output=True)  # fmt: skip
t = np.linspace(0, 300, 600)
X = slew.sol(t).T
end = slew.y[:, -1]
print("attitude error at 300 s [rad]:", np.max(np.abs(symdyn.attitude_error(end[:4], q_ref))))
print("wheel momenta at the end:", np.round(end[7:], 8))
print("the initial inertial momentum:", np.round(momentum(x0[None])[0], 8))
fig, axes = plt.subplots(1, 2, figsize=(9, 3))
axes[0].plot(t, np.degrees(symdyn.attitude_error(X[:, :4], q_ref)), label=["x", "y", "z"])
axes[0].set_title("attitude error [deg]")
axes[1].plot(t, X[:, 7:], label=["h1", "h2", "h3"])
axes[1].set_title("wheel momenta [N m s]")
for a in axes:
    a.set_xlabel("t [s]")
    a.legend()
