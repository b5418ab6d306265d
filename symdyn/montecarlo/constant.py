"""Columns constant up to rounding: a value fixed by a terminal event is one value, not a spread.

A quantity that a terminal event fixes (``h`` at parachute deployment) comes out of every
sample with the same value to a few roundings. :func:`constant_value` tells such a column from
one that varies, so that the statistics (:mod:`symdyn.montecarlo.stats`), the footprint
(:mod:`symdyn.montecarlo.footprint`) and the plots report it as one value instead of
dividing by the variance of rounding noise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import NonFiniteError, ShapeError

__all__ = ["CONSTANT_EPS", "constant_value"]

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
