"""The linearisation-accuracy report: per direction, error scaling and validity envelope.

:func:`~symdyn.linear.accuracy.linearization_accuracy` measures an :class:`AccuracyReport`, one
:class:`DirectionAccuracy` per state and input direction; the report renders itself as the
table ``symdyn envelope`` prints (:meth:`AccuracyReport.to_text`), as JSON-ready data with the
golden comparison's tolerances (:meth:`AccuracyReport.to_dict`, the form of the golden files)
and as CSV (:meth:`AccuracyReport.to_csv`).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

from ..tables import aligned_rows
from .golden import TOLERANCES

__all__ = ["AccuracyReport", "DirectionAccuracy", "REFERENCE_EPS"]

#: Perturbation at which the error is recorded in the golden files.
REFERENCE_EPS = 1e-3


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
        Rounding noise floor of ``error_at_reference``
        (:data:`~symdyn.linear.golden.REMAINDER_NOISE_ULPS`).
    response_noise : float
        Integration noise floor of ``response_error``
        (:data:`~symdyn.linear.golden.RESPONSE_NOISE`); a response whose gap stays below it is
        exact (``response_slope`` is None).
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
    second order in the perturbation (checked by
    :func:`~symdyn.linear.golden.compare_to_golden`); at a point the model moves away from (the
    entry interface of ``mars_entry``), the linearisation is only the first term of a
    time-varying one and its response error need not be: there only the remainder's Taylor
    order is demanded.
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

    def to_text(self) -> str:
        """What ``symdyn envelope`` prints: a title, then one line per direction (slopes to
        3 decimals, errors to 4 significant digits, the envelope to 6)."""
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
        lines = aligned_rows(header, rows[1:])
        title = (
            f"{self.model} at {self.operating_point}: linearisation accuracy "
            f"(envelope: relative error <= {self.threshold:g} per component)"
        )
        return "\n".join([title, *lines])

    def table(self) -> str:
        """:meth:`to_text` and a final newline (its older name)."""
        return self.to_text() + "\n"

    def __str__(self) -> str:
        return self.to_text()

    def to_csv(self) -> str:
        """One row per direction: the fields of :class:`DirectionAccuracy`.

        Numbers are written with ``repr`` (they read back as the same floats; ``inf`` for an
        unbounded envelope), a missing value (an exact direction's slope) as an empty cell,
        ``uncaptured`` as its names joined by spaces.
        """

        def cell(value: Any) -> str:
            if value is None:
                return ""
            if isinstance(value, tuple):
                return " ".join(value)
            return repr(float(value)) if isinstance(value, float) else str(value)

        names = [f.name for f in fields(DirectionAccuracy)]
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(names)
        writer.writerows([cell(getattr(d, name)) for name in names] for d in self.directions)
        return buffer.getvalue()
