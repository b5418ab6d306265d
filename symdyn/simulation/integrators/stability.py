"""Linear stability: where ``|R(lambda dt)| <= 1``, and a hint when a step size is outside it."""

from __future__ import annotations

import cmath
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from ...checks import time_step
from ...errors import ShapeError
from .stepper import AbstractStepper

__all__ = ["UnstableMode", "describe_mode", "ray_limit", "stiffness_hint", "unstable_mode"]

_SCAN_POINTS = 4096


def ray_limit(R: Callable[[Any], Any], direction: complex, r_max: float) -> float | None:
    """The first ``r`` in ``(0, r_max]`` where ``|R(r direction)|`` crosses 1, or None.

    The stability region along the ray ``r direction`` (``|direction| = 1``) is taken to be
    the interval from 0 to this ``r``. ``R`` is scanned on a grid, then the crossing is
    refined with Brent's method (to about 1e-15). Returns 0.0 when ``|R| > 1`` right away.
    ``R`` is called with one complex number and with an array of them (elementwise).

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


@dataclass(frozen=True)
class UnstableMode:
    """The mode of a Jacobian that limits an explicit method's step: see :func:`unstable_mode`.

    Attributes
    ----------
    eigenvalue : complex
        The mode, ``Re lambda < 0``.
    growth : float
        ``|R(lambda dt)|`` at the step asked for, > 1.
    dt_max : float
        The largest stable step for this mode (where its ray leaves the stability region);
        0.0 if no step is stable for it.
    """

    eigenvalue: complex
    growth: float
    dt_max: float

    def advice(self, alternative: str | None = "backward-euler") -> str:
        """What to do: a smaller step, or an ``alternative`` method (None: none to offer)."""
        if self.dt_max > 0:
            other = f" or {alternative}" if alternative else ""
            return f"use dt < {self.dt_max:.6g}{other}"
        if alternative:
            return f"no step size makes it stable: use {alternative}"
        return "no step size makes it stable"


def unstable_mode(
    stepper: AbstractStepper, eigenvalues: ArrayLike, dt: float, tolerance: float = 0.0
) -> UnstableMode | None:
    """The decaying mode that needs the smallest step, if ``dt`` is unstable for any; or None.

    A mode is judged only if it decays, ``Re lambda < -tolerance``: one that grows or is
    undamped (``Re lambda = 0``, an oscillator) is physics, not a step-size problem (forward
    Euler on an undamped oscillator grows for every ``dt``; it is not refused). It is unstable
    at ``dt`` if ``|R(lambda dt)| > 1`` even after moving ``lambda`` by ``tolerance`` (the
    eigenvalue's uncertainty, 1/s) the favourable way: ``|R(z)| - |R'(z)| dt tolerance > 1``,
    with ``z = lambda dt``. With ``tolerance = 0`` this is the plain test ``|R(z)| > 1``.

    Parameters
    ----------
    stepper : AbstractStepper
    eigenvalues : array_like, real or complex, shape (k,)
    dt : float
    tolerance : float
        >= 0, in the units of the eigenvalues.

    Returns
    -------
    UnstableMode or None

    Examples
    --------
    >>> from symdyn.simulation.integrators import get_stepper
    >>> unstable_mode(get_stepper("euler"), [-1000.0, -1.0], 0.01)
    UnstableMode(eigenvalue=(-1000+0j), growth=9.0, dt_max=0.002)
    """
    dt = time_step(dt)
    lambdas = np.asarray(eigenvalues, dtype=complex)
    if lambdas.ndim > 1:
        raise ShapeError(f"eigenvalues must be a 1-D array, got shape {lambdas.shape}")
    R = stepper.stability_polynomial
    offending = []
    for lam in lambdas.ravel():
        if not lam.real < -tolerance or not cmath.isfinite(lam):
            continue
        z = lam * dt
        growth = abs(R(z))
        if growth - _slope(R, z) * dt * tolerance > 1.0:
            r = ray_limit(R, lam / abs(lam), abs(lam) * dt)
            dt_max = 0.0 if r is None else r / abs(lam)
            offending.append(UnstableMode(complex(lam), float(growth), float(dt_max)))
    if not offending:
        return None
    return min(offending, key=lambda mode: (mode.dt_max, mode.eigenvalue.real))


def _slope(R: Callable[[complex], complex], z: complex) -> float:
    """``|R'(z)|`` by a central difference: it only scales a tolerance."""
    h = 1e-6 * max(1.0, abs(z))
    return abs(R(z + h) - R(z - h)) / (2 * h)


def stiffness_hint(stepper: AbstractStepper, eigenvalues: ArrayLike, dt: float) -> str | None:
    """Why ``stepper`` with step ``dt`` is unstable for a system with these eigenvalues, or None.

    Only decaying modes (``Re lambda < 0``) are checked: a mode whose exact solution decays
    but whose step factor ``|R(lambda dt)|`` exceeds 1 blows up numerically. Among those, the
    message names the mode that needs the smallest step (for real spectra, the most negative
    eigenvalue) and the step that would make every offending mode stable
    (:func:`unstable_mode` with no tolerance, :func:`describe_mode` words it).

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
    mode = unstable_mode(stepper, eigenvalues, dt)
    return None if mode is None else describe_mode(mode, stepper.name, dt)


def describe_mode(
    mode: UnstableMode,
    method: str,
    dt: float,
    place: str = "",
    alternative: str | None = "backward-euler",
) -> str:
    """The words of :func:`stiffness_hint` for ``mode`` of ``method`` at step ``dt``.

    ``place`` (e.g. ``"at the start point"``) goes before the advice; ``alternative`` is the
    method it offers besides a smaller step (see :meth:`UnstableMode.advice`).
    """
    where = f" {place}" if place else ""
    return (
        f"dt = {dt:.6g} exceeds the stability limit of {method} for the fastest mode "
        f"lambda = {_format(mode.eigenvalue)} (|R(lambda dt)| = {mode.growth:.6g}){where}: "
        f"{mode.advice(alternative)}"
    )


def _format(lam: complex) -> str:
    if lam.imag == 0:
        return f"{lam.real:.6g}"
    return f"{lam.real:.6g}{lam.imag:+.6g}j"
