"""The continuous-discrete extended Kalman filter on a model's own f, Jacobians and sensors.

:class:`ExtendedKalmanFilter` estimates the state of ``x' = f(t, x, u, p) + G w`` (``w``
continuous white noise of power spectral density ``Qc``) from the readings
``z_k = h(t_k, x_k, u_k, p) + v_k`` of the model's declared measurements
(:func:`symdyn.measurement_set`), sampled every ``dt``:

- **predict**: the mean is propagated over ``dt`` with the model's integrator (a fixed-step
  stepper, RK4 by default, the input held), the covariance with the exact Jacobian
  ``A = df/dx`` at the estimate: ``P- = Ad P Ad^T + Qd`` with ``Ad = e^{A dt}`` and ``Qd`` by
  Van Loan's method (:func:`symdyn.discretize_noise`) at that ``A``. ``G`` is given, or the
  columns of the exact ``B = df/du`` of the named inputs (a white disturbance on them);
- **update**: ``H = dh/dx`` exact at the prediction, then the Joseph-form update of
  :meth:`symdyn.KalmanFilter.update` with ``R = diag(sigma^2)`` of the sensors (or given).

On a linear model with a step the integrator takes exactly (the double integrator and RK4)
it is the linear :class:`~symdyn.estimation.kalman.KalmanFilter` of the ZOH discretisation,
to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import NonFiniteError
from ..model.vectors import VectorLike
from .kalman import Estimate, Innovation, joseph_update
from .model_filter import ModelFilter

__all__ = ["ExtendedKalmanFilter"]


@dataclass(frozen=True, eq=False)
class ExtendedKalmanFilter(ModelFilter):
    """A continuous-discrete EKF of a model, its sensors sampled every ``dt``.

    The parameters are those of :class:`~symdyn.estimation.model_filter.ModelFilter`.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import Estimate, load_model
    >>> ekf = ExtendedKalmanFilter(load_model("double_integrator"), 0.1, [[0.5]],
    ...                            noise_inputs=["u"])
    >>> prior = ekf.predict(Estimate(np.zeros(2), np.eye(2)), [0.0])
    >>> post, innovation = ekf.update(prior, [0.3], [0.0])

    By hand, as the linear filter: ``P-[0, 0] = 1 + dt^2 + q dt^3 / 3 = 1.0101667``, the
    position fix's ``R = 0.01^2``, so ``x+[0] = 0.3 P-[0, 0] / (P-[0, 0] + R)``:

    >>> round(float(post.x[0]), 6)
    0.29997
    """

    def predict(self, est: Estimate, u: VectorLike | None = None, t: float = 0.0) -> Estimate:
        """The prediction over one ``dt`` from time ``t``, the input ``u`` held: the mean by
        the integrator, ``P- = Ad P Ad^T + Qd`` at the estimate."""
        uv = self._input(u)
        x = self._propagate(est.x, uv, t)
        Ad, Qd = self._transition(est.x, uv, t)
        P = Ad @ est.P @ Ad.T + Qd
        if not (np.isfinite(x).all() and np.isfinite(P).all()):
            raise NonFiniteError(f"the prediction from t = {t} is not finite (x = {x})")
        return Estimate(x, (P + P.T) / 2)

    def update(
        self, est: Estimate, z: ArrayLike, u: VectorLike | None = None, t: float = 0.0,
        *, step: int | None = None,
    ) -> tuple[Estimate, Innovation]:  # fmt: skip
        """The update of ``est`` by the readings ``z`` at time ``t`` (Joseph form, ``H`` exact
        at the prediction)."""
        uv = self._input(u)
        zv = self._readings(z, step)
        h, H = self.sensors.evaluate(t, est.x, uv, self._p)
        at = "" if step is None else f" at step {step}"
        return joseph_update(est, zv - h, H, np.asarray(self.R), at)
