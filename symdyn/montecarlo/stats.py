"""Statistics of Monte-Carlo outcomes: per-column summaries over the samples that succeeded.

A campaign yields per-sample columns (``columns[name]``, shape (N,)) and a status code per
sample (0 = ok; nonzero = diverged, no event, ...). :func:`summarize` counts the samples of
every status and computes statistics over the status-0 samples only: the others are counted and
reported, never averaged, because their values (a diverged state, the time at ``t_final``) are
not outcomes of the same experiment.

The footprint ellipses live in :mod:`symdyn.montecarlo.footprint` and the test for a column
constant to rounding in :mod:`symdyn.montecarlo.constant`; their public names are re-exported
here, the statistics' one place to import from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import finite_real
from ..errors import CampaignError, NonFiniteError, ShapeError
from .constant import CONSTANT_EPS as CONSTANT_EPS
from .constant import constant_value as constant_value
from .footprint import Ellipse as Ellipse
from .footprint import ellipse_scale as ellipse_scale
from .footprint import footprint_ellipses as footprint_ellipses
from .footprint import sigma_probability as sigma_probability

__all__ = [
    "constant_value",
    "sigma_probability",
    "ellipse_scale",
    "Ellipse",
    "footprint_ellipses",
    "Summary",
    "summarize",
]

#: Percentile levels reported by :func:`summarize` unless told otherwise.
DEFAULT_PERCENTILES: tuple[float, ...] = (1.0, 5.0, 50.0, 95.0, 99.0)


def _readonly(value: ArrayLike) -> np.ndarray:
    arr = np.array(value, dtype=float)  # a copy: the result owns its data
    arr.setflags(write=False)
    return arr


def _plain(value: Any) -> Any:
    """Plain Python floats, lists and None (for NaN: JSON has no NaN) from numpy values."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True, eq=False)
class Summary:
    """Status counts and statistics over the status-0 samples of a Monte-Carlo campaign.

    Samples with a nonzero status are counted in ``statuses`` and nowhere else: every
    statistic is over the ``n_ok`` status-0 samples. Statistics that need more samples than
    there are (all with ``n_ok = 0``; ``std`` and ``cov`` with ``n_ok = 1``) are NaN. A column
    constant to rounding (:func:`constant_value`, e.g. ``h`` fixed by the event) has ``std``
    0, zero covariance, and its one value as mean, min, max and every percentile.

    Parameters
    ----------
    n_samples : int
        N, all samples whatever their status.
    statuses : tuple of (int, str, int)
        (code, name, count) per status, by code; named statuses with no samples included.
    names : tuple of str
        The columns, in the order given.
    units : tuple of str
        Their units (``""`` where none was given).
    percentiles : tuple of float
        The percentile levels q, in [0, 100].
    mean, std, min, max : ndarray, shape (n,)
        Per column; ``std`` with ``ddof=1``.
    percentile_values : ndarray, shape (len(percentiles), n)
        ``numpy.percentile`` (linear interpolation) per level and column.
    cov : ndarray, shape (n, n)
        Covariance of the columns (``ddof=1``), in column order.
    footprint_names : tuple of str, optional
        The two columns of the footprint, when one was asked for.
    footprint : tuple of Ellipse, optional
        Their 1-, 2-, 3-sigma ellipses (see :func:`footprint_ellipses`).
    ok_code : int
        The status code of the samples the statistics are over (0 unless ``summarize`` was
        given another ``ok``).

    Examples
    --------
    >>> s = summarize({"h": np.array([1.0, 2.0, 3.0, 99.0])}, np.array([0, 0, 0, 1], np.int8),
    ...               {0: "ok", 1: "diverged"}, percentiles=(50,), units={"h": "m"})
    >>> s.n_ok, s.counts, s.mean.tolist(), s.percentile_values.tolist()
    (3, {'ok': 3, 'diverged': 1}, [2.0], [[2.0]])
    """

    n_samples: int
    statuses: tuple[tuple[int, str, int], ...]
    names: tuple[str, ...]
    units: tuple[str, ...]
    percentiles: tuple[float, ...]
    mean: np.ndarray
    std: np.ndarray
    min: np.ndarray
    max: np.ndarray
    percentile_values: np.ndarray
    cov: np.ndarray
    footprint_names: tuple[str, str] | None = None
    footprint: tuple[Ellipse, ...] | None = None
    ok_code: int = 0

    def __post_init__(self) -> None:
        for name in ("mean", "std", "min", "max", "percentile_values", "cov"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @property
    def n_ok(self) -> int:
        """Number of status-0 samples, those the statistics are over."""
        return sum(count for code, _, count in self.statuses if code == self.ok_code)

    @property
    def counts(self) -> dict[str, int]:
        """Samples per status name, by code."""
        return {name: count for _, name, count in self.statuses}

    def _ok_name(self) -> str:
        fallback = f"status {self.ok_code}"
        return next((name for code, name, _ in self.statuses if code == self.ok_code), fallback)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (plain ints, floats, strings, lists; None for NaN).

        ``json.loads(json.dumps(summary.to_dict()))`` equals ``summary.to_dict()``.
        """
        footprint = None
        if self.footprint is not None:
            footprint = {
                "names": list(self.footprint_names or ()),
                "ellipses": [
                    {
                        "sigma": _plain(e.sigma),
                        "probability": _plain(e.probability),
                        "radius": _plain(e.radius),
                        "center": _plain(e.center),
                        "cov": _plain(e.cov),
                        "semi_axes": _plain(e.semi_axes),
                        "angle": _plain(e.angle),
                        "half_widths": _plain(e.half_widths),
                    }
                    for e in self.footprint
                ],
            }
        columns = {
            name: {
                "unit": self.units[j],
                "mean": _plain(self.mean[j]),
                "std": _plain(self.std[j]),
                "min": _plain(self.min[j]),
                "max": _plain(self.max[j]),
                "percentiles": _plain(self.percentile_values[:, j]),
            }
            for j, name in enumerate(self.names)
        }
        return {
            "n_samples": int(self.n_samples),
            "n_ok": int(self.n_ok),
            "statuses": [{"code": int(c), "name": n, "count": int(k)} for c, n, k in self.statuses],
            "percentiles": _plain(self.percentiles),
            "columns": columns,
            "covariance": {"names": list(self.names), "matrix": _plain(self.cov)},
            "footprint": footprint,
        }

    def to_text(self) -> str:
        """A readable report: status counts, then an aligned table of statistics per column
        (5 significant digits), then the footprint's ellipses if any; what ``symdyn
        montecarlo report`` prints."""

        def num(value: float) -> str:
            return f"{value:>12.5g}" if math.isfinite(value) else f"{'-':>12}"

        n_other = self.n_samples - self.n_ok
        width = max(len("status"), *(len(n) for _, n, _ in self.statuses))
        lines = [f"{self.n_samples} samples", f"  {'status':<{width}}  code  count"]
        lines += [f"  {n:<{width}}  {c:>4}  {k:>5}" for c, n, k in self.statuses]
        lines += [
            "",
            f"statistics over the {self.n_ok} samples with status {self._ok_name()} "
            f"({self.ok_code}); the "
            f"other {n_other} are counted above, not averaged",
        ]
        name_w = max(len("column"), *(len(n) for n in self.names))
        unit_w = max(len("unit"), *(len(u) for u in self.units))
        heads = ["mean", "std", "min", *(f"p{q:g}" for q in self.percentiles), "max"]
        lines.append(
            f"  {'column':<{name_w}}  {'unit':<{unit_w}}" + "".join(f"{h:>12}" for h in heads)
        )
        for j, name in enumerate(self.names):
            values = [
                self.mean[j],
                self.std[j],
                self.min[j],
                *self.percentile_values[:, j],
                self.max[j],
            ]
            lines.append(
                f"  {name:<{name_w}}  {self.units[j] or '-':<{unit_w}}"
                + "".join(num(v) for v in values)
            )
        if self.footprint is not None and self.footprint_names is not None:
            x, y = self.footprint_names
            ux, uy = (self.units[self.names.index(n)] or "-" for n in (x, y))
            first = self.footprint[0]
            (cx, cy), c = first.center, first.cov
            rho = c[0, 1] / math.sqrt(c[0, 0] * c[1, 1])  # unit-free, unlike the axes' angle
            lines += [
                "",
                f"footprint ({x}, {y}): mean ({cx:.6g} {ux}, {cy:.6g} {uy}), "
                f"correlation {rho:.3f}; ellipses sized for a 2-D normal (chi-square, "
                "2 degrees of freedom)",
            ]
            lines.append(
                f"  {'sigma':>5}  {'holds':>7}  {'radius':>7}  {'+-' + x:>12}  {'+-' + y:>12}"
            )
            for e in self.footprint:
                hx, hy = e.half_widths
                lines.append(
                    f"  {e.sigma:>5g}  {100 * e.probability:>6.2f}%  {e.radius:>7.4f}  "
                    f"{hx:>12.5g}  {hy:>12.5g}"
                )
        return "\n".join(lines)

    def format_text(self) -> str:
        """:meth:`to_text` (its older name)."""
        return self.to_text()

    def __str__(self) -> str:
        return self.to_text()

    def _repr_html_(self) -> str:
        from .display import summary_html

        return summary_html(self)


def _status_table(
    status: np.ndarray, status_names: Mapping[int, str]
) -> tuple[tuple[int, str, int], ...]:
    codes, counts = np.unique(status, return_counts=True)
    found = dict(zip(codes.tolist(), counts.tolist()))
    names = {int(code): str(name) for code, name in status_names.items()}
    return tuple(
        (code, names.get(code, f"status {code}"), int(found.get(code, 0)))
        for code in sorted(set(names) | set(found))
    )


def summarize(
    columns: Mapping[str, ArrayLike],
    status: ArrayLike,
    status_names: Mapping[int, str],
    percentiles: Sequence[float] = DEFAULT_PERCENTILES,
    units: Mapping[str, str] | None = None,
    *,
    footprint: tuple[str, str] | None = None,
    ok: int = 0,
) -> Summary:
    """Count the samples per status and summarise each column over the status-0 samples.

    Samples with a nonzero status are counted and reported, never averaged: they may hold
    NaN or values of a failed run, and no statistic includes them.

    Parameters
    ----------
    columns : mapping of str to array_like, shape (N,)
        Per-sample outcomes and sampled inputs; their order is kept.
    status : array_like of int, shape (N,)
        0 for an ok sample; nonzero codes for the others.
    status_names : mapping of int to str
        Names of the codes (``{0: "ok", 1: "diverged", 2: "no_event"}``); a code without a
        name is reported as ``"status <code>"``.
    percentiles : sequence of float
        Levels in [0, 100] for ``numpy.percentile``.
    units : mapping of str to str, optional
        Units per column; columns without one get ``""``.
    footprint : tuple of two str, optional
        Two columns whose 1-, 2-, 3-sigma ellipses (:func:`footprint_ellipses`) to include.
    ok : int
        The status code of the samples to summarise (default 0); the codes are reported as
        given.

    Returns
    -------
    Summary

    Raises
    ------
    ShapeError
        If ``status`` or a column is not a vector of length N.
    NonFiniteError
        If a column holds NaN or infinity among the status-0 samples (named in the message).
    CampaignError
        For no samples or no columns, non-integer status codes, percentiles outside [0, 100],
        an unknown footprint column, or a footprint ``footprint_ellipses`` refuses.

    Examples
    --------
    >>> cols = {"s": np.array([10.0, 12.0, 11.0, np.nan]), "V": np.array([3.0, 5.0, 4.0, 0.0])}
    >>> s = summarize(cols, np.array([0, 0, 0, 1]), {0: "ok", 1: "diverged"}, units={"s": "m"})
    >>> s.n_ok, s.counts["diverged"], s.mean.tolist(), s.std.tolist()
    (3, 1, [11.0, 4.0], [1.0, 1.0])
    """
    status = _status_codes(status)
    if not columns:
        raise CampaignError("there are no columns to summarise")
    levels = tuple(finite_real(q, "a percentile", type_error=CampaignError) for q in percentiles)
    if any(not 0.0 <= q <= 100.0 for q in levels):
        raise CampaignError(f"percentiles must lie in [0, 100], got {list(levels)}")
    units = dict(units or {})

    names = tuple(columns)
    data = _ok_rows(columns, status, ok)
    stats = _statistics(data, levels)

    ellipses = None
    if footprint is not None:
        fx, fy = footprint
        missing = [c for c in (fx, fy) if c not in columns]
        if missing:
            raise CampaignError(
                f"footprint column(s) {missing} not among the columns {list(names)}"
            )
        xy = data[:, [names.index(fx), names.index(fy)]]
        ellipses = footprint_ellipses(xy, names=(fx, fy))
        footprint = (fx, fy)

    return Summary(
        n_samples=int(status.size),
        statuses=_status_table(status, status_names),
        names=names,
        units=tuple(str(units.get(name, "")) for name in names),
        percentiles=levels,
        **stats,
        footprint_names=footprint,
        footprint=ellipses,
        ok_code=int(ok),
    )


def _status_codes(status: ArrayLike) -> np.ndarray:
    """``status`` as a non-empty vector of integer codes."""
    status = np.asarray(status)
    if status.ndim != 1:
        raise ShapeError(f"status must be a vector (N,), got shape {status.shape}")
    if status.size == 0:
        raise CampaignError("there are no samples to summarise (status is empty)")
    if status.dtype.kind not in "iu":
        raise CampaignError(f"status must hold integer codes, got dtype {status.dtype}")
    return status


def _ok_rows(columns: Mapping[str, ArrayLike], status: np.ndarray, code: int = 0) -> np.ndarray:
    """The status-``code`` rows of the columns, shape (n_ok, n), each checked for shape and NaN."""
    ok = status == code
    n_ok = int(ok.sum())
    data = np.empty((n_ok, len(columns)))
    for j, name in enumerate(columns):
        col = np.asarray(columns[name], dtype=float)
        if col.shape != status.shape:
            raise ShapeError(f"column {name!r} has shape {col.shape}; status has {status.shape}")
        data[:, j] = col[ok]
        bad = ~np.isfinite(data[:, j])
        if bad.any():
            first = int(np.flatnonzero(ok)[np.argmax(bad)])
            raise NonFiniteError(
                f"column {name!r} holds {int(bad.sum())} NaN/inf values among the {n_ok} "
                f"samples with status {code} (first at sample {first})"
            )
    return data


def _statistics(data: np.ndarray, levels: tuple[float, ...]) -> dict[str, np.ndarray]:
    """Mean, std, min, max, percentiles and covariance of the rows of ``data`` (n_ok, n).

    NaN where there are too few rows; a column constant to rounding gets its one value and
    no spread.
    """
    n_ok, n = data.shape
    nan_row, nan_cov = np.full(n, np.nan), np.full((n, n), np.nan)
    if n_ok == 0:
        mean = lo = hi = nan_row
        pct = np.full((len(levels), n), np.nan)
    else:
        mean, lo, hi = data.mean(axis=0), data.min(axis=0), data.max(axis=0)
        pct = np.percentile(data, levels, axis=0).reshape(len(levels), n)
    if n_ok >= 2:
        std = data.std(axis=0, ddof=1)
        cov = np.atleast_2d(np.cov(data, rowvar=False))
        # a column constant to rounding has no spread: its noise (5.8e-13 m for h fixed by
        # the event at 10 km) is not an outcome
        value = constant_value(data)
        fixed = ~np.isnan(value)
        mean, lo, hi = (np.where(fixed, value, a) for a in (mean, lo, hi))
        pct = np.where(fixed, value, pct)
        std = np.where(fixed, 0.0, std)
        cov[fixed, :] = 0.0
        cov[:, fixed] = 0.0
    else:  # ddof=1 needs two samples; numpy would warn and divide by zero
        std, cov = nan_row, nan_cov
    return {"mean": mean, "std": std, "min": lo, "max": hi, "percentile_values": pct, "cov": cov}
