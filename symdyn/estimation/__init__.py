"""The estimation stage: filters built on the model's linearisations and discretisations.

It comes after the hand-off to python-control (:mod:`symdyn.interop.control`), whose checked
``dlqe`` gives the filters their steady state.

:mod:`.kalman`: the discrete linear Kalman filter (Joseph form, innovations, NIS, the steady
state from the Riccati equation); :mod:`.ekf`: the continuous-discrete extended Kalman
filter on a model's own f, exact Jacobians and declared measurements; :mod:`.ukf`: the
unscented filter on the same model pieces (:mod:`.model_filter` holds what they share).
"""

from __future__ import annotations

from .ekf import ExtendedKalmanFilter as ExtendedKalmanFilter
from .kalman import Estimate as Estimate
from .kalman import FilterRun as FilterRun
from .kalman import Innovation as Innovation
from .kalman import KalmanFilter as KalmanFilter
from .kalman import SteadyState as SteadyState
from .ukf import UnscentedKalmanFilter as UnscentedKalmanFilter

__all__ = [
    "Estimate", "ExtendedKalmanFilter", "FilterRun", "Innovation", "KalmanFilter", "SteadyState",
    "UnscentedKalmanFilter",
]  # fmt: skip
