"""The batch kernel's normal streams from NumPy: :func:`symdyn.numeric.streams.normals` in C.

Every batch kernel (:mod:`symdyn.codegen.targets.batch_c`) holds ``<model>_batch_normals``,
which draws the same standard normals as :func:`symdyn.numeric.streams.normals`, bit for bit
(the same Philox4x64-10 counters, the same polar method and logarithm, contraction off), on
the kernel's threads. A campaign on the batch kernel draws its noise with it.
"""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any

import numpy as np

from ..codegen.targets import batch_c
from ..errors import BatchError
from .batch import BatchKernel

__all__ = ["kernel_normals"]

_ARGTYPES = [
    ctypes.c_int64, ctypes.c_int64, ctypes.c_uint64, ctypes.c_uint64,
    ctypes.POINTER(ctypes.c_int64), ctypes.POINTER(ctypes.c_double), ctypes.c_int,
]  # fmt: skip


@cache
def _function(library: str, name: str) -> Any:
    fn = getattr(ctypes.CDLL(library), name)
    fn.argtypes = _ARGTYPES
    fn.restype = ctypes.c_int
    return fn


def kernel_normals(
    kernel: BatchKernel, key: tuple[int, int], samples: np.ndarray, steps: int, n_threads: int = 1
) -> np.ndarray:
    """The standard normal draws (len(samples), steps) of a noise source's ``key``, in C.

    The same numbers as :func:`symdyn.numeric.streams.normals` ``(key, samples, steps)``.

    Raises
    ------
    BatchError
        For negative sample indices or steps.
    """
    idx = np.ascontiguousarray(samples, dtype=np.int64)
    if idx.ndim != 1 or (idx.size and idx.min() < 0) or steps < 0:
        raise BatchError("noise sample indices must be non-negative integers, one row, and "
                         f"steps >= 0; got shape {idx.shape} and steps {steps}")  # fmt: skip
    out = np.empty((idx.size, steps))
    fn = _function(str(kernel.library), f"{batch_c.prefix(kernel.model)}_batch_normals")
    rc = fn(idx.size, steps, key[0], key[1], idx.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
            out.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), int(n_threads))  # fmt: skip
    if rc != 0:
        raise BatchError(f"the kernel's normal streams refused their arguments (code {rc})")
    return out
