"""The one check before an explicit fixed-step run: is ``dt`` inside the method's stability region?

Every route that steps a model with an explicit fixed-step method calls :func:`check_step` with
the method, the Jacobian of the closed loop at the start point and ``dt``, before the first
step: :func:`symdyn.simulate` (``euler``, ``rk2``, ``rk4`` and CasADi's ``casadi-rk``),
:meth:`CompiledModel.trajectory <symdyn.compiled.casadi_c.CompiledModel.trajectory>` and
:meth:`BatchKernel.run <symdyn.compiled.batch.BatchKernel.run>` (RK4 in C; every row of a
batch) and Monte-Carlo campaigns (:func:`symdyn.montecarlo.preflight.check_campaign_step`, at
the nominal sample). A step outside the region is refused with
:class:`~symdyn.errors.UnstableStepError`, which names the method, ``dt``, the fastest
offending mode and the largest stable ``dt``, unless the caller passes
``allow_unstable=True``; then the run goes on, watched by the growth guard
(:func:`growth_guard`, :func:`first_growth`), which stops it with
:class:`~symdyn.errors.DivergenceError` once the states grow past :data:`GROWTH_LIMIT` times
their initial scale.

Decisions, and why:

- *Which modes.* A mode is judged only if it decays, ``Re lambda < -delta``. A growing mode is
  physics, not a step-size problem; an undamped one (``Re lambda = 0``: the double integrator,
  an oscillator) is left alone too, although forward Euler amplifies it at every ``dt``
  (``|1 + i w dt| > 1``): refusing it would refuse Euler on every undamped example, and the
  growth per step, ``(w dt)^2 / 2``, is an accuracy matter the user chooses ``dt`` for. RK4's
  region holds the imaginary axis up to ``|w| dt = 2 sqrt(2)``, so for RK4 an undamped mode is
  stable inside that anyway.
- *The margin* ``delta``. ``numpy.linalg.eigvals`` is backward stable: its eigenvalues are
  exact for ``J + E`` with ``||E||_2`` of the order of ``n eps ||J||_2``. The check takes
  ``delta = n eps ||J||_F`` (``||J||_F >= ||J||_2``) as each eigenvalue's uncertainty (exact
  for a normal ``J``, optimistic for an ill-conditioned eigenvalue): a mode is refused only
  if ``|R(z)| - |R'(z)| dt delta > 1`` (:func:`~symdyn.simulation.integrators.stability.
  unstable_mode`), so an eigenvalue that is on the boundary to rounding is accepted, and a
  computed ``-1e-17 + 3i`` of an undamped mode is not taken for a decaying one.
- *casadi-rk* takes :data:`CASADI_RK_STEPS` classical RK4 steps per grid interval
  (CasADi's ``number_of_finite_elements``, set in
  :mod:`symdyn.simulation.casadi_integrators`): its step is ``dt / CASADI_RK_STEPS``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import numpy as np

from ..checks import time_step
from ..errors import DivergenceError, ShapeError, UnstableStepError
from ..model.lowering import lower
from ..model.model import Model
from .integrators import METHODS, AbstractStepper, get_stepper
from .integrators.stability import UnstableMode, describe_mode, ray_limit, unstable_mode

__all__ = [
    "ALLOW",
    "CASADI_RK_STEPS",
    "GROWTH_LIMIT",
    "check_step",
    "eigenvalue_tolerance",
    "first_growth",
    "growth_guard",
    "initial_scale",
    "method_stepper",
    "model_jacobians",
    "singular_rows",
]

#: RK4 steps of ``casadi-rk`` per grid interval (CasADi's ``number_of_finite_elements``).
CASADI_RK_STEPS = 1

#: After ``allow_unstable``: a run whose states grow past this factor of their initial scale
#: (:func:`initial_scale`) has diverged. An unstable mode grows geometrically, so it passes
#: any such factor within a few more steps; 1e8 leaves a legitimate transient ample room.
GROWTH_LIMIT = 1e8

#: The end of the refusal: how to run anyway.
ALLOW = "allow_unstable=True (--allow-unstable on the command line) runs it anyway"


def method_stepper(method: str) -> tuple[AbstractStepper, int] | None:
    """The explicit stepper behind ``method`` and its steps per grid interval, or None.

    None for the implicit and adaptive methods (``backward-euler``, ``cvodes``, ``idas``,
    ``collocation``), which :func:`check_step` does not concern.

    Examples
    --------
    >>> method_stepper("casadi-rk")
    (<ExplicitRungeKutta 'rk4', order 4>, 1)
    >>> method_stepper("cvodes") is None
    True
    """
    if method == "casadi-rk":
        return get_stepper("rk4"), CASADI_RK_STEPS
    stepper = METHODS.get(method) if isinstance(method, str) else None
    if stepper is None or stepper.implicit:
        return None
    return stepper, 1


def eigenvalue_tolerance(jacobian: np.ndarray) -> np.ndarray:
    """``n eps ||J||_F`` per matrix: the uncertainty of ``eigvals(J)``, shape ``J.shape[:-2]``."""
    J = np.asarray(jacobian, dtype=float)
    n = J.shape[-1]
    return n * np.finfo(float).eps * np.linalg.norm(J, axis=(-2, -1))


def check_step(
    stepper: AbstractStepper,
    jacobian: np.ndarray,
    dt: float,
    *,
    method: str | None = None,
    substeps: int = 1,
    allow_unstable: bool = False,
    where: Callable[[int | None], str] | None = None,
    override: str = ALLOW,
    alternative: str | None = "backward-euler",
) -> str | None:
    """Refuse ``dt`` if it puts a decaying mode of ``jacobian`` outside ``stepper``'s region.

    Parameters
    ----------
    stepper : AbstractStepper
        An explicit method (an implicit one is never refused).
    jacobian : ndarray, shape (n, n) or (N, n, n)
        The closed loop's ``d f / d x`` at the start point, or at each of N points (a batch's
        rows; the points of a nominal trajectory). Points where it is not finite are not
        judged (the non-finite guards report them).
    dt : float
        The grid step.
    method : str, optional
        The name to show (default ``stepper.name``; e.g. ``"casadi-rk"``).
    substeps : int
        Steps of ``stepper`` per grid interval: each has length ``dt / substeps``.
    allow_unstable : bool
        Return the reason instead of raising.
    where : callable, optional
        ``where(row)`` words the point (``row`` None for a single matrix), e.g.
        ``"at the start point"``; default: nothing, or ``"in batch row i of N"``.
    override : str
        How to run it anyway, the end of the message (default :data:`ALLOW`).
    alternative : str or None
        The method the advice offers besides a smaller step (None: only the step).

    Returns
    -------
    str or None
        None if ``dt`` is stable at every point; the reason if not and ``allow_unstable``.

    Raises
    ------
    UnstableStepError
        ``dt`` is unstable at some point and not ``allow_unstable``: the message names the
        method, ``dt``, the fastest offending mode (of the point needing the smallest step),
        ``|R(lambda dt)|``, the largest stable ``dt`` and the point.
    ShapeError
        ``jacobian`` is not square.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn.simulation.integrators import get_stepper
    >>> check_step(get_stepper("euler"), np.array([[-1000.0]]), 0.001) is None
    True
    >>> check_step(get_stepper("euler"), np.array([[-1000.0]]), 0.01)
    Traceback (most recent call last):
    ...
    symdyn.errors.UnstableStepError: dt = 0.01 exceeds the stability limit of euler for the \
fastest mode lambda = -1000 (|R(lambda dt)| = 9): use dt < 0.002 or backward-euler; \
allow_unstable=True (--allow-unstable on the command line) runs it anyway
    """
    dt = time_step(dt)
    if stepper.implicit:
        return None
    J = np.asarray(jacobian, dtype=float)
    if J.ndim not in (2, 3) or J.shape[-1] != J.shape[-2]:
        raise ShapeError(f"jacobian must have shape (n, n) or (N, n, n), got {J.shape}")
    single = J.ndim == 2
    stack = J[None] if single else J
    h = dt / substeps
    found = _worst(stepper, stack, h)
    if found is None:
        return None
    row, mode = found
    mode = dataclasses.replace(mode, dt_max=mode.dt_max * substeps)  # in grid steps
    name = method or stepper.name
    if where is not None:
        place = where(None if single else row)
    else:
        place = "" if single else f"in batch row {row} of {len(stack)}"
    reason = describe_mode(mode, name, dt, place, alternative)
    if substeps != 1:
        reason += f" ({name} takes {substeps} {stepper.name} steps of dt / {substeps} each)"
    if allow_unstable:
        return reason
    raise UnstableStepError(f"{reason}; {override}", method=name, dt=dt, dt_max=mode.dt_max,
                            eigenvalue=mode.eigenvalue)  # fmt: skip


def _worst(
    stepper: AbstractStepper, stack: np.ndarray, h: float
) -> tuple[int, UnstableMode] | None:
    """The (row, UnstableMode) needing the smallest step among the rows of ``stack``, or None.

    Two vectorised screens first: a row with ``||J||_inf h <= r`` (:func:`_left_disk`) has all
    its eigenvalues inside the method's region and needs no eigenvalues; then, over every
    eigenvalue, ``|R(z)| > 1`` (necessary for a refusal). The exact test of
    :func:`unstable_mode` runs on the few rows left.
    """
    judged = np.isfinite(stack).all(axis=(-2, -1))
    radius = _left_disk(stepper)
    if radius > 0:  # spectral radius <= ||J||_inf
        with np.errstate(invalid="ignore"):
            judged &= ~(np.abs(stack).sum(axis=-1).max(axis=-1) * h <= radius)
    if not judged.any():
        return None
    rows = np.flatnonzero(judged)
    lambdas = np.linalg.eigvals(stack[rows])
    delta = eigenvalue_tolerance(stack[rows])
    R = stepper.stability_polynomial
    with np.errstate(over="ignore", invalid="ignore"):
        growth = np.abs(R(lambdas * h))
    suspect = ((growth > 1.0) & (lambdas.real < -delta[:, None])).any(axis=1)
    best = None
    for i in np.flatnonzero(suspect):
        mode = unstable_mode(stepper, lambdas[i], h, float(delta[i]))
        if mode is not None and (best is None or mode.dt_max < best[1].dt_max):
            best = (int(rows[i]), mode)
    return best


@functools.cache
def _left_disk(stepper: AbstractStepper) -> float:
    """A radius ``r`` such that ``{|z| <= r, Re z <= 0}`` lies in the stepper's region, or 0.

    The smallest ray limit over the directions of the upper left quadrant, every half degree
    (the region is symmetric about the real axis), less 5% for the directions between them
    (the ray limit varies smoothly: for RK4 the minimum on this grid, 2.61564, is within 1e-4
    of the minimum on a 4001-direction grid, 2.61559, at 122.75 degrees; r = 2.485). Euler
    and RK2 give 0: their regions touch the imaginary axis only at 0.
    """
    R = stepper.stability_polynomial
    limits = []
    for theta in np.linspace(np.pi / 2, np.pi, 181):
        r = ray_limit(R, complex(np.cos(theta), np.sin(theta)), 10.0)
        limits.append(10.0 if r is None else r)
    return 0.95 * min(limits)


def initial_scale(x0: np.ndarray) -> np.ndarray:
    """Each trajectory's scale: ``max_i |x0_i|`` (shape ``x0.shape[:-1]``); 1 where x0 = 0.

    An initial state of zeros has no scale of its own; one unit of the states stands in.
    """
    scale = np.max(np.abs(np.asarray(x0, dtype=float)), axis=-1)
    return np.where(scale > 0, scale, 1.0)


def growth_guard(
    reason: str,
    method: str,
    x0: np.ndarray,
    post_step: Callable[[float, np.ndarray], np.ndarray] | None = None,
    stability_limit: float | None = None,
) -> Callable[[float, np.ndarray], np.ndarray]:
    """A ``post_step`` hook that stops a run allowed to be unstable once it has diverged.

    The hook raises :class:`~symdyn.errors.DivergenceError` (naming ``t``, the method and
    ``reason``) when a trajectory's largest ``|x_i|`` passes :data:`GROWTH_LIMIT` times its
    :func:`initial_scale`; otherwise it hands ``x`` to ``post_step``.
    """
    limit = GROWTH_LIMIT * initial_scale(x0)

    def guard(t: float, x: np.ndarray) -> np.ndarray:
        size = np.max(np.abs(x), axis=-1)
        if np.any(size > limit):
            raise DivergenceError(
                f"{method} diverged by t = {t:.6g} s (the states grew past {GROWTH_LIMIT:.0e} "
                f"times their initial scale): {reason}",
                stability_limit=stability_limit,
                t=t,
            )
        return x if post_step is None else post_step(t, x)

    return guard


def first_growth(t: np.ndarray, X: np.ndarray, x0: np.ndarray | None) -> float | None:
    """The first time of ``t`` (K,) at which ``X`` (K, n) or (K, N, n) is non-finite or has
    grown past :data:`GROWTH_LIMIT` times the :func:`initial_scale` of ``x0`` (``x0`` None:
    only non-finite); or None."""
    limit = np.inf if x0 is None else GROWTH_LIMIT * initial_scale(x0)
    with np.errstate(invalid="ignore"):
        size = np.max(np.abs(X), axis=-1)
        bad = ~np.isfinite(size) | (size > limit)
    bad = bad.reshape(len(t), -1).any(axis=1)
    return float(t[np.argmax(bad)]) if bad.any() else None


def model_jacobians(
    model: Model, x: np.ndarray, u: np.ndarray, p: np.ndarray, t: float | np.ndarray = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """``df/dx`` (N, n, n) and ``df/du`` (N, n, m) at N points with their own parameters.

    ``x`` (N, n), ``u`` (N, m), ``p`` (N, np), ``t`` a time or one per point (N,): the model's
    one lowering
    (:func:`symdyn.model.lowering.lower`, its ``jacobians`` block), vectorised over the rows.
    Singularities are not checked here: values at one are not finite and are not judged.
    """
    lowered = lower(model)
    fn = lowered.function(lowered.jacobians, "numpy", "txup")
    N = x.shape[0]
    n, m = model.n_states, model.n_inputs
    with np.errstate(all="ignore"):
        values = fn(_time(t), *x.T, *u.T, *p.T)
    flat = np.empty((N, n * n + n * m))
    for k, value in enumerate(values):
        flat[:, k] = np.broadcast_to(np.asarray(value, dtype=float), (N,))
    return flat[:, : n * n].reshape(N, n, n), flat[:, n * n :].reshape(N, n, m)


def singular_rows(
    model: Model, x: np.ndarray, u: np.ndarray, p: np.ndarray, t: float | np.ndarray = 0.0
) -> np.ndarray:
    """Which of N points lie at one of the model's declared singularities, (N,) bool.

    ``|guard| < tolerance`` for a guard of the lowering (gimbal lock): the Jacobian there is
    huge but finite, and says nothing about the step; the singularity guards report it.
    """
    N = x.shape[0]
    hit = np.zeros(N, dtype=bool)
    if not model.singularities:
        return hit
    lowered = lower(model)
    fn = lowered.function(lowered.guards, "numpy", "txup")
    with np.errstate(all="ignore"):
        values = fn(_time(t), *x.T, *u.T, *p.T)
    for value, sing in zip(values, model.singularities):
        hit |= np.broadcast_to(np.abs(np.asarray(value, dtype=float)) < sing.tolerance, (N,))
    return hit


def _time(t: float | np.ndarray) -> float | np.ndarray:
    return float(t) if np.ndim(t) == 0 else np.asarray(t, dtype=float)
