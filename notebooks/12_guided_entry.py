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
# # Guided entry: a bank-angle law, its footprint, and what navigation error costs
#
# Notebook 08 flew the Mars entry capsule open loop: a constant bank angle, and a footprint
# set by the dispersions alone. A real entry is guided: the capsule rolls its lift vector
# (the bank angle $\sigma$) to fly a planned trajectory, and it can do that only as well as
# it knows where it is. This notebook builds that story on symdyn's planar entry model:
#
# 1. a downrange wind, derived into the equations (the aerodynamics follow the air, not the
#    ground);
# 2. a moving atmosphere: a density perturbation and a wind, Gauss-Markov processes in time;
# 3. a reference trajectory, fitted as polynomials of the speed, and a range-control law;
# 4. three campaigns with the same dispersions: open loop, guided on the true state, and
#    guided on a filter's estimate; their footprints compared.

# %%
import math
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from IPython.display import Math, display

import symdyn
from symdyn import montecarlo as mc

sp.init_printing()
model = symdyn.load_model("mars_entry", density_input=True, wind_input=True)
print(model.input_names)

# %% [markdown]
# ## 1. Flying through moving air
#
# The drag and the lift act on the velocity relative to the air. With a downrange wind
# $w_d$ (the air moving along $\mathbf{e}_d$, a tailwind when positive) the air-relative
# velocity is $\mathbf{v}_a = V\hat{\mathbf{v}} - w_d\,\mathbf{e}_d$, of speed
# $V_a = \sqrt{V^2 - 2 V w_d\cos\gamma + w_d^2}$. Drag points against $\mathbf{v}_a$, lift
# along $\mathbf{v}_a$ turned by $90°$ towards $\mathbf{e}_r$, and both scale with $V_a^2$.
# The model derives its equations again from these vectors with the transport theorem
# (the build option `wind_input=True`), so the wind enters the speed and flight-path angle
# equations through both the size and the direction of the aerodynamic force:

# %%
h, V, gamma, s = (model.symbol(n) for n in model.state_names)
display(Math(r"\dot V = " + sp.latex(model.f[1])))
calm = model.f.xreplace({model.symbol("w_d"): 0, model.symbol("k_atm"): 1})
plain = symdyn.load_model("mars_entry").f
Vp = sp.Symbol("V", positive=True)
print(
    "with w_d = 0 and k_atm = 1 the equations are the model's without them:",
    all(sp.simplify(a.xreplace({V: Vp}) - b.xreplace({V: Vp})) == 0 for a, b in zip(calm, plain)),
)

# %% [markdown]
# ## 2. The nominal entry and its reference profiles
#
# The guidance needs a plan: where the capsule should be at each stage of the flight. The
# nominal entry (60° bank, no wind, the model atmosphere) provides it. Time is a poor index
# (a dispersed capsule is early or late), but the speed falls monotonically once the
# atmosphere bites, so the references are functions of $V$: the downrange $s_\mathrm{ref}(V)$,
# the altitude $h_\mathrm{ref}(V)$ and the sink rate $\dot h_\mathrm{ref}(V)$.
# `symdyn.montecarlo.fit_reference` fits each as a degree-8 polynomial of $z$, the speed
# scaled to $[-1, 1]$ over 400..5400 m/s, and writes it as expression text for the spec.

# %%
nominal = symdyn.simulate(model, at="entry", t_final=600.0, dt=0.1, event="deploy")
H_, V_, G_, S_ = nominal.x.T
print(
    f"nominal deploys at t = {nominal.t[-1]:.1f} s, s = {S_[-1] / 1e3:.1f} km, V = {V_[-1]:.0f} m/s"
)
profiles = {}
for name, y in (("s_ref", S_), ("h_ref", H_), ("hdot_ref", V_ * np.sin(G_))):
    text, residual = mc.fit_reference(V_, y, lower=400.0, upper=5400.0, degree=8)
    profiles[name] = text
    print(f"{name:9s} fit residual {residual:10.3g}   text: {text[:60]}...")

# %% [markdown]
# The guided spec (`mars_entry_guided`, shipped with the model) holds exactly these texts in
# its `[control] define` table; the test suite fits them again from a fresh nominal and
# checks that they still agree.

# %%
guided = mc.load_spec("mars_entry_guided")
Vs = sp.Symbol("V")
z = symdyn.parse_expression(guided.control.define["z"], {"V_hat": Vs})
grid = np.linspace(400.0, 5400.0, 200)
for name, text in profiles.items():
    ours, spec_s = (
        sp.lambdify(Vs, symdyn.parse_expression(t, {"z": z}))(grid)
        for t in (text, guided.control.define[name])
    )
    print(
        f"{name:9s} this fit against the spec's: largest difference",
        f"{np.max(np.abs(ours - spec_s)):.2g}",
    )
for key in ("z", "on", "c"):
    print(f"{key:3s} = {guided.control.define[key]}")
print("sigma =", guided.control.law_text["sigma"])

# %% [markdown]
# ## 3. The law
#
# Only the vertical part of the lift, $\cos\sigma$ of it, steers the range. Below 5400 m/s
# the law moves $\cos\sigma$ off the nominal 0.5 in proportion to three errors against the
# reference at the current speed: downrange short (fly more lift up, go further), altitude
# low (more lift up, climb out of the thick air), sinking faster than planned (more lift
# up). Above 5400 m/s (the first minute, in thin air) it holds the nominal bank: there is
# too little drag for the bank to matter, and the speed is not yet a monotonic index. The
# gains came from a small grid search on 400 samples of the open-loop spec. The law is
# written with `<state>_hat`: without navigation that is the true state, with a
# `[navigation]` section it is the filter's estimate, so one law serves both campaigns.
#
# ## 4. Three campaigns
#
# `mars_entry_dispersed` is the open-loop reference: notebook 08's dispersions (entry
# flight-path angle and speed, ballistic coefficient, L/D, density scale) plus two
# processes in time, a 5 % density perturbation (Gauss-Markov, 20 s) and a 20 m/s downrange
# wind (Gauss-Markov, 30 s), at the constant 60° bank. `mars_entry_guided` adds the law;
# `mars_entry_guided_nav` makes it read the estimate of the model's EKF. The filter takes
# the altitude (50 m) and the speed (1 m/s) once a second, each as a discrete update, and
# starts with the entry state known to 500 m, 1 km downrange, 1 m/s and 0.01°. The speed
# is an inertial navigation's: it drifts as a random walk that the filter does not know
# of. The downrange is never measured.

# %%
N = 400  # a notebook-sized campaign; the numbers at 10^4 samples are in the how-to
WORK = Path(tempfile.mkdtemp())
names = {
    "open loop": "mars_entry_dispersed",
    "guided": "mars_entry_guided",
    "guided, navigation error": "mars_entry_guided_nav",
}
data = {}
for label, spec_name in names.items():
    mc.run_campaign(model, mc.load_spec(spec_name), N, WORK / spec_name, progress=False)
    data[label] = mc.load_campaign(WORK / spec_name)
    print(f"{label:26s} statuses: {np.bincount(data[label].status, minlength=3)[:3]}")

# %%
comparison = mc.compare_footprints(list(data.values()), list(data), footprint=("s", "V"))
print(comparison)

# %% [markdown]
# The same table comes from the command line,
# `symdyn montecarlo compare open guided guided_nav --footprint s,V --plot footprints.png`.
# The ratio's interval is the F distribution's at 99 % for normal samples: an interval
# below 1 says the footprint is narrower than the open-loop one beyond sampling noise.

# %%
fig, ax = plt.subplots(figsize=(7.5, 5))
for k, (label, pts, ring) in enumerate(
    zip(comparison.labels, comparison.points, comparison.ellipses(2.0))
):
    ax.scatter(pts[:, 0] / 1e3, pts[:, 1], s=4, alpha=0.3, color=f"C{k}", linewidths=0)
    xy = ring.points()
    ax.plot(xy[:, 0] / 1e3, xy[:, 1], color=f"C{k}", lw=2, label=f"{label} (2σ)")
ax.set_xlabel("downrange s at deployment [km]")
ax.set_ylabel("V at deployment [m/s]")
ax.legend()
ax.grid(alpha=0.3)
ax.set_title("Parachute deployment footprints")
# %% [markdown]
# ## 5. What the navigation error does
#
# With the filter in the loop the law drives the *estimated* downrange onto the reference,
# so the true downrange misses it by the navigation error. Since the downrange is never
# measured, its error at deployment is essentially the initial one: it adds to the guided
# footprint's spread (in quadrature, as an independent error would), and the miss is
# anti-correlated with it (the rest of the miss is what the law leaves of the dispersions).

# %%
nav = data["guided, navigation error"].columns
ok = data["guided, navigation error"].status == 0
miss = nav["s"][ok] - comparison.mean[2, 0]
print(f"s_err at deployment: std {np.std(nav['s_err'][ok]):.0f} m (initial 1000 m)")
print(
    "correlation of the downrange miss with s_err:",
    f"{np.corrcoef(miss, nav['s_err'][ok])[0, 1]:+.2f}",
)
var_guided, var_nav = comparison.std[1, 0] ** 2, comparison.std[2, 0] ** 2
print(f"the spread navigation adds, in quadrature: {math.sqrt(max(var_nav - var_guided, 0)):.0f} m")
