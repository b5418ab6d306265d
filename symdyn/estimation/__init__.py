"""The estimation stage: filters built on the model's linearisations and discretisations.

:mod:`.kalman`: the discrete linear Kalman filter (Joseph form, innovations, NIS, the steady
state from the Riccati equation).
"""

from __future__ import annotations

from .kalman import Estimate as Estimate
from .kalman import FilterRun as FilterRun
from .kalman import Innovation as Innovation
from .kalman import KalmanFilter as KalmanFilter
from .kalman import SteadyState as SteadyState

__all__ = ["Estimate", "FilterRun", "Innovation", "KalmanFilter", "SteadyState"]
