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
# # Estimation: the discrete model as a Kalman filter's dynamics
#
# The discrete form $\mathbf x_{k+1} = A_d\,\mathbf x_k + B_d\,\mathbf u_k$ is first of all
# the dynamics equation of a Kalman filter. This notebook takes that step with symdyn's
# models: the process noise discretised exactly (Van Loan), the double integrator's filter
# and its steady state, and an extended Kalman filter on the nonlinear quadrotor near hover,
# checked for consistency over a small Monte-Carlo of filter runs.

# %%
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import display
from scipy import stats

import symdyn
from symdyn.compiled import CompiledEKF, has_compiler

# %% [markdown]
# ## 1. Process noise over one step, by hand and by Van Loan
#
# A white force of power spectral density $q$ pushes the double integrator, $\dot x = v$,
# $\dot v = (u + w)/m$. Over one step of length $\Delta t$ the state picks up the covariance
#
# $$Q_d = \int_0^{\Delta t} e^{A s}\, G\, q\, G^T e^{A^T s}\, ds,
# \qquad A = \begin{bmatrix} 0 & 1 \\ 0 & 0 \end{bmatrix},\quad
# G = \begin{bmatrix} 0 \\ 1/m \end{bmatrix}.$$
#
# With $e^{A s} = I + A s$ the integral is a polynomial one; sympy does it by hand:

# %%
s, dt, q, m = sp.symbols("s Delta_t q m", positive=True)
A = sp.Matrix([[0, 1], [0, 0]])
G = sp.Matrix([0, 1 / m])
E = sp.eye(2) + A * s
by_hand = sp.simplify((E * G * q * G.T * E.T).integrate((s, 0, dt)))
display(by_hand)

# %% [markdown]
# `symdyn.discretize_noise_symbolic` gets it from the exponential of Van Loan's block matrix
# $\begin{bmatrix} -A & G q G^T \\ 0 & A^T \end{bmatrix}$, chosen by its structure (nilpotent
# here), and `symdyn.discretize_noise` numerically:

# %%
Ad_exact, Qd_exact = symdyn.discretize_noise_symbolic(A, G, sp.Matrix([[q]]), dt)
print("exact:", sp.simplify(Qd_exact - by_hand) == sp.zeros(2, 2))
Ad_num, Qd_num = symdyn.discretize_noise(np.array(A, float), [0.0, 1.0], 0.5, 0.1)
closed = np.array(by_hand.subs({q: 0.5, m: 1, dt: 0.1}), dtype=float)
print("numeric, largest difference:", np.abs(Qd_num - closed).max())

# %% [markdown]
# ## 2. The double integrator's filter
#
# The model declares a position fix (`symdyn show double_integrator` lists it: 1 cm). The
# filter's pieces all come from the model: $A_d$, $B_d$ from its ZOH discretisation, $Q_d$
# for white noise on its input, $H$ and $R$ from its measurement.

# %%
model = symdyn.load_model("double_integrator")
lin = symdyn.linearize(model, "rest")
step, psd = 0.1, 0.5
d = symdyn.discretize_linearization(lin, step)
Ad, Qd = symdyn.discretize_noise_linearization(lin, [[psd]], step, inputs=["u"])
sensors = symdyn.measurement_set(model, ["x_fix"])
H, R = np.array(sensors.jacobians()[0], dtype=float), sensors.covariance()
kf = symdyn.KalmanFilter(Ad, H, Qd, R, B=d.Bd, state_names=model.state_names)

rng = np.random.default_rng(9)
steps = 150
x = np.zeros(2)
truth, z = np.empty((steps, 2)), np.empty((steps, 1))
for k in range(steps):
    x = Ad @ x + rng.multivariate_normal(np.zeros(2), Qd)
    truth[k], z[k] = x, H @ x + rng.normal(0.0, np.sqrt(R[0, 0]), size=1)
run = kf.run(np.zeros(2), np.eye(2), z, np.zeros((steps, 1)))

t = step * np.arange(1, steps + 1)
sigma_v = np.sqrt(run.P_post[:, 1, 1])
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(t, truth[:, 1], label="true v")
ax.plot(t, run.x_post[:, 1], label="estimated v")
ax.fill_between(t, run.x_post[:, 1] - 2 * sigma_v, run.x_post[:, 1] + 2 * sigma_v,
                alpha=0.3, label="$\\pm 2\\sigma$")  # fmt: skip
ax.set_xlabel("t [s]")
ax.set_ylabel("v [m/s]")
ax.legend()
plt.show()

# %% [markdown]
# The velocity is never measured: the filter infers it from the positions, and its own
# $\pm 2\sigma$ band says how well. The gain converges to the steady state of the discrete
# Riccati equation, which `KalmanFilter.steady_state` and `symdyn.dlqe` (python-control's,
# with the checks it leaves out) agree on:

# %%
ss = kf.steady_state()
L, P, poles = symdyn.dlqe(d, np.eye(2), H, Qd, R)
print("gain after 150 steps:", run.K[-1].ravel(), " steady state:", ss.K.ravel())
print("dlqe's predictor gain is Ad K:", np.allclose(L, Ad @ ss.K))

# %% [markdown]
# ## 3. An extended Kalman filter on the quadrotor near hover
#
# The quadrotor declares a position fix, an attitude reading and a gyro. Near hover its
# yaw enters nothing (the thrust is along the yaw axis), so without the yaw reading no
# measurement sees it: `symdyn.observability` names it.

# %%
quad = symdyn.load_model("quadrotor")
dq = symdyn.discretize_linearization(symdyn.linearize(quad, "hover"), 0.02)
for names in (["x_fix", "y_fix", "z_fix", "p_gyro", "q_gyro", "r_gyro"], None):
    H_q = np.array(symdyn.measurement_set(quad, names).jacobians()[0], dtype=float)
    obs = symdyn.observability(dq, H_q)
    print(f"{len(H_q)} readings: rank {obs.rank} of {obs.n}, unseen: {obs.unobservable_states}")

# %% [markdown]
# The EKF reads all nine. Its mean is propagated by RK4 on the nonlinear equations, its
# covariance by the exact Jacobian and Van Loan's $Q_d$ at each estimate, with a white
# disturbance on the four rotor thrusts. The truth runs the same equations with noise of
# that covariance added each step, from a start drawn from the filter's initial covariance.

# %%
qc = 1e-4  # N^2 s: 0.01 N per sqrt(Hz) on each thrust
ekf = symdyn.ExtendedKalmanFilter(quad, 0.02, qc * np.eye(4),
                                  noise_inputs=list(quad.input_names))  # fmt: skip
x_hover, u_hover = quad.operating_point_values("hover")
P0 = np.diag([0.5] * 3 + [0.1] * 3 + [1e-3] * 3 + [1e-3] * 3)
rhs = symdyn.numpy_rhs(quad)  # the truth: the same f, its exact Jacobians
rk4 = symdyn.get_stepper("rk4")
H_all = np.array(ekf.sensors.jacobians()[0], dtype=float)
sigmas = np.sqrt(np.diag(ekf.R))


def true_step(x, rng):
    """One step of the truth: RK4 at hover thrust, plus noise of Van Loan's Qd there."""
    A, B = rhs.jacobian_x(0.0, x, u_hover), rhs.jacobian_u(0.0, x, u_hover)
    _, Qk = symdyn.discretize_noise(A, B, qc * np.eye(4), 0.02)
    x_next, _ = rk4.step(lambda t, xi: rhs(t, xi, u_hover), 0.0, x, 0.02)
    return x_next + rng.multivariate_normal(np.zeros(12), Qk)


def one_run(seed, steps=60):
    rng = np.random.default_rng(seed)
    x = x_hover + rng.multivariate_normal(np.zeros(12), P0)
    est = symdyn.Estimate(x_hover.copy(), P0)
    nees, nis = [], []
    for _ in range(steps):
        x = true_step(x, rng)
        z = H_all @ x + sigmas * rng.normal(size=len(sigmas))
        est, inno = ekf.update(ekf.predict(est, u_hover), z, u_hover)
        e = x - est.x
        nees.append(e @ np.linalg.solve(est.P, e))
        nis.append(inno.nis)
    return np.array(nees), np.array(nis)


print("readings, in order:", ekf.sensors.names)

# %% [markdown]
# The readings come in the order the model declares them: position, attitude, gyro. Over
# $N$ independent runs a consistent filter's NEES, summed over the runs at one step, is
# chi-square with $N n$ degrees of freedom, and the NIS with $N m$; the run averages at each
# step should sit inside their 95 % band at about 95 % of the steps.

# %%
N = 40
results = [one_run(seed) for seed in range(N)]
nees = np.mean([r[0] for r in results], axis=0)  # averaged over the runs, per step
nis = np.mean([r[1] for r in results], axis=0)
band_nees = stats.chi2.ppf([0.025, 0.975], N * 12) / N
band_nis = stats.chi2.ppf([0.025, 0.975], N * 9) / N
inside_nees = np.mean((band_nees[0] < nees) & (nees < band_nees[1]))
inside_nis = np.mean((band_nis[0] < nis) & (nis < band_nis[1]))
print(f"time-averaged NEES {nees.mean():.2f} (n = 12), steps inside the 95 % band: "
      f"{100 * inside_nees:.0f} %")  # fmt: skip
print(f"time-averaged NIS  {nis.mean():.2f} (m = 9),  steps inside the 95 % band: "
      f"{100 * inside_nis:.0f} %")  # fmt: skip

fig, axes = plt.subplots(1, 2, figsize=(9, 3))
panels = ((axes[0], nees, band_nees, "NEES"), (axes[1], nis, band_nis, "NIS"))
for ax, values, band, label in panels:
    ax.plot(0.02 * np.arange(1, len(values) + 1), values)
    ax.axhline(band[0], color="k", ls="--")
    ax.axhline(band[1], color="k", ls="--")
    ax.set_xlabel("t [s]")
    ax.set_title(f"{label}, averaged over {N} runs")
plt.show()

# %% [markdown]
# Near hover the quadrotor is close to linear over a second, and the EKF is consistent:
# its errors are the size its covariance claims. A larger Monte-Carlo (the test suite's)
# narrows the bands; far from hover, or with a larger initial error, the linearisation at
# the estimate is where an EKF stops being consistent, and the unscented filter
# (`symdyn.UnscentedKalmanFilter`, the same arguments) is the next thing to try.

# %% [markdown]
# ## 4. The same filter as generated C
#
# The thrust noise above is the quadrotor's declared process noise (`psd` on each rotor's
# input), so `symdyn.ExtendedKalmanFilter(quad, 0.02)` builds this filter too. The `ekf-c`
# code-generation target writes the filter's predict, update and whole run as plain C99
# (committed for every built-in model in `generated/<model>/<model>_ekf.c`);
# `symdyn.compiled.CompiledEKF` compiles it for a configured filter and runs it with the
# Python filter's arguments. On one run's readings both give the same estimates to rounding
# (the benchmark `benchmarks/bench_filter.py` measures the speed: tens of times faster).

# %%
print("declared:", symdyn.process_noise(quad).inputs, symdyn.process_noise(quad).Qc[0, 0])
rng = np.random.default_rng(0)
x = x_hover + rng.multivariate_normal(np.zeros(12), P0)
readings = []
for _ in range(60):
    x = true_step(x, rng)
    readings.append(H_all @ x + sigmas * rng.normal(size=len(sigmas)))
u_steps = np.tile(u_hover, (60, 1))
python_run = ekf.run(x_hover, P0, readings, u_steps)
if has_compiler():
    c_run = CompiledEKF.build(ekf).run(x_hover, P0, readings, u_steps)
    print("largest difference of the estimates, C - Python:",
          f"{np.abs(c_run.x_post - python_run.x_post).max():.1e}")  # fmt: skip
else:
    print("no C compiler here: the generated filter is not compiled")
