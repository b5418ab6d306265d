"""Linear stability: where ``|R(lambda dt)| <= 1``, and a hint when a step size is outside it."""

from __future__ import annotations

import cmath
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from ...checks import time_step
from ...errors import ShapeError
from .stepper import AbstractStepper

__all__ = ["ray_limit", "stiffness_hint"]

_SCAN_POINTS = 4096


def ray_limit(R: Callable[[complex], complex], direction: complex, r_max: float) -> float | None:
    """The first ``r`` in ``(0, r_max]`` where ``|R(r direction)|`` crosses 1, or None.

    The stability region along the ray ``r direction`` (``|direction| = 1``) is taken to be
    the interval from 0 to this ``r``. ``R`` is scanned on a grid, then the crossing is
    refined with Brent's method (to about 1e-15). Returns 0.0 when ``|R| > 1`` right away.

    Examples
    --------
    >>> ray_limit(lambda z: 1 + z, -1.0, 10.0)  # forward Euler on the negative real axis
    2.0
    """

    def excess(r: float) -> float:
        return abs(R(r * direction)) - 1.0

    r = np.linspace(0.0, r_max, _SCAN_POINTS + 1)[1:]
    outside = np.abs(R(r * direction)) - 1.0 > 0
    if not outside.any():
        return None
    first = int(np.argmax(outside))
    if first == 0:
        return 0.0
    root = brentq(excess, r[first - 1], r[first], xtol=1e-15, rtol=4 * np.finfo(float).eps)
    return float(root)


def stiffness_hint(stepper: AbstractStepper, eigenvalues: ArrayLike, dt: float) -> str | None:
    """Why ``stepper`` with step ``dt`` is unstable for a system with these eigenvalues, or None.

    Only decaying modes (``Re lambda < 0``) are checked: a mode whose exact solution decays
    but whose step factor ``|R(lambda dt)|`` exceeds 1 blows up numerically. Among those, the
    message names the mode that needs the smallest step (for real spectra, the most negative
    eigenvalue) and the step that would make every offending mode stable.

    Parameters
    ----------
    stepper : AbstractStepper
    eigenvalues : array_like, real or complex
        Eigenvalues of the Jacobian d rhs/dx (e.g. ``numpy.linalg.eigvals(J)``).
    dt : float

    Returns
    -------
    str or None

    Examples
    --------
    >>> from symdyn.simulation.integrators import get_stepper
    >>> print(stiffness_hint(get_stepper("euler"), [-1000.0], 0.01))
    dt = 0.01 exceeds the stability limit of euler for the fastest mode lambda = -1000 \
(|R(lambda dt)| = 9): use dt < 0.002 or backward-euler
    >>> stiffness_hint(get_stepper("backward-euler"), [-1000.0], 0.01) is None
    True
    """
    dt = time_step(dt)
    lambdas = np.asarray(eigenvalues, dtype=complex)
    if lambdas.ndim > 1:
        raise ShapeError(f"eigenvalues must be a 1-D array, got shape {lambdas.shape}")
    R = stepper.stability_polynomial
    offending = []  # (largest stable dt for the mode, lambda, |R(lambda dt)|)
    for lam in lambdas.ravel():
        if not lam.real < 0 or not cmath.isfinite(lam):
            continue
        growth = abs(R(lam * dt))
        if growth > 1.0:
            r = ray_limit(R, lam / abs(lam), abs(lam) * dt)
            offending.append((0.0 if r is None else r / abs(lam), complex(lam), growth))
    if not offending:
        return None
    dt_max, lam, growth = min(offending, key=lambda item: (item[0], item[1].real))
    if dt_max > 0:
        advice = f"use dt < {dt_max:.6g} or backward-euler"
    else:
        advice = "no step size makes it stable: use backward-euler"
    return (
        f"dt = {dt:.6g} exceeds the stability limit of {stepper.name} for the fastest mode "
        f"lambda = {_format(lam)} (|R(lambda dt)| = {growth:.6g}): {advice}"
    )


def _format(lam: complex) -> str:
    if lam.imag == 0:
        return f"{lam.real:.6g}"
    return f"{lam.real:.6g}{lam.imag:+.6g}j"
