"""A model's ``f`` at one point, checked: what :meth:`symdyn.Model.evaluate` computes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ShapeError
from .bounds import warn_outside_bounds
from .lowering import lower
from .params import BoundParams, _real_number
from .point_guards import check_finite, model_point_text, rate_labels
from .vectors import VectorLike

if TYPE_CHECKING:  # the model calls this; here it is an annotation only
    from .model import Model

__all__ = ["evaluate_model"]


def evaluate_model(
    model: Model, x: VectorLike, u: VectorLike | None,
    params: Mapping[str, Any] | BoundParams | None, t: float,
) -> np.ndarray:  # fmt: skip
    """``f(t, x, u, p)`` as :meth:`symdyn.Model.evaluate` documents it: the vectors and
    ``t`` checked, the singularities and input bounds checked, a non-finite ``f`` refused."""
    xv = model.vector(x, "x")
    if u is None and model.inputs:
        raise ShapeError(f"model {model.name!r} has inputs {list(model.input_names)}: give u")
    uv = model.vector([] if u is None else u, "u")
    tv = _real_number(t, "t", ShapeError)
    pv = model.bind(params).array.tolist()
    model.check_singularities(xv, uv, pv)
    warn_outside_bounds(model, uv, pv, "Model.evaluate")  # the rule: symdyn.model.bounds
    lowered = lower(model)
    f = lowered.point(lowered.f, "txup", [tv, *xv.tolist(), *uv.tolist(), *pv])
    out = np.array(f)
    if not np.all(np.isfinite(out)):  # the message is made only when it is needed
        at = model_point_text(model, xv, uv, tv)
        check_finite(model, "f", at, [(f, rate_labels(model))])
    return out
