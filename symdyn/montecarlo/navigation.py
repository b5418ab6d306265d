"""The ``[navigation]`` section of a campaign spec: a filter in the loop, written as equations.

.. code-block:: toml

    [navigation]
    measurements = ["x_fix", "y_fix", "z_fix", "p_gyro", "q_gyro", "r_gyro"]
    rate = 50.0          # Hz: the sensors' sampling rate, or a table by reading:
    # rate = { x_fix = 10.0, y_fix = 10.0, z_fix = 10.0, p_gyro = 500.0, ... }
    filter = "ekf"       # or "steady": the constant gain of the filter at the start point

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

__all__ = ["FILTERS", "NavigationSpec"]

#: The filters ``filter = ...`` may name.
FILTERS = ("ekf", "steady")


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
    """

    measurements: tuple[str, ...]
    rate: float | Mapping[str, float]
    filter: str = "ekf"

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

    @classmethod
    def from_dict(cls, d: Any) -> NavigationSpec:
        """The section of a spec file."""
        if not isinstance(d, Mapping):
            raise DispersionError(f"[navigation] must be a table, got {d!r}")
        check_keys(d, ("measurements", "rate", "filter"), "[navigation]")
        for key in ("measurements", "rate"):
            if key not in d:
                raise DispersionError(f"[navigation] needs {key}")
        return cls(d["measurements"], d["rate"], d.get("filter", "ekf"))

    def to_dict(self) -> dict[str, Any]:
        """The section as the spec file writes it."""
        rate = dict(self.rate) if isinstance(self.rate, Mapping) else self.rate
        return {"measurements": list(self.measurements), "rate": rate, "filter": self.filter}

    def rates(self) -> tuple[float, ...]:
        """Each reading's rate, Hz, in order."""
        if isinstance(self.rate, Mapping):
            return tuple(self.rate[name] for name in self.measurements)
        return (float(self.rate),) * len(self.measurements)

    def validate(self, model: Model) -> None:
        """Refuse readings the model does not declare."""
        known = tuple(m.name for m in model.measurements)
        for name in self.measurements:
            if name not in known:
                raise DispersionError(
                    f"[navigation] measurements: model {model.name!r} has no measurement "
                    f"{name!r}; its measurements are {', '.join(known) or 'none'}"
                )
