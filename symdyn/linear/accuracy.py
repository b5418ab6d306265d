"""How far a linearisation can be trusted: error scaling and the validity envelope.

For every state and input direction ``d`` of an operating point, the remainder of the linear
model along ``d``,

    e(eps) = f(x0 + eps d) - (f0 + eps A d),     (inputs likewise with B)

is measured at perturbations of increasing size. Its max-norm scales as ``eps^k`` where ``k``
is the order of the first non-vanishing Taylor term along ``d``, obtained exactly from the
symbolic model (``k = 2`` unless the second derivative vanishes, as for odd functions); the
fitted log-log slope must match it.

The **validity envelope** of a direction is the largest ``eps`` (either sign, within the input
bounds) up to which every component of the linear prediction stays within a relative error
``threshold`` of the nonlinear value, ``|f_i - f_lin,i| <= threshold |f_i|``. For the bicycle
driving straight this is where the small-angle approximations ``cos(theta) ~ 1`` and
``tan(delta) ~ delta`` are off by 1 %. Components that the linear model does not move at all
along ``d`` (zero offset and zero first-order change, e.g. the quadrotor's vertical
acceleration under a roll perturbation) cannot be judged relatively; they are listed as
*uncaptured* instead of making the envelope zero.

The report and its renderers live in :mod:`symdyn.linear.accuracy_report`, the comparison with
the committed golden files and its tolerances in :mod:`symdyn.linear.golden`; both are
re-exported here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from ..model.model import TIME, Model
from ..model.params import BoundParams
from ..numeric.numpy import numpy_rhs
from ..progress import progress_bar
from .accuracy_report import REFERENCE_EPS as REFERENCE_EPS
from .accuracy_report import AccuracyReport, DirectionAccuracy
from .accuracy_response import Responses
from .accuracy_sweep import Sweep, envelope
from .golden import ENVELOPE_RTOL as ENVELOPE_RTOL
from .golden import HEADROOM as HEADROOM
from .golden import REMAINDER_NOISE_ULPS, RESPONSE_NOISE, TOLERANCES, compare_to_golden
from .linearize import Linearization, linearize

__all__ = [
    "DirectionAccuracy",
    "AccuracyReport",
    "TOLERANCES",
    "linearization_accuracy",
    "compare_to_golden",
]

#: Perturbations at which the error scaling is fitted.
SLOPE_EPS: tuple[float, ...] = tuple(float(e) for e in np.logspace(-4, -2, 5))
#: Largest order of the Taylor remainder looked for (beyond it: exact along d).
MAX_ORDER = 5
#: Horizon (s) of the response comparison.
HORIZON = 1.0
#: Seconds before the progress bar appears (a quick report prints none).
PROGRESS_DELAY = 1.0


def _taylor_order(
    model: Model, lin: Linearization, index: int, kind: str, values: Mapping[str, float]
) -> int | None:
    eps = sp.Symbol("eps")
    subs: dict[sp.Symbol, Any] = {sp.Symbol(k): sp.Float(v) for k, v in values.items()}
    subs.update({s: sp.Float(v) for s, v in zip(model.x, lin.x0)})
    subs.update({s: sp.Float(v) for s, v in zip(model.u, lin.u0)})
    target = (model.x if kind == "state" else model.u)[index]
    subs[target] = subs[target] + eps
    subs[TIME] = sp.Float(lin.t0)
    g = sp.Matrix(model.f).xreplace(subs)
    scale = 1.0 + float(np.max(np.abs(lin.f0), initial=0.0))
    derivative = g
    for order in range(1, MAX_ORDER + 1):
        derivative = derivative.diff(eps)
        if order < 2:
            continue
        at0 = np.array([complex(e.xreplace({eps: 0}).evalf()) for e in derivative])
        if np.max(np.abs(at0)) > 1e-9 * scale:
            return order
    return None


def _remainder_noise(
    nonlinear: np.ndarray, lin: Linearization, index: int, kind: str, eps: float
) -> float:
    """The rounding noise floor of ``max |f(x0 + eps d) - (f0 + eps A d)|``."""
    column = lin.A[:, index] if kind == "state" else lin.B[:, index]
    size = (np.max(np.abs(nonlinear), initial=0.0) + np.max(np.abs(lin.f0), initial=0.0)
            + abs(eps) * np.max(np.abs(column), initial=0.0))  # fmt: skip
    return float(REMAINDER_NOISE_ULPS * np.finfo(float).eps * size)


def _response_noise(size: float, lin: Linearization) -> float:
    """The integration noise floor of a response gap with linear deviation ``size``."""
    return RESPONSE_NOISE * (1.0 + size + float(np.max(np.abs(lin.x0), initial=0.0)))


def linearization_accuracy(
    model: Model,
    at: str | None,
    *,
    x: Mapping[str, float] | None = None,
    u: Mapping[str, float] | None = None,
    threshold: float = 0.01,
    params: Mapping[str, Any] | BoundParams | None = None,
    directions: Sequence[str] | None = None,
    horizon: float = HORIZON,
    progress: bool | None = None,
) -> AccuracyReport:
    """Error scaling and validity envelope of the linearisation at an operating point.

    The model is evaluated at the perturbations of each direction in a few batched calls of
    its NumPy code (:mod:`symdyn.linear.accuracy_sweep`); the responses share the nominal one
    and the matrix exponentials (:mod:`symdyn.linear.accuracy_response`).

    Parameters
    ----------
    model : Model
    at : str or None
        Name of the operating point.
    x, u : mapping of name to value, optional
        State and input values setting or overriding ``at``'s (without ``at``, every state
        and input), as :func:`~symdyn.linear.linearize.linearize` takes them; the report's
        ``operating_point`` names them after ``at``.
    threshold : float
        Relative error per component that ends the envelope (0.01 is 1 %).
    params : mapping of str to float, or BoundParams, optional
        Parameter overrides, checked once (:meth:`symdyn.Model.bind`).
    directions : sequence of str, optional
        State and input names to examine; all by default.
    horizon : float
        Duration (s) of the response comparison.
    progress : bool, optional
        Show a progress bar over the directions once the report takes longer than
        :data:`PROGRESS_DELAY` seconds (:func:`symdyn.progress.progress_bar`); default: only
        where somebody watches (a terminal or a Jupyter kernel, not CI).

    Returns
    -------
    AccuracyReport

    Examples
    --------
    >>> from symdyn import load_model
    >>> report = linearization_accuracy(load_model("bicycle"), "straight")
    >>> round({d.name: d.envelope for d in report.directions}["theta"], 4)  # acos(1/1.01)
    0.1408
    """
    if not 0 < threshold < 1:
        raise ValueError(f"threshold must be between 0 and 1 (a relative error), got {threshold}")
    bound = model.bind(params)  # checked once: every evaluation below takes the bound values
    lin = linearize(model, at, x=x, u=u, params=bound, warn=False)
    wanted = list(model.state_names + model.input_names) if directions is None else directions
    unknown = [n for n in wanted if n not in model.state_names + model.input_names]
    if unknown:
        raise ValueError(f"unknown directions {unknown}; states and inputs are "
                         f"{list(model.state_names + model.input_names)}")  # fmt: skip
    rhs = numpy_rhs(model, bound)
    bounds = model.input_bounds(bound)
    responses = Responses(model, lin, rhs, bound, horizon)
    results = []
    for name in _progress(wanted, f"{model.name} envelope", progress):
        kind = "state" if name in model.state_names else "input"
        index = (model.state_names if kind == "state" else model.input_names).index(name)
        sweep = Sweep(model, lin, rhs, bound, index, kind, bounds)
        results.append(_direction(sweep, name, threshold, responses))
    # a point that moves (f0 != 0 beyond rounding) linearises a time-varying system
    equilibrium = bool(
        np.max(np.abs(lin.f0), initial=0.0) <= 1e-12 * (1.0 + np.max(np.abs(lin.x0), initial=0.0))
    )
    given = [f"{k}={float(v):.12g}" for k, v in {**(x or {}), **(u or {})}.items()]
    point = ", ".join(([at] if at else []) + given)  # e.g. "straight, theta=0.1"
    return AccuracyReport(model.name, point, threshold, dict(bound.values), tuple(results),
                          equilibrium)  # fmt: skip


def _progress(items: Sequence[str], desc: str, progress: bool | None) -> Iterable[str]:
    """``items``, with a bar (:func:`symdyn.progress.progress_bar`; ``None``: only where
    somebody watches) after :data:`PROGRESS_DELAY` seconds, removed when done."""
    if progress is False:
        return items

    def bar() -> Iterator[str]:
        with progress_bar(items, desc=desc, unit="direction", enabled=progress,
                          delay=PROGRESS_DELAY, leave=False) as shown:  # fmt: skip
            yield from shown

    return bar()


def _direction(
    sweep: Sweep, name: str, threshold: float, responses: Responses
) -> DirectionAccuracy:
    """The accuracy along one direction: Taylor order, error scaling, envelope, responses."""
    model, lin, index, kind = sweep.model, sweep.lin, sweep.index, sweep.kind
    order = _taylor_order(model, lin, index, kind, dict(sweep.params.values))
    at = sweep.evaluate(np.array((*SLOPE_EPS, REFERENCE_EPS)))
    for k in np.flatnonzero(at.singular | at.bad)[:1]:  # the scalar algorithm raised here
        x, u = sweep.points(at.eps[k : k + 1])
        sweep.raise_at(x[0], u[0])
    remainders = [float(r) for r in np.max(np.abs(at.nonlinear - at.linear), axis=1)]
    error_noise = _remainder_noise(at.nonlinear[-1], lin, index, kind, REFERENCE_EPS)
    slope = None
    if order is not None:
        slope = float(np.polyfit(np.log(SLOPE_EPS), np.log(remainders[:-1]), 1)[0])
    gaps = [responses.error(index, kind, eps) for eps in (*SLOPE_EPS, REFERENCE_EPS)]
    response_slope = None
    # exact when the gap at the largest perturbation is at the integration tolerance
    biggest, size = gaps[len(SLOPE_EPS) - 1]
    if biggest > _response_noise(size, lin):
        logs = np.log([g for g, _ in gaps[:-1]])
        response_slope = float(np.polyfit(np.log(SLOPE_EPS), logs, 1)[0])
    sides: list[float] = [1.0, -1.0]
    base = lin.x0[index] if kind == "state" else lin.u0[index]
    eps_max = 10.0 * (1.0 + abs(float(base)))
    if kind == "input":
        lower, upper = sweep.bounds
        room_up, room_down = upper[index] - base, base - lower[index]
        sides = [s for s, room in ((1.0, room_up), (-1.0, room_down)) if room > 0]
        eps_max = min(eps_max, *(r for r in (room_up, room_down) if r > 0))
    uncaptured: set[int]
    limit, where, uncaptured = (math.inf, None, set())
    if order is not None and sides:
        limit, where, uncaptured = envelope(sweep, threshold, sides, eps_max)
    return DirectionAccuracy(
        name,
        kind,
        order,
        slope,
        remainders[-1],
        limit,
        None if where is None else model.state_names[where],
        tuple(model.state_names[i] for i in sorted(uncaptured)),
        response_slope,
        gaps[-1][0],
        error_noise,
        _response_noise(gaps[-1][1], lin),
    )  # fmt: skip
