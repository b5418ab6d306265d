"""When a linearisation-accuracy report is no worse than its committed golden file.

``tests/golden/linearization/*.json`` hold :meth:`AccuracyReport.to_dict
<symdyn.linear.accuracy_report.AccuracyReport.to_dict>` of every built-in model's operating
points; :func:`compare_to_golden` lists the ways a fresh report is worse. The errors compared
are partly rounding or integration noise, which another CPU, libm or BLAS changes, so each is
compared against a multiple of the golden value plus its noise floor; :data:`TOLERANCES` says
how each field is compared, and why, and every golden file repeats it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the report embeds TOLERANCES: here it is an annotation only
    from .accuracy_report import AccuracyReport

__all__ = [
    "ENVELOPE_RTOL",
    "HEADROOM",
    "REMAINDER_NOISE_ULPS",
    "RESPONSE_NOISE",
    "TOLERANCES",
    "compare_to_golden",
]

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
