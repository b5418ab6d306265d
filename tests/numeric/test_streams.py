"""The counter-based normal streams of noise processes (symdyn.numeric.streams).

References: NumPy's own Philox4x64-10 (numpy.random.Philox, whose ``random_raw`` yields the
block of its counter plus one), NumPy's ``log``, and the standard normal distribution
(scipy.stats: the Kolmogorov-Smirnov statistic's critical value, the moments' standard errors).
The streams are the same bits on every machine (only correctly rounded operations), so these
checks of one fixed stream have the same verdict everywhere.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from symdyn.errors import DispersionError
from symdyn.numeric.streams import MAX_ATTEMPTS, normals, philox4x64, polar_log


def test_philox_is_numpys_philox_for_any_key_and_counter():
    rng = np.random.default_rng(11)
    for _ in range(100):
        key = rng.integers(0, 2**64, 2, dtype=np.uint64)  # uint64 arrays: a list goes via float
        counter = rng.integers(0, 2**63, 4, dtype=np.uint64)
        ref = np.random.Philox(key=key, counter=counter).random_raw(4)
        ours = [np.array([int(counter[0]) + 1], dtype=np.uint64), *(counter[1:, None])]
        words = philox4x64(tuple(ours), (int(key[0]), int(key[1])))
        assert [int(w[0]) for w in words] == ref.tolist()


def test_polar_log_is_within_a_few_ulp_of_numpys_log():
    x = np.concatenate([np.geomspace(1e-300, 1.0, 20001), np.linspace(0.5, 1.5, 20001)])
    x = x[x != 1.0]
    # 2t + 2t^3 P(t^2) truncated below 2**-60, Horner's rounding: a few ulp of log(x)
    rel = np.abs(polar_log(x) - np.log(x)) / np.abs(np.log(x))
    assert rel.max() < 8 * np.finfo(float).eps
    assert polar_log(np.array([1.0]))[0] == 0.0


def test_normals_are_standard_normal():
    z = normals((2026, 17), np.arange(2000), 500).ravel()  # 10**6 draws
    n = z.size
    assert not np.isnan(z).any()  # no draw ran out of attempts (probability 0.215**128)
    # mean and variance within 4 standard errors (sd 1/sqrt(n) and sqrt(2/n))
    assert abs(z.mean()) < 4 / np.sqrt(n)
    assert abs(z.var() - 1.0) < 4 * np.sqrt(2.0 / n)
    # Kolmogorov-Smirnov: below its 99.9 % critical value, 1.949 / sqrt(n)
    assert scipy.stats.kstest(z, "norm").statistic < 1.949 / np.sqrt(n)
    # neighbours in step and in sample are uncorrelated (correlation's sd 1/sqrt(n))
    grid = z.reshape(2000, 500)
    for a, b in ((grid[:, 1:], grid[:, :-1]), (grid[1:], grid[:-1])):
        assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 4 / np.sqrt(a.size)


def test_a_draw_depends_on_its_sample_and_step_only():
    full = normals((5, 6), np.arange(10), 20)
    some = normals((5, 6), np.array([7, 2, 7]), 12)
    assert np.array_equal(some, full[[7, 2, 7], :12])
    assert not np.array_equal(normals((5, 7), np.arange(10), 20), full)  # another key
    assert normals((5, 6), np.arange(0), 3).shape == (0, 3)
    assert MAX_ATTEMPTS >= 32


@pytest.mark.parametrize("samples, steps", [(np.array([-1]), 3), (np.array([[1]]), 3),
                                            (np.array([1.5]), 3), (np.array([1]), -1)])  # fmt: skip
def test_bad_indices_are_refused(samples, steps):
    with pytest.raises(DispersionError, match="noise"):
        normals((1, 2), samples, steps)
