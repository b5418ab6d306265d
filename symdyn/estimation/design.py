"""A steady-state Kalman filter designed at an operating point: what ``symdyn kalman`` prints.

:func:`kalman_design` linearises a model at a point, discretises it (ZOH), discretises the
process noise on the named inputs by Van Loan's method, takes the named measurements' exact
``H`` and their ``R``, checks observability (the rank and the modes no reading sees) and,
where the pair is detectable, solves for the steady-state gain and covariances with the
checked :func:`symdyn.dlqe`. The :class:`KalmanDesign` renders itself as text and JSON.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import ModelError
from ..interop.control.estimator import dlqe, observability
from ..linear.discretize import discretize_linearization
from ..linear.linearize import linearize
from ..linear.noise import discretize_noise_linearization
from ..model.measurements import measurement_set
from ..model.model import Model
from ..model.process_noise import process_noise
from ..tables import matrix_json, matrix_text
from .kalman import steady_state_of

__all__ = ["KalmanDesign", "kalman_design"]


@dataclass(frozen=True)
class KalmanDesign:
    """A discrete steady-state Kalman filter at an operating point, and its observability.

    Attributes
    ----------
    model : str
    dt : float
    state_names, measurement_names, noise_inputs : tuple of str
    Qc : ndarray
        The power spectral density of the noise on ``noise_inputs``.
    Ad, Qd, H, R : ndarray
        The ZOH transition, the process noise over a step, the measurement Jacobian and
        the readings' noise covariance.
    rank : int
        The observability rank of ``(Ad, H)``, out of ``n``.
    unobservable : tuple of tuple of str
        The states of each mode no reading sees.
    K, P_prior, P_post : ndarray or None
        The steady-state update gain and covariances; None where there is none (``note``).
    note : str
    """

    model: str
    dt: float
    state_names: tuple[str, ...]
    measurement_names: tuple[str, ...]
    noise_inputs: tuple[str, ...]
    Qc: np.ndarray
    Ad: np.ndarray
    Qd: np.ndarray
    H: np.ndarray
    R: np.ndarray
    rank: int
    unobservable: tuple[tuple[str, ...], ...]
    K: np.ndarray | None
    P_prior: np.ndarray | None
    P_post: np.ndarray | None
    note: str = ""

    def to_text(self) -> str:
        """Labelled tables: Qc, Ad, Qd, H, R, the observability rank, K and P (what the CLI
        prints)."""
        x, z = list(self.state_names), list(self.measurement_names)
        lines = [f"{self.model}: steady-state Kalman filter, dt = {self.dt}, measuring "
                 f"{', '.join(z)}, process noise on {', '.join(self.noise_inputs)}\n"]  # fmt: skip
        w = list(self.noise_inputs)
        lines += [matrix_text("Qc (noise density)", self.Qc, w, w),
                  matrix_text("Ad", self.Ad, x, x), matrix_text("Qd", self.Qd, x, x),
                  matrix_text("H", self.H, z, x), matrix_text("R", self.R, z, z)]  # fmt: skip
        seen = f"observability rank {self.rank} of {len(x)}"
        if self.unobservable:
            seen += "; unseen: " + "; ".join(", ".join(s) for s in self.unobservable)
        lines.append(seen + "\n")
        if self.K is not None and self.P_post is not None:
            lines += [matrix_text("K (update gain)", self.K, x, z),
                      matrix_text("P (after the update)", self.P_post, x, x)]  # fmt: skip
        if self.note:
            lines.append(f"note: {self.note}\n")
        return "".join(lines).removesuffix("\n")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: names, ``dt``, the matrices as nested lists, ``rank``, ``unobservable``,
        ``K``/``P_prior``/``P_post`` (None where there is no steady state) and ``note``."""

        def m(value: np.ndarray | None) -> Any:
            return None if value is None else matrix_json(value)

        return {"model": self.model, "dt": self.dt, "states": list(self.state_names),
                "measurements": list(self.measurement_names),
                "noise_inputs": list(self.noise_inputs), "Qc": m(self.Qc), "Ad": m(self.Ad),
                "Qd": m(self.Qd),
                "H": m(self.H), "R": m(self.R), "rank": self.rank,
                "unobservable": [list(s) for s in self.unobservable], "K": m(self.K),
                "P_prior": m(self.P_prior), "P_post": m(self.P_post),
                "note": self.note}  # fmt: skip


def kalman_design(
    model: Model,
    dt: float,
    *,
    at: str | None = None,
    x: Mapping[str, float] | None = None,
    u: Mapping[str, float] | None = None,
    params: Mapping[str, float] | None = None,
    measurements: Sequence[str] | None = None,
    noise_inputs: Sequence[str] | None = None,
    psd: float | None = None,
    sigmas: Mapping[str, float] | None = None,
) -> KalmanDesign:
    """The steady-state discrete Kalman filter of ``model`` at a point.

    Parameters
    ----------
    model : Model
    dt : float
        The sampling interval, > 0.
    at, x, u, params
        The operating point, as for :func:`symdyn.linearize`.
    measurements : sequence of str, optional
        The model's measurements read (all by default).
    noise_inputs : sequence of str, optional
        The inputs a white disturbance enters with: by default those that declare a ``psd``
        (:func:`symdyn.process_noise`), or every input when none does.
    psd : float, optional
        Its power spectral density on each of them (``Qc = psd I``); by default each input's
        declared ``psd`` (an input without one is an error: give ``psd``).
    sigmas : mapping of str to float, optional
        Standard deviations replacing the declared ones, by measurement name.

    Raises
    ------
    ModelError
        Unknown measurement or input names, a model without inputs for the noise, bad
        covariances (the errors of the pieces).

    Examples
    --------
    >>> from symdyn import load_model
    >>> d = kalman_design(load_model("double_integrator"), 0.1, at="rest")
    >>> d.rank, d.K.shape
    (2, (2, 1))
    """
    lin = linearize(model, at, x=x, u=u, params=params)
    sensors = measurement_set(model, measurements)
    declared = tuple(i.name for i in model.inputs if i.psd is not None)
    noise = tuple(noise_inputs or declared or model.input_names)
    if not noise:
        raise ModelError(f"model {model.name!r} has no inputs for the process noise to enter")
    if psd is None:
        Qc = process_noise(model, noise, params).Qc
    else:
        Qc = float(psd) * np.eye(len(noise))
    unknown = sorted(set(sigmas or {}) - set(sensors.names))
    if unknown:
        raise ModelError(f"--sigma names {unknown[0]!r}, not one of the measurements read: "
                         f"{', '.join(sensors.names)}")  # fmt: skip
    chosen = tuple(
        replace(mm, sigma=float((sigmas or {})[mm.name])) if mm.name in (sigmas or {}) else mm
        for mm in sensors.measurements
    )
    sensors = replace(sensors, measurements=chosen)
    d = discretize_linearization(lin, dt)
    Ad, Qd = discretize_noise_linearization(lin, Qc, dt, inputs=noise)
    p = np.asarray(model.bind(params).array, dtype=float)
    _, H = sensors.evaluate(0.0, np.asarray(lin.x0), np.asarray(lin.u0), p)
    R = sensors.covariance(params)
    obs = observability(d, H)
    K = P = P_post = None
    note = ""
    try:  # dlqe of the Discretization: its messages name the model's states
        ss = steady_state_of(np.asarray(Ad), H, R, dlqe(d, np.eye(model.n_states), H, Qd, R)[1])
        K, P, P_post = ss.K, ss.P_prior, ss.P_post
    except ModelError as exc:
        note = f"no steady state: {exc}"
    return KalmanDesign(model.name, float(dt), model.state_names, sensors.names, noise, Qc,
                        np.asarray(Ad), np.asarray(Qd), H, R, obs.rank, obs.unobservable_states,
                        K, P, P_post, note)  # fmt: skip
