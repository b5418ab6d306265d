"""The arguments of a batch-kernel run, checked and converted once to the kernel's layout.

The user gives one row per trajectory (``x0`` of shape (N, n), parameters (N, np)); the
kernel (:mod:`symdyn.codegen.targets.batch_c`) reads structures of arrays (n, N), with the
inputs as one of a few modes. Each function here checks one argument of
:meth:`BatchKernel.run <symdyn.compiled.batch.BatchKernel.run>` and returns it in that layout,
C-contiguous, so that the kernel never sees a bad value or a strided view.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from ..errors import InputSpecError, ModelError, NonFiniteError, ParameterError, ShapeError
from ..model.constraints import check_param_rows
from ..model.model import Model
from ..model.params import BoundParams, check_param_names
from ..simulation.inputs import LinearFeedback

__all__ = ["finite_array", "kernel_bounds", "kernel_inputs", "kernel_params", "kernel_states"]

#: The kernel's input modes (SYMDYN_BATCH_INPUT_* in the generated header); SHARED is or-ed
#: into TABLE or FEEDBACK when one table or gain serves every trajectory.
ZERO, TABLE, FEEDBACK, SHARED = 0, 1, 2, 4


def finite_array(value: Any, what: str, shapes: Sequence[tuple[int, ...]]) -> np.ndarray:
    """``value`` as a float array of one of ``shapes``, finite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{what} must be numeric: {exc}") from None
    if arr.shape not in shapes:
        shown = " or ".join(str(s) for s in shapes)
        raise ShapeError(f"{what} must have shape {shown}, got {arr.shape}")
    if not np.isfinite(arr).all():
        where = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise NonFiniteError(f"{what} holds NaN or infinity (first at index {where})")
    return arr


def kernel_states(model: Model, x0: Any) -> np.ndarray:
    """The initial states as a finite (N, n) float array, one row per trajectory, N >= 1."""
    n = model.n_states
    try:
        x = np.asarray(x0, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"x0 must be numeric: {exc}") from None
    if x.ndim != 2 or x.shape[1] != n or x.shape[0] < 1:
        raise ShapeError(
            f"x0 must have shape (N, {n}) (one row per trajectory, columns "
            f"{list(model.state_names)}), got {x.shape}"
        )
    return finite_array(x, "x0", [(x.shape[0], n)])


def kernel_params(model: Model, defaults: np.ndarray, params: Any, N: int) -> np.ndarray:
    """The parameters as the kernel's (np, N) array, checked like the model's.

    ``defaults`` (np,) fill what ``params`` does not give.
    """
    n_p = len(model.params)
    P = np.empty((n_p, N))
    P[...] = defaults[:, None]
    if isinstance(params, BoundParams):  # checked by the model that bound it
        params = model.bind(params).array
    if isinstance(params, Mapping):
        check_param_names(model, params)
        for name, value in params.items():
            column = np.asarray(value, dtype=float)
            if column.shape not in ((), (N,)):
                raise ShapeError(
                    f"parameter {name!r} must be a number or have shape ({N},), got {column.shape}"
                )
            P[model.param_names.index(name)] = column
    elif params is not None:
        try:
            arr = np.asarray(params, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"params must be numeric: {exc}") from None
        if arr.shape not in ((N, n_p), (n_p,)):
            raise ShapeError(
                f"params must have shape ({N}, {n_p}) (one row per trajectory, columns "
                f"{list(model.param_names)}) or ({n_p},), got {arr.shape}"
            )
        P = np.array(arr.T) if arr.ndim == 2 else np.repeat(arr[:, None], N, axis=1)
    bad = ~np.isfinite(P)
    if bad.any():
        j, i = np.argwhere(bad)[0]
        raise ParameterError(
            f"parameter {model.param_names[j]!r} of trajectory {i} must be finite, got {P[j, i]!r}"
        )
    check_param_rows(model, P)
    return np.ascontiguousarray(P)


def kernel_inputs(
    model: Model, N: int, n_steps: int, u_table: Any, feedback: Any
) -> tuple[int, dict[str, np.ndarray | None]]:
    """The kernel's input mode and arrays for ``u_table``, ``feedback`` (with ``u_table``: its
    offsets of ``u0`` per step, ``(N, n_steps, m)``) or neither."""
    n, m = model.n_states, model.n_inputs
    arrays: dict[str, np.ndarray | None] = dict.fromkeys(("u_table", "u0", "K", "x_ref"))
    if u_table is not None and feedback is None:
        table = finite_array(u_table, "u_table", [(n_steps, m), (N, n_steps, m)])
        if table.ndim == 2:
            arrays["u_table"] = np.ascontiguousarray(table.T)
            return TABLE | SHARED, arrays
        arrays["u_table"] = np.ascontiguousarray(table.transpose(2, 1, 0))
        return TABLE, arrays
    if feedback is None:
        return ZERO, arrays
    if isinstance(feedback, LinearFeedback):
        feedback = (feedback.u0, feedback.K, feedback.x0)
    if not isinstance(feedback, Sequence) or len(feedback) != 3:
        raise InputSpecError(
            f"feedback must be a LinearFeedback or a tuple (u0, K, x0ref), not {feedback!r}"
        )
    u0 = finite_array(feedback[0], "feedback u0", [(m,), (N, m)])
    K = finite_array(feedback[1], "feedback K", [(m, n), (N, m, n)])
    x_ref = finite_array(feedback[2], "feedback x0ref", [(n,), (N, n)])
    if u0.ndim == 1 and K.ndim == 2 and x_ref.ndim == 1 and u_table is None:
        arrays.update(u0=u0, K=np.ascontiguousarray(K), x_ref=x_ref)
        return FEEDBACK | SHARED, arrays
    if u_table is not None:  # offsets of u0, held over each step, per trajectory
        table = finite_array(u_table, "u_table (offsets of feedback u0)", [(N, n_steps, m)])
        arrays["u_table"] = np.ascontiguousarray(table.transpose(2, 1, 0))
    u0 = np.broadcast_to(u0, (N, m))
    K = np.broadcast_to(K, (N, m, n)).reshape(N, m * n)
    x_ref = np.broadcast_to(x_ref, (N, n))
    arrays.update(u0=np.ascontiguousarray(u0.T), K=np.ascontiguousarray(K.T),
                  x_ref=np.ascontiguousarray(x_ref.T))  # fmt: skip
    return FEEDBACK, arrays


def kernel_bounds(
    model: Model, defaults: np.ndarray, bounds: Any, P: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The input bounds the kernel clips to, (lower, upper) of shape (m,) each, or None."""
    m = model.n_inputs
    if bounds is False or bounds is None or m == 0:
        return None, None
    if bounds is True:
        depends = sorted({str(s) for i in model.inputs for b in (i.lower, i.upper)
                          if b is not None for s in sp.sympify(b).free_symbols})  # fmt: skip
        rows = [model.param_names.index(name) for name in depends]
        varying = [model.param_names[j] for j in rows if np.ptp(P[j]) != 0.0]
        if varying:
            raise ModelError(
                f"the input bounds of model {model.name!r} depend on {', '.join(varying)}, "
                "which vary across the batch; give bounds=(lower, upper) or bounds=False"
            )
        first = {model.param_names[j]: float(P[j, 0]) for j in rows}
        lower, upper = model.input_bounds({**dict(zip(model.param_names, defaults)),
                                           **first})  # fmt: skip
        return np.ascontiguousarray(lower), np.ascontiguousarray(upper)
    if not isinstance(bounds, Sequence) or len(bounds) != 2:
        raise InputSpecError(f"bounds must be True, False or (lower, upper), not {bounds!r}")
    lower, upper = (np.asarray(b, dtype=float).reshape(-1) for b in bounds)
    if lower.shape != (m,) or upper.shape != (m,):
        raise ShapeError(f"bounds must have shape ({m},) each, got {lower.shape}, {upper.shape}")
    if np.isnan(lower).any() or np.isnan(upper).any() or (lower > upper).any():
        raise ModelError(f"bounds must satisfy lower <= upper, got {lower} and {upper}")
    return np.ascontiguousarray(lower), np.ascontiguousarray(upper)
