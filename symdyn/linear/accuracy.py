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
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from ..errors import SingularityError
from ..model.model import TIME, Model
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
#: Perturbation at which the error is recorded in the golden files.
REFERENCE_EPS = 1e-3
#: Largest order of the Taylor remainder looked for (beyond it: exact along d).
MAX_ORDER = 5
#: Horizon (s) of the response comparison.
HORIZON = 1.0
#: Rounding noise of one evaluation of the remainder, in units of the unit roundoff times the
#: size of what it is computed from (``|f(x0 + eps d)| + |f0| + eps |A d|``): f is a short
#: expression (tens of operations), so 64 ulps bounds a different libm's or compiler's result.
REMAINDER_NOISE_ULPS = 64.0
#: Relative size below which a response gap is integration noise: DOP853 runs at rtol = 1e-12,
#: and the gap is the difference of two such solutions over the horizon, so 1e-9 of the size of
#: the state and of the deviation leaves three orders of magnitude for error growth.
RESPONSE_NOISE = 1e-9
#: A result is no worse than golden while ``value <= HEADROOM * golden + noise floor``: a real
#: regression (a wrong sign, a dropped term) changes these errors by orders of magnitude; a
#: different CPU, libm or BLAS changes them by a few ulps, or by their noise floor where the
#: error *is* noise (the remainder of a direction along which the model is linear).
HEADROOM = 2.0
#: The envelope is a bisection, to 60 halvings, of a smooth relative error against the
#: threshold; rounding moves it by ~1e-13 relative, so 1e-6 leaves ample room for other libms.
ENVELOPE_RTOL = 1e-6


@dataclass(frozen=True)
class DirectionAccuracy:
    """Accuracy of a linearisation along one state or input direction.

    Attributes
    ----------
    name : str
        The state or input perturbed.
    kind : {"state", "input"}
    expected_order : int or None
        Order of the first non-vanishing Taylor term of the remainder along the direction, from
        the exact model; ``None`` if the model is linear along it (no remainder).
    slope : float or None
        Fitted log-log slope of the remainder over ``SLOPE_EPS``; ``None`` when exact.
    error_at_reference : float
        Max-norm of the remainder at ``eps = REFERENCE_EPS``.
    envelope : float
        Validity envelope (``inf`` when the linear model is exact along the direction or stays
        within the threshold up to the largest perturbation tried).
    limiting : str or None
        Component whose relative error ends the envelope.
    uncaptured : tuple of str
        Components the linear model does not move along the direction but the model does.
    response_slope : float or None
        Fitted log-log slope of the response error (below); ``None`` when the linear response
        is exact to the integration tolerance.
    response_error : float
        Max over the horizon of ``|x_nonlinear(t) - x_linear(t)|`` after a perturbation of
        ``REFERENCE_EPS`` (initial state, or a constant input step), where coupling between
        directions shows (a thrust step tilts the body, which then bends the thrust).
    error_noise : float
        Rounding noise floor of ``error_at_reference`` (:data:`REMAINDER_NOISE_ULPS`).
    response_noise : float
        Integration noise floor of ``response_error`` (:data:`RESPONSE_NOISE`); a response
        whose gap stays below it is exact (``response_slope`` is None).
    """

    name: str
    kind: str
    expected_order: int | None
    slope: float | None
    error_at_reference: float
    envelope: float
    limiting: str | None
    uncaptured: tuple[str, ...]
    response_slope: float | None
    response_error: float
    error_noise: float = 0.0
    response_noise: float = 0.0


@dataclass(frozen=True)
class AccuracyReport:
    """Linearisation accuracy of a model at one operating point, per direction.

    ``equilibrium`` says whether ``f = 0`` there. At an equilibrium the response error is
    second order in the perturbation (checked by :func:`compare_to_golden`); at a point the
    model moves away from (the entry interface of ``mars_entry``), the linearisation is only
    the first term of a time-varying one and its response error need not be: there only the
    remainder's Taylor order is demanded.
    """

    model: str
    operating_point: str
    threshold: float
    params: Mapping[str, float]
    directions: tuple[DirectionAccuracy, ...]
    equilibrium: bool = True

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``inf`` as ``None``)."""

        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, tuple):
                return list(value)
            return value

        return {
            "model": self.model,
            "operating_point": self.operating_point,
            "threshold": self.threshold,
            "params": dict(self.params),
            "reference_eps": REFERENCE_EPS,
            "equilibrium": self.equilibrium,
            "tolerances": TOLERANCES,
            "directions": [{k: clean(v) for k, v in asdict(d).items()} for d in self.directions],
        }

    def table(self) -> str:
        """A plain-text table: one line per direction."""
        header = ("direction", "order", "slope", f"error@{REFERENCE_EPS:g}", "response slope",
                  "response error", "envelope", "limited by", "uncaptured")  # fmt: skip
        rows = [header]
        for d in self.directions:
            rows.append((
                f"{d.kind} {d.name}",
                "exact" if d.expected_order is None else str(d.expected_order),
                "-" if d.slope is None else f"{d.slope:.3f}",
                f"{d.error_at_reference:.3e}",
                "exact" if d.response_slope is None else f"{d.response_slope:.3f}",
                f"{d.response_error:.3e}",
                "inf" if math.isinf(d.envelope) else f"{d.envelope:.6g}",
                d.limiting or "-",
                ", ".join(d.uncaptured) or "-",
            ))  # fmt: skip
        widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
        lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
        lines.insert(1, "  ".join("-" * w for w in widths))
        title = (
            f"{self.model} at {self.operating_point}: linearisation accuracy "
            f"(envelope: relative error <= {self.threshold:g} per component)"
        )
        return "\n".join([title, *lines]) + "\n"


#: How :func:`compare_to_golden` compares each field, and why (written into the golden files).
TOLERANCES: Mapping[str, str] = {
    "expected_order": "equal (exact: from the symbolic model's Taylor series)",
    "slope": "within 0.2 of expected_order (a fitted log-log exponent)",
    "error_at_reference": (
        f"at most {HEADROOM:g} x golden + error_noise, the larger of the report's and the golden "
        f"file's (error_noise: {REMAINDER_NOISE_ULPS:g} ulps of |f(x0 + eps d)| + |f0| + "
        "eps |A d|, the rounding of one evaluation of f)"
    ),
    "response_error": (
        f"at most {HEADROOM:g} x golden + response_noise, the larger of the two (response_noise: "
        f"{RESPONSE_NOISE:g} x (1 + |x0| + |deviation|), the integration noise of DOP853 at "
        "rtol 1e-12); a response below it is exact (response_slope null) in both"
    ),
    "response_slope": "within 0.2 of 2 at an equilibrium (second order in the perturbation)",
    "envelope": (
        f"at least golden x (1 - {ENVELOPE_RTOL:g}) (a bisection of a smooth relative error; "
        "rounding moves it by ~1e-13 relative)"
    ),
}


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


def _remainder(model, lin, index, kind, eps, params) -> np.ndarray:
    x, u = lin.x0.copy(), lin.u0.copy()
    if kind == "state":
        x[index] += eps
        linear = lin.f0 + eps * lin.A[:, index]
    else:
        u[index] += eps
        linear = lin.f0 + eps * lin.B[:, index]
    return model.evaluate(x, u, params, t=lin.t0), linear


def _remainder_noise(nonlinear: np.ndarray, lin: Linearization, index, kind, eps) -> float:
    """The rounding noise floor of ``max |f(x0 + eps d) - (f0 + eps A d)|``."""
    column = lin.A[:, index] if kind == "state" else lin.B[:, index]
    size = (np.max(np.abs(nonlinear), initial=0.0) + np.max(np.abs(lin.f0), initial=0.0)
            + abs(eps) * np.max(np.abs(column), initial=0.0))  # fmt: skip
    return float(REMAINDER_NOISE_ULPS * np.finfo(float).eps * size)


def _response_noise(size: float, lin: Linearization) -> float:
    """The integration noise floor of a response gap with linear deviation ``size``."""
    return RESPONSE_NOISE * (1.0 + size + float(np.max(np.abs(lin.x0), initial=0.0)))


def _relative_error(model, lin, index, kind, eps, params, judged) -> tuple[float, int | None]:
    try:
        nonlinear, linear = _remainder(model, lin, index, kind, eps, params)
    except SingularityError:
        return math.inf, None
    worst, where = 0.0, None
    for i in np.flatnonzero(judged):
        err = abs(nonlinear[i] - linear[i])
        ref = abs(nonlinear[i])
        rel = err / ref if ref > 0 else (0.0 if err == 0 else math.inf)
        if rel > worst:
            worst, where = rel, int(i)
    return worst, where


def _envelope(model, lin, index, kind, params, threshold, sides, eps_max):
    column = lin.A[:, index] if kind == "state" else lin.B[:, index]
    moves = (column != 0) | (lin.f0 != 0)
    grid = np.geomspace(1e-6, eps_max, 80)
    uncaptured: set[int] = set()
    for eps in grid[::8]:
        for sign in sides:
            try:
                nonlinear, _ = _remainder(model, lin, index, kind, sign * eps, params)
            except SingularityError:
                continue
            uncaptured |= {int(i) for i in np.flatnonzero(~moves & (nonlinear != 0))}

    def rel(eps: float) -> tuple[float, int | None]:
        worst: tuple[float, int | None] = (0.0, None)
        for sign in sides:
            value = _relative_error(model, lin, index, kind, sign * eps, params, moves)
            worst = max(worst, value, key=lambda v: v[0])
        return worst

    previous = 0.0
    for eps in grid:
        value, where = rel(eps)
        if value > threshold:
            lo, hi = previous, eps
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if rel(mid)[0] > threshold:
                    hi = mid
                else:
                    lo = mid
            return float(lo), where, uncaptured
        previous = eps
    return math.inf, None, uncaptured


def _response_error(model, lin, index, kind, eps, params, horizon) -> tuple[float, float]:
    """Max-norm gap between nonlinear and linear responses, and the linear deviation's size.

    Each response is taken relative to its own unperturbed response from the operating point,
    so that away from an equilibrium the curvature of the nominal trajectory itself (which the
    affine model does not follow beyond first order) is not counted as a linearisation error;
    at an equilibrium both nominal responses stay at the point and this is the plain gap.
    """
    n = len(lin.x0)
    dx0 = np.zeros(n)
    du = np.zeros(len(lin.u0))
    (dx0 if kind == "state" else du)[index] = eps
    times = np.linspace(0.0, horizon, 21)

    def nonlinear(x0: np.ndarray, u: np.ndarray) -> Any:
        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            return model.evaluate(x, u, params, t=lin.t0)

        return solve_ivp(rhs, (0.0, horizon), x0, method="DOP853", t_eval=times,
                         rtol=1e-12, atol=1e-14)  # fmt: skip

    sol = nonlinear(lin.x0 + dx0, lin.u0 + du)
    nominal = nonlinear(lin.x0, lin.u0)
    if not (sol.success and nominal.success):
        return math.inf, 1.0

    def affine(z0: np.ndarray, offset: np.ndarray) -> np.ndarray:
        # z = [dx; 1], z' = [[A, offset], [0, 0]] z
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = lin.A
        aug[:n, n] = offset
        return np.array([lin.x0 + (expm(aug * t) @ z0)[:n] for t in times]).T

    linear = affine(np.append(dx0, 1.0), lin.f0 + lin.B @ du)
    linear_nominal = affine(np.append(np.zeros(n), 1.0), lin.f0)
    gap = float(np.max(np.abs((sol.y - nominal.y) - (linear - linear_nominal))))
    deviation = float(np.max(np.abs(linear - linear[:, :1] + dx0[:, None]), initial=0.0))
    return gap, deviation


def linearization_accuracy(
    model: Model,
    at: str,
    *,
    threshold: float = 0.01,
    params: Mapping[str, Any] | None = None,
    directions: Sequence[str] | None = None,
    horizon: float = HORIZON,
) -> AccuracyReport:
    """Error scaling and validity envelope of the linearisation at an operating point.

    Parameters
    ----------
    model : Model
    at : str
        Name of the operating point.
    threshold : float
        Relative error per component that ends the envelope (0.01 is 1 %).
    params : mapping of str to float, optional
        Parameter overrides.
    directions : sequence of str, optional
        State and input names to examine; all by default.
    horizon : float
        Duration (s) of the response comparison.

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
    lin = linearize(model, at, params=params, warn=False)
    values = dict(lin.params or {})
    lower, upper = model.input_bounds(values)
    wanted = list(model.state_names + model.input_names) if directions is None else directions
    unknown = [n for n in wanted if n not in model.state_names + model.input_names]
    if unknown:
        raise ValueError(f"unknown directions {unknown}; states and inputs are "
                         f"{list(model.state_names + model.input_names)}")  # fmt: skip
    results = []
    for name in wanted:
        kind = "state" if name in model.state_names else "input"
        index = (model.state_names if kind == "state" else model.input_names).index(name)
        order = _taylor_order(model, lin, index, kind, values)
        remainders = []
        for eps in (*SLOPE_EPS, REFERENCE_EPS):
            nonlinear, linear = _remainder(model, lin, index, kind, eps, values)
            remainders.append(float(np.max(np.abs(nonlinear - linear))))
        error_noise = _remainder_noise(nonlinear, lin, index, kind, REFERENCE_EPS)
        slope = None
        if order is not None:
            slope = float(np.polyfit(np.log(SLOPE_EPS), np.log(remainders[:-1]), 1)[0])
        gaps = [
            _response_error(model, lin, index, kind, eps, values, horizon)
            for eps in (*SLOPE_EPS, REFERENCE_EPS)
        ]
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
            room_up, room_down = upper[index] - base, base - lower[index]
            sides = [s for s, room in ((1.0, room_up), (-1.0, room_down)) if room > 0]
            eps_max = min(eps_max, *(r for r in (room_up, room_down) if r > 0))
        envelope, where, uncaptured = (math.inf, None, set())
        if order is not None and sides:
            envelope, where, uncaptured = _envelope(
                model, lin, index, kind, values, threshold, sides, eps_max
            )
        results.append(
            DirectionAccuracy(
                name,
                kind,
                order,
                slope,
                remainders[-1],
                envelope,
                None if where is None else model.state_names[where],
                tuple(model.state_names[i] for i in sorted(uncaptured)),
                response_slope,
                gaps[-1][0],
                error_noise,
                _response_noise(gaps[-1][1], lin),
            )  # fmt: skip
        )
    # a point that moves (f0 != 0 beyond rounding) linearises a time-varying system
    equilibrium = bool(
        np.max(np.abs(lin.f0), initial=0.0) <= 1e-12 * (1.0 + np.max(np.abs(lin.x0), initial=0.0))
    )
    return AccuracyReport(model.name, at, threshold, values, tuple(results), equilibrium)


def compare_to_golden(report: AccuracyReport, golden: Mapping[str, Any]) -> list[str]:
    """Ways in which ``report`` is worse than a committed golden report (empty: none).

    Checks per direction, as :data:`TOLERANCES` says (the golden files repeat it): the same
    expected order; the fitted slope within 0.2 of it; the error at the reference perturbation
    and the response error no larger than :data:`HEADROOM` times the golden one plus their
    noise floor; the envelope no smaller (by :data:`ENVELOPE_RTOL`). The noise floors are the
    larger of the report's and the golden file's (older files without them count as 0).
    Directions present in only one of them are reported too.
    """
    problems: list[str] = []
    if golden.get("threshold") != report.threshold:
        problems.append(f"threshold {report.threshold} differs from golden {golden['threshold']}")
    gold = {d["name"]: d for d in golden["directions"]}
    seen = set()
    for d in report.directions:
        seen.add(d.name)
        g = gold.get(d.name)
        where = f"{report.model} at {report.operating_point}, direction {d.name}"
        if g is None:
            problems.append(f"{where}: not in the golden file")
            continue
        if d.expected_order != g["expected_order"]:
            problems.append(f"{where}: order {d.expected_order} != golden {g['expected_order']}")
        if d.expected_order is not None and (
            d.slope is None or abs(d.slope - d.expected_order) > 0.2
        ):
            problems.append(f"{where}: slope {d.slope} is not {d.expected_order} +- 0.2")
        noise = max(d.error_noise, g.get("error_noise") or 0.0)
        if d.error_at_reference > HEADROOM * g["error_at_reference"] + noise:
            problems.append(
                f"{where}: error {d.error_at_reference:.6e} exceeds golden "
                f"{g['error_at_reference']:.6e} (x {HEADROOM:g}, + noise floor {noise:.3e})"
            )
        if (report.equilibrium and d.response_slope is not None
                and abs(d.response_slope - 2.0) > 0.2):  # fmt: skip
            problems.append(f"{where}: response slope {d.response_slope:.3f} is not 2 +- 0.2")
        if (d.response_slope is None) != (g["response_slope"] is None):
            problems.append(f"{where}: response exactness changed from the golden file")
        noise = max(d.response_noise, g.get("response_noise") or 0.0)
        if d.response_error > HEADROOM * g["response_error"] + noise:
            problems.append(
                f"{where}: response error {d.response_error:.6e} exceeds golden "
                f"{g['response_error']:.6e} (x {HEADROOM:g}, + noise floor {noise:.3e})"
            )
        golden_env = math.inf if g["envelope"] is None else g["envelope"]
        if d.envelope < golden_env * (1 - ENVELOPE_RTOL):
            problems.append(f"{where}: envelope {d.envelope:.6g} below golden {golden_env:.6g}")
    for name in gold.keys() - seen:
        problems.append(f"{report.model} at {report.operating_point}: direction {name} missing")
    return problems
