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
# # Monte-Carlo simulation: where does a Mars entry capsule deploy its parachute?
#
# The lecture opens its case for simulation with Mars entry, descent and landing (EDL): we
# want to predict where the spacecraft comes down, but the entry state, the vehicle's
# aerodynamics and the atmosphere's density are all uncertain, and the dynamics are
# nonlinear, so there is no analytical solution that would carry the uncertainty from the
# inputs to the landing point. The answer is a Monte-Carlo study: draw many entries from the
# input distributions, simulate each one, and estimate the distribution of the outcome from
# the simulated samples.
#
# This notebook runs that study on symdyn's planar Mars entry model:
#
# 1. the model, derived with the transport theorem, and one nominal entry;
# 2. the dispersion spec, and why every sample is reproducible on its own;
# 3. a campaign of a few thousand entries, and its folder on disk;
# 4. statistics: the deployment footprint and its $1\sigma$, $2\sigma$, $3\sigma$ ellipses;
# 5. which dispersed quantity moves the deployment point most;
# 6. how fast the Monte-Carlo estimate converges with the number of samples.

# %%
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import sympy as sp
from IPython.display import Math, display

import symdyn
from symdyn import montecarlo as mc
from symdyn.model.printing import model_to_latex
from symdyn.montecarlo.seeds import target_key

sp.init_printing()

model = symdyn.load_model("mars_entry")
# The spec ships beside the model file (models/mars_entry_edl.toml) and loads by name.
SPEC_PATH = Path(model.source).with_name("mars_entry_edl.toml")
spec = mc.load_spec("mars_entry_edl")
print(model.description)
print("spec:", SPEC_PATH.name)

# %% [markdown]
# ## 1. The model
#
# The capsule flies in a plane over a spherical, non-rotating Mars of radius $R$. Its state
# is the altitude $h$, the speed $V$ relative to the planet, the flight-path angle $\gamma$
# (the angle of the velocity above the local horizontal, negative while descending) and the
# downrange distance $s$ along the surface. The equations are written in the local
# vertical/downrange frame $(\mathbf{e}_r, \mathbf{e}_d, \mathbf{e}_n)$: $\mathbf{e}_r$ up,
# $\mathbf{e}_d$ downrange, $\mathbf{e}_n = \mathbf{e}_r \times \mathbf{e}_d$ normal to the
# plane. As the capsule flies downrange through the central angle $\theta = s/R$, this frame
# turns with $\boldsymbol{\omega} = \dot\theta\,\mathbf{e}_n$. In it
#
# $$\mathbf{r} = (R + h)\,\mathbf{e}_r, \qquad
#   \mathbf{v} = V\,(\sin\gamma\,\mathbf{e}_r + \cos\gamma\,\mathbf{e}_d),$$
#
# and the lecture's transport theorem gives the inertial derivatives from the components in
# the turning frame:
#
# $$\left.\frac{d\mathbf{a}}{dt}\right|_I = \left.\frac{d\mathbf{a}}{dt}\right|_B
#   + \boldsymbol{\omega} \times \mathbf{a}.$$
#
# The kinematics $\dot{\mathbf{r}}|_I = \mathbf{v}$ and Newton's law per unit mass,
# $\dot{\mathbf{v}}|_I = -g\,\mathbf{e}_r - (D/m)\,\hat{\mathbf{v}} +
# (L/m)\cos\sigma\,\hat{\mathbf{l}}$ (gravity, drag against the velocity, and the part of
# the lift that the bank angle $\sigma$ leaves in the vertical plane, $\hat{\mathbf{l}}$ the
# velocity direction turned $90°$ up), are four scalar equations for
# $\dot h, \dot V, \dot\gamma, \dot\theta$. Here are the two transport-theorem derivatives
# in $(\mathbf{e}_r, \mathbf{e}_d, \mathbf{e}_n)$ components:

# %%
t = symdyn.TIME
R = sp.Symbol("R", positive=True)
h_t, V_t, gamma_t, theta_t = (sp.Function(name)(t) for name in ("h", "V", "gamma", "theta"))
omega = sp.Matrix([0, 0, theta_t.diff(t)])
r_vec = sp.Matrix([R + h_t, 0, 0])
v_vec = V_t * sp.Matrix([sp.sin(gamma_t), sp.cos(gamma_t), 0])
display(
    Math(
        r"\left.\dot{\mathbf{r}}\right|_I = " + sp.latex(symdyn.transport_theorem(r_vec, omega, t))
    )
)
display(
    Math(
        r"\left.\dot{\mathbf{v}}\right|_I = "
        + sp.latex(sp.simplify(symdyn.transport_theorem(v_vec, omega, t)))
    )
)

# %% [markdown]
# Equating the first with $\mathbf{v}$ gives $\dot h = V\sin\gamma$ and
# $(R + h)\dot\theta = V\cos\gamma$, so $\dot s = R\dot\theta = RV\cos\gamma/(R + h)$; the
# second, projected on $\hat{\mathbf{v}}$ and $\hat{\mathbf{l}}$, gives $\dot V$ and
# $\dot\gamma$ (the term $V\cos\gamma/(R + h)$ in $\dot\gamma$ is the turning of the local
# horizontal under a vehicle flying over a round planet). The force models close the system:
# an exponential atmosphere with a dispersion factor $k_\rho$,
#
# $$\rho(h) = k_\rho\,\rho_0\, e^{-h/H}, \qquad
#   \frac{D}{m} = \frac{\rho V^2}{2\beta}, \qquad
#   \frac{L}{m} = \frac{L}{D}\,\frac{D}{m}, \qquad
#   g = \frac{\mu}{(R + h)^2},$$
#
# with the ballistic coefficient $\beta = m/(C_D A)$. The model file does this derivation
# symbolically; the result, as the model holds it, is checked below against the textbook
# planar entry equations
#
# $$\dot h = V\sin\gamma, \quad
#   \dot V = -\frac{D}{m} - g\sin\gamma, \quad
#   \dot\gamma = \frac{L}{m}\frac{\cos\sigma}{V} - \Big(\frac{g}{V} - \frac{V}{R + h}\Big)
#   \cos\gamma, \quad
#   \dot s = \frac{R V\cos\gamma}{R + h}.$$

# %%
display(Math(model_to_latex(model)))

sym = {s.name: s for s in (*model.x, *model.u, *model.p)}
h, V, gamma = sym["h"], sym["V"], sym["gamma"]
rho = sym["k_rho"] * sym["rho0"] * sp.exp(-h / sym["H"])
drag = rho * V**2 / (2 * sym["beta"])
g = sym["mu"] / (sym["R"] + h) ** 2
textbook = sp.Matrix(
    [
        V * sp.sin(gamma),
        -drag - g * sp.sin(gamma),
        sym["LD"] * drag * sp.cos(sym["sigma"]) / V - (g / V - V / (sym["R"] + h)) * sp.cos(gamma),
        sym["R"] * V * sp.cos(gamma) / (sym["R"] + h),
    ]
)
assert sp.simplify(model.f - textbook) == sp.zeros(4, 1)
print("the derived f equals the textbook planar entry equations")

# %% [markdown]
# The parameters are representative of an MSL-class capsule (the model file cites its
# sources). The flight ends, for this study, at parachute deployment: the model declares a
# terminal **event** $e(\mathbf{x}) = h - h_\mathrm{deploy}$ falling through zero. A
# simulation on the fixed grid $t_k = k\,\Delta t$ finds the step over which $e$ changes sign
# and locates the crossing inside it on the cubic Hermite interpolant through
# $(\mathbf{x}_k, \mathbf{f}_k)$ and $(\mathbf{x}_{k+1}, \mathbf{f}_{k+1})$, which is as
# accurate as the RK4 step itself.

# %%
print(f"{'parameter':10s} {'value':>12s}  {'unit':8s} description")
for p in model.params:
    print(f"{p.name:10s} {p.default:12.6g}  {p.unit:8s} {p.description}")
print()
for event in model.events:
    print("event:", event)
x_entry, u_entry = model.operating_point_values("entry")
print(
    "entry interface:",
    ", ".join(
        f"{n} = {v:.6g} {s.unit}" for n, v, s in zip(model.state_names, x_entry, model.states)
    ),
)
print(f"  gamma = {np.degrees(x_entry[2]):.2f} deg, sigma = {np.degrees(u_entry[0]):.1f} deg")

# %% [markdown]
# ### The nominal entry, and one entry per bank angle
#
# `symdyn.simulate(..., event="deploy")` flies each entry on the campaign's RK4 grid and stops
# at the deploy event: its last point is the crossing of $h = h_\mathrm{deploy}$, located
# within the last step on the step's cubic Hermite interpolant (the campaign runner does the
# same for every sample). The bank angle is held constant over each entry (no guidance).
# Besides the nominal bank angle we fly the other two values that the dispersion spec allows:
# the smaller the bank angle, the more lift points up, the longer the capsule stays high in
# thin air, and the farther it flies.

# %%
banks = np.array(spec.dispersion.inputs["sigma"].values)
f = symdyn.numpy_rhs(model)
G0 = 9.80665  # m/s^2, standard Earth gravity, the usual unit of entry loads
paths = []
print(
    f"{'bank':>6s} {'t_deploy':>9s} {'s_deploy':>9s} {'V_deploy':>9s} {'gamma':>7s} "
    f"{'peak decel':>11s}"
)
for bank in banks:
    traj = symdyn.simulate(model, x_entry, [bank], t_final=spec.t_final, dt=spec.dt,
                           event="deploy")  # fmt: skip
    decel = -f(0.0, traj.x, traj.u)[:, 1] / G0
    paths.append((traj, decel))
    h_d, V_d, gamma_d, s_d = traj.x_final
    print(
        f"{np.degrees(bank):4.0f}° {traj.t[-1]:8.1f}s {s_d / 1e3:7.1f}km "
        f"{V_d:7.1f}m/s {np.degrees(gamma_d):6.1f}° {decel.max():9.2f} g "
        f"(at {traj.t[decel.argmax()]:.0f} s)"
    )
print(paths[0][0].notes[0])

# %%
h_deploy = model.defaults["h_deploy"]
fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
for j, (bank, (traj, decel)) in enumerate(zip(banks, paths)):
    style = dict(
        color=f"C{j}",
        lw=2.0 if np.isclose(bank, u_entry[0]) else 1.0,
        label=f"$\\sigma$ = {np.degrees(bank):.0f}°",
    )
    h_km, s_km = traj.state("h") / 1e3, traj.state("s") / 1e3
    axes[0].plot(traj.state("V") / 1e3, h_km, **style)
    axes[0].plot(traj.x_final[1] / 1e3, h_deploy / 1e3, "o", color=f"C{j}")
    axes[1].plot(s_km, h_km, **style)
    axes[1].plot(traj.x_final[3] / 1e3, h_deploy / 1e3, "o", color=f"C{j}")
    axes[2].plot(traj.t, decel, **style)
for ax in axes[:2]:
    ax.axhline(h_deploy / 1e3, color="k", ls="--", lw=0.8, label="$h_\\mathrm{deploy}$")
axes[0].set_xlabel("speed V [km/s]")
axes[0].set_ylabel("altitude h [km]")
axes[0].set_title("Altitude against speed")
axes[1].set_xlabel("downrange s [km]")
axes[1].set_ylabel("altitude h [km]")
axes[1].set_title("Altitude against downrange (dots: deployment)")
axes[2].set_xlabel("t [s]")
axes[2].set_ylabel("deceleration $-\\dot V$ [Earth g]")
axes[2].set_title("Deceleration along the path")
for ax in axes:
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
fig.suptitle("Mars entry from 125 km to parachute deployment, constant bank angle")
fig.tight_layout()
plt.show()

# %% [markdown]
# The capsule falls almost ballistically through the thin upper atmosphere, decelerates
# hard where the density rises, and then the lift, bent upwards by the bank angle, holds it
# up and flattens the flight path. The three bank angles deploy far apart: this will show in
# the footprint.
#
# ## 2. The dispersion spec
#
# A campaign is described by a TOML file: the seed, the simulation settings (step, final
# time, the event that ends each trajectory, the operating point it starts from), and one
# distribution per dispersed quantity. Everything not named keeps its nominal value.

# %%
print(SPEC_PATH.read_text())

# %% [markdown]
# Each dispersed quantity is a *target* `section.name`. Sample $i$ of target $T$ is drawn by
# inverse-CDF sampling, $x_i = F_T^{-1}(u_i)$, from a uniform $u_i \in (0, 1)$ that depends
# on the seed, $i$ and the target's name only: the first 64-bit word of NumPy's
# `SeedSequence(seed, spawn_key=(i, crc32(T)))`, with its top 53 bits mapped to
# $u = (k + \tfrac12)\,2^{-53}$. A sample therefore does not depend on how the campaign is
# cut into chunks, on how many workers run it, on the order the chunks finish in, or on the
# other targets of the spec (adding a dispersed quantity leaves the draws of the others
# alone). Below, sample 7 of `params.beta` is rebuilt by hand from `SeedSequence`, and
# drawn in three different slices of the sample range.

# %%
i, target = 7, "params.beta"
word = np.random.SeedSequence(spec.dispersion.seed, spawn_key=(i, target_key(target)))
word = int(word.generate_state(1, np.uint64)[0])
u = ((word >> 11) + 0.5) * 2.0**-53
by_hand = spec.dispersion.params["beta"].ppf([u])[0]
print(f"{target} sample {i}: u = {u:.15f}, F^-1(u) = {by_hand:.12f} kg/m^2")
for start, stop in [(0, 10), (7, 8), (5, 4000)]:
    drawn = spec.dispersion.sample(start, stop)[target][i - start]
    print(f"  drawn in samples {start}..{stop - 1}: {drawn:.12f}  equal: {drawn == by_hand}")

# %% [markdown]
# The same holds for whole trajectories: each one depends only on its own dispersed values,
# so two campaigns cut into different chunks agree bit for bit on every column they share.
# A small campaign of a few hundred samples, once in one chunk and once in chunks of 64:

# %%
workdir = tempfile.TemporaryDirectory()
WORK = Path(workdir.name)
N_SMALL = 300
small = {}
for chunk in (N_SMALL, 64):
    run = mc.run_campaign(model, spec, N_SMALL, WORK / f"chunk{chunk}", chunk=chunk, progress=False)
    small[chunk] = mc.load_campaign(run.out)
    print(f"chunk {chunk:3d}: {run.n_chunks} chunk files, backend {run.backend}")
same = all(
    np.array_equal(small[N_SMALL].columns[c], small[64].columns[c], equal_nan=True)
    for c in small[64].columns
)
print(f"all {len(small[64].columns)} columns of the {N_SMALL} samples identical: {same}")

# %% [markdown]
# ## 3. The campaign
#
# `run_campaign` draws the samples, runs them in chunks on the fastest engine it can build
# (`backend="auto"`: the compiled C batch kernel where there is a C compiler, NumPy
# otherwise; both are RK4 on the same grid and agree to rounding) and writes each chunk to
# disk as soon as it is done, so an interrupted campaign can be resumed.

# %%
N = 4000
OUT = WORK / "edl"
run = mc.run_campaign(model, spec, N, OUT, chunk=1000, backend="auto", progress=False)
print(
    f"{run.n} samples in {run.n_chunks} chunks, {run.wall_time:.2f} s "
    f"({run.n / run.wall_time:,.0f} samples/s)"
)
print("backend:", run.backend)
print("  ", run.backend_description)

# %% [markdown]
# The folder is meant for data users as much as for symdyn: a JSON manifest (what was run:
# the model and its fingerprint, the whole spec, the backend, the columns with their units)
# and one Parquet file per chunk, one column per quantity. The folder is a Parquet dataset:
# pandas, polars, DuckDB and Dask read it without symdyn (the files that are not data start
# with `_`, which Parquet readers skip).

# %%
for path in sorted(OUT.rglob("*")):
    if path.is_file():
        print(f"{str(path.relative_to(OUT)):28s} {path.stat().st_size:8d} bytes")
manifest = json.loads((OUT / "_manifest.json").read_text())
print("\nmanifest keys:", ", ".join(manifest))
print("columns:", ", ".join(f"{c['name']} [{c['unit'] or '-'}]" for c in manifest["columns"]))

# %%
table = pd.read_parquet(OUT)  # the whole folder, read by pandas (pyarrow) alone
print(f"pandas.read_parquet: {len(table)} rows, columns:", ", ".join(table.columns))
first = {name: table[name].to_numpy()[1000:1003] for name in ("index", "status", "t_end", "s")}
for name, values in first.items():
    print(f"  {name:7s}", values)

data = mc.load_campaign(OUT)
print(
    "load_campaign rows 1000..1002 give the same:",
    all(np.array_equal(data.columns[k][1000:1003], v) for k, v in first.items()),
)

# %% [markdown]
# ## 4. Statistics
#
# Every sample ends with a status: it reached the event, or it diverged, never deployed
# before $t_\mathrm{final}$, started past the event, or had invalid parameters. Only the
# samples that deployed are outcomes of the experiment; the others are counted, never
# averaged. `campaign_summary` gives the counts, per-column statistics and percentiles, and
# the footprint ellipses of the two columns the spec names (downrange $s$ and speed $V$ at
# deployment).

# %%
summary = mc.campaign_summary(data, footprint=("s", "V"))
print(summary.format_text())

# %% [markdown]
# ### The footprint ellipses, and why $k\sigma$ is the wrong radius in 2-D
#
# For a 1-D normal, $\pm k\sigma$ holds $p_k = \operatorname{erf}(k/\sqrt2)$ of the
# probability. For a 2-D normal $\mathbf{z} \sim \mathcal{N}(\boldsymbol\mu, \Sigma)$ the
# curves of equal density are the ellipses of constant Mahalanobis distance
# $d^2 = (\mathbf{z} - \boldsymbol\mu)^T\Sigma^{-1}(\mathbf{z} - \boldsymbol\mu)$. Whitening,
# $\mathbf{w} = \Sigma^{-1/2}(\mathbf{z} - \boldsymbol\mu) \sim \mathcal{N}(0, I)$, turns
# them into circles $|\mathbf{w}| = d$, and $d$ has the Rayleigh density
# $d\,e^{-d^2/2}$, so
#
# $$P(d \le r) = \int_0^r \rho\, e^{-\rho^2/2}\, d\rho = 1 - e^{-r^2/2},$$
#
# the $\chi^2$ distribution with two degrees of freedom. The ellipse that holds $p_k$, the
# same probability as the 1-D $\pm k\sigma$ interval, has radius
#
# $$r_k^2 = -2 \ln(1 - p_k),$$
#
# not $r = k$: the naive ellipse of radius $k$ holds only $1 - e^{-k^2/2}$. symdyn's
# "$k\sigma$" footprint ellipses are the $\chi^2$ ones. The table compares, for the sample
# mean and covariance of the footprint, the probability each ellipse holds for a 2-D normal
# with the fraction of the campaign's samples that fall inside it.

# %%
ok = data.status == 0
xy = np.column_stack([data.columns["s"][ok], data.columns["V"][ok]])
ellipses = summary.footprint
print(
    f"{'k':>2s} {'p_k 1-D':>8s} {'r_k':>6s} {'chi2 ellipse: normal':>21s} {'samples':>8s}   "
    f"{'radius k: normal':>17s} {'samples':>8s}"
)
for e in ellipses:
    k = e.sigma
    naive = 1 - np.exp(-(k**2) / 2)
    inside = e.contains(xy).mean()
    inside_naive = (e.mahalanobis2(xy) <= k**2).mean()
    p_k = mc.sigma_probability(k)
    assert np.isclose(e.radius, mc.ellipse_scale(p_k))
    print(
        f"{k:2g} {100 * p_k:7.2f}% {e.radius:6.3f} {100 * e.probability:20.2f}% "
        f"{100 * inside:7.1f}%   {100 * naive:16.2f}% {100 * inside_naive:7.1f}%"
    )

# %%
fig, ax = plt.subplots(figsize=(8, 5.5))
mc.plot_footprint(
    xy / [1e3, 1],
    mc.footprint_ellipses(xy / [1e3, 1]),
    labels=("downrange at deployment s [km]", "speed at deployment V [m/s]"),
    title=f"Deployment footprint of {len(xy)} dispersed entries: one Gaussian fit",
    ax=ax,
)
plt.show()

# %% [markdown]
# ### Three bank angles, three clusters
#
# The bank angle is not a continuous dispersion but a discrete choice of three values, and
# it dominates the downrange: the footprint is a *mixture* of three clusters, one per bank
# angle. A single Gaussian ellipse describes such a mixture poorly. Its centre, the overall
# mean, need not lie where samples are; its covariance adds the spread *between* the clusters
# to the spread within them (the law of total variance,
# $\operatorname{Var}s = \mathbb{E}[\operatorname{Var}(s\mid\sigma)] +
# \operatorname{Var}(\mathbb{E}[s\mid\sigma])$), so the ellipse covers empty space
# between the clusters, and its tails, sized for a normal, do not match the mixture's. Fitted
# per bank angle instead, each cluster gets its own ellipses, which follow the samples
# (though the steepest cluster, at the largest bank angle, is still skewed in $V$):

# %%
sigma_col = data.columns["inputs.sigma"][ok]
groups = [(bank, sigma_col == bank) for bank in banks]
per_bank = []
fig, ax = plt.subplots(figsize=(8, 5.5))
print(
    f"{'bank':>5s} {'samples':>8s} {'mean s':>9s} {'std s':>8s} {'mean V':>8s} {'std V':>7s}"
    "   inside 1/2/3 sigma ellipses"
)
for j, (bank, sel) in enumerate(groups):
    pts = xy[sel]
    own = mc.footprint_ellipses(pts)
    per_bank.append(own)
    ax.scatter(
        pts[:, 0] / 1e3,
        pts[:, 1],
        s=4,
        alpha=0.3,
        color=f"C{j}",
        linewidths=0,
        label=f"$\\sigma$ = {np.degrees(bank):.0f}° ({sel.sum()} samples)",
    )
    for e, ls in zip(own, ["-", "--", ":"]):
        ring = e.points()
        ax.plot(ring[:, 0] / 1e3, ring[:, 1], color=f"C{j}", ls=ls, lw=1.2)
    inside = " / ".join(f"{100 * e.contains(pts).mean():.1f}%" for e in own)
    print(
        f"{np.degrees(bank):4.0f}° {sel.sum():8d} {pts[:, 0].mean() / 1e3:7.1f}km "
        f"{pts[:, 0].std(ddof=1) / 1e3:6.2f}km {pts[:, 1].mean():8.1f} {pts[:, 1].std(ddof=1):7.1f}"
        f"   {inside}"
    )
print("nominal for a 2-D normal:", " / ".join(f"{100 * e.probability:.1f}%" for e in ellipses))
for e, ls in zip(ellipses, ["-", "--", ":"]):
    ring = e.points()
    ax.plot(
        ring[:, 0] / 1e3,
        ring[:, 1],
        color="k",
        ls=ls,
        lw=1.0,
        label=f"single Gaussian fit, {e.sigma:g}σ",
    )
ax.set_xlabel("downrange at deployment s [km]")
ax.set_ylabel("speed at deployment V [m/s]")
ax.set_title("Footprint per bank angle: 1σ (solid), 2σ (dashed), 3σ (dotted) ellipses")
ax.grid(True, alpha=0.3)
ax.legend(fontsize="small")
plt.show()

s_ok = data.columns["s"][ok]
weights = np.array([sel.mean() for _, sel in groups])
group_means = np.array([s_ok[sel].mean() for _, sel in groups])
group_vars = np.array([s_ok[sel].var() for _, sel in groups])
within, between = weights @ group_vars, weights @ (group_means - s_ok.mean()) ** 2
print(
    f"variance of downrange: {100 * between / s_ok.var():.1f}% between the bank angles, "
    f"{100 * within / s_ok.var():.1f}% within them"
)

# Area fractions do not depend on the axes' units: any scaling of s or V scales all areas alike.
e2 = ellipses[1]
lo, hi = e2.center - e2.half_widths, e2.center + e2.half_widths
mesh = np.meshgrid(np.linspace(lo[0], hi[0], 400), np.linspace(lo[1], hi[1], 400))
cells = np.column_stack([m.ravel() for m in mesh])
cells = cells[e2.contains(cells)]
covered = np.zeros(len(cells), dtype=bool)
for own in per_bank:
    covered |= own[2].contains(cells)
print(
    f"{100 * (1 - covered.mean()):.0f}% of the area of the single fit's 2-sigma ellipse lies "
    "outside all three per-bank 3-sigma ellipses"
)

# %% [markdown]
# Almost all of the downrange variance is the choice of bank angle. The single fit's
# coverage can look acceptable at one level and be off at another (compare the fractions in
# the tables above), and the coverage alone hides that a large part of its area, between the
# clusters, holds hardly any entries: a "$2\sigma$ ellipse" drawn from it would claim a
# target area that almost no entry reaches. For a discrete dispersion like this, report
# the footprint per mode (or fit a mixture of normals). A guided entry, which modulates the
# bank angle to null its range error, does not have this problem: its footprint is one
# cluster.
#
# The histograms of the end state show the three modes clearly in the deployment time and
# the downrange; in $V$ and $\gamma$ they overlap into broad, skewed distributions (the
# altitude is $h_\mathrm{deploy}$ for every sample, by construction, and is left out):

# %%
axes = mc.plot_histograms(
    data.columns, ["t_end", "V", "gamma", "s"], units=data.units, status=data.status
)
axes[0].figure.suptitle(f"End state at parachute deployment, {N} samples")
plt.show()

# %% [markdown]
# ## 5. Sensitivities: what moves the deployment point?
#
# Each panel plots the downrange at deployment against one dispersed quantity, coloured by
# bank angle. Across the whole campaign the bank angle hides everything else, so the table
# gives the correlation coefficient both over all samples and within each bank angle, and the
# within-bank linear sensitivity: the least-squares fit
# $s \approx s_0 + \sum_q b_q\,(q - \bar q)/\sigma_q$ on all dispersed quantities at once,
# whose coefficient $b_q$ is the downrange shift per standard deviation of $q$, and whose
# $R^2$ says how much of the within-bank spread is linear in the dispersions.

# %%
QUANTITIES = {
    "x0.gamma": ("entry flight-path angle $\\gamma_0$ [deg]", np.degrees),
    "params.beta": ("ballistic coefficient $\\beta$ [kg/m$^2$]", None),
    "params.LD": ("lift-to-drag ratio L/D [-]", None),
    "params.k_rho": ("density scale factor $k_\\rho$ [-]", None),
}
fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharey=True)
for ax, (name, (label, convert)) in zip(axes.ravel(), QUANTITIES.items()):
    values = data.columns[name][ok]
    for j, (bank, sel) in enumerate(groups):
        shown = values[sel] if convert is None else convert(values[sel])
        ax.scatter(
            shown,
            s_ok[sel] / 1e3,
            s=3,
            alpha=0.4,
            color=f"C{j}",
            label=f"$\\sigma$ = {np.degrees(bank):.0f}°",
        )
    ax.set_xlabel(label)
    ax.set_ylabel("downrange at deployment s [km]")
    ax.set_title(f"s against {name}: correlation {np.corrcoef(values, s_ok)[0, 1]:+.2f} overall")
    ax.grid(True, alpha=0.3)
axes[0, 0].legend(fontsize="small", markerscale=4)
fig.suptitle("Downrange at deployment against each dispersed quantity")
fig.tight_layout()
plt.show()

# %%
dispersed = [c for c in data.columns if c.startswith(("x0.", "params."))]
fits = []
for _, sel in groups:
    Q = np.column_stack([data.columns[c][ok][sel] for c in dispersed])
    A = np.column_stack([np.ones(sel.sum()), (Q - Q.mean(axis=0)) / Q.std(axis=0, ddof=1)])
    coef, *_ = np.linalg.lstsq(A, s_ok[sel], rcond=None)
    r2 = 1 - (s_ok[sel] - A @ coef).var() / s_ok[sel].var()
    fits.append((coef[1:], r2))
print(f"{'':14s} {'all':>6s}" + "".join(f"   {np.degrees(b):5.0f}° bank    " for b in banks))
print(f"{'quantity':14s} {'corr':>6s}" + "   corr  b_q [km]" * len(banks))
for k, name in enumerate(dispersed):
    row = f"{name:14s} {np.corrcoef(data.columns[name][ok], s_ok)[0, 1]:+6.2f}"
    for (_, sel), (b, _) in zip(groups, fits):
        r = np.corrcoef(data.columns[name][ok][sel], s_ok[sel])[0, 1]
        row += f"  {r:+5.2f}  {b[k] / 1e3:+7.2f} "
    print(row)
print(f"{'R^2 of the fit':14s} {'':6s}" + "".join(f"  {r2:14.3f} " for _, r2 in fits))

# %% [markdown]
# Within a bank angle the lift-to-drag ratio moves the deployment point most; next come the
# entry flight-path angle, where a steeper entry (more negative $\gamma_0$) comes down
# shorter, and, at the lower bank angles, the density: a denser atmosphere decelerates the
# capsule earlier and shortens the flight. The ballistic coefficient and the entry speed, at
# their small dispersions, hardly matter. The spread within a bank angle also shrinks as the
# bank angle grows: with less lift in the vertical plane, the lift's uncertainty matters
# less. The high $R^2$ says that within one bank angle the footprint is close to
# linear in the dispersions, which is why its per-bank ellipses fit well.
#
# ## 6. Convergence of the Monte-Carlo estimate
#
# The mean downrange of $N$ independent samples, $\bar s_N = \frac1N\sum_i s_i$, is itself a
# random variable with standard deviation
#
# $$\operatorname{SE}(\bar s_N) = \frac{\sigma_s}{\sqrt N},$$
#
# the standard error, estimated with the sample standard deviation. It falls as
# $N^{-1/2}$ whatever the number of dispersed quantities: that is what makes Monte-Carlo the
# method for many uncertain inputs, where a grid of $n$ values per quantity would need $n^d$
# runs for $d$ quantities. It also falls *only* as $N^{-1/2}$: each extra digit costs a
# hundred times the samples. From the campaign already run, the mean of the first $N$
# samples for growing $N$ (the samples are independent, so the first $N$ are a campaign of
# $N$):

# %%
d = len(spec.dispersion.targets)
print(f"{d} dispersed quantities: a grid of 10 values each would need {10**d:,} runs")
Ns = np.unique(np.geomspace(10, len(s_ok), 40).astype(int))
means = np.array([s_ok[:n].mean() for n in Ns])
se = np.array([s_ok[:n].std(ddof=1) / np.sqrt(n) for n in Ns])
slope, _ = np.polyfit(np.log(Ns), np.log(se), 1)
sigma_s = s_ok.std(ddof=1)
print(f"fitted slope of log SE against log N: {slope:.3f} (theory -0.5)")
print(
    f"standard error at N = {len(s_ok)}: {se[-1] / 1e3:.2f} km "
    f"(downrange std {sigma_s / 1e3:.1f} km)"
)
for target_se in (1e3, 100.0):
    needed = int(np.ceil((sigma_s / target_se) ** 2))
    print(f"samples for a standard error of {target_se / 1e3:g} km: {needed:,}")

fig, ax = plt.subplots(figsize=(7, 4.5))
ax.loglog(Ns, se / 1e3, "o-", ms=3, label="standard error $s_N / \\sqrt{N}$ (sample std)")
ax.loglog(
    Ns[:-1],
    np.abs(means[:-1] - s_ok.mean()) / 1e3,
    "x",
    ms=4,
    color="C1",
    label=f"$|\\bar s_N - \\bar s_{{{len(s_ok)}}}|$, the realised error",
)
ax.loglog(
    Ns,
    sigma_s / np.sqrt(Ns) / 1e3,
    "k--",
    lw=1,
    label=f"$\\sigma_s / \\sqrt{{N}}$, slope $-1/2$ (fit {slope:.2f})",
)
ax.set_xlabel("number of samples N [-]")
ax.set_ylabel("error of the mean downrange [km]")
ax.set_title("Monte-Carlo convergence of the mean downrange at deployment")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize="small")
plt.show()

# %% [markdown]
# The realised error scatters around the standard error, as an error should: some first-$N$
# means happen to be close, some far, and the line is its typical size, not a bound. (Near
# the full campaign it is measured against the campaign's own mean, which it increasingly
# contains, so there it shrinks faster than the truth would.) Tail quantities such as the
# 99th percentile or the probability of landing outside a target ellipse converge with the
# same $N^{-1/2}$ but a larger constant, which is why EDL campaigns run many thousands of
# samples.

# %%
workdir.cleanup()
