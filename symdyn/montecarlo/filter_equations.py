"""The navigation filter's equations in a closed-loop model (:mod:`symdyn.montecarlo.navigation`).

:func:`filter_equations` writes the continuous-time EKF (or its steady-state gain) of a model
as right-hand sides of new states, symbolically: the estimate's ``f(xh, u_known) + K (y -
h(xh))`` and the covariance's Riccati equation, with the model's exact Jacobians at the
estimate; for discrete updates, the prediction alone (``K = 0`` between readings, and no
``K Rc K'`` in ``P'``), the updates being :mod:`symdyn.montecarlo.filter_updates`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from ..errors import DispersionError, ModelError
from ..model.model import Model
from ..model.params import BoundParams
from ..model.process_noise import process_noise
from ..model.variables import Input, State

if TYPE_CHECKING:
    from .spec import Spec

__all__ = ["FilterEquations", "filter_equations"]


@dataclass(frozen=True)
class FilterEquations:
    """The filter's part of a closed-loop model: states, their right-hand sides, inputs."""

    states: list[State]
    rhs: list[sp.Expr]
    inputs: list[Input]
    start: dict[str, float]
    noise: dict[str, dict[str, object]] = field(default_factory=dict)
    updates: dict[str, int] | None = None


def _numeric(matrix: sp.Matrix, values: dict[sp.Symbol, float], what: str) -> np.ndarray:
    out = matrix.xreplace(values)
    if out.free_symbols:
        raise DispersionError(f"[navigation] {what} depends on {sorted(map(str, out.free_symbols))}"
                              " at the start point")  # fmt: skip
    return np.array(out.tolist(), dtype=float)


def _noise_density(model: Model, bound: BoundParams) -> tuple[list[sp.Symbol], np.ndarray]:
    """The inputs declaring a process noise and their ``Qc`` (none: an empty list)."""
    try:
        pn = process_noise(model, params=bound)
    except ModelError:
        return [], np.zeros((0, 0))
    return [model.symbol(name) for name in pn.inputs], np.asarray(pn.Qc, dtype=float)


def filter_equations(
    model: Model, spec: Spec, bound: BoundParams, errors: list[sp.Symbol],
    offsets: dict[sp.Symbol, sp.Expr], known: dict[sp.Symbol, sp.Expr], x_ref: np.ndarray,
    u_ref: np.ndarray,
) -> FilterEquations:  # fmt: skip
    """The estimation errors' and (EKF) the covariance's equations of ``spec.navigation``.

    ``errors`` are the error states (the estimate is the state plus its error), ``offsets``
    give the true inputs (the law plus its offsets), ``known`` the inputs the filter
    assumes; ``x_ref``, ``u_ref`` the start point. The error's rate is the estimate's,
    ``f(xh, u_known) + K (y - h(xh))``, less the truth's, ``f(x, u)``.
    """
    estimate = [x + e for x, e in zip(model.x, errors)]
    nav = spec.navigation
    assert nav is not None
    by_name = {m.name: m for m in model.measurements}
    readings = [by_name[name] for name in nav.measurements]
    values = {p.symbol: bound.values[p.name] for p in model.params}
    noise_in = [Input(f"v_{r.name}", r.unit, f"noise of reading {r.name}") for r in readings]
    truth = model.f.xreplace(offsets)
    sigma = np.array([float(sp.sympify(r.sigma).xreplace(values)) for r in readings])
    rates = np.array(nav.rates())
    Rc = sigma**2 / rates  # the readings' noise density
    x = sp.Matrix(model.x)
    to_estimate = {**dict(zip(model.x, estimate)), **known}
    h = sp.Matrix([sp.sympify(r.expr) for r in readings])
    y = sp.Matrix([h[i].xreplace(offsets) + noise_in[i].symbol for i in range(len(readings))])
    h_hat = h.xreplace(to_estimate)
    F = model.f.jacobian(x).xreplace(to_estimate)
    H = h.jacobian(x).xreplace(to_estimate)
    noisy, Qc = _noise_density(model, bound)
    G = model.f.jacobian(sp.Matrix(noisy)).xreplace(to_estimate) if noisy else sp.zeros(len(x), 0)
    GQG = G * sp.Matrix(Qc) * G.T if noisy else sp.zeros(len(x), len(x))
    Rinv = sp.diag(*[sp.Float(1.0 / r) for r in Rc])
    n = model.n_states
    names = model.state_names
    states = [State(e.name, s.unit, f"estimation error of {s.name} (estimate - truth)")
              for e, s in zip(errors, model.states)]  # fmt: skip
    start = {e.name: 0.0 for e in errors}
    variances = {name: dist.moments[1] for name, dist in spec.dispersion.x0.items()}
    point = {**dict(zip(model.x, x_ref)), **dict.fromkeys(errors, 0.0), **values,
             **{u: float(v) for u, v in zip(model.u, u_ref)}}  # fmt: skip
    F0, H0 = _numeric(F.xreplace(point), point, "F"), _numeric(H.xreplace(point), point, "H")
    Q0 = _numeric(GQG.xreplace(point), point, "G Qc G'")
    P0 = np.diag([float(variances.get(e.name, 0.0)) for e in errors])
    discrete = nav.updates == "discrete"
    if nav.filter == "steady":
        K = _steady_gain(F0, H0, Q0, Rc)
        _check_bandwidth(F0 - K @ H0, rates, "its steady gain")
        gain = sp.Matrix(K)
        rhs = list(model.f.xreplace(to_estimate) + gain * (y - h_hat) - truth)
        return FilterEquations(states, rhs, noise_in, start, _noise_sources(readings, Rc))
    if not discrete:
        _check_bandwidth(F0 - P0 @ H0.T / Rc @ H0, rates, "its initial covariance")
        try:
            _check_bandwidth(F0 - _steady_gain(F0, H0, Q0, Rc) @ H0, rates, "its steady state")
        except _NoSteadyGain:
            pass  # the EKF need not settle (a state no reading sees): its start is checked
    P = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            P[i, j] = P[j, i] = sp.Symbol(f"P_{i}_{j}")
            states.append(State(f"P_{i}_{j}", description=f"filter covariance of {names[i]}, "
                                f"{names[j]}"))  # fmt: skip
            start[f"P_{i}_{j}"] = float(variances.get(errors[i].name, 0.0)) if i == j else 0.0
    if discrete:  # the prediction; each reading's noise has variance sigma^2 at its update
        Pdot = F * P + P * F.T + GQG
        rhs = list(model.f.xreplace(to_estimate) - truth)
        rhs += [Pdot[i, j] for i in range(n) for j in range(i, n)]
        every = dict(zip(nav.measurements, nav.every(spec.dt)))
        return FilterEquations(states, rhs, noise_in, start,
                               _noise_sources(readings, sigma**2 * spec.dt), every)  # fmt: skip
    K = P * H.T * Rinv
    Pdot = F * P + P * F.T + GQG - K * sp.diag(*[sp.Float(r) for r in Rc]) * K.T
    rhs = list(model.f.xreplace(to_estimate) + K * (y - h_hat) - truth)
    rhs += [Pdot[i, j] for i in range(n) for j in range(i, n)]
    return FilterEquations(states, rhs, noise_in, start, _noise_sources(readings, Rc))


def _noise_sources(readings: list, Rc: np.ndarray) -> dict[str, dict[str, object]]:
    """The ``[noise]`` sources of the readings: white, of density ``Rc`` (for discrete
    updates ``sigma^2 dt``: held over a step, a draw of variance ``sigma^2``)."""
    return {f"{r.name}_noise": {"input": f"v_{r.name}", "process": "white", "psd": float(q)}
            for r, q in zip(readings, Rc)}  # fmt: skip


class _NoSteadyGain(DispersionError):
    """The filter's algebraic Riccati equation has no stabilising solution."""


def _check_bandwidth(error_dynamics: np.ndarray, rates: np.ndarray, where: str) -> None:
    """Refuse a filter whose error dynamics have a mode faster than its fastest reading."""
    fastest = float(np.max(np.abs(np.linalg.eigvals(error_dynamics)), initial=0.0))
    if fastest > rates.max():
        raise DispersionError(
            f"[navigation] the filter's fastest mode at {where}, |lambda| = {fastest:.4g} 1/s, "
            f"is faster than its readings come (at most {rates.max():g} Hz): a continuous "
            "filter does not stand for one that updates at that rate; give the accurate "
            "readings a higher rate, or start the filter less uncertain"
        )


def _steady_gain(F: np.ndarray, H: np.ndarray, Q: np.ndarray, Rc: np.ndarray) -> np.ndarray:
    """``K = P H' Rc^-1`` of the stabilising solution of ``F P + P F' + Q - P H' Rc^-1 H P =
    0`` (scipy's solve_continuous_are on the dual problem)."""
    from scipy.linalg import solve_continuous_are

    try:
        P = solve_continuous_are(F.T, H.T, Q, np.diag(Rc))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise _NoSteadyGain(f"[navigation] the steady filter has no stabilising gain at the "
                              f"start point ({exc}): the readings must see every mode that "
                              "is not stable (yaw without a heading reading is one); add a "
                              "reading, or use filter = \"ekf\"") from None  # fmt: skip
    return P @ H.T / Rc
