"""A campaign's time step, checked before any sample is run: :func:`check_campaign_step`.

Both engines of a campaign step classical RK4 with the spec's ``dt``. Before the first chunk,
:func:`check_campaign_step` runs the one pre-run check of every explicit fixed-step route,
:func:`symdyn.simulation.step_check.check_step`, on the campaign's *nominal sample*: the spec's
nominal initial state and inputs (:meth:`Spec.nominal <symdyn.montecarlo.spec.Spec.nominal>`:
the start point with every dispersed quantity at its median) and the bound parameters.

It judges the nominal trajectory, not only its start. The start point alone misses what
makes a step too large for a campaign: an entry vehicle starts in a near-vacuum, with modes
of a few 1e-3 1/s, and meets its fast modes (drag, in dense air) only later. So the nominal
sample is stepped with RK4 at the campaign's own ``dt`` (:func:`symdyn.simulate`, NumPy, one
trajectory, to the spec's event or ``t_final``, inputs not clipped: as the engines run it)
and the Jacobian ``df/dx`` is judged at every point it reaches, the start and the event's
crossing included. A nominal that becomes non-finite (physics can blow up too, ``x' = x^2``)
or reaches a declared singularity is judged on the points before; either is the samples' own
outcome to report (``diverged``, ``singular``), not a step-size error.

Cost: one trajectory on the NumPy backend, a small part of any campaign of many samples.

Example (``mars_entry``: the shipped ``dt = 0.1`` s passes; ``dt = 50`` s is refused):

>>> from symdyn import load_model
>>> from symdyn.montecarlo.spec import load_spec
>>> import dataclasses
>>> model, spec = load_model("mars_entry"), load_spec("mars_entry_edl")
>>> check_campaign_step(model, spec) is None
True
>>> check_campaign_step(model, dataclasses.replace(spec, dt=50.0))  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
symdyn.errors.UnstableStepError: dt = 50 exceeds the stability limit of the campaign's RK4 ...
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import DivergenceError, EventError, SingularityError
from ..model.model import Model
from ..model.params import BoundParams
from ..simulation.inputs import LinearFeedback
from ..simulation.integrators import get_stepper
from ..simulation.simulate import simulate
from ..simulation.step_check import check_step, model_jacobians, singular_rows
from .control import campaign_law
from .engines import LinearLaw
from .spec import Spec

__all__ = ["OVERRIDE", "check_campaign_step"]

#: The end of the refusal: what to change, or how to run anyway.
OVERRIDE = "lower [simulation] dt in the spec, or run the campaign anyway with allow_unstable"


def check_campaign_step(
    model: Model,
    spec: Spec,
    params: BoundParams | None = None,
    *,
    allow_unstable: bool = False,
) -> str | None:
    """Refuse a campaign whose ``dt`` is unstable for RK4 along its nominal trajectory.

    Parameters
    ----------
    model : Model
    spec : Spec
        The campaign (its ``dt``, ``t_final``, ``event`` and nominal sample).
    params : BoundParams, optional
        The campaign's bound parameters (:meth:`symdyn.Model.bind`); the defaults if None.
    allow_unstable : bool
        Return the reason instead of raising.

    Returns
    -------
    str or None
        None if ``dt`` is stable at every point of the nominal trajectory; the reason if it is
        not and ``allow_unstable``.

    Raises
    ------
    UnstableStepError
        Naming ``dt``, the fastest offending mode, where on the nominal trajectory (the time)
        and the largest stable ``dt`` there.
    DivergenceError
        The nominal sample itself becomes non-finite with RK4 at ``dt`` but not, or more
        than a step later, at ``dt / 4``: a step-size failure the points before it did not
        show (a filter's Riccati equation overshooting in its first steps), which every
        sample would meet. A nominal that blows up at the same time whatever the step
        (``x' = x^2``) is physics, not refused.
    DispersionError
        The spec does not fit the model (:meth:`Spec.nominal`).
    """
    params = model.bind(params)
    x0, u0 = spec.nominal(model, params)
    # the closed loop (or the zero gain under noise): its nominal and its Jacobian
    law, u0 = campaign_law(model, spec.control, spec.noise, params, u0)
    t, X, blown = _nominal_path(model, spec, params, x0, u0, law)
    U = np.broadcast_to(u0, (len(t), model.n_inputs))
    if law is not None:
        U = law.at(X, U)
    P = np.broadcast_to(params.array, (len(t), len(params.array)))
    J, B = model_jacobians(model, X, U, P, t)
    if law is not None:  # f_x + f_u du/dx, du/dx = -K where the input is not clipped
        raw = u0 - (X - law.x_ref) @ law.K.T
        inside = (raw >= law.lower) & (raw <= law.upper)
        J = J - np.einsum("knm,mj,km->knj", B, law.K, inside.astype(float))
    J[singular_rows(model, X, U, P, t)] = np.nan  # not judged: the samples report singular

    def where(row: int | None) -> str:
        if not row:
            return "at the start point of the nominal sample"
        return f"at t = {t[row]:.6g} s of the nominal trajectory (RK4 at this dt)"

    reason = check_step(get_stepper("rk4"), J, spec.dt, method="the campaign's RK4",
                        allow_unstable=allow_unstable, where=where, override=OVERRIDE,
                        alternative=None)  # fmt: skip
    if reason is None and blown is not None:
        fine, _, _ = _nominal_path(model, spec, params, x0, u0, law, dt=spec.dt / 4)
        if fine[-1] > t[-1] + spec.dt:  # finer steps go further: the step is to blame
            reason = (f"the campaign's nominal sample (no dispersion, no noise) diverges at "
                      f"dt = {spec.dt:g} but not at dt / 4: {blown}")  # fmt: skip
            if not allow_unstable:
                raise DivergenceError(f"{reason}; {OVERRIDE}")
    return reason


def _nominal_path(
    model: Model, spec: Spec, params: BoundParams, x0: np.ndarray, u0: np.ndarray,
    law: LinearLaw | None = None, dt: float | None = None,
) -> tuple[np.ndarray, np.ndarray, str | None]:  # fmt: skip
    """The nominal sample's times (K,) and states (K, n), stepped as the campaign steps it
    (under ``law``, saturated at its bounds, as the engines run it), and the message of its
    divergence (None if it stayed finite)."""
    times, states = [0.0], [x0]

    def record(t: float, x: np.ndarray) -> np.ndarray:
        times.append(t)
        states.append(np.array(x, dtype=float))
        return x

    try:
        inputs: Any = u0 if law is None else LinearFeedback(u0, law.K, law.x_ref)
        traj = simulate(model, x0, inputs, t_final=spec.t_final, dt=dt or spec.dt, method="rk4",
                        params=params, saturate=law is not None, event=spec.event,
                        post_step=record, allow_unstable=True)  # fmt: skip
    except (DivergenceError, SingularityError, EventError) as exc:
        # blown up, singular or started past the event: judge the points reached before
        X = np.array(states)
        finite = np.isfinite(X).all(axis=1)
        blown = str(exc) if isinstance(exc, DivergenceError) else None
        return np.array(times)[finite], X[finite], blown
    return traj.t, traj.x, None
