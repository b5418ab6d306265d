"""The stability check of a batch-kernel run: every trajectory's start point, before it runs.

:meth:`BatchKernel.run <symdyn.compiled.batch.BatchKernel.run>` steps RK4. Before the kernel
runs, :func:`check_batch_step` applies the one pre-run check,
:func:`symdyn.simulation.step_check.check_step`, to every trajectory's start point: the closed
loop's Jacobian ``A + B du/dx`` at ``(0, x0_i, u_i, p_i)`` (``du/dx = -K`` for linear feedback,
0 for a table or zero inputs and for an input clipped at the start), from the model's one
lowering with each row's own parameters (:func:`~symdyn.simulation.step_check.model_jacobians`)
and eigenvalues of the stacked (N, n, n) array (a row whose ``||J||_inf dt`` is inside
RK4's region needs none: see ``check_step``). Rows at a declared singularity are not judged
(the kernel flags them ``singular``). A run allowed to be unstable is not checked at all.
"""

from __future__ import annotations

import numpy as np

from ..model.model import Model
from ..simulation.integrators import get_stepper
from ..simulation.step_check import check_step, model_jacobians, singular_rows
from .batch_args import FEEDBACK, SHARED, TABLE

__all__ = ["check_batch_step"]

_RK4 = get_stepper("rk4")


def check_batch_step(
    model: Model,
    x: np.ndarray,
    P: np.ndarray,
    mode: int,
    inputs: dict[str, np.ndarray | None],
    bounds: tuple[np.ndarray | None, np.ndarray | None],
    dt: float,
) -> None:
    """Refuse ``dt`` if it is unstable for RK4 at any trajectory's start point.

    Parameters
    ----------
    model : Model
    x : ndarray, shape (N, n)
        The initial states.
    P : ndarray, shape (np, N)
        The parameters, in the kernel's layout.
    mode, inputs
        The kernel's input mode and arrays (:func:`~symdyn.compiled.batch_args.kernel_inputs`).
    bounds : (lower, upper)
        The kernel's bounds (:func:`~symdyn.compiled.batch_args.kernel_bounds`), or Nones.
    dt : float

    Raises
    ------
    UnstableStepError
        Naming the batch row whose start needs the smallest step, its fastest offending mode
        and the largest stable ``dt``.
    """
    N, n = x.shape
    m = model.n_inputs
    u, du = _start_inputs(mode, inputs, x, N, n, m)
    lower, upper = bounds
    if lower is not None and upper is not None and m:
        clipped = (u < lower) | (u > upper)
        u = np.clip(u, lower, upper)
        if du is not None:
            du = np.where(clipped[..., None], 0.0, du)
    A, B = model_jacobians(model, x, u, P.T)
    J = A if du is None else A + B @ du
    J[singular_rows(model, x, u, P.T)] = np.nan  # not judged: the kernel flags them singular

    def where(row: int | None) -> str:
        return f"at the start point of batch row {row} of {N}"

    check_step(_RK4, J, dt, method="BatchKernel.run (RK4)", where=where)


def _start_inputs(
    mode: int, inputs: dict[str, np.ndarray | None], x: np.ndarray, N: int, n: int, m: int
) -> tuple[np.ndarray, np.ndarray | None]:
    """The inputs at ``t = 0``, (N, m), and ``du/dx``, (N, m, n) or None (constant inputs)."""
    if mode & TABLE:
        table = inputs["u_table"]
        assert table is not None
        # shared: (m, n_steps); per trajectory: (m, n_steps, N)
        u = table[:, 0] if mode & SHARED else table[:, 0, :].T
        return np.broadcast_to(u, (N, m)), None
    if mode & FEEDBACK:
        u0, K, x_ref = inputs["u0"], inputs["K"], inputs["x_ref"]
        assert u0 is not None and K is not None and x_ref is not None
        if mode & SHARED:  # u0 (m,), K (m, n), x_ref (n,)
            gains = np.broadcast_to(K, (N, m, n))
            offsets = x - x_ref
            base = np.broadcast_to(u0, (N, m))
        else:  # u0 (m, N), K (m n, N), x_ref (n, N)
            gains = K.T.reshape(N, m, n)
            offsets = x - x_ref.T
            base = u0.T
        u = base - np.einsum("imn,in->im", gains, offsets)
        return u, -gains
    return np.zeros((N, m)), None
