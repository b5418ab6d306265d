"""Counter-based normal streams: the draw of ``(seed, source, sample, step)`` is a pure function
of those four numbers, the same in NumPy and in the C batch kernel, bit for bit.

A noise source's stream (:mod:`symdyn.montecarlo.noise`) is made of standard normal draws
``z[i, k]``, one per sample ``i`` and step ``k``. Each comes from NumPy's Philox4x64-10
(:class:`numpy.random.Philox`, Salmon et al. 2011, the Random123 generator), a counter-based
generator: its output block is a bijection of a 256-bit counter under a 128-bit key, with no
state carried from one draw to the next. Here

- the key is the source's (:func:`symdyn.montecarlo.noise.source_key`: two words of the
  campaign seed and the source's name), so a source added to a spec leaves every other
  source's draws unchanged;
- the counter is ``(step, sample, attempt, 0)``: no draw depends on the chunk, the workers,
  the engine or the order in which samples are run.

The four 64-bit words of a block give two points ``(a, b)`` of the square ``[-1, 1)^2``
(``a = (w >> 11) 2^-52 - 1``, exact); the first with ``0 < s = a^2 + b^2 < 1`` gives
``z = a sqrt(-2 log(s) / s)`` (Marsaglia's polar method); if neither is inside the unit disc
(probability ``(1 - pi/4)^2``, 4.6 %), the next ``attempt`` is drawn, up to
:data:`MAX_ATTEMPTS`. The whole transform uses only ``+ - * /``, ``sqrt`` and ``frexp``, which
IEEE 754 rounds correctly and every platform computes alike, and :func:`polar_log`, a
logarithm written out in those operations (libm's ``log`` and NumPy's differ in the last
bit from one machine to another). The C kernel prints the same constants
(:data:`LOG_COEFFICIENTS`) and evaluates the same operations in the same order, with
floating-point contraction (FMA) switched off for those functions; the tests compare the two
bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DispersionError

__all__ = [
    "LOG_COEFFICIENTS", "MAX_ATTEMPTS", "PHILOX_M", "PHILOX_W", "c_constants", "normals",
    "philox4x64", "polar_log",
]  # fmt: skip

#: Philox4x64's multipliers and Weyl key increments (Random123, as in NumPy's philox.h).
PHILOX_M = (0xD2E7470EE14C6C93, 0xCA5A826395121157)
PHILOX_W = (0x9E3779B97F4A7C15, 0xBB67AE8584CAA73B)
_ROUNDS = 10
_U64 = 2**64 - 1
_MASK32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)

#: Attempts of the polar method at most (two points each); a draw that finds no point inside
#: the disc in all of them (probability 0.215**128) is NaN.
MAX_ATTEMPTS = 64

#: log(m) = 2 t (1 + t^2/3 + t^4/5 + ...), t = (m - 1)/(m + 1), for m in [sqrt(1/2), sqrt(2)):
#: |t| < 0.1716, so 12 terms leave a truncation below 2**-60 of the sum.
LOG_COEFFICIENTS = tuple(1.0 / (2 * j + 1) for j in range(1, 13))
_LN2 = math.log(2.0)
_SQRT_HALF = math.sqrt(0.5)


def _mulhilo(a: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The high and low words of the 128-bit products ``a * m`` (uint64 arrays), exact."""
    m_lo, m_hi = np.uint64(m & 0xFFFFFFFF), np.uint64(m >> 32)
    a_lo, a_hi = a & _MASK32, a >> _S32
    ll, lh, hl, hh = a_lo * m_lo, a_lo * m_hi, a_hi * m_lo, a_hi * m_hi
    mid = (ll >> _S32) + (lh & _MASK32) + (hl & _MASK32)  # < 3 2^32: no overflow
    hi = hh + (lh >> _S32) + (hl >> _S32) + (mid >> _S32)
    return hi, a * np.uint64(m)


def philox4x64(counter: tuple[np.ndarray, ...], key: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Philox4x64-10 of the counters ``counter`` (four uint64 arrays, broadcast) under ``key``.

    Returns the four output words, as :class:`numpy.random.Philox` computes them (its
    ``random_raw`` yields the block of the counter it holds plus one).

    Examples
    --------
    >>> ref = np.random.Philox(key=[7, 9], counter=[4, 5, 6, 7]).random_raw(4)
    >>> c = [np.array([x], dtype=np.uint64) for x in (5, 5, 6, 7)]
    >>> [int(w[0]) for w in philox4x64(tuple(c), (7, 9))] == ref.tolist()
    True
    """
    with np.errstate(over="ignore"):
        x0, x1, x2, x3 = np.broadcast_arrays(*[np.asarray(c, dtype=np.uint64) for c in counter])
        k0, k1 = key
        for r in range(_ROUNDS):
            if r:
                k0, k1 = (k0 + PHILOX_W[0]) & _U64, (k1 + PHILOX_W[1]) & _U64
            hi0, lo0 = _mulhilo(x0, PHILOX_M[0])
            hi1, lo1 = _mulhilo(x2, PHILOX_M[1])
            x0, x1, x2, x3 = hi1 ^ x1 ^ np.uint64(k0), lo1, hi0 ^ x3 ^ np.uint64(k1), lo0
    return x0, x1, x2, x3


def polar_log(s: np.ndarray) -> np.ndarray:
    """The natural logarithm of positive finite ``s``, in correctly rounded operations only.

    ``s = m 2^e`` with ``m`` in ``[sqrt(1/2), sqrt(2))`` (:func:`numpy.frexp`, exact), then
    ``e ln 2 + 2 t + 2 t^3 P(t^2)``, ``t = (m - 1)/(m + 1)`` (:data:`LOG_COEFFICIENTS`, Horner).
    Within a few ulp of :func:`numpy.log`; its point is to be the same on every machine.

    Examples
    --------
    >>> x = np.array([1e-300, 0.3, 1.0, 2.5])
    >>> bool(np.allclose(polar_log(x), np.log(x), rtol=4e-16, atol=0))
    True
    """
    m, e = np.frexp(np.asarray(s, dtype=float))
    low = m < _SQRT_HALF
    m = np.where(low, m * 2.0, m)
    e = (e - low).astype(float)
    t = (m - 1.0) / (m + 1.0)
    t2 = t * t
    poly = np.full_like(t, LOG_COEFFICIENTS[-1])
    for c in LOG_COEFFICIENTS[-2::-1]:
        poly = poly * t2 + c
    two_t = 2.0 * t
    return e * _LN2 + (two_t + two_t * (t2 * poly))


def _unit_square(word: np.ndarray) -> np.ndarray:
    """``(w >> 11) 2^-52 - 1``: a uint64 word to [-1, 1), exactly."""
    return (word >> np.uint64(11)).astype(np.float64) * 2.0**-52 - 1.0


def normals(key: tuple[int, int], samples: np.ndarray, steps: int) -> np.ndarray:
    """The standard normal draws ``z[i, k]`` of sample indices ``samples`` and steps ``0 ..
    steps - 1`` under a source's ``key`` (two uint64 words).

    Returns
    -------
    ndarray, shape (len(samples), steps)

    Examples
    --------
    >>> z = normals((1, 2), np.array([3, 0]), 4)
    >>> bool(np.array_equal(z[0], normals((1, 2), np.array([3]), 4)[0]))
    True
    """
    idx = np.asarray(samples)
    if idx.ndim != 1 or (idx.size and (idx.dtype.kind not in "iu" or idx.min() < 0)):
        raise DispersionError("noise sample indices must be non-negative integers, one row")
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
        raise DispersionError(f"noise steps must be a non-negative integer, not {steps!r}")
    k_grid, i_grid = np.meshgrid(np.arange(steps, dtype=np.uint64),
                                 idx.astype(np.uint64), indexing="xy")  # fmt: skip
    out = np.full(k_grid.shape, np.nan)
    todo = np.ones(k_grid.shape, dtype=bool)
    for attempt in range(MAX_ATTEMPTS):
        if not todo.any():
            break
        k, i = k_grid[todo], i_grid[todo]
        zero = np.zeros_like(k)
        words = philox4x64((k, i, zero + np.uint64(attempt), zero), key)
        z = np.full(k.shape, np.nan)
        found = np.zeros(k.shape, dtype=bool)
        for pair in ((words[0], words[1]), (words[2], words[3])):
            a, b = _unit_square(pair[0]), _unit_square(pair[1])
            s = a * a + b * b
            take = ~found & (s > 0.0) & (s < 1.0)
            sl = np.where(take, s, 0.5)
            z = np.where(take, a * np.sqrt((-2.0 * polar_log(sl)) / sl), z)
            found |= take
        out[todo] = z
        todo[todo] = ~found
    return out


def c_constants() -> dict[str, object]:
    """The constants the C batch kernel prints for its copy of :func:`normals`, as C text."""
    return {
        "rounds": _ROUNDS, "m0": PHILOX_M[0], "m1": PHILOX_M[1], "w0": PHILOX_W[0],
        "w1": PHILOX_W[1], "max_attempts": MAX_ATTEMPTS, "ln2": repr(_LN2),
        "sqrt_half": repr(_SQRT_HALF), "log_coefficients": [repr(c) for c in LOG_COEFFICIENTS],
    }  # fmt: skip
