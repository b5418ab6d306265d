"""Measurements: what a model's sensors read, ``z = h(t, x, u, p) + v``, with their noise.

A :class:`Measurement` names one scalar reading ``h`` (an expression of the states, inputs,
parameters and ``t``: a position fix ``x``, a gyro's body rate ``p``, an altimeter's ``h``)
with its unit and the standard deviation ``sigma`` of its additive white Gaussian noise ``v``
(a number, or an expression of the parameters, so that a sensor's quality can be a parameter
of the model). A model declares the sensors it may carry in ``Model.measurements``; a filter
picks a set of them by name (:func:`measurement_set`), which gives

- ``h``, the readings as a sympy column (:attr:`MeasurementSet.h`);
- its exact Jacobians ``H = dh/dx`` and ``D = dh/du`` (:meth:`MeasurementSet.jacobians`);
- ``R = diag(sigma^2)`` at the parameter values (:meth:`MeasurementSet.covariance`): the
  readings' noises are independent.

The names of measurements are their own, distinct from the states', inputs' and parameters'
(a position fix of state ``x`` is e.g. ``x_fix``): they become columns beside the states.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..errors import ModelError
from ..suggest import with_hint
from .variables import check_identifier

if TYPE_CHECKING:  # the model declares its measurements; here it is an annotation only
    from .model import Model
    from .params import BoundParams

__all__ = ["Measurement", "MeasurementSet", "measurement_set"]


@dataclass(frozen=True)
class Measurement:
    """A sensor reading ``z = h + v``, ``v`` white Gaussian noise of standard deviation ``sigma``.

    Parameters
    ----------
    name : str
        Identifier of the reading, distinct from the model's states, inputs and parameters
        (``"x_fix"``, ``"gyro_p"``).
    expr : sympy expression
        ``h``, of the states, inputs, parameters and ``t``.
    sigma : float or sympy expression of parameters
        The noise's standard deviation, in ``unit``; positive.
    unit : str
        The reading's unit.
    description, latex : str, optional
        For printing.

    Examples
    --------
    >>> import sympy as sp
    >>> Measurement("x_fix", sp.Symbol("x"), 0.05, "m", "position fix").sigma
    0.05
    """

    name: str
    expr: sp.Expr
    sigma: float | sp.Expr
    unit: str = ""
    description: str = ""
    latex: str | None = None

    def __post_init__(self) -> None:
        check_identifier(self.name, "measurement")
        where = f"measurement {self.name!r}"
        expr = self.expr
        if isinstance(expr, numbers.Real) or not isinstance(expr, sp.Basic):
            raise ModelError(f"{where}: expr must be a sympy expression, not {expr!r}")
        if isinstance(self.sigma, bool) or not isinstance(self.sigma, numbers.Real | sp.Expr):
            raise ModelError(f"{where}: sigma must be a number or a sympy expression")
        if isinstance(self.sigma, numbers.Real) and not (0 < float(self.sigma) < np.inf):
            raise ModelError(f"{where}: sigma must be positive and finite, got {self.sigma}")


@dataclass(frozen=True, eq=False)
class MeasurementSet:
    """Some of a model's measurements, in order: ``h``, its Jacobians and ``R``.

    Attributes
    ----------
    model : Model
    measurements : tuple of Measurement
    """

    model: Model
    measurements: tuple[Measurement, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The readings' names, in order."""
        return tuple(m.name for m in self.measurements)

    @property
    def units(self) -> tuple[str, ...]:
        """The readings' units, in order."""
        return tuple(m.unit for m in self.measurements)

    @property
    def h(self) -> sp.Matrix:
        """The readings ``h(t, x, u, p)``, a column of the set's size."""
        return sp.Matrix([m.expr for m in self.measurements])

    def jacobians(self) -> tuple[sp.Matrix, sp.Matrix]:
        """The exact ``H = dh/dx`` (m, n) and ``D = dh/du`` (m, inputs)."""
        h = self.h
        D = h.jacobian(sp.Matrix(self.model.u)) if self.model.u else sp.zeros(h.rows, 0)
        return h.jacobian(sp.Matrix(self.model.x)), D

    def evaluate(
        self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric ``h`` (m,) and ``H = dh/dx`` (m, n) at one point, through the model's
        lowering (:mod:`symdyn.model.lowering`, as ``f`` is evaluated); ``p`` in the model's
        parameter order."""
        lowered, h_block, H_block = self._blocks
        values = [float(t), *map(float, x), *map(float, u), *map(float, p)]
        h = lowered.point(h_block, "txup", values)
        H = lowered.point(H_block, "txup", values)
        return np.array(h), np.array(H).reshape(len(self.measurements), len(self.model.x))

    @cached_property
    def _blocks(self) -> tuple[Any, Any, Any]:
        """The model's lowering and the blocks of ``h`` and ``H``, made once per set."""
        from .lowering import lower

        lowered = lower(self.model)
        H, _ = self.jacobians()
        return (lowered, lowered.expression("measurements", self.h),
                lowered.expression("measurement_jacobian", H))  # fmt: skip

    def covariance(self, params: Mapping[str, Any] | BoundParams | None = None) -> np.ndarray:
        """``R = diag(sigma^2)`` at the parameter values (the defaults with ``params``)."""
        values = {sp.Symbol(k): sp.Float(v) for k, v in self.model.bind(params).values.items()}
        sigmas = [float(sp.sympify(m.sigma).xreplace(values)) for m in self.measurements]
        return np.diag(np.square(sigmas))


def measurement_set(model: Model, names: Sequence[str] | None = None) -> MeasurementSet:
    """The model's measurements ``names`` (all of them when omitted), in that order.

    Raises
    ------
    ModelError
        An unknown name (with the model's measurements and a close match), a name given
        twice, or a model that declares no measurements.

    Examples
    --------
    >>> from symdyn import load_model
    >>> measurement_set(load_model("double_integrator")).names
    ('x_fix',)
    """
    declared = {m.name: m for m in model.measurements}
    if not declared:
        raise ModelError(f"model {model.name!r} declares no measurements (Model.measurements)")
    chosen = list(declared) if names is None else [names] if isinstance(names, str) else names
    for name in chosen:
        if name not in declared:
            message = (f"model {model.name!r} has no measurement {name!r}; its measurements "
                       f"are {', '.join(declared)}")  # fmt: skip
            raise ModelError(with_hint(message, str(name), declared))
    if len(set(chosen)) != len(chosen):
        raise ModelError(f"measurement names given twice: {list(chosen)}")
    return MeasurementSet(model, tuple(declared[n] for n in chosen))
