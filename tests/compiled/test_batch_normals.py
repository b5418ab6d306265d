"""The batch kernel's normal streams (``<model>_batch_normals``) against NumPy's, bit for bit.

Reference: symdyn.numeric.streams.normals. Both the fast build (FMA contraction, AVX, OpenMP
threads) and the strict build must give the same bits: the kernel switches contraction off for
the transform, which without it would differ in about 15 % of the draws (measured when the
switch was written: 152386 of 10**6, by up to 6e-14).
"""

from __future__ import annotations

import numpy as np
import pytest

import symdyn
from symdyn.compiled import has_compiler
from symdyn.compiled.batch import BatchKernel
from symdyn.compiled.batch_normals import kernel_normals
from symdyn.errors import BatchError
from symdyn.numeric.streams import normals

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")


@pytest.mark.parametrize("fast", [True, False])
def test_kernel_normals_are_numpys_bit_for_bit(fast):
    kernel = BatchKernel.build(symdyn.load_model("double_integrator"), fast=fast)
    key = (0x123456789ABCDEF0, 0xFEDCBA9876543210)
    samples = np.arange(1000) * 7919 + 3  # scattered indices, some above 2**16
    c = kernel_normals(kernel, key, samples, 1000, n_threads=2)  # 10**6 draws
    assert np.array_equal(c, normals(key, samples, 1000))


def test_kernel_normals_refuse_bad_indices():
    kernel = BatchKernel.build(symdyn.load_model("double_integrator"))
    with pytest.raises(BatchError, match="non-negative"):
        kernel_normals(kernel, (1, 2), np.array([-1]), 3)
    assert kernel_normals(kernel, (1, 2), np.arange(0), 3).shape == (0, 3)
