"""Linear covariance analysis (LinCov) of a campaign: its dispersion in one run, no samples.

:func:`lincov` propagates the mean and covariance of a spec's dispersions along its nominal
trajectory, to first order. The state is augmented with the dispersed parameters and the
dispersed constant inputs (constants: their rows of the transition are the identity), so
``z = [x, p_d, u_d]``, and each step of the campaign's integrator is linearised exactly:
the derivative of the RK4 step map itself, by the chain rule through its four stages with the
model's exact Jacobians (``df/dx``, ``df/du`` and, through the augmented model, ``df/dp``)
and, under ``[control]``, the feedback's ``du/dx = -K`` (0 for an input its bounds clip at
the nominal). So ``z_{k+1} - z*_{k+1} = Phi_k (z_k - z*_k)`` is the campaign's own discrete
map, linearised, and for a linear model with Gaussian dispersions the Monte-Carlo covariance
converges to LinCov's exactly; for a nonlinear one, to within the second-order terms of the
dispersions. The initial covariance is diagonal, each dispersed quantity's variance
(:attr:`~symdyn.montecarlo.distributions.AbstractDistribution.moments`); the mean starts at
the distributions' means, which the nominal (their medians) may differ from.

With a terminal event the covariance is mapped to where each sample meets it: at the
nominal's crossing ``t*`` (inside its step, by an RK4 step of the found length),
``dz* = (I - f g_z / (g_z f)) dz(t*)`` with the event function's exact gradient ``g_z`` and
``f`` there: the first-order footprint.

With ``[noise]`` (:mod:`symdyn.montecarlo.noise`) each source's value ``d`` joins ``z``: held
over the step (a constant of the RK4 step, entering through ``df/du``), then carried to the
next by its own exact recursion, ``d_k+1 = phi d_k + q w_k``: white noise ``(0, psd / dt)``,
Gauss-Markov ``(exp(-dt / tau), sigma^2 (1 - phi^2))``, random walk ``(1, psd dt)``, bias
``(1, 0)`` (``q^2`` the variance added), starting from the source's variance at step 0. So
``P_k+1 = T Phi P Phi' T' + Q``, the campaign's noise propagated to first order, exact for a
linear model.

With a filter's discrete updates (``[simulation] updates``, :mod:`symdyn.montecarlo.
filter_updates`) the step that ends at a reading is followed by the update map, ``Phi <- J
Phi`` with its exact Jacobian ``J`` (through the reading's noise, a white source held over
that step, and the dispersed parameters): the nominal's own covariance ``P`` jumps with it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import sympy as sp

from ..errors import CampaignError
from ..model.model import Model
from ..model.params import BoundParams
from ..model.variables import State
from ..numeric.numpy import NumpyRHS, numpy_rhs
from ..simulation.simulate import time_grid
from .closed_loop import closed_loop, needs_closed_loop
from .control import campaign_law
from .engines import LinearLaw
from .filter_updates import FilterUpdates, filter_updates
from .footprint import Ellipse
from .spec import Spec

__all__ = ["LinCov", "LinCovReport", "lincov"]


@dataclass(frozen=True, eq=False)
class LinCov:
    """The first-order mean and covariance of a campaign's state along its nominal.

    Attributes
    ----------
    state_names : tuple of str
    t : ndarray, shape (K + 1,)
        The grid, ``k dt``.
    nominal : ndarray, shape (K + 1, n)
        The nominal trajectory (every quantity at its median).
    mean : ndarray, shape (K + 1, n)
        The first-order mean: the nominal moved by the propagated offset of the means.
    cov : ndarray, shape (K + 1, n, n)
        The covariance of the state.
    t_event, t_std : float or None
        With a terminal event: the nominal's event time (``t[-1]``, the last row being the
        state at the event) and the event time's standard deviation.
    """

    state_names: tuple[str, ...]
    t: np.ndarray
    nominal: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    t_event: float | None = None
    t_std: float | None = None

    @property
    def std(self) -> np.ndarray:
        """The standard deviation of each state at each time, shape (K + 1, n)."""
        return np.sqrt(np.maximum(np.diagonal(self.cov, axis1=1, axis2=2), 0.0))

    def ellipses(
        self, names: tuple[str, str], sigmas: tuple[float, ...] = (1, 2, 3)
    ) -> tuple[Ellipse, ...]:
        """The k-sigma ellipses of two states at the end (the footprint LinCov predicts)."""
        j = [self.state_names.index(n) for n in names if n in self.state_names]
        if len(j) != 2:
            raise CampaignError(
                f"a LinCov footprint is of two states ({', '.join(self.state_names)}), not {names}"
            )
        cov = self.cov[-1][np.ix_(j, j)]
        return tuple(Ellipse.from_covariance(self.mean[-1, j], cov, k) for k in sigmas)

    def compared(
        self, end: np.ndarray | None = None, t_end: np.ndarray | None = None
    ) -> LinCovReport:
        """The end of the analysis, beside the end states ``end`` (N, n) of a campaign (and
        its event times ``t_end``)."""
        return LinCovReport(self, None if end is None else np.asarray(end, dtype=float),
                            None if t_end is None else np.asarray(t_end, dtype=float))  # fmt: skip


@dataclass(frozen=True, eq=False)
class LinCovReport:
    """LinCov's mean and spread at ``t_final``, and a campaign's beside them (what ``symdyn
    montecarlo lincov`` prints)."""

    lincov: LinCov
    end: np.ndarray | None = None
    t_end: np.ndarray | None = None

    def _rows(self) -> list[dict[str, Any]]:
        lc, rows = self.lincov, []
        for j, name in enumerate(lc.state_names):
            row: dict[str, Any] = {
                "state": name, "nominal": float(lc.nominal[-1, j]),
                "mean": float(lc.mean[-1, j]), "std": float(lc.std[-1, j]),
            }  # fmt: skip
            if self.end is not None:
                column = self.end[:, j][np.isfinite(self.end[:, j])]
                row["mc_mean"] = float(column.mean()) if column.size else float("nan")
                row["mc_std"] = float(column.std(ddof=1)) if column.size > 1 else float("nan")
            rows.append(row)
        return rows

    def _event_times(self) -> dict[str, Any] | None:
        lc = self.lincov
        if lc.t_event is None:
            return None
        out: dict[str, Any] = {"t_event": lc.t_event, "t_std": lc.t_std}
        if self.t_end is not None:
            times = self.t_end[np.isfinite(self.t_end)]
            out |= {"mc_mean": float(times.mean()), "mc_std": float(times.std(ddof=1))}
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``t``, ``states`` (one row each), ``cov`` at ``t``, ``event`` (the event
        time's nominal and std, or None), ``samples``."""
        return {"t": float(self.lincov.t[-1]), "states": self._rows(),
                "cov": self.lincov.cov[-1].tolist(), "event": self._event_times(),
                "samples": None if self.end is None else int(len(self.end))}  # fmt: skip

    def to_text(self) -> str:
        """A table: each state's nominal, first-order mean and std (and the campaign's)."""
        rows, t = self._rows(), float(self.lincov.t[-1])
        keys = ["nominal", "mean", "std"] + (["mc_mean", "mc_std"] if self.end is not None else [])
        head = f"linear covariance analysis at t = {t:g} s"
        event = self._event_times()
        if event is not None:
            head += f" (the nominal's event; its time's std {event['t_std']:.6g} s"
            if "mc_std" in event:
                head += f", the samples' {event['mc_std']:.6g} s"
            head += ")"
        if self.end is not None:
            head += f", beside the campaign's {len(self.end)} samples (mc_*)"
        width = max(len(r["state"]) for r in rows)
        lines = [head, "  " + "state".ljust(width) + "".join(f"{k:>14}" for k in keys)]
        lines += ["  " + r["state"].ljust(width) + "".join(f"{r[k]:>14.6g}" for k in keys)
                  for r in rows]  # fmt: skip
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class _Augmented:
    """The model with its dispersed parameters as constant states, and how ``z`` is cut."""

    model: Model
    rhs: NumpyRHS
    n: int
    params: tuple[int, ...]  # rows of the model's p that became states
    inputs: tuple[int, ...]  # the dispersed constant inputs
    p: np.ndarray  # the values of the parameters that stayed parameters
    noise: tuple[int, ...] = ()  # the input each noise source drives

    @property
    def tail(self) -> int:
        """Where the noise sources start in ``z``."""
        return self.n + len(self.params) + len(self.inputs)


def _augmented(model: Model, spec: Spec, bound: BoundParams) -> _Augmented:
    dispersed = [t.partition(".")[2] for t in spec.dispersion.targets if t.startswith("params.")]
    kept = tuple(p for p in model.params if p.name not in dispersed)
    states = (*model.states, *(State(name) for name in dispersed))
    inputs = tuple(replace(i, lower=None, upper=None, psd=None) for i in model.inputs)
    f = [*model.f, *([sp.Integer(0)] * len(dispersed))]
    aug = Model(f"{model.name}_lincov", states, inputs, kept, f)
    values = {p.name: bound.values[p.name] for p in kept}
    rhs = numpy_rhs(aug, values, check_singularities=False)
    columns = tuple(model.param_names.index(name) for name in dispersed)
    targets = [t.partition(".")[2] for t in spec.dispersion.targets if t.startswith("inputs.")]
    sources = () if spec.noise is None else spec.noise.sources
    return _Augmented(aug, rhs, model.n_states, columns,
                      tuple(model.input_names.index(n) for n in targets),
                      np.asarray(aug.bind(values).array, dtype=float),
                      tuple(model.input_names.index(s.input) for s in sources))  # fmt: skip


def _noise_transition(spec: Spec, aug: _Augmented, size: int) -> tuple[np.ndarray, np.ndarray]:
    """``(T, Q)``: the noise sources' step from ``d_k`` to ``d_k+1`` on ``z`` (identity
    elsewhere) and the variance it adds (see the module docstring)."""
    T, Q = np.eye(size), np.zeros((size, size))
    dt = spec.dt
    for s, source in enumerate(() if spec.noise is None else spec.noise.sources):
        row = aug.tail + s
        phi, c = source.recursion(dt)  # the step the campaign's paths take
        T[row, row], Q[row, row] = phi, c * c
    return T, Q


def lincov(model: Model, spec: Spec, params: BoundParams | None = None) -> LinCov:
    """The linear covariance analysis of ``spec`` on ``model`` (see the module docstring).

    Parameters
    ----------
    model : Model
    spec : Spec
        Its ``[control]``, if any, is designed at ``params``.
    params : BoundParams, optional
        The nominal parameters (the model's defaults when None).

    Returns
    -------
    LinCov
        On the grid up to ``t_final``, or up to the step in which the nominal meets the
        spec's terminal event, whose last row is then the state at the event (``t_event``
        and its standard deviation ``t_std`` set).

    Raises
    ------
    CampaignError
        A nominal trajectory that is not finite, or that does not meet the spec's event
        before ``t_final``.
    DispersionError
        A spec that does not fit the model.
    """
    if needs_closed_loop(spec):  # LinCov of the closed loop: the filter's error included
        values = dict(model.bind(params).values)
        model, spec = closed_loop(model, spec, model.bind(values))
        bound = model.bind(values)
    else:
        bound = model.bind(params)
    x0, u0 = spec.nominal(model, bound)
    law, u0 = campaign_law(model, spec.control, spec.noise, bound, u0)
    aug = _augmented(model, spec, bound)
    updates = filter_updates(model, spec.updates)
    z, mean0, var0 = _start(model, spec, bound, x0, u0, aug)
    T, Q = _noise_transition(spec, aug, len(z))
    event = None if spec.event is None else _event_of(model.event(spec.event), aug, len(z))
    _, n_steps = time_grid(spec.t_final, spec.dt)
    dt, n = spec.dt, model.n_states
    rows: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
    P, d = np.diag(var0), mean0 - z
    g0 = None if event is None else event.value(z, law, u0, 0.0, aug)
    for k in range(n_steps + 1):
        rows.append((k * dt, z[:n], d[:n], P[:n, :n]))
        if k == n_steps:
            break
        z_next, Phi = _step(aug, law, u0, z, k * dt, dt)
        if not np.isfinite(z_next).all():
            raise CampaignError(f"the nominal trajectory is not finite at t = {(k + 1) * dt}")
        if event is not None:
            g1 = event.value(z_next, law, u0, (k + 1) * dt, aug)
            if event.crossed(g0, g1):
                row, t_std = event.map(aug, law, u0, z, P, d, k * dt, dt)
                rows.append(row)
                return _result(model, rows, t_std)
            g0 = g1
        if updates is not None and updates.due(k + 1):
            z_next, Phi = _updated(updates, k + 1, aug, law, u0, z_next, Phi, bound.array)
        Phi = T @ Phi
        z, P, d = z_next, Phi @ P @ Phi.T + Q, Phi @ d
    if event is not None:
        raise CampaignError(f"the nominal trajectory does not meet event {spec.event!r} before "
                            f"t_final = {spec.t_final}: LinCov has no event to map to")  # fmt: skip
    return _result(model, rows, None)


def _updated(
    updates: FilterUpdates, k: int, aug: _Augmented, law: LinearLaw | None, u0: np.ndarray,
    z: np.ndarray, Phi: np.ndarray, p: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """``z`` after the filter's updates at grid point ``k``, and ``J Phi``: the update map's
    exact Jacobian on ``z`` (the step's inputs, the readings' noise among them, and the
    dispersed parameters, through ``z``) after the step's."""
    n, size = aug.n, len(z)
    u, du = _inputs(law, u0, z, aug, size)
    p = np.array(p, dtype=float)
    p[list(aug.params)] = z[n : n + len(aug.params)]
    x, Jx, Ju, Jp = updates.jump(k, z[:n], u, p)
    J = np.eye(size)
    J[:n, :n] = Jx
    J[:n] += Ju @ du
    for c, j in enumerate(aug.params):
        J[:n, n + c] += Jp[:, j]
    z = z.copy()
    z[:n] = x
    return z, J @ Phi


def _result(
    model: Model, rows: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]],
    t_std: float | None,
) -> LinCov:  # fmt: skip
    t = np.array([r[0] for r in rows])
    nominal = np.array([r[1] for r in rows])
    cov = np.array([r[3] for r in rows])
    cov = (cov + cov.transpose(0, 2, 1)) / 2
    return LinCov(model.state_names, t, nominal, nominal + np.array([r[2] for r in rows]), cov,
                  None if t_std is None else float(t[-1]), t_std)  # fmt: skip


@dataclass(frozen=True, eq=False)
class _EventMap:
    """A terminal event on the augmented state: its value, its exact gradient, the map."""

    lowered: Any
    value_block: Any
    gradient_block: Any
    direction: int
    size: int

    def _point(self, block: Any, z: np.ndarray, u: np.ndarray, t: float, aug: _Augmented
               ) -> list[float]:  # fmt: skip
        values = [t, *z[: aug.n + len(aug.params)], *u, *aug.p]
        return self.lowered.point(block, "txup", values)

    def value(
        self, z: np.ndarray, law: LinearLaw | None, u0: np.ndarray, t: float, aug: _Augmented
    ) -> float:
        """``g`` at ``z``, its input the law's (or the constant one)."""
        u, _ = _inputs(law, u0, z, aug, self.size)
        return self._point(self.value_block, z, u, t, aug)[0]

    def crossed(self, g0: float | None, g1: float) -> bool:
        """Whether ``g`` went from ``g0`` to ``g1`` across zero in the event's direction."""
        if g0 is None:
            return False
        falling, rising = g0 > 0.0 >= g1, g0 < 0.0 <= g1
        return (
            falling if self.direction < 0 else rising if self.direction > 0 else (falling or rising)
        )

    def map(
        self, aug: _Augmented, law: LinearLaw | None, u0: np.ndarray, z: np.ndarray,
        P: np.ndarray, d: np.ndarray, t: float, dt: float,
    ) -> tuple[tuple[float, np.ndarray, np.ndarray, np.ndarray], float]:  # fmt: skip
        """The row at the event inside the step from ``(t, z)``, and the event time's std.

        The crossing is where ``g`` of an RK4 step of size ``tau`` from ``z`` vanishes; there
        ``dz* = (I - f g_z / (g_z f)) dz(t*)``: the state where each sample meets the event,
        to first order, and ``dt* = -g_z dz / (g_z f)``.
        """
        from scipy.optimize import brentq

        def g_after(tau: float) -> float:
            return self.value(_step(aug, law, u0, z, t, tau)[0], law, u0, t + tau, aug)

        tau = float(brentq(g_after, 0.0, dt, xtol=1e-12 * dt, rtol=4 * np.finfo(float).eps))
        z_star, Phi = (z, np.eye(len(z))) if tau == 0.0 else _step(aug, law, u0, z, t, tau)
        P_star, d_star = Phi @ P @ Phi.T, Phi @ d
        u, du = _inputs(law, u0, z_star, aug, self.size)
        gradient = np.array(self._point(self.gradient_block, z_star, u, t + tau, aug))
        k = aug.n + len(aug.params)
        g_z = np.zeros(self.size)
        g_z[:k] = gradient[:k]
        g_z += gradient[k:] @ du
        f = np.zeros(self.size)
        f[:k] = aug.rhs(t + tau, z_star[:k], u)
        rate = float(g_z @ f)
        if rate == 0.0:
            raise CampaignError(f"the nominal meets the event tangentially at t = {t + tau}: "
                                "its time is not a smooth function of the dispersions")  # fmt: skip
        M = np.eye(self.size) - np.outer(f, g_z) / rate
        P_event, n = M @ P_star @ M.T, aug.n
        t_std = float(np.sqrt(max(g_z @ P_star @ g_z, 0.0)) / abs(rate))
        return (t + tau, z_star[:n], (M @ d_star)[:n], P_event[:n, :n]), t_std


def _event_of(event: Any, aug: _Augmented, size: int) -> _EventMap:
    """The event's value and exact gradient over ``[z_x, z_p, u]`` on the augmented model."""
    from ..model.lowering import lower

    model = aug.model
    names = model.namespace
    expr = sp.sympify(event.expr)
    expr = expr.xreplace({s: names[s.name] for s in expr.free_symbols if s.name in names})
    lowered = lower(model)
    wrt = sp.Matrix([*model.x, *model.u])
    value = lowered.expression("lincov event", sp.Matrix([expr]))
    gradient = lowered.expression("lincov event gradient", sp.Matrix([expr]).jacobian(wrt))
    return _EventMap(lowered, value, gradient, int(event.direction), size)


def _start(
    model: Model, spec: Spec, bound: BoundParams, x0: np.ndarray, u0: np.ndarray,
    aug: _Augmented,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The nominal ``z0``, the mean of ``z0`` and its variances (diagonal)."""
    noise = () if spec.noise is None else spec.noise.sources
    z = np.concatenate([x0, bound.array[list(aug.params)], u0[list(aug.inputs)],
                        np.zeros(len(noise))])  # fmt: skip
    mean, var = z.copy(), np.zeros_like(z)
    for s, source in enumerate(noise):
        var[aug.tail + s] = float(source.variance(0, spec.dt))
    where = {**{f"x0.{s}": i for i, s in enumerate(model.state_names)},
             **{f"params.{model.param_names[j]}": aug.n + k for k, j in enumerate(aug.params)},
             **{f"inputs.{model.input_names[j]}": aug.n + len(aug.params) + k
                for k, j in enumerate(aug.inputs)}}  # fmt: skip
    for target, dist in spec.dispersion.items():
        mean[where[target]], var[where[target]] = dist.moments
    return z, mean, var


def _step(
    aug: _Augmented, law: LinearLaw | None, u0: np.ndarray, z: np.ndarray, t: float, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """One RK4 step of the augmented state and its exact derivative ``Phi`` (the chain rule
    through the stages: ``J_i = (f_z + f_u du/dz) dz_i/dz``)."""
    size, n, q = len(z), aug.n, len(aug.params)
    identity = np.eye(size)

    def stage(zi: np.ndarray, ti: float) -> tuple[np.ndarray, np.ndarray]:
        u, du = _inputs(law, u0, zi, aug, size)
        xa = zi[: n + q]
        f = np.concatenate([aug.rhs(ti, xa, u), np.zeros(size - n - q)])
        G = np.zeros((size, size))
        G[: n + q, : n + q] = aug.rhs.jacobian_x(ti, xa, u)
        G[: n + q] += aug.rhs.jacobian_u(ti, xa, u) @ du
        return f, G

    k1, G1 = stage(z, t)
    J1 = G1
    k2, G2 = stage(z + h / 2 * k1, t + h / 2)
    J2 = G2 @ (identity + h / 2 * J1)
    k3, G3 = stage(z + h / 2 * k2, t + h / 2)
    J3 = G3 @ (identity + h / 2 * J2)
    k4, G4 = stage(z + h * k3, t + h)
    J4 = G4 @ (identity + h * J3)
    z_next = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z_next, identity + h / 6 * (J1 + 2 * J2 + 2 * J3 + J4)


def _inputs(
    law: LinearLaw | None, u0: np.ndarray, z: np.ndarray, aug: _Augmented, size: int
) -> tuple[np.ndarray, np.ndarray]:
    """The inputs at ``z`` and their derivative ``du/dz`` (m, size): ``u0`` (its dispersed
    entries from ``z``) plus the noise, through the law."""
    m, n = len(u0), aug.n
    du = np.zeros((m, size))
    u = u0.copy()
    base = n + len(aug.params)
    for k, j in enumerate(aug.inputs):
        u[j] = z[base + k]
        du[j, base + k] = 1.0
    for s, j in enumerate(aug.noise):
        u[j] = u[j] + z[aug.tail + s]
        du[j, aug.tail + s] = 1.0
    if law is None:
        return u, du
    raw = u - law.K @ (z[:n] - law.x_ref)
    inside = (raw >= law.lower) & (raw <= law.upper)
    du[:, :n] = -law.K
    du *= inside[:, None]
    return np.clip(raw, law.lower, law.upper), du
