"""Footprint ellipses of Monte-Carlo outcomes: the k-sigma ellipses of two columns' samples.

Footprint ellipses are sized for a two-dimensional normal distribution. The "k-sigma" ellipse
here is the one that holds the same probability as +-k sigma of a 1-D normal (68.27 %, 95.45 %,
99.73 % for k = 1, 2, 3), so its Mahalanobis radius is the chi-square quantile for 2 degrees of
freedom, ``r**2 = -2 ln(1 - p)`` (r = 1.515, 2.486, 3.439), not k. The naive ellipse of radius k
holds only ``1 - exp(-k**2 / 2)`` of a 2-D normal: 39.35 %, 86.47 %, 98.89 %.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.special
from numpy.typing import ArrayLike

from ..checks import count, finite_real
from ..errors import CampaignError, NonFiniteError, ShapeError
from .constant import constant_value

__all__ = ["sigma_probability", "ellipse_scale", "Ellipse", "footprint_ellipses"]

# 1 - rho**2 below this is a straight line to float64 (collinear points give ~1e-16); a real,
# strongly correlated footprint (rho = 0.99999) is at 2e-5. Correlation, not the eigenvalue
# ratio, is tested because the two columns may differ in scale by many orders of magnitude.
_COLLINEAR_TOL = 1e-12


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
        return cls(_readonly(center), cov, sigma, probability, radius, semi_axes, angle)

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
