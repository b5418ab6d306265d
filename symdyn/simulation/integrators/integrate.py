"""Running a stepper over a fixed grid ``t_k = t0 + k dt``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ...checks import count, finite_real
from ...checks import time_step as check_time_step
from ...errors import DivergenceError, NonFiniteError, ShapeError, TimeStepError
from .stepper import JAC, RHS, AbstractStepper

__all__ = ["check_time_step", "integrate_fixed"]


def integrate_fixed(
    stepper: AbstractStepper,
    rhs: RHS,
    t0: float,
    x0: ArrayLike,
    dt: float,
    n_steps: int,
    jac: JAC | None = None,
    post_step: Callable[[float, np.ndarray], np.ndarray] | None = None,
    stop: Callable[[float, np.ndarray, np.ndarray], bool] | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Take ``n_steps`` steps of ``stepper`` from ``(t0, x0)``, or fewer if ``stop`` says so.

    Parameters
    ----------
    stepper : AbstractStepper
        E.g. ``get_stepper("rk4")``.
    rhs : callable
        ``rhs(t, x) -> dx/dt`` for ``x`` of shape ``(n,)`` or ``(N, n)``.
    t0 : float
    x0 : array_like, shape (n,) or (N, n)
        One initial state, or a batch of ``N``.
    dt : float
        The step, > 0.
    n_steps : int
        >= 1.
    jac : callable, optional
        ``jac(t, x) -> d rhs/dx``; required by implicit steppers.
    post_step : callable, optional
        ``x = post_step(t_{k+1}, x)`` after each step (e.g. angle wrapping).
    stop : callable, optional
        ``stop(t_{k+1}, x_k, x_{k+1})`` after each step; True ends the run there (a terminal
        event between the two states), and the arrays returned end at step ``k + 1``.

    Returns
    -------
    t : numpy.ndarray, shape (n_steps + 1,)
        ``t0 + k dt`` (not accumulated, so no drift); shorter when ``stop`` ended the run.
    X : numpy.ndarray, shape (n_steps + 1, n) or (n_steps + 1, N, n)
    n_evals : int
        rhs calls in all (a call on a batch counts once).

    Raises
    ------
    TimeStepError
        ``dt`` is not a positive finite number, or ``n_steps`` is not an integer >= 1.
    DivergenceError
        A state became non-finite; the run stops there. ``stability_limit`` carries the
        explicit stepper's limit of ``|lambda| dt`` (compare with the model's eigenvalues,
        e.g. with :func:`~symdyn.simulation.integrators.stiffness_hint`).

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn.simulation.integrators import get_stepper
    >>> t, X, n = integrate_fixed(get_stepper("rk4"), lambda t, x: -x, 0.0, [1.0], 0.1, 10)
    >>> t.shape, X.shape, n
    ((11,), (11, 1), 40)
    >>> bool(abs(X[-1, 0] - np.exp(-1.0)) < 1e-6)
    True
    """
    if not isinstance(stepper, AbstractStepper):
        raise TypeError(f"stepper must be an AbstractStepper (see get_stepper), got {stepper!r}")
    dt = check_time_step(dt)
    n_steps = count(n_steps, "n_steps", error=TimeStepError)
    t0 = finite_real(t0, "t0")
    x = np.array(x0, dtype=float)
    if x.ndim not in (1, 2) or x.shape[-1] == 0:
        raise ShapeError(f"x0 must have shape (n,) or (N, n), got {x.shape}")
    if not np.isfinite(x).all():
        raise NonFiniteError("x0 holds NaN or infinity")

    t = float(t0) + dt * np.arange(n_steps + 1)
    X = np.empty((n_steps + 1, *x.shape))
    X[0] = x
    n_evals = 0
    # overflow is how divergence shows; it is reported once, below, not as a wall of warnings
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            x, n = stepper.step(rhs, float(t[k]), x, dt, jac)
            n_evals += n
            finite = np.isfinite(x)
            if not finite.all():
                raise _divergence(stepper, k + 1, float(t[k + 1]), dt, finite)
            if post_step is not None:
                y = np.asarray(post_step(float(t[k + 1]), x), dtype=float)
                if y.shape != x.shape:
                    raise ShapeError(
                        f"post_step(t, x) returned shape {y.shape} for x of shape {x.shape}"
                    )
                x = y
            X[k + 1] = x
            if stop is not None and stop(float(t[k + 1]), X[k], x):
                return t[: k + 2].copy(), X[: k + 2].copy(), n_evals
    return t, X, n_evals


def _divergence(
    stepper: AbstractStepper, step: int, t: float, dt: float, finite: np.ndarray
) -> DivergenceError:
    if finite.ndim == 1:
        rows, where = None, ""
    else:
        rows = tuple(int(r) for r in np.flatnonzero(~finite.all(axis=1)))
        shown = ", ".join(str(r) for r in rows[:10]) + (", ..." if len(rows) > 10 else "")
        where = f" in batch rows {shown} ({len(rows)} of {len(finite)})"
    limit = stepper.stability_limit
    if limit is not None:
        why = (
            f"{stepper.name} is stable only for |lambda| dt <= {limit:.6g} on the negative real "
            f"axis; if the model's fastest mode has |lambda| > {limit / dt:.6g} 1/s, use "
            f"dt < {limit:.6g} / |lambda| or backward-euler"
        )
    else:
        why = (
            f"{stepper.name} is A-stable, so the solution itself blows up here, or rhs met an "
            "invalid operation"
        )
    return DivergenceError(
        f"the state became non-finite at step {step} (t = {t:.6g}){where} with "
        f"{stepper.name}, dt = {dt:.6g}: {why}",
        stability_limit=limit, step=step, t=t, rows=rows,
    )  # fmt: skip
