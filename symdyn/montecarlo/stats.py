"""Statistics of Monte-Carlo outcomes: per-column summaries and k-sigma footprint ellipses.

A campaign yields per-sample columns (``columns[name]``, shape (N,)) and a status code per
sample (0 = ok; nonzero = diverged, no event, ...). :func:`summarize` counts the samples of
every status and computes statistics over the status-0 samples only: the others are counted and
reported, never averaged, because their values (a diverged state, the time at ``t_final``) are
not outcomes of the same experiment.

Footprint ellipses are sized for a two-dimensional normal distribution. The "k-sigma" ellipse
here is the one that holds the same probability as +-k sigma of a 1-D normal (68.27 %, 95.45 %,
99.73 % for k = 1, 2, 3), so its Mahalanobis radius is the chi-square quantile for 2 degrees of
freedom, ``r**2 = -2 ln(1 - p)`` (r = 1.515, 2.486, 3.439), not k. The naive ellipse of radius k
holds only ``1 - exp(-k**2 / 2)`` of a 2-D normal: 39.35 %, 86.47 %, 98.89 %.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.special
from numpy.typing import ArrayLike

from ..checks import count, finite_real
from ..errors import CampaignError, NonFiniteError, ShapeError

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

# 1 - rho**2 below this is a straight line to float64 (collinear points give ~1e-16); a real,
# strongly correlated footprint (rho = 0.99999) is at 2e-5. Correlation, not the eigenvalue
# ratio, is tested because the two columns may differ in scale by many orders of magnitude.
_COLLINEAR_TOL = 1e-12


#: k of :func:`constant_value`: a column whose spread is at most k eps max|x| is one value.
#: A value fixed by a terminal event (h at parachute deployment) is the cubic Hermite
#: interpolant at the located crossing, ``x0 + h01 (x1 - x0) + dt (h10 f0 + h11 f1)``. It is
#: off the exact value by half an ulp (the last addition) plus about 8 eps |dx|, dx the step's
#: change of x: the crossing's bracket is 4 eps of the step wide (symdyn.model.events) and the
#: correction terms round by a few eps of their size. Two samples then differ by at most
#: eps |x| + 16 eps |dx|: one ulp or two when a step changes x by a small fraction of x (h: 15 m
#: of 10 km in a 0.1 s step; the README's 10 000-sample campaign spreads by one ulp, 0.82 eps
#: max|x|). k = 16 holds that with a margin of 8 or more, and is 10**10 below a physical
#: dispersion (1e-6 relative is 4.5e9 eps).
CONSTANT_EPS = 16


def constant_value(values: ArrayLike) -> np.ndarray:
    """The value of each column that is constant up to rounding; NaN where a column varies.

    A column is constant when ``max - min <= CONSTANT_EPS * eps * max|x|`` (``CONSTANT_EPS``
    = 16, eps = 2.2e-16, the float64 machine epsilon): its spread is the rounding noise of a
    value fixed by a terminal event (``h`` at parachute deployment varies by one ulp, 1.8e-12
    m at 10 km, over 10 000 samples). The bound is relative to the column's own magnitude, so
    it has no unit: tiny values that vary relative to their size (``1e-20 * rng.random(n)``)
    vary, and only an exactly zero column is constant at zero. Rounding noise around zero
    (a quantity that is exactly 0 at the event, computed by cancellation) is not detected:
    its floor is set by the cancelled terms, which the column does not hold.

    The value is the column's median, a value the samples hold (or the midpoint of two of
    them), not an average of the noise.

    Parameters
    ----------
    values : array_like, shape (N,) or (N, n)
        N >= 1 finite samples of one column, or of n columns.

    Returns
    -------
    ndarray, shape () or (n,)
        The value per column, NaN for a column that varies.

    Raises
    ------
    ShapeError
        For no samples, or an array that is not 1-D or 2-D.
    NonFiniteError
        If a value is NaN or infinite.

    Examples
    --------
    >>> h = np.array([10000.0, 10000.0, np.nextafter(10000.0, np.inf)])  # 1 ulp apart
    >>> float(constant_value(h)), bool(np.ptp(h) > 0)
    (10000.0, True)
    >>> bool(np.isnan(constant_value(1e-20 * np.array([1.0, 2.0, 3.0]))))
    True
    """
    x = np.asarray(values, dtype=float)
    if x.ndim not in (1, 2) or x.shape[0] == 0:
        raise ShapeError(f"values must have shape (N,) or (N, n) with N >= 1, got {x.shape}")
    if not np.isfinite(x).all():
        raise NonFiniteError("values must be finite to tell whether a column is constant")
    eps = np.finfo(float).eps
    constant = np.ptp(x, axis=0) <= CONSTANT_EPS * eps * np.abs(x).max(axis=0)
    return np.where(constant, np.median(x, axis=0), np.nan)


def _readonly(value: ArrayLike) -> np.ndarray:
    arr = np.array(value, dtype=float)  # a copy: the result owns its data
    arr.setflags(write=False)
    return arr


def sigma_probability(k: float) -> float:
    """The probability inside +-k standard deviations of a 1-D normal, ``erf(k / sqrt(2))``.

    Parameters
    ----------
    k : float
        Number of standard deviations, ``k >= 0``.

    Returns
    -------
    float
        ``P(|X - mu| <= k sigma)`` for a normal X.

    Examples
    --------
    >>> [round(sigma_probability(k), 5) for k in (1, 2, 3)]
    [0.68269, 0.9545, 0.9973]
    """
    k = finite_real(k, "k", type_error=CampaignError)
    if k < 0:
        raise CampaignError(f"k must be >= 0 standard deviations, got {k}")
    return math.erf(k / math.sqrt(2.0))


def ellipse_scale(probability: float, dof: int = 2) -> float:
    """The Mahalanobis radius r whose ellipsoid holds ``probability`` of a ``dof``-D normal.

    r solves ``P(chi2_dof <= r**2) = probability``. For ``dof = 2`` the closed form
    ``r**2 = -2 ln(1 - p)`` is used; otherwise the inverse regularised incomplete gamma function.

    Parameters
    ----------
    probability : float
        Probability inside the ellipse, ``0 < p < 1``.
    dof : int
        Degrees of freedom (dimension of the normal), ``>= 1``.

    Returns
    -------
    float
        The radius r (``r = k`` for ``dof = 1`` and ``p = sigma_probability(k)``).

    Examples
    --------
    >>> round(ellipse_scale(sigma_probability(1.0)), 4)  # the 1-sigma 2-D ellipse
    1.5152
    >>> round(ellipse_scale(sigma_probability(2.0), dof=1), 12)
    2.0
    """
    p = finite_real(probability, "probability", type_error=CampaignError)
    if not 0.0 < p < 1.0:
        raise CampaignError(f"probability must be in (0, 1), got {p}")
    dof = count(dof, "dof", error=CampaignError)
    if dof == 2:
        return math.sqrt(-2.0 * math.log1p(-p))  # log1p: exact for small p too
    return math.sqrt(2.0 * float(scipy.special.gammaincinv(dof / 2.0, p)))


@dataclass(frozen=True, eq=False)
class Ellipse:
    """A k-sigma ellipse of a 2-D normal: ``(z - center)^T cov^-1 (z - center) <= radius**2``.

    Build one with :meth:`from_covariance`; :func:`footprint_ellipses` does so for samples.

    Parameters
    ----------
    center : ndarray, shape (2,)
        The mean.
    cov : ndarray, shape (2, 2)
        The covariance matrix (symmetric positive definite).
    sigma : float
        k, the 1-D equivalent: the ellipse holds ``sigma_probability(k)``.
    probability : float
        The probability a 2-D normal puts inside the ellipse.
    radius : float
        The Mahalanobis radius r, ``ellipse_scale(probability, dof=2)``.
    semi_axes : tuple of float
        (major, minor) semi-axis lengths in the data plane, ``r * sqrt(eigenvalues of cov)``.
        They and ``angle`` are geometric only when both axes share a unit (they change with
        the axes' relative scaling); with mixed units :attr:`half_widths` is the clean extent.
    angle : float
        Angle of the major axis from the x axis, rad, in (-pi/2, pi/2].

    Examples
    --------
    >>> e = Ellipse.from_covariance([0.0, 0.0], [[4.0, 0.0], [0.0, 1.0]], sigma=1.0)
    >>> round(e.probability, 4), round(e.radius, 4), [round(a, 4) for a in e.semi_axes], e.angle
    (0.6827, 1.5152, [3.0303, 1.5152], 0.0)
    >>> e.contains(np.array([[3.0, 0.0], [0.0, 1.0]])).tolist()
    [True, True]
    """

    center: np.ndarray
    cov: np.ndarray
    sigma: float
    probability: float
    radius: float
    semi_axes: tuple[float, float]
    angle: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _readonly(self.center))
        object.__setattr__(self, "cov", _readonly(self.cov))
        if self.center.shape != (2,) or self.cov.shape != (2, 2):
            raise ShapeError(
                f"an ellipse needs center (2,) and cov (2, 2), got {self.center.shape} and "
                f"{self.cov.shape}"
            )

    @classmethod
    def from_covariance(cls, center: ArrayLike, cov: ArrayLike, sigma: float) -> Ellipse:
        """The ellipse holding ``sigma_probability(sigma)`` of the normal N(center, cov).

        Parameters
        ----------
        center : array_like, shape (2,)
        cov : array_like, shape (2, 2)
            Symmetric positive definite.
        sigma : float
            k > 0.
        """
        cov = np.asarray(cov, dtype=float)
        if cov.shape != (2, 2):
            raise ShapeError(f"cov must have shape (2, 2), got {cov.shape}")
        sigma = finite_real(sigma, "sigma", type_error=CampaignError)
        if sigma <= 0:
            raise CampaignError(f"sigma must be > 0, got {sigma}")
        probability = sigma_probability(sigma)
        radius = ellipse_scale(probability, dof=2)
        minor_var, major_var = np.linalg.eigvalsh(cov)
        if not minor_var > 0:
            raise CampaignError(
                f"cov must be positive definite; its eigenvalues are {minor_var:g}, {major_var:g}"
            )
        # Closed form for 2x2: exact 0 for a diagonal cov (and for a circle), where an
        # eigenvector's sign or the choice between equal eigenvalues would be arbitrary.
        angle = 0.5 * math.atan2(2.0 * cov[0, 1], cov[0, 0] - cov[1, 1])
        semi_axes = (radius * math.sqrt(major_var), radius * math.sqrt(minor_var))
        return cls(center, cov, sigma, probability, radius, semi_axes, angle)

    @property
    def half_widths(self) -> tuple[float, float]:
        """Half-widths of the bounding box along x and y, ``r * sqrt(diag(cov))``, data units."""
        return (self.radius * math.sqrt(self.cov[0, 0]), self.radius * math.sqrt(self.cov[1, 1]))

    def points(self, n: int = 256) -> np.ndarray:
        """Points on the ellipse, a closed curve (the last point is the first), shape (n, 2)."""
        if n < 3:
            raise CampaignError(f"an ellipse needs n >= 3 points, got {n}")
        theta = np.linspace(0.0, 2.0 * np.pi, n)
        major, minor = self.semi_axes
        c, s = math.cos(self.angle), math.sin(self.angle)
        rotation = np.array([[c, -s], [s, c]])
        local = np.stack([major * np.cos(theta), minor * np.sin(theta)])
        pts = self.center + (rotation @ local).T
        pts[-1] = pts[0]
        return pts

    def mahalanobis2(self, xy: ArrayLike) -> np.ndarray:
        """Squared Mahalanobis distances of points ``xy`` (N, 2) from the center, shape (N,)."""
        xy = np.asarray(xy, dtype=float)
        if xy.ndim != 2 or xy.shape[1] != 2:
            raise ShapeError(f"points must have shape (N, 2), got {xy.shape}")
        d = xy - self.center
        return np.einsum("ni,in->n", d, np.linalg.solve(self.cov, d.T))

    def contains(self, xy: ArrayLike) -> np.ndarray:
        """Whether each point of ``xy`` (N, 2) lies inside (or on) the ellipse, bool (N,)."""
        return self.mahalanobis2(xy) <= self.radius**2


def _check_footprint(xy: np.ndarray, names: tuple[str, str]) -> None:
    for j, name in enumerate(names):
        bad = ~np.isfinite(xy[:, j])
        if bad.any():
            raise NonFiniteError(
                f"footprint column {name!r} holds {int(bad.sum())} NaN/inf values (first at "
                f"point {int(np.argmax(bad))})"
            )
    # a column constant to rounding has a variance of rounding noise: as singular as zero
    value = constant_value(xy)
    constant = [name for name, v in zip(names, value) if not np.isnan(v)]
    if len(constant) == 2:
        raise CampaignError(
            f"degenerate footprint: all {len(xy)} points coincide at {tuple(value.tolist())}"
        )
    if constant:
        j = names.index(constant[0])
        raise CampaignError(
            f"degenerate footprint: {constant[0]!r} is constant ({value[j]:g}, to rounding) "
            f"over all {len(xy)} points, so the covariance is singular; choose two columns "
            "that vary"
        )
    cov = np.cov(xy, rowvar=False)
    rho = cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])
    if 1.0 - rho**2 <= _COLLINEAR_TOL:
        raise CampaignError(
            f"degenerate footprint: the points lie on a line ({names[0]!r} and {names[1]!r} "
            f"have correlation {rho:.12f}), so the covariance is singular"
        )


def footprint_ellipses(
    xy: ArrayLike,
    sigmas: Sequence[float] = (1, 2, 3),
    *,
    names: tuple[str, str] = ("x", "y"),
) -> tuple[Ellipse, ...]:
    """The k-sigma ellipses of the sample mean and covariance of 2-D points.

    Each ellipse holds ``sigma_probability(k)`` of a 2-D normal with that mean and covariance,
    so its Mahalanobis radius is the chi-square quantile for 2 degrees of freedom
    (``r = 1.515, 2.486, 3.439`` for k = 1, 2, 3), not k: an ellipse of radius k = 1 would hold
    only 39.3 % of a 2-D normal (86.5 % for k = 2, 98.9 % for k = 3).

    Parameters
    ----------
    xy : array_like, shape (N, 2)
        The points, N >= 3.
    sigmas : sequence of float
        The k values, each > 0.
    names : tuple of str
        Names of the two columns, used in error messages.

    Returns
    -------
    tuple of Ellipse
        One per k, in the order of ``sigmas``.

    Raises
    ------
    ShapeError
        If ``xy`` is not (N, 2).
    NonFiniteError
        If a coordinate is NaN or infinite.
    CampaignError
        For fewer than 3 points, no or non-positive ``sigmas``, or a degenerate footprint (a
        column constant to rounding, see :func:`constant_value`, all points equal, or
        collinear points: a singular covariance).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> xy = rng.multivariate_normal([0.0, 0.0], [[4.0, 1.0], [1.0, 1.0]], size=20_000)
    >>> e1, e2, e3 = footprint_ellipses(xy)
    >>> round(e1.radius, 3), round(float(e1.contains(xy).mean()), 2)
    (1.515, 0.68)
    """
    xy = np.asarray(xy, dtype=float)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ShapeError(f"footprint points must have shape (N, 2), got {xy.shape}")
    if len(xy) < 3:
        # Two points always lie on a line: the covariance of fewer than 3 is singular.
        raise CampaignError(f"a footprint needs at least 3 points, got {len(xy)}")
    sigmas = tuple(float(k) for k in sigmas)
    if not sigmas:
        raise CampaignError("sigmas must hold at least one k")
    _check_footprint(xy, (str(names[0]), str(names[1])))
    center, cov = xy.mean(axis=0), np.cov(xy, rowvar=False)
    return tuple(Ellipse.from_covariance(center, cov, k) for k in sigmas)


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

    def __post_init__(self) -> None:
        for name in ("mean", "std", "min", "max", "percentile_values", "cov"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @property
    def n_ok(self) -> int:
        """Number of status-0 samples, those the statistics are over."""
        return sum(count for code, _, count in self.statuses if code == 0)

    @property
    def counts(self) -> dict[str, int]:
        """Samples per status name, by code."""
        return {name: count for _, name, count in self.statuses}

    def _ok_name(self) -> str:
        return next((name for code, name, _ in self.statuses if code == 0), "status 0")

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

    def format_text(self) -> str:
        """A readable report: status counts, then an aligned table of statistics per column."""

        def num(value: float) -> str:
            return f"{value:>12.5g}" if math.isfinite(value) else f"{'-':>12}"

        n_other = self.n_samples - self.n_ok
        width = max(len("status"), *(len(n) for _, n, _ in self.statuses))
        lines = [f"{self.n_samples} samples", f"  {'status':<{width}}  code  count"]
        lines += [f"  {n:<{width}}  {c:>4}  {k:>5}" for c, n, k in self.statuses]
        lines += [
            "",
            f"statistics over the {self.n_ok} samples with status {self._ok_name()} (0); the "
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

    def __str__(self) -> str:
        return self.format_text()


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
    status = np.asarray(status)
    if status.ndim != 1:
        raise ShapeError(f"status must be a vector (N,), got shape {status.shape}")
    if status.size == 0:
        raise CampaignError("there are no samples to summarise (status is empty)")
    if status.dtype.kind not in "iu":
        raise CampaignError(f"status must hold integer codes, got dtype {status.dtype}")
    if not columns:
        raise CampaignError("there are no columns to summarise")
    levels = tuple(finite_real(q, "a percentile", type_error=CampaignError) for q in percentiles)
    if any(not 0.0 <= q <= 100.0 for q in levels):
        raise CampaignError(f"percentiles must lie in [0, 100], got {list(levels)}")
    units = dict(units or {})

    names = tuple(columns)
    ok = status == 0
    n_ok = int(ok.sum())
    data = np.empty((n_ok, len(names)))
    for j, name in enumerate(names):
        col = np.asarray(columns[name], dtype=float)
        if col.shape != status.shape:
            raise ShapeError(f"column {name!r} has shape {col.shape}; status has {status.shape}")
        data[:, j] = col[ok]
        bad = ~np.isfinite(data[:, j])
        if bad.any():
            first = int(np.flatnonzero(ok)[np.argmax(bad)])
            raise NonFiniteError(
                f"column {name!r} holds {int(bad.sum())} NaN/inf values among the {n_ok} "
                f"samples with status 0 (first at sample {first})"
            )

    n = len(names)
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
        mean=mean,
        std=std,
        min=lo,
        max=hi,
        percentile_values=pct,
        cov=cov,
        footprint_names=footprint,
        footprint=ellipses,
    )
