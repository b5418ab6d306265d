"""A model's declared process noise: white disturbances on its inputs, with their densities.

An :class:`~symdyn.model.variables.Input` declared with ``psd`` carries a continuous white
noise ``w`` of that power spectral density: ``x' = f(t, x, u + w, p)``, so ``w`` enters
through the exact columns ``G = df/du`` of those inputs. :func:`process_noise` collects the
declaration at given parameter values, and the filters (:mod:`symdyn.estimation`) and
:func:`~symdyn.estimation.design.kalman_design` take it when they are given no noise of
their own. A disturbance that is not a control (a gust) is an input of its own, nominally 0,
declared with its ``psd``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ..errors import ModelError
from ..suggest import with_hint
from .model import Model
from .params import BoundParams

__all__ = ["ProcessNoise", "process_noise"]


@dataclass(frozen=True)
class ProcessNoise:
    """The declared noise of some inputs: their names and ``Qc = diag(psd)`` (q, q)."""

    inputs: tuple[str, ...]
    Qc: np.ndarray


def process_noise(
    model: Model,
    inputs: Sequence[str] | None = None,
    params: Mapping[str, Any] | BoundParams | None = None,
) -> ProcessNoise:
    """The declared process noise of ``inputs`` (every input declaring a ``psd`` when
    omitted), at the parameter values ``params`` (the defaults when omitted).

    Raises
    ------
    ModelError
        An unknown input, one given twice, an input without a declared ``psd`` (say the
        density: ``Qc``, or ``--psd``), or no input of the model declaring one.

    Examples
    --------
    >>> from symdyn import load_model
    >>> noise = process_noise(load_model("double_integrator"))
    >>> noise.inputs, noise.Qc.tolist()
    (('u',), [[0.5]])
    """
    by_name = {i.name: i for i in model.inputs}
    if inputs is None:
        names = tuple(i.name for i in model.inputs if i.psd is not None)
        if not names:
            raise ModelError(f"model {model.name!r} declares no process noise (no input has "
                             "a psd): give the noise's density and way in (Qc with noise_inputs "
                             "or G)")  # fmt: skip
    else:
        names = (inputs,) if isinstance(inputs, str) else tuple(inputs)
    for k, name in enumerate(names):
        if name not in by_name:
            message = (f"model {model.name!r} has no input {name!r}; its inputs are "
                       f"{', '.join(model.input_names) or 'none'}")  # fmt: skip
            raise ModelError(with_hint(message, name, model.input_names))
        if name in names[:k]:
            raise ModelError(f"input {name!r} is given twice for the process noise")
        if by_name[name].psd is None:
            raise ModelError(
                f"input {name!r} of model {model.name!r} declares no psd: give the noise's "
                "power spectral density (Qc; symdyn kalman: --psd)"
            )
    values = {sp.Symbol(k): sp.Float(v) for k, v in model.bind(params).values.items()}
    psd = [float(sp.sympify(by_name[n].psd).xreplace(values)) for n in names]
    return ProcessNoise(names, np.diag(psd))
