"""Reference profiles for expression laws: a nominal quantity as a polynomial of another.

A tracking law (drag tracking, range control in entry guidance) compares the state with a
reference along the nominal trajectory, indexed by a quantity that moves monotonically (the
speed V while an entry capsule decelerates, its energy, the altitude). :func:`fit_reference`
fits such a profile by least squares in the Chebyshev basis and writes it as expression text
in Horner form, for ``[control] define`` (:mod:`symdyn.montecarlo.control`)::

    [control]
    define = { z = "min(max((2*V_hat - 5800)/5000, -1), 1)", s_ref = "<fit_reference(...)>" }

The polynomial is in the scaled variable ``z = (2 x - (upper + lower)) / (upper - lower)``,
in [-1, 1] over the fitted range, where the power basis is well conditioned; the law defines
``z`` (clipped, so the profile is not extrapolated).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import chebyshev

from ..errors import ShapeError

__all__ = ["fit_reference", "scaled_variable_text"]


def scaled_variable_text(variable: str, lower: float, upper: float) -> str:
    """The expression text of ``z``: ``variable`` scaled to [-1, 1] over [lower, upper], clipped.

    Examples
    --------
    >>> scaled_variable_text("V_hat", 400.0, 5400.0)
    'min(max((2*V_hat - 5800.0)/5000.0, -1), 1)'
    """
    if not upper > lower:
        raise ValueError(f"the range needs upper > lower, got [{lower}, {upper}]")
    return f"min(max((2*{variable} - {upper + lower!r})/{upper - lower!r}, -1), 1)"


def fit_reference(
    x: np.ndarray,
    y: np.ndarray,
    *,
    lower: float,
    upper: float,
    degree: int,
    variable: str = "z",
) -> tuple[str, float]:
    """``y`` as a polynomial of ``z`` (``x`` scaled to [-1, 1]), as expression text.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        The nominal's index quantity and the quantity to track, at its steps.
    lower, upper : float
        The range of ``x`` fitted; the points outside it are left out.
    degree : int
        The polynomial's degree (0 to 20), with at least ``degree + 1`` points in the range.
    variable : str
        The name of the scaled variable in the text (defined by :func:`scaled_variable_text`).

    Returns
    -------
    text : str
        ``c0 + z*(c1 + z*(...))``, the coefficients written to 17 digits (round-trip).
    residual : float
        The largest ``|fit - y|`` over the fitted points: how closely the text follows the
        nominal (the law tracks the text, so this is the reference's own error).

    Raises
    ------
    ShapeError
        ``x`` and ``y`` are not two vectors of one length, or hold a non-finite value.
    ValueError
        An empty range, a degree outside 0..20, or too few points in the range.

    Examples
    --------
    >>> text, residual = fit_reference([0.0, 1.0, 2.0], [1.0, 3.0, 5.0], lower=0.0,
    ...                                upper=2.0, degree=1)
    >>> text.count("z*"), residual < 1e-12
    (1, True)
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise ShapeError(f"x and y must be vectors of one length, got {x.shape} and {y.shape}")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise ShapeError("x and y must be finite (a nominal that stopped early?)")
    scaled_variable_text(variable, lower, upper)  # checks the range
    if not 0 <= degree <= 20:
        raise ValueError(f"degree must be 0..20 (a long power series is ill conditioned), "
                         f"got {degree}")  # fmt: skip
    inside = (x >= lower) & (x <= upper)
    if inside.sum() <= degree:
        raise ValueError(f"{int(inside.sum())} points lie in [{lower}, {upper}]: a degree "
                         f"{degree} fit needs at least {degree + 1}")  # fmt: skip
    z = (2 * x[inside] - (upper + lower)) / (upper - lower)
    series = chebyshev.Chebyshev.fit(z, y[inside], degree, domain=[-1, 1])
    power = chebyshev.cheb2poly(series.coef)
    residual = float(np.abs(np.polynomial.polynomial.polyval(z, power) - y[inside]).max())
    text = repr(float(power[-1]))
    for c in power[-2::-1]:
        text = f"{float(c)!r} + {variable}*({text})"
    return text, residual
