"""What the filters of a model share: the model, its sensors, the process noise, the step.

:class:`ModelFilter` holds and checks the configuration of a continuous-discrete filter of a
:class:`~symdyn.Model` (the sampling interval ``dt``, the power spectral density ``Qc`` of
the process noise and how it enters, the measurements read and their ``R``, the parameters,
the integrator of the mean) and gives its subclasses the pieces they are made of: the mean
propagated over one interval by the model's integrator, the exact Jacobians, Van Loan's
``Qd``, the readings checked, and :meth:`ModelFilter.run` over a whole sequence.
:class:`~symdyn.estimation.ekf.ExtendedKalmanFilter` and
:class:`~symdyn.estimation.ukf.UnscentedKalmanFilter` differ only in ``predict`` and
``update``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import time_step
from ..errors import ModelError, NonFiniteError, ShapeError
from ..linear.matrix_checks import covariance
from ..linear.noise import discretize_noise
from ..model.measurements import MeasurementSet, measurement_set
from ..model.model import Model
from ..model.process_noise import process_noise
from ..model.vectors import VectorLike
from ..numeric.numpy import NumpyRHS, numpy_rhs
from ..simulation.integrators import get_stepper
from .kalman import Estimate, FilterRun, Innovation

__all__ = ["ModelFilter"]


@dataclass(frozen=True, eq=False)
class ModelFilter:
    """The configuration of a continuous-discrete filter of a model (see the subclasses).

    Parameters
    ----------
    model : Model
    dt : float
        The sampling interval (s), > 0.
    Qc : array_like, shape (q, q), optional
        Power spectral density of the process noise ``w``, symmetric positive semidefinite.
        Omitted: the model's declared densities (``Input(..., psd=...)``,
        :func:`symdyn.process_noise`) of ``noise_inputs``.
    measurements : sequence of str, optional
        The model's measurements the filter reads, in order (all of them when omitted).
    noise_inputs : sequence of str, optional
        The inputs ``w`` disturbs: ``G`` is their columns of ``df/du`` at the estimate.
        Omitted with ``G``: the inputs that declare a ``psd``.
    G : array_like, shape (n, q), optional
        A constant noise matrix instead of ``noise_inputs`` (``Qc`` is then required).
    R : array_like, shape (m, m), optional
        The readings' noise covariance; default ``diag(sigma^2)`` of the measurements.
    params : mapping of str to float, optional
        Parameter values (the model's defaults otherwise).
    method : str
        The fixed-step integrator of the mean (``"rk4"``, ``"rk2"``, ``"euler"``).
    substeps : int
        Integrator steps per sample.
    """

    model: Model
    dt: float
    Qc: Any = None
    measurements: Sequence[str] | None = None
    noise_inputs: Sequence[str] | None = None
    G: Any = None
    R: Any = None
    params: Any = None
    method: str = "rk4"
    substeps: int = 1
    sensors: MeasurementSet = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.model, Model):
            raise ModelError(f"model must be a symdyn Model, not {type(self.model).__name__}")
        object.__setattr__(self, "dt", time_step(self.dt))
        if self.noise_inputs is not None and self.G is not None:
            raise ModelError("give the noise's way in: noise_inputs (names of inputs) or G")
        if self.G is None and (self.Qc is None or self.noise_inputs is None):
            declared = process_noise(self.model, self.noise_inputs, self.params)
            object.__setattr__(self, "noise_inputs", declared.inputs)
            object.__setattr__(self, "Qc", declared.Qc if self.Qc is None else self.Qc)
        if self.Qc is None:
            raise ModelError("with G, give Qc: the power spectral density of its columns' noise")
        sensors = measurement_set(self.model, self.measurements)
        object.__setattr__(self, "sensors", sensors)
        q = len(self.noise_inputs) if self.noise_inputs is not None else np.shape(self.G)[-1]
        object.__setattr__(self, "Qc", covariance(self.Qc, int(q), "Qc", definite=False))
        R = sensors.covariance(self.params) if self.R is None else self.R
        object.__setattr__(self, "R", covariance(R, len(sensors.names), "R", definite=True))
        if self.G is not None:
            G = np.asarray(self.G, dtype=float)
            if G.shape != (self.model.n_states, q):
                raise ShapeError(f"G must have shape ({self.model.n_states}, q), got {G.shape}")
            object.__setattr__(self, "G", G)
        else:
            unknown = [n for n in self.noise_inputs or () if n not in self.model.input_names]
            if unknown:
                raise ModelError(f"model {self.model.name!r} has no input {unknown[0]!r}; its "
                                 f"inputs are {', '.join(self.model.input_names)}")  # fmt: skip
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int):
            raise ShapeError("substeps must be an int >= 1")
        if self.substeps < 1:
            raise ShapeError("substeps must be an int >= 1")
        get_stepper(self.method)  # an unknown method: its error, now

    @cached_property
    def _rhs(self) -> NumpyRHS:
        return numpy_rhs(self.model, self.params)

    @cached_property
    def _p(self) -> np.ndarray:
        return np.asarray(self.model.bind(self.params).array, dtype=float)

    def _noise_matrix(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        if self.G is not None:
            return np.asarray(self.G)
        columns = [self.model.input_names.index(n) for n in self.noise_inputs or ()]
        return self._rhs.jacobian_u(t, x, u)[:, columns]

    def _input(self, u: VectorLike | None) -> np.ndarray:
        if u is None:
            if self.model.n_inputs:
                raise ShapeError(f"model {self.model.name!r} has inputs: give u")
            return np.zeros(0)
        return self.model.vector(u, "u")

    def _propagate(self, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
        """The state after one ``dt`` from ``(t, x)``, ``u`` held, by the integrator."""
        stepper, h = get_stepper(self.method), self.dt / self.substeps
        x = np.asarray(x, dtype=float)
        for i in range(self.substeps):
            x, _ = stepper.step(lambda ti, xi: self._rhs(ti, xi, u), t + i * h, x, h)
        return x

    def _transition(self, x: np.ndarray, u: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``Ad = e^{A dt}`` and Van Loan's ``Qd`` at ``A = df/dx(t, x, u)``."""
        A = self._rhs.jacobian_x(t, x, u)
        Ad, Qd = discretize_noise(A, self._noise_matrix(t, x, u), self.Qc, self.dt)
        return np.asarray(Ad), np.asarray(Qd)

    def _readings(self, z: ArrayLike, step: int | None) -> np.ndarray:
        at = "" if step is None else f" at step {step}"
        zv = np.asarray(z, dtype=float).reshape(-1)
        if zv.shape != (len(self.sensors.names),):
            names = ", ".join(self.sensors.names)
            raise ShapeError(f"z must hold the readings {names}, got shape {zv.shape}")
        if not np.isfinite(zv).all():
            raise NonFiniteError(f"measurement z{at} holds NaN or infinity: {zv.tolist()}")
        return zv

    def predict(self, est: Estimate, u: VectorLike | None = None, t: float = 0.0) -> Estimate:
        """The prediction over one ``dt`` from time ``t``, the input ``u`` held."""
        raise NotImplementedError

    def update(
        self, est: Estimate, z: ArrayLike, u: VectorLike | None = None, t: float = 0.0,
        *, step: int | None = None,
    ) -> tuple[Estimate, Innovation]:  # fmt: skip
        """The update of ``est`` by the readings ``z`` at time ``t``."""
        raise NotImplementedError

    def run_arguments(
        self, x0: VectorLike, P0: ArrayLike, z: ArrayLike, u: ArrayLike | None = None
    ) -> tuple[Estimate, np.ndarray, np.ndarray]:
        """The checked arguments of :meth:`run`: the first estimate, ``z`` (N, m) and ``u``
        (N, inputs; (N, 0) for a model without inputs)."""
        n, m = self.model.n_states, len(self.sensors.names)
        est = Estimate(self.model.vector(x0, "x"), covariance(P0, n, "P0", definite=False))
        zs = np.asarray(z, dtype=float)
        if zs.ndim != 2 or zs.shape[1] != m:
            raise ShapeError(f"z must have shape (N, {m}), got {zs.shape}")
        N = len(zs)
        us = np.zeros((N, 0)) if u is None else np.asarray(u, dtype=float)
        if us.shape != (N, self.model.n_inputs):
            raise ShapeError(f"u must have shape ({N}, {self.model.n_inputs}), got {us.shape}")
        return est, zs, us

    def run(
        self, x0: VectorLike, P0: ArrayLike, z: ArrayLike, u: ArrayLike | None = None,
        t0: float = 0.0,
    ) -> FilterRun:  # fmt: skip
        """Filter the readings ``z`` (N, m), ``z[k]`` taken at ``t0 + (k + 1) dt``; ``u[k]``
        (N, inputs) is held over the step before it."""
        est, zs, us = self.run_arguments(x0, P0, z, u)
        steps = []
        for k in range(len(zs)):
            t = t0 + k * self.dt
            prior = self.predict(est, us[k] if self.model.n_inputs else None, t)
            est, inno = self.update(prior, zs[k], us[k] if self.model.n_inputs else None,
                                    t + self.dt, step=k)  # fmt: skip
            steps.append((prior, est, inno))
        return FilterRun.from_steps(steps)
