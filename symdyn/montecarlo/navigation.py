"""The ``[navigation]`` section of a campaign spec: a filter in the loop, written as equations.

.. code-block:: toml

    [navigation]
    measurements = ["x_fix", "y_fix", "z_fix", "p_gyro", "q_gyro", "r_gyro"]
    rate = 50.0          # Hz: the sensors' sampling rate, or a table by reading:
    # rate = { x_fix = 10.0, y_fix = 10.0, z_fix = 10.0, p_gyro = 500.0, ... }
    filter = "ekf"       # or "steady": the constant gain of the filter at the start point
    updates = "discrete" # or "continuous" (the default): how the readings enter the filter

The filter is the continuous-time extended Kalman filter (Kalman-Bucy) of the model, run
beside the true state in every sample (:mod:`symdyn.montecarlo.closed_loop` writes it into
the campaign's equations)::

    xh' = f(xh, u_known) + K (y - h(xh)),      K = P H' Rc^-1
    P'  = F P + P F' + G Qc G' - P H' Rc^-1 H P

with ``F = df/dx`` and ``H = dh/dx`` at the estimate, ``G = df/du`` of the inputs that
declare a process noise (their ``psd``, ``Qc``: :func:`symdyn.process_noise`), and ``Rc`` the
readings' noise density, ``sigma^2 / rate``: a sensor of standard deviation ``sigma``
sampled at ``rate`` is, for a filter much slower than the rate, white noise of that density
(the continuous limit of the discrete filter). Every reading ``y = h(x) + v`` is made of the
true state and a white noise source of density ``Rc`` (a ``[noise]`` stream of its own,
``<reading>_noise``). The filter starts at the nominal initial state with ``P`` the variances
of the ``[x0]`` dispersions: the initial estimation error is the dispersion itself.
``u_known`` is what the filter knows of the inputs: the commands of ``[control]`` (not the
noise on them), the start point's values of the others (a wind it cannot see).

``filter = "steady"`` replaces ``K`` by its value at the start point (the stabilising solution
of the filter's algebraic Riccati equation, :func:`scipy.linalg.solve_continuous_are`) and
drops ``P``: the steady-state filter, for a vehicle held near a point (hover).

``updates = "discrete"`` runs the EKF as GNC flight software does, continuous-discrete: between
readings the estimate and ``P`` are only predicted (``xh' = f(xh, u_known)``, ``P' = F P + P
F' + G Qc G'``), and each reading updates them when it is taken, every ``1 / (rate dt)``
steps (an integer: a rate that does not divide the grid is refused), by the Kalman update of
a scalar reading of variance ``R = sigma^2``, the readings due at a step in their listed
order (sequential updates, exact for independent readings)::

    s = H P H' + R,   K = P H' / s,   xh <- xh + K (y - h(xh)),   P <- P - K s K'

with ``H = dh/dx`` at the estimate before that reading's update (the update map is
:mod:`symdyn.montecarlo.filter_updates`). Each reading's noise is a white ``[noise]`` stream
held over the step that ends at the update, of variance ``sigma^2``. A discrete filter may
converge in one update, so no bandwidth limit applies to it.

A continuous filter stands for a discrete one only while it is slower than its readings
come. The filter is refused where its fastest mode at the start (for the EKF, at its
initial covariance and at its steady state, where that exists) has ``|lambda|`` above the
fastest reading's rate, i.e. a time constant shorter than one sample: give such a reading
a higher rate, or start the filter less uncertain (a filter very uncertain of a state that
is read accurately converges in one update, which a continuous filter cannot represent).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import DispersionError
from ..model.model import Model
from .dispersion import check_keys

__all__ = ["FILTERS", "UPDATES", "NavigationSpec"]

#: The filters ``filter = ...`` may name.
FILTERS = ("ekf", "steady")

#: How readings may enter the filter, ``updates = ...``.
UPDATES = ("continuous", "discrete")


@dataclass(frozen=True)
class NavigationSpec:
    """``[navigation]``: the readings a filter in the loop takes, their rate, the filter.

    Parameters
    ----------
    measurements : sequence of str
        Names of the model's measurements (:attr:`symdyn.Model.measurements`).
    rate : float or mapping of str to float
        Their sampling rate, Hz (> 0): one for all, or one per reading.
    filter : {"ekf", "steady"}
    updates : {"continuous", "discrete"}
        The Kalman-Bucy filter, or updates at each reading's rate (``"ekf"`` only).
    """

    measurements: tuple[str, ...]
    rate: float | Mapping[str, float]
    filter: str = "ekf"
    updates: str = "continuous"

    def __post_init__(self) -> None:
        names = self.measurements
        if isinstance(names, str) or not isinstance(names, Sequence) or not names:
            raise DispersionError(f"[navigation] measurements must be a list of reading names, "
                                  f"not {names!r}")  # fmt: skip
        if len(set(names)) != len(names) or not all(isinstance(n, str) and n for n in names):
            raise DispersionError(f"[navigation] measurements must be names, each once: {names!r}")
        object.__setattr__(self, "measurements", tuple(names))
        rates = self.rate if isinstance(self.rate, Mapping) else dict.fromkeys(names, self.rate)
        if set(rates) != set(names):
            raise DispersionError(f"[navigation] rate must give every reading a rate (and only "
                                  f"those): {', '.join(names)}")  # fmt: skip
        for name, rate in rates.items():
            ok = isinstance(rate, int | float) and not isinstance(rate, bool)
            if not ok or not (math.isfinite(rate) and rate > 0):
                raise DispersionError(f"[navigation] rate of {name} must be a number > 0 (Hz), "
                                      f"not {rate!r}")  # fmt: skip
        if isinstance(self.rate, Mapping):
            object.__setattr__(self, "rate", {k: float(rates[k]) for k in names})
        else:
            object.__setattr__(self, "rate", float(self.rate))
        if self.filter not in FILTERS:
            raise DispersionError(f"[navigation] filter must be one of {', '.join(FILTERS)}, "
                                  f"not {self.filter!r}")  # fmt: skip
        if self.updates not in UPDATES:
            raise DispersionError(f"[navigation] updates must be one of {', '.join(UPDATES)}, "
                                  f"not {self.updates!r}")  # fmt: skip
        if self.updates == "discrete" and self.filter != "ekf":
            raise DispersionError("[navigation] updates = \"discrete\" runs the EKF: its gain "
                                  "follows P from update to update; use filter = \"ekf\" (or "
                                  "updates = \"continuous\" for the steady gain)")  # fmt: skip

    @classmethod
    def from_dict(cls, d: Any) -> NavigationSpec:
        """The section of a spec file."""
        if not isinstance(d, Mapping):
            raise DispersionError(f"[navigation] must be a table, got {d!r}")
        check_keys(d, ("measurements", "rate", "filter", "updates"), "[navigation]")
        for key in ("measurements", "rate"):
            if key not in d:
                raise DispersionError(f"[navigation] needs {key}")
        return cls(d["measurements"], d["rate"], d.get("filter", "ekf"),
                   d.get("updates", "continuous"))  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The section as the spec file writes it."""
        rate = dict(self.rate) if isinstance(self.rate, Mapping) else self.rate
        out = {"measurements": list(self.measurements), "rate": rate, "filter": self.filter}
        return out | ({"updates": self.updates} if self.updates != "continuous" else {})

    def rates(self) -> tuple[float, ...]:
        """Each reading's rate, Hz, in order."""
        if isinstance(self.rate, Mapping):
            return tuple(self.rate[name] for name in self.measurements)
        return (float(self.rate),) * len(self.measurements)

    def every(self, dt: float) -> tuple[int, ...]:
        """Each reading's steps between discrete updates, ``1 / (rate dt)``.

        Raises
        ------
        DispersionError
            A rate whose period is not a whole number of steps (to 1e-9 of a step).
        """
        out = []
        for name, rate in zip(self.measurements, self.rates()):
            steps = 1.0 / (rate * dt)
            if round(steps) < 1 or abs(steps - round(steps)) > 1e-9 * steps:
                raise DispersionError(
                    f"[navigation] {name} is read at {rate:g} Hz, every {steps:.6g} steps of "
                    f"dt = {dt:g} s: discrete updates fall on the grid; give a rate whose "
                    "period is a whole number of steps (at most 1 / dt)"
                )
            out.append(int(round(steps)))
        return tuple(out)

    def validate(self, model: Model) -> None:
        """Refuse readings the model does not declare."""
        known = tuple(m.name for m in model.measurements)
        for name in self.measurements:
            if name not in known:
                raise DispersionError(
                    f"[navigation] measurements: model {model.name!r} has no measurement "
                    f"{name!r}; its measurements are {', '.join(known) or 'none'}"
                )
