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
# # Deriving the quadrotor's equations of motion
#
# This notebook follows the lecture's quadrotor step by step. Each step is checked against
# the lecture's formulas with exact symbolic comparisons:
#
# 1. the elementary rotations and the 3-2-1 direction-cosine matrix;
# 2. the Euler-rate kinematics $W(\phi, \theta)$ and gimbal lock;
# 3. the transport theorem and its proof;
# 4. the Newton-Euler equations of a rigid body with diagonal inertia;
# 5. the rotor forces and moments, with tilted rotor planes;
# 6. the complete $\mathbf{f}(\mathbf{x}, \mathbf{u})$ of the built-in model;
# 7. the lecture's small-angle shortcut
#    $\boldsymbol{\omega}_B = \tfrac{d}{dt}[\phi, \theta, \psi]^T$ simulated against the exact
#    kinematics.
#
# **Conventions** (the lecture's aircraft convention). The inertial frame is north-east-down
# (gravity $+mg\,\mathbf{e}_D$). The body frame has $+x_B$ forward, $+y_B$ right and $+z_B$
# down. Roll $\phi$ is about $x_B$, pitch $\theta$ about $y_B$ and yaw $\psi$ about $z_B$. The
# state is
#
# $$\mathbf{x} = [x, y, z, v_x, v_y, v_z, \phi, \theta, \psi, p, q, r]^T ,$$
#
# with position and velocity in the inertial frame and body rates $p, q, r$ about the body
# axes.

# %%
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import Math, display

import symdyn

sp.init_printing()

phi, theta, psi = sp.symbols("phi theta psi")

# %% [markdown]
# ## 1. Elementary rotations and the 3-2-1 direction-cosine matrix
#
# The rotations are *frame* (passive) rotations. $R_1(\phi)$ gives the coordinates of a
# vector in a frame turned by $\phi$ about $x$:
#
# $$R_1(\phi) = \begin{bmatrix} 1 & 0 & 0 \\ 0 & \cos\phi & \sin\phi \\
#   0 & -\sin\phi & \cos\phi \end{bmatrix}, \quad
#   R_2(\theta) = \begin{bmatrix} \cos\theta & 0 & -\sin\theta \\ 0 & 1 & 0 \\
#   \sin\theta & 0 & \cos\theta \end{bmatrix}, \quad
#   R_3(\psi) = \begin{bmatrix} \cos\psi & \sin\psi & 0 \\ -\sin\psi & \cos\psi & 0 \\
#   0 & 0 & 1 \end{bmatrix} .$$

# %%
display(
    Math(
        r"R_1(\phi) = " + sp.latex(symdyn.R1(phi)) + r",\quad "
        r"R_2(\theta) = " + sp.latex(symdyn.R2(theta)) + r",\quad "
        r"R_3(\psi) = " + sp.latex(symdyn.R3(psi))
    )
)

# %% [markdown]
# Yaw $\psi$ about $Z$, then pitch $\theta$ about the new $y$, then roll $\phi$ about the new
# $x$ take inertial coordinates to body coordinates:
#
# $$\begin{bmatrix} x \\ y \\ z \end{bmatrix} = R_1(\phi) R_2(\theta) R_3(\psi)
#   \begin{bmatrix} X \\ Y \\ Z \end{bmatrix} .$$
#
# `symdyn.dcm_321` is that product, $C_{BI}$. Below it is compared with the matrix typed from
# the lecture's slide, and shown to be a rotation ($C C^T = I$, $\det C = 1$). Its transpose
# maps body coordinates back to inertial ones.

# %%
C_BI = symdyn.dcm_321(phi, theta, psi)

c, s = sp.cos, sp.sin
C_lecture = sp.Matrix(
    [
        [c(theta) * c(psi), c(theta) * s(psi), -s(theta)],
        [
            -c(phi) * s(psi) + s(phi) * s(theta) * c(psi),
            c(phi) * c(psi) + s(phi) * s(theta) * s(psi),
            s(phi) * c(theta),
        ],
        [
            s(phi) * s(psi) + c(phi) * s(theta) * c(psi),
            -s(phi) * c(psi) + c(phi) * s(theta) * s(psi),
            c(phi) * c(theta),
        ],
    ]
)

assert sp.simplify(C_BI - C_lecture) == sp.zeros(3, 3)
assert sp.simplify(C_BI * C_BI.T) == sp.eye(3)
assert sp.simplify(C_BI.det()) == 1
print("dcm_321 equals the lecture's matrix, and it is a proper rotation")
display(Math(r"C_{BI} = R_1(\phi) R_2(\theta) R_3(\psi) = " + sp.latex(C_BI)))

# %% [markdown]
# ## 2. Euler-rate kinematics and gimbal lock
#
# The body rates $\boldsymbol{\omega}_B = [p, q, r]^T$ are **not** the Euler-angle rates.
# Each angle rate is a rotation about an axis of a different intermediate frame. The yaw rate
# $\dot\psi$ acts about $Z$ before pitch and roll, and the pitch rate $\dot\theta$ acts about
# $y$ before roll. Expressed in body axes:
#
# $$\boldsymbol{\omega}_B = \begin{bmatrix} \dot\phi \\ 0 \\ 0 \end{bmatrix}
#   + R_1(\phi) \begin{bmatrix} 0 \\ \dot\theta \\ 0 \end{bmatrix}
#   + R_1(\phi) R_2(\theta) \begin{bmatrix} 0 \\ 0 \\ \dot\psi \end{bmatrix}
#   = E(\phi, \theta) \begin{bmatrix} \dot\phi \\ \dot\theta \\ \dot\psi \end{bmatrix} .$$
#
# The kinematics need the inverse,
# $[\dot\phi, \dot\theta, \dot\psi]^T = W(\phi, \theta)\,[p, q, r]^T$ with $W = E^{-1}$.
# `symdyn.euler_rate_matrix` gives $W$. Below, $E$ is built from the elementary rotations, and
# the check is that $W E = I$.

# %%
e_x, e_y, e_z = (sp.eye(3).col(n) for n in range(3))
E = sp.Matrix.hstack(e_x, symdyn.R1(phi) * e_y, symdyn.R1(phi) * symdyn.R2(theta) * e_z)
W = symdyn.euler_rate_matrix(phi, theta)

assert sp.simplify(W * E) == sp.eye(3)
display(Math(r"E(\phi, \theta) = " + sp.latex(E)))
display(Math(r"W(\phi, \theta) = E^{-1} = " + sp.latex(W)))
display(Math(r"\det W = " + sp.latex(sp.simplify(W.det()))))

# %% [markdown]
# $\det W = 1/\cos\theta$, so $W$ is singular at $\theta = \pm\pi/2$. This is **gimbal
# lock**. With the nose pointing straight up or down, yaw and roll turn about the same axis,
# and the Euler angles cannot represent the rates. Just short of the pole, $W$ already turns
# a body rate of 1 rad/s into Euler rates of about a thousand rad/s:

# %%
near_lock = symdyn.euler_rate_matrix(0.3, np.pi / 2 - 1e-3)
display(Math(r"W(0.3,\ \pi/2 - 10^{-3}) \approx " + sp.latex(near_lock.evalf(4))))

# %% [markdown]
# At the pole itself symdyn refuses to return rates like $10^{16}$ rad/s. Evaluating $W$ at
# $\theta = \pi/2$ (exactly, or as the float `np.pi / 2`) raises `GimbalLockError`. The same
# guard is part of the quadrotor model, so `Model.evaluate` and `simulate` stop there too.

# %%
for pitch in (sp.pi / 2, np.pi / 2):
    try:
        symdyn.euler_rate_matrix(0.3, pitch)
    except symdyn.GimbalLockError as err:
        print(f"theta = {pitch}: GimbalLockError: {err}\n")

quad = symdyn.load_model("quadrotor")
x_hover, u_hover = quad.operating_point_values("hover")
x_locked = dict(zip(quad.state_names, x_hover)) | {"theta": np.pi / 2}
try:
    quad.evaluate(x_locked, u_hover)
except symdyn.GimbalLockError as err:
    print(f"quad.evaluate at theta = pi/2: GimbalLockError: {err}")

# %% [markdown]
# ## 3. The transport theorem
#
# Let $\mathbf{x}$ be a vector and $B$ a frame rotating with angular velocity
# $\boldsymbol{\omega}_B$. The time derivative seen in the inertial frame is
#
# $$\frac{d\mathbf{x}}{dt} = \underbrace{\frac{\delta\mathbf{x}}{\delta t}}_{\text{seen in the
#   rotating frame}} + \underbrace{\boldsymbol{\omega}_B \times \mathbf{x}}_{\text{change of
#   the frame itself}} = \dot{\mathbf{x}}_B + \boldsymbol{\omega}_B \times \mathbf{x} .$$
#
# **Proof (the lecture's).** Write the vector in the body frame,
# $\mathbf{x} = x_i\mathbf{i} + x_j\mathbf{j} + x_k\mathbf{k}$, and apply the chain rule:
#
# $$\frac{d\mathbf{x}}{dt} = \frac{dx_i}{dt}\mathbf{i} + \frac{dx_j}{dt}\mathbf{j}
#   + \frac{dx_k}{dt}\mathbf{k} + x_i\frac{d\mathbf{i}}{dt} + x_j\frac{d\mathbf{j}}{dt}
#   + x_k\frac{d\mathbf{k}}{dt} .$$
#
# The unit vectors turn with the frame:
#
# $$\frac{d\mathbf{i}}{dt} = \omega_k\mathbf{j} - \omega_j\mathbf{k}, \quad
#   \frac{d\mathbf{j}}{dt} = \omega_i\mathbf{k} - \omega_k\mathbf{i}, \quad
#   \frac{d\mathbf{k}}{dt} = \omega_j\mathbf{i} - \omega_i\mathbf{j} .$$
#
# Below, each step is done symbolically. The vectors are written by their body components,
# so that $\mathbf{i}, \mathbf{j}, \mathbf{k}$ are the columns of $I$. Three checks follow:
# the unit-vector derivatives are the transport theorem applied to a body-fixed vector;
# the last three terms add up to $\boldsymbol{\omega} \times \mathbf{x}$; and the whole sum
# is `symdyn.transport_theorem`.

# %%
t = sp.Symbol("t")
w_i, w_j, w_k = sp.symbols("omega_i omega_j omega_k")
omega = sp.Matrix([w_i, w_j, w_k])
x_i, x_j, x_k = (sp.Function(name)(t) for name in ("x_i", "x_j", "x_k"))
i_hat, j_hat, k_hat = (sp.eye(3).col(n) for n in range(3))

# the lecture's unit-vector derivatives
di = w_k * j_hat - w_j * k_hat
dj = w_i * k_hat - w_k * i_hat
dk = w_j * i_hat - w_i * j_hat
for unit, derivative in ((i_hat, di), (j_hat, dj), (k_hat, dk)):
    assert symdyn.transport_theorem(unit, omega, t) == derivative  # a body-fixed unit vector

frame_terms = x_i * di + x_j * dj + x_k * dk
x_vec = sp.Matrix([x_i, x_j, x_k])
assert sp.expand(frame_terms - omega.cross(x_vec)) == sp.zeros(3, 1)
display(Math(r"x_i\dot{\mathbf{i}} + x_j\dot{\mathbf{j}} + x_k\dot{\mathbf{k}} = "
             + sp.latex(frame_terms.applyfunc(sp.collect_const)) + r" = \boldsymbol{\omega}"
             r" \times \mathbf{x}"))  # fmt: skip

chain_rule = x_i.diff(t) * i_hat + x_j.diff(t) * j_hat + x_k.diff(t) * k_hat + frame_terms
assert sp.expand(chain_rule - symdyn.transport_theorem(x_vec, omega, t)) == sp.zeros(3, 1)
print("the chain rule with the lecture's unit-vector derivatives is transport_theorem")

# %% [markdown]
# The theorem also ties the rotations of sections 1 and 2 together. A vector fixed in the
# inertial frame, with constant components $[X, Y, Z]^T$, has body components
# $\mathbf{x}_B(t) = C_{BI}(\phi(t), \theta(t), \psi(t))\,[X, Y, Z]^T$ that change as the
# vehicle turns. Its inertial derivative is zero. So the transport theorem, with
# $\boldsymbol{\omega}_B = E\,[\dot\phi, \dot\theta, \dot\psi]^T$, must give exactly zero.
# That checks the DCM and the Euler-rate kinematics against each other.

# %%
angles_t = [sp.Function(name)(t) for name in ("phi", "theta", "psi")]
fixed_inertial = sp.Matrix(sp.symbols("X Y Z"))
x_body = symdyn.dcm_321(*angles_t) * fixed_inertial
omega_t = E.xreplace({phi: angles_t[0], theta: angles_t[1]}) * sp.Matrix(angles_t).diff(t)

inertial_rate = sp.simplify(symdyn.transport_theorem(x_body, omega_t, t))
assert inertial_rate == sp.zeros(3, 1)
print("d/dt of an inertially fixed vector, by the transport theorem:", list(inertial_rate))

# %% [markdown]
# ## 4. Newton-Euler equations
#
# Translation is written in the inertial frame, $\mathbf{F} = \frac{d(m\mathbf{v})}{dt}
# = m[\ddot x, \ddot y, \ddot z]^T$. Rotation is written in the body frame. There the
# inertia tensor is constant, and the transport theorem applied to the angular momentum
# $\mathbf{H} = I\boldsymbol{\omega}_B$ gives Euler's equation:
#
# $$\mathbf{N} = \frac{d(I\boldsymbol{\omega}_B)}{dt} = I\dot{\boldsymbol{\omega}}_B
#   + \boldsymbol{\omega}_B \times I\boldsymbol{\omega}_B, \qquad
#   I = \begin{bmatrix} I_x & 0 & 0 \\ 0 & I_y & 0 \\ 0 & 0 & I_z \end{bmatrix} .$$
#
# `symdyn.RigidBody` holds $m$ and $I$. Its `euler_residual` is
# $I\dot{\boldsymbol{\omega}} + \boldsymbol{\omega} \times I\boldsymbol{\omega} - \mathbf{N}$,
# and `angular_acceleration` solves it for $\dot{\boldsymbol{\omega}}$. First, the
# derivation: the transport theorem applied to $\mathbf{H}$ is Euler's left-hand side.

# %%
m, Ix, Iy, Iz = sp.symbols("m I_x I_y I_z")
p, q, r = sp.symbols("p q r")
N_x, N_y, N_z = sp.symbols("N_x N_y N_z")
body = symdyn.RigidBody(m, sp.diag(Ix, Iy, Iz))
moment = sp.Matrix([N_x, N_y, N_z])

omega_fn = sp.Matrix([sp.Function(name)(t) for name in ("p", "q", "r")])
dH_dt = symdyn.transport_theorem(body.angular_momentum(omega_fn), omega_fn, t)
assert sp.expand(dH_dt - moment - body.euler_residual(moment, omega_fn, omega_fn.diff(t))) == (
    sp.zeros(3, 1)
)
display(Math(r"\frac{d\mathbf{H}}{dt} = " + sp.latex(dH_dt)))

omega_dot = body.angular_acceleration(moment, sp.Matrix([p, q, r]))
display(Math(r"\dot{\boldsymbol{\omega}}_B = I^{-1}(\mathbf{N} - \boldsymbol{\omega}_B \times "
             r"I\boldsymbol{\omega}_B) = " + sp.latex(omega_dot)))  # fmt: skip

# %% [markdown]
# The lecture then takes the small-angle shortcut
# $\boldsymbol{\omega}_B = \frac{d}{dt}[\phi, \theta, \psi]^T = [p, q, r]^T$ and writes
# Euler's equation in components:
#
# $$\mathbf{N} = \begin{bmatrix} I_x\ddot\phi \\ I_y\ddot\theta \\ I_z\ddot\psi \end{bmatrix}
#   + \begin{bmatrix} \dot\phi \\ \dot\theta \\ \dot\psi \end{bmatrix} \times
#   \begin{bmatrix} I_x\dot\phi \\ I_y\dot\theta \\ I_z\dot\psi \end{bmatrix}
#   = \begin{bmatrix} I_x\ddot\phi \\ I_y\ddot\theta \\ I_z\ddot\psi \end{bmatrix}
#   + \begin{bmatrix} \dot\theta\dot\psi(I_z - I_y) \\ \dot\phi\dot\psi(I_x - I_z) \\
#   \dot\phi\dot\theta(I_y - I_x) \end{bmatrix} .$$
#
# The cell below types in that form and asserts it against `RigidBody` with
# $\boldsymbol{\omega} = \dot{\boldsymbol{\eta}}$, where
# $\boldsymbol{\eta} = [\phi, \theta, \psi]^T$.

# %%
eta = sp.Matrix(angles_t)
eta_d, eta_dd = eta.diff(t), eta.diff(t, 2)
lecture_N = sp.Matrix([Ix * eta_dd[0], Iy * eta_dd[1], Iz * eta_dd[2]]) + sp.Matrix(
    [
        eta_d[1] * eta_d[2] * (Iz - Iy),
        eta_d[0] * eta_d[2] * (Ix - Iz),
        eta_d[0] * eta_d[1] * (Iy - Ix),
    ]
)
assert sp.expand(body.euler_residual(moment, eta_d, eta_dd) - (lecture_N - moment)) == (
    sp.zeros(3, 1)
)
# and solved for the angular acceleration: eta'' = I^-1 (N - the lecture's gyroscopic terms)
gyroscopic = lecture_N - sp.diag(Ix, Iy, Iz) * eta_dd
eta_dd_lecture = sp.diag(Ix, Iy, Iz).inv() * (moment - gyroscopic)
assert sp.simplify(body.angular_acceleration(moment, eta_d) - eta_dd_lecture) == sp.zeros(3, 1)
print("the lecture's component form is RigidBody's Euler equation with omega = d(eta)/dt")

# %% [markdown]
# In the built-in model the shortcut is the named option `attitude="small_angle"`. It only
# replaces the kinematics rows: $[\dot\phi, \dot\theta, \dot\psi] = [p, q, r]$ instead of
# $W(\phi, \theta)\,[p, q, r]^T$. Euler's equation for $\dot p, \dot q, \dot r$ is the same in
# both models.

# %%
quad_small = symdyn.load_model("quadrotor", attitude="small_angle")
ns = quad.namespace
rows = {name: i for i, name in enumerate(quad.state_names)}
kin_rows = slice(rows["phi"], rows["psi"] + 1)
rate_rows = slice(rows["p"], rows["r"] + 1)
body_rates = sp.Matrix([ns["p"], ns["q"], ns["r"]])

assert quad_small.f[kin_rows, 0] == body_rates
assert quad.f[kin_rows, 0] == symdyn.euler_rate_matrix(ns["phi"], ns["theta"]) * body_rates
assert sp.simplify(quad_small.f[rate_rows, 0] - quad.f[rate_rows, 0]) == sp.zeros(3, 1)
display(Math(r"\text{small angle: } \frac{d}{dt}[\phi, \theta, \psi]^T = "
             + sp.latex(quad_small.f[kin_rows, 0].T)))  # fmt: skip
display(Math(r"\text{exact: } \frac{d}{dt}[\phi, \theta, \psi]^T = "
             + sp.latex(quad.f[kin_rows, 0].T)))  # fmt: skip

# %% [markdown]
# ## 5. Rotor forces and moments
#
# Each of the four rotors pushes with thrust $T_i \ge 0$ along $-z$ of its rotor plane
# $R_i$. It also applies a reaction torque $N_i = s_i k T_i$ about its axis, where
# $s_i = \pm 1$ is the spin direction. Following the lecture [Hoffman et al. '08]:
#
# $$\mathbf{F} = \underbrace{-D_b\mathbf{e}_v}_{\text{drag}}
#   + \underbrace{mg\,\mathbf{e}_D}_{\text{gravity}}
#   + \sum_{i=1}^4 \left(-T_i R_{R_i,I}\,\mathbf{z}_{R_i}\right), \qquad
#   \mathbf{N} = \sum_{i=1}^4 \left(\mathbf{N}_i + \mathbf{l}_i \times
#   (-T_i R_{R_i,B}\,\mathbf{z}_{R_i})\right) .$$
#
# A rotor plane tilted by $(\alpha, \beta)$ from the body has
# $R_{R,B} = (R_1(\alpha) R_2(\beta))^T$ (`symdyn.rotor_orientation`). The inertial direction
# is $R_{R,I} = C_{BI}^T R_{R,B}$. `total_wrench` sums the forces in body axes and rotates
# them once.
#
# Below, a single `symdyn.Rotor` on the $+x_B$ arm with a symbolic tilt is checked against
# the lecture's force and moment. A positive pitch tilt $\beta$ tips the thrust towards
# $-x_B$; a positive roll tilt $\alpha$ tips it towards $+y_B$.

# %%
alpha, beta, T, k, l = sp.symbols("alpha beta T k l")
R_RB = symdyn.rotor_orientation(alpha, beta)
rotor = symdyn.Rotor("T", position=(l, 0, 0), spin=+1, torque_coefficient=k, orientation=R_RB)

# a rotor's wrench does not depend on the body's motion: any kinematics will do
at_rest = symdyn.BodyKinematics(velocity=sp.zeros(3, 1), C_BI=sp.eye(3), mass=m)
wrench = rotor.wrench(at_rest)

z_R, l_vec = sp.Matrix([0, 0, 1]), sp.Matrix([l, 0, 0])
thrust_force = -T * R_RB * z_R
assert sp.simplify(wrench.force - thrust_force) == sp.zeros(3, 1)
assert sp.simplify(wrench.moment - (k * T * R_RB * z_R + l_vec.cross(thrust_force))) == (
    sp.zeros(3, 1)
)
display(Math(r"R_{R,B} = (R_1(\alpha) R_2(\beta))^T = " + sp.latex(R_RB)))
display(Math(r"\mathbf{F}_B = -T R_{R,B}\mathbf{z}_R = " + sp.latex(wrench.force)))
display(Math(r"\mathbf{N} = k T R_{R,B}\mathbf{z}_R + \mathbf{l} \times \mathbf{F}_B = "
             + sp.latex(wrench.moment)))  # fmt: skip

# %% [markdown]
# Now take the whole vehicle, with all four rotor planes pitched by $\beta = 0.1$ rad. At
# level attitude and at rest, the total force is $m\,\dot{\mathbf{v}}$ from the model's
# velocity rows. It is
# $[-\sin\beta \sum T_i,\ 0,\ mg - \cos\beta \sum T_i]^T$. The tilt trades lift for a
# forward-backward force, so level hover no longer exists, and the model has no `hover`
# operating point. Trim finds the attitude that does hover: pitched by $-\beta$, so that the
# thrust is vertical again.

# %%
quad_tilted = symdyn.load_model("quadrotor", tilt=(0, 0.1))
tns = quad_tilted.namespace
level_at_rest = {s: 0 for s in quad_tilted.x}
vel_rows = slice(rows["vx"], rows["vz"] + 1)
F_level = (tns["m"] * quad_tilted.f[vel_rows, 0]).xreplace(level_at_rest).applyfunc(sp.simplify)
N_level = (
    (sp.diag(tns["Ix"], tns["Iy"], tns["Iz"]) * quad_tilted.f[rate_rows, 0])
    .xreplace(level_at_rest)
    .applyfunc(sp.expand)
)

sum_T = sum(tns[name] for name in quad_tilted.input_names)
tilt = sp.Rational(1, 10)
F_expected = sp.Matrix([-sp.sin(tilt) * sum_T, 0, tns["m"] * tns["g"] - sp.cos(tilt) * sum_T])
assert sp.simplify(F_level - F_expected) == sp.zeros(3, 1)
equal_thrusts = {tns[name]: sp.Symbol("T_eq") for name in quad_tilted.input_names}
assert sp.simplify(N_level.xreplace(equal_thrusts)) == sp.zeros(3, 1)
names = quad_tilted.latex_names
display(Math(r"\mathbf{F}\big|_\text{level, at rest} = " + sp.latex(F_level, symbol_names=names)))
display(Math(r"\mathbf{N}\big|_\text{level, at rest} = " + sp.latex(N_level, symbol_names=names)))

print("operating points of the tilted model:", quad_tilted.operating_points)
free_rows = [n for n in quad_tilted.state_names if n not in ("x", "y", "z")]
tilted_hover = symdyn.trim(quad_tilted, free_states=["theta"], rows=free_rows)
thrusts = ", ".join(f"{name} = {value:.4f}" for name, value in tilted_hover.u.items())
print(f"trim: theta = {tilted_hover.x['theta']:.6f} rad, thrusts {thrusts} N")
assert abs(tilted_hover.x["theta"] + 0.1) < 1e-9

# %% [markdown]
# With equal thrusts, the reaction torques cancel ($s_i = +1, -1, +1, -1$). So do the arm
# moments of opposite rotors. The tilt also couples roll and yaw: $\mathbf{l}_2 \times
# \mathbf{F}_2$ now has a $z_B$ part, and the reaction torques have an $x_B$ part.
#
# ## 6. The complete right-hand side
#
# `symdyn.rigid_body_6dof` puts the pieces together:
# $\dot{\mathbf{p}} = \mathbf{v}$, $\dot{\mathbf{v}} = \mathbf{F}/m$,
# $\dot{\boldsymbol{\eta}} = W(\phi, \theta)\,\boldsymbol{\omega}_B$ and
# $\dot{\boldsymbol{\omega}}_B = I^{-1}(\mathbf{N} - \boldsymbol{\omega}_B \times
# I\boldsymbol{\omega}_B)$. The plus-layout quadrotor (rotor 1 on $+x_B$, 2 on $+y_B$,
# 3 on $-x_B$, 4 on $-y_B$) has this $\mathbf{f}(\mathbf{x}, \mathbf{u})$:

# %%
print(quad)
display(
    Math(r"\mathbf{f}(\mathbf{x}, \mathbf{u}) = " + sp.latex(quad.f, symbol_names=quad.latex_names))
)

# %% [markdown]
# ## 7. Small-angle kinematics against the exact ones
#
# The shortcut $[\dot\phi, \dot\theta, \dot\psi]^T = [p, q, r]^T$ drops every term of
# $W - I$, and each of those terms is at least first order in $\phi$ or $\theta$. Its error
# should therefore grow with the size of the attitude motion.
#
# Both models are simulated (RK4, $\Delta t = 10$ ms, 2 s, hover thrusts) from the same
# initial states. The states are rolled and pitched by $a$, with body rates
# $[p, q, r] = a\,[0.5, -0.5, 1]$ rad/s, for five sizes $a$. All five runs are one batch.
# The body rates evolve identically in both models (section 4). The whole difference is in
# the Euler angles.

# %%
sizes = np.array([0.025, 0.05, 0.1, 0.2, 0.4])  # rad (and rad/s for the body rates)
pattern = np.zeros(quad.n_states)
for name, value in {"phi": 1.0, "theta": 1.0, "p": 0.5, "q": -0.5, "r": 1.0}.items():
    pattern[rows[name]] = value
X0 = sizes[:, None] * pattern  # a batch of initial states, shape (5, 12)

runs = {
    label: symdyn.simulate(model, X0, u_hover, t_final=2.0, dt=0.01, method="rk4")
    for label, model in (("exact", quad), ("small angle", quad_small))
}
angles = ["phi", "theta", "psi"]
exact = np.stack([runs["exact"].state(n) for n in angles], axis=-1)  # (K+1, 5, 3)
small = np.stack([runs["small angle"].state(n) for n in angles], axis=-1)
difference = small - exact
assert np.array_equal(runs["exact"].state("p"), runs["small angle"].state("p"))

# %%
time_s = runs["exact"].t
fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 8))
for ax, j, symbol in zip(axes, range(3), (r"\phi", r"\theta", r"\psi")):
    for n, size in enumerate(sizes):
        ax.plot(time_s, np.degrees(difference[:, n, j]), label=f"a = {size:g} rad")
    ax.set_ylabel(rf"$\Delta{symbol}$ [deg]")
    ax.grid(True, alpha=0.3)
axes[0].set_title("Quadrotor: Euler angles, small-angle minus exact kinematics")
axes[1].legend(fontsize="small", loc="upper left")
axes[-1].set_xlabel("t [s]")
fig.tight_layout()
plt.show()

# %% [markdown]
# The largest difference over the run scales as $a^2$. The shortcut's error is second order
# in the size of the motion: angle times rate. Relative to the angles themselves it grows
# like $a$. At $a = 0.4$ rad the peak attitude is about 55 degrees, and the shortcut's angles
# are off by about half of that.

# %%
peak_difference = np.abs(difference).max(axis=(0, 2))
peak_angle = np.abs(exact).max(axis=(0, 2))
slope = np.polyfit(np.log(sizes), np.log(peak_difference), 1)[0]
for size, dmax, amax in zip(sizes, peak_difference, peak_angle):
    print(
        f"a = {size:5.3f} rad: peak angle {np.degrees(amax):5.1f} deg, "
        f"peak difference {np.degrees(dmax):7.3f} deg ({dmax / amax:5.1%} of the angle)"
    )
print(f"fitted slope of log(difference) against log(a): {slope:.2f}")
assert 1.8 < slope < 2.2

fig, ax = plt.subplots(figsize=(6, 4))
ax.loglog(sizes, np.degrees(peak_difference), "o-", label="simulated")
reference = peak_difference[0] * (sizes / sizes[0]) ** 2
ax.loglog(sizes, np.degrees(reference), "k--", label="slope 2: error ~ $a^2$")
ax.set_xticks(sizes, [f"{size:g}" for size in sizes])
ax.minorticks_off()
ax.set(
    title="Small-angle kinematics: the error grows with the motion",
    xlabel="size a of the initial roll and pitch [rad] (body rates ~ a rad/s)",
    ylabel="peak Euler-angle difference [deg]",
)
ax.legend(fontsize="small")
ax.grid(True, alpha=0.3)
plt.show()
