"""State and input vectors of a model: from a sequence or a mapping by name to a checked array.

:meth:`Model.vector <symdyn.model.model.Model.vector>` and :meth:`Model.evaluate
<symdyn.model.model.Model.evaluate>` take ``x`` and ``u`` as a sequence in declaration order or
as a mapping that names every state (input); :func:`as_vector` turns either into a float array
of the right length with finite values, or says what is wrong.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import NonFiniteError, ShapeError
from ..suggest import with_hint

if TYPE_CHECKING:  # the model reads its vectors with this module: an annotation only here
    from .model import Model

__all__ = ["VectorLike", "as_vector"]

#: A state or input vector as :func:`as_vector` takes it.
VectorLike = Sequence[float] | np.ndarray | Mapping[str, float]


def as_vector(model: Model, value: VectorLike, kind: str) -> np.ndarray:
    """A state (``kind="x"``) or input (``kind="u"``) vector of ``model`` as a float array.

    Parameters
    ----------
    model : Model
    value : sequence of float, ndarray, or mapping of str to float
        In declaration order, or a mapping with every name (and no other); a scalar is
        accepted for a model with a single state (input).
    kind : {"x", "u"}

    Returns
    -------
    ndarray, shape (n,) or (m,)

    Raises
    ------
    ShapeError
        A mapping with unknown or missing names, values that are not numbers, or the wrong
        number of values.
    NonFiniteError
        NaN or infinity, naming the components.
    """
    names = {"x": model.state_names, "u": model.input_names}[kind]
    what = {"x": "state", "u": "input"}[kind]
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in names]
        missing = [n for n in names if n not in value]
        if unknown or missing:
            message = (
                f"model {model.name!r}: {what} mapping must name exactly {list(names)}; "
                f"unknown {unknown}, missing {missing}"
            )
            raise ShapeError(with_hint(message, unknown, names) if unknown else message)
        value = [value[n] for n in names]
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"model {model.name!r}: {what} vector is not numeric: {exc}") from None
    if arr.ndim == 0 and len(names) == 1:
        arr = arr.reshape(1)
    if arr.shape != (len(names),):
        raise ShapeError(
            f"model {model.name!r} has {len(names)} {what}s {list(names)}, "
            f"got an array of shape {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        shown = ", ".join(f"{n}={v}" for n, v, b in zip(names, arr, bad) if b)
        raise NonFiniteError(f"model {model.name!r}: non-finite {what} values: {shown}")
    return arr
