"""The numeric matrix exponential, with exact diagonal blocks where the structure allows.

:func:`expm_structured` is the scaling and squaring algorithm of Al-Mohy and Higham (2009,
Algorithm 6.1: the Pade degree and the scaling chosen from the 1-norms of powers of ``T``,
here exact rather than estimated, with the ``ell`` correction that avoids over-scaling)
applied to ``T`` permuted to block upper triangular form. The blocks are the strongly
connected components of the sparsity graph: one block for a general matrix; 1x1 and 2x2
blocks for a triangular or quasi-triangular one (the real Schur form's shape) and for the
Van Loan block matrices of a discretisation when ``A`` is such a matrix. After the Pade
approximant and after every squaring it overwrites

* each 1x1 diagonal block by ``exp(2^(j-s) t_ii)``,
* each real 2x2 diagonal block with complex eigenvalues ``mu +- i nu`` by its closed form
  ``e^mu (cos(nu) I + sin(nu)/nu (B - mu I))``,
* each first-superdiagonal entry between two 1x1 blocks by the exact divided difference
  ``t_12 e^l1 expm1(l2 - l1) / (l2 - l1)`` (Al-Mohy and Higham 2009, Code Fragment 2.1;
  Higham 2008, eq. 10.42), anchored at the eigenvalue of larger real part so that nothing
  overflows before the result does,

so the squarings start from, and keep, exact values where rounding in the approximant and in
repeated squaring loses the most (``[[1, 1e8], [0, 1 + 1e-8]]``: ``scipy.linalg.expm``
1.35e-9 normwise relative error, this 1e-16). Entries below the diagonal blocks are exact
zeros. Schur-based methods are not used: a computed Schur form is not exact, and they do not
beat scaling and squaring on general matrices.

References: A. H. Al-Mohy and N. J. Higham, "A new scaling and squaring algorithm for the
matrix exponential", SIAM J. Matrix Anal. Appl. 31(3), 970-989, 2009; N. J. Higham,
"Functions of Matrices: Theory and Computation", SIAM, 2008, chapter 10.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np

__all__ = ["block_order", "expm_structured"]

#: Pade coefficients b_0..b_m of the [m/m] approximant to exp (Higham 2005).
_PADE: dict[int, tuple[float, ...]] = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
        110880.0, 3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
         129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
         40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}  # fmt: skip

#: The largest ||A|| (in the eta sense) for which degree m meets unit roundoff backward error
#: (Al-Mohy and Higham 2009, Table 3.1; theta_13 = 4.25 as in their Algorithm 6.1).
_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1,
          9: 2.097847961257068e0, 13: 4.25}  # fmt: skip

_UNIT_ROUNDOFF = 2.0**-53
_PRESCALE_EXPONENT = 90
#: Above this many states the components come from scipy.sparse.csgraph.
_CLOSURE_LIMIT = 128


def block_order(M: np.ndarray) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """A permutation making ``M`` block upper triangular, and its diagonal blocks.

    The blocks are the strongly connected components of the graph with an edge ``i -> j``
    for each nonzero ``M[i, j]``, ordered topologically (ties by their smallest index, so an
    upper triangular ``M`` keeps the identity order).

    Returns
    -------
    order : ndarray of int, shape (n,)
        ``M[order][:, order]`` is block upper triangular.
    blocks : list of tuple of int
        The diagonal blocks as consecutive positions in ``order``: ``(k,)``, ``(k, k + 1)``...
    """
    n = M.shape[0]
    if not np.any(np.tril(M, -1)):  # upper triangular already: the common case, fast
        return np.arange(n), [(k,) for k in range(n)]
    if np.count_nonzero(M) == n * n:  # dense: one block
        return np.arange(n), [tuple(range(n))]
    count, labels = _strong_components(M != 0)
    if count == 1:
        return np.arange(n), [tuple(range(n))]
    rows, cols = np.nonzero(M)
    tails, heads = labels[rows], labels[cols]
    between = tails != heads
    edges = np.unique(tails[between] * count + heads[between])
    members: list[list[int]] = [[] for _ in range(count)]
    for i in range(n):
        members[labels[i]].append(i)
    successors: list[list[int]] = [[] for _ in range(count)]
    indegree = [0] * count
    for a, b in zip(*np.divmod(edges, count)):
        successors[int(a)].append(int(b))
        indegree[int(b)] += 1
    ready = [(members[c][0], c) for c in range(count) if indegree[c] == 0]
    heapq.heapify(ready)
    order: list[int] = []
    blocks: list[tuple[int, ...]] = []
    while ready:
        _, c = heapq.heappop(ready)
        start = len(order)
        order.extend(members[c])
        blocks.append(tuple(range(start, len(order))))
        for b in successors[c]:
            indegree[b] -= 1
            if indegree[b] == 0:
                heapq.heappush(ready, (members[b][0], b))
    return np.array(order, dtype=int), blocks


def _strong_components(pattern: np.ndarray) -> tuple[int, np.ndarray]:
    """The strongly connected components of the graph of ``pattern``: count and labels.

    Small graphs by the transitive closure (boolean squarings: a few microseconds, where
    building a sparse matrix for :mod:`scipy.sparse.csgraph` costs a hundred); large by
    Tarjan's algorithm in ``csgraph``.
    """
    n = pattern.shape[0]
    if n > _CLOSURE_LIMIT:
        import scipy.sparse  # here: importing it costs ~0.1 s that small matrices never need
        import scipy.sparse.csgraph

        graph = scipy.sparse.csr_matrix(pattern)
        count, labels = scipy.sparse.csgraph.connected_components(graph, connection="strong")
        return int(count), labels
    reach = (pattern | np.eye(n, dtype=bool)).astype(float)
    while True:
        wider = ((reach @ reach) > 0).astype(float)
        if np.array_equal(wider, reach):
            break
        reach = wider
    mutual = (reach > 0) & (reach > 0).T
    first = np.argmax(mutual, axis=1)  # each state's component, named by its smallest member
    _, labels = np.unique(first, return_inverse=True)
    return int(labels.max()) + 1, labels


def expm_structured(M: np.ndarray) -> np.ndarray:
    """``e^M`` by scaling and squaring on the block triangular form, diagonal blocks exact.

    A cheap probe of the structure comes first, so that small matrices pay no graph work:
    a 1x1 matrix and a real 2x2 one (triangular, or a single 2x2 block) are closed forms
    outright (the last overwrite of the algorithm below writes every entry); a dense matrix
    is one block, exponentiated by Algorithm 6.1 alone; only the rest is permuted.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Finite float or complex entries (``A t`` already multiplied).

    Returns
    -------
    ndarray, shape (n, n)
        Infinity or NaN where ``e^M`` leaves the float range (the caller checks).

    Examples
    --------
    >>> float(expm_structured(np.array([[1.0, 1e8], [0.0, 1.0 + 1e-8]]))[0, 1])  # e^(1 + 5e-9) 1e8
    271828184.205...
    """
    n = M.shape[0]
    if n == 1:
        return np.exp(M)
    if n == 2 and not np.iscomplexobj(M):
        return _expm_2x2_any(M)
    if np.count_nonzero(M) == n * n:  # dense: one block, nothing exact to overwrite
        return _expm_dense(M)
    order, blocks = block_order(M)
    if len(blocks) == 1:
        return _expm_dense(M)
    if np.array_equal(order, np.arange(len(order))):
        return _expm_block_triangular(M, blocks)
    X = _expm_block_triangular(M[np.ix_(order, order)], blocks)
    result = np.empty_like(X)
    result[np.ix_(order, order)] = X
    return result


def _expm_2x2_any(B: np.ndarray) -> np.ndarray:
    """``e^B`` of a real 2x2 ``B`` in closed form: triangular (either way) or one block."""
    b, c = float(B[0, 1]), float(B[1, 0])
    if b != 0.0 and c != 0.0:
        block = _expm_2x2(B)
        assert block is not None  # real
        return block
    a, d = float(B[0, 0]), float(B[1, 1])
    off = b if c == 0.0 else c
    # the divided difference exactly as the superdiagonal overwrite computes it
    dd = float(_divided_difference(np.array(a), np.array(d)))
    X = np.array([[np.exp(a), 0.0], [0.0, np.exp(d)]])
    if off != 0.0:
        X[(0, 1) if c == 0.0 else (1, 0)] = off * dd
    return X


def _expm_dense(T: np.ndarray) -> np.ndarray:
    """Algorithm 6.1 of Al-Mohy and Higham (2009) on one block: no structure to keep."""
    pre = _prescaling(T)
    powers = _Powers(T * 2.0**-pre)
    m, s = _degree_and_scaling(powers)
    X = _pade(powers, m, s)
    for _ in range(s + pre):
        X = X @ X
    return X


def _expm_block_triangular(T: np.ndarray, blocks: list[tuple[int, ...]]) -> np.ndarray:
    """Algorithm 6.1 of Al-Mohy and Higham (2009) on block upper triangular ``T``."""
    pre = _prescaling(T)
    powers = _Powers(T * 2.0**-pre)
    m, s = _degree_and_scaling(powers)
    X = _pade(powers, m, s)
    s += pre
    below = _below_blocks(T.shape[0], blocks)
    exact = _ExactBlocks(T, blocks)
    X[below] = 0.0
    for j in range(s, -1, -1):
        if j < s:
            X = X @ X
            X[below] = 0.0  # no inf * 0 = NaN where e^T has structural zeros
        exact.overwrite(X, 2.0**-j)
    return X


def _prescaling(T: np.ndarray) -> int:
    """Squarings applied before Algorithm 6.1 so that ``T^10`` cannot overflow (huge ``T``).

    Zero unless ``||T||_1 > 2^90``; then the ``k`` that brings ``||2^-k T||_1`` to ``2^90``
    or below, so ``||T^10||`` stays below ``2^900`` (the algorithm scales further anyway:
    theta_13 = 4.25).
    """
    biggest = float(np.abs(T).max())
    if biggest * T.shape[0] <= 2.0**_PRESCALE_EXPONENT:  # a bound on ||T||_1 that cannot overflow
        return 0
    return max(math.ceil(math.log2(biggest) + math.log2(T.shape[0])) - _PRESCALE_EXPONENT, 0)


class _Powers:
    """``T``, its even powers and the exact 1-norms of powers, computed once when asked."""

    def __init__(self, T: np.ndarray) -> None:
        self.T = T
        self.even: dict[int, np.ndarray] = {0: np.eye(T.shape[0], dtype=T.dtype), 2: T @ T}
        self._abs_powers = [_normalised(np.abs(T))]  # |T|^(2^k) = 2^e B, as (B, e)
        self._plain = [self._abs_powers[0][0]]  # B^(2^k), B = |T| / 2^e
        self._log2_abs_norms: dict[int, float] = {}  # log2 || |T|^p ||_1 by p
        self.norm1 = _norm1(T)

    def power(self, k: int) -> np.ndarray:
        """``T^k`` for even ``k``."""
        if k not in self.even:
            self.even[k] = self.power(k - 2) @ self.even[2]
        return self.even[k]

    def d(self, k: int) -> float:
        """``||T^k||_1^(1/k)``."""
        return _norm1(self.power(k)) ** (1.0 / k)

    def log2_abs_norm(self, p: int) -> float:
        """``log2 || |T|^p ||_1`` (``-inf`` for zero), without overflow for any ``p``.

        ``||B||_1`` of a nonnegative ``B`` is the largest entry of ``1^T B``: the row
        ``1^T`` times the binary powers ``|T|^(2^k)`` that make up ``p`` (a handful of
        products instead of ``p``), with ``|T|`` scaled by a power of two so that its largest
        entry is below 1: nothing can overflow. Where that product underflows (below
        ``2^-900``: powers decaying by a thousand binades), it is redone with every power and
        the row rescaled after each product.
        """
        if p not in self._log2_abs_norms:
            B, e = self._abs_powers[0]
            value = -math.inf
            if e > -math.inf:
                top = float(self._row_times_powers(p, self._plain_power).max())
                value = math.log2(top) + p * e if top > 2.0**-900 else self._log2_rescaled(p)
            self._log2_abs_norms[p] = value
        return self._log2_abs_norms[p]

    def _row_times_powers(self, p: int, power: Callable[[int], np.ndarray]) -> np.ndarray:
        """``1^T`` times ``power(k)`` for the binary digits ``k`` of ``p``."""
        row, k = np.ones(self.T.shape[0]), 0
        while p >> k:
            if (p >> k) & 1:
                row = row @ power(k)
            k += 1
        return row

    def _plain_power(self, k: int) -> np.ndarray:
        """``B^(2^k)`` of the scaled ``B = 2^-e |T|`` (largest entry in [0.5, 1))."""
        while len(self._plain) <= k:
            self._plain.append(self._plain[-1] @ self._plain[-1])
        return self._plain[k]

    def _log2_rescaled(self, p: int) -> float:
        """:meth:`log2_abs_norm` with every power and the row rescaled (no underflow)."""
        row, log2_row, k = np.ones(self.T.shape[0]), 0.0, 0
        while p >> k:
            if (p >> k) & 1:
                base, log2_base = self._binary_power(k)
                row, exponent = _normalised(row @ base)
                if exponent == -math.inf:
                    return -math.inf
                log2_row += log2_base + exponent
            k += 1
        return log2_row + math.log2(float(row.max()))

    def _binary_power(self, k: int) -> tuple[np.ndarray, float]:
        """``|T|^(2^k)`` as ``(B, e)`` with ``|T|^(2^k) = 2^e B``, ``max B`` in [0.5, 1)."""
        while len(self._abs_powers) <= k:
            B, e = self._abs_powers[-1]
            square, exponent = _normalised(B @ B)
            self._abs_powers.append((square, 2 * e + exponent))
        return self._abs_powers[k]

    def ell(self, m: int, scale: float = 1.0) -> int:
        """Extra squarings that keep the backward error of degree ``m`` at unit roundoff.

        ``max(ceil(log2(|c_{2m+1}| || |sT|^{2m+1} ||_1 / (u ||sT||_1)) / (2m)), 0)`` with
        ``|c_{2m+1}| = (m!)^2 / ((2m)! (2m+1)!)`` (Al-Mohy and Higham 2009, eq. 5.1).
        """
        p = 2 * m + 1
        log2_abs = self.log2_abs_norm(p)
        if log2_abs == -math.inf or self.norm1 == 0.0:
            return 0
        c = math.factorial(m) ** 2 / (math.factorial(2 * m) * math.factorial(p))
        log2_alpha = math.log2(c) + log2_abs + (p - 1) * math.log2(scale) - math.log2(self.norm1)
        return max(math.ceil((log2_alpha - math.log2(_UNIT_ROUNDOFF)) / (2 * m)), 0)


def _normalised(X: np.ndarray) -> tuple[np.ndarray, float]:
    """``(X / 2^e, e)`` for a nonnegative ``X``, ``e`` the exponent of its largest entry
    (exact: a power of two); ``(X, -inf)`` for zero."""
    top = float(X.max())
    if top == 0.0:
        return X, -math.inf
    exponent = math.frexp(top)[1]
    return np.ldexp(X, -exponent), float(exponent)


def _norm1(X: np.ndarray) -> float:
    return float(np.abs(X).sum(axis=0).max())


def _degree_and_scaling(powers: _Powers) -> tuple[int, int]:
    """Pade degree ``m`` and scaling ``s`` (Al-Mohy and Higham 2009, Algorithm 6.1)."""
    d4, d6 = powers.d(4), powers.d(6)
    eta1 = max(d4, d6)
    if eta1 <= _THETA[3] and powers.ell(3) == 0:
        return 3, 0
    if eta1 <= _THETA[5] and powers.ell(5) == 0:
        return 5, 0
    d8 = powers.d(8)
    eta3 = max(d6, d8)
    if eta3 <= _THETA[7] and powers.ell(7) == 0:
        return 7, 0
    if eta3 <= _THETA[9] and powers.ell(9) == 0:
        return 9, 0
    eta5 = min(eta3, max(d8, powers.d(10)))
    s = 0 if eta5 == 0.0 else max(math.ceil(math.log2(eta5 / _THETA[13])), 0)
    return 13, s + powers.ell(13, 2.0**-s)


def _pade(powers: _Powers, m: int, s: int) -> np.ndarray:
    """The [m/m] Pade approximant ``r_m(2^-s T)``: ``(V - U) \\ (V + U)``."""
    b = _PADE[m]
    T = powers.T * 2.0**-s
    even = {k: powers.power(k) * 2.0 ** (-k * s) for k in (0, 2, 4, 6) if k <= max(m - 1, 6)}
    if m == 13:
        inner = even[6] @ (b[13] * even[6] + b[11] * even[4] + b[9] * even[2])
        U = T @ (inner + b[7] * even[6] + b[5] * even[4] + b[3] * even[2] + b[1] * even[0])
        V = even[6] @ (b[12] * even[6] + b[10] * even[4] + b[8] * even[2])
        V = V + b[6] * even[6] + b[4] * even[4] + b[2] * even[2] + b[0] * even[0]
    else:
        for k in range(4, m, 2):
            even.setdefault(k, powers.power(k) * 2.0 ** (-k * s))
        U = T @ sum(b[k + 1] * even[k] for k in range(0, m, 2))
        V = sum(b[k] * even[k] for k in range(0, m, 2))
    # a block triangular Q is factored without row exchanges across blocks (its entries below
    # the blocks are zero), so the solution keeps e^T's structural zeros
    return np.linalg.solve(V - U, V + U)


def _below_blocks(n: int, blocks: list[tuple[int, ...]]) -> np.ndarray:
    """The entries below the diagonal blocks (structurally zero in ``e^T``)."""
    block_of = np.empty(n, dtype=int)
    for index, block in enumerate(blocks):
        block_of[list(block)] = index
    return block_of[:, None] > block_of[None, :]


class _ExactBlocks:
    """The entries of ``e^(scale T)`` known in closed form, written over an approximation."""

    def __init__(self, T: np.ndarray, blocks: list[tuple[int, ...]]) -> None:
        self.T = T
        self.singles = np.array([b[0] for b in blocks if len(b) == 1], dtype=int)
        self.pairs = np.array(
            [b[0] for b, after in zip(blocks, blocks[1:]) if len(b) == len(after) == 1],
            dtype=int,
        )  # 1x1 blocks followed by a 1x1 block: the superdiagonal entry between them
        self.twos = [b[0] for b in blocks if len(b) == 2]
        self.diagonal = np.diag(T).copy()

    def overwrite(self, X: np.ndarray, scale: float) -> None:
        """Overwrite the diagonal blocks of ``X ~ e^(scale T)`` and the superdiagonal."""
        k = self.singles
        X[k, k] = np.exp(scale * self.diagonal[k])
        k = self.pairs
        if len(k):
            # e^T[k, k + 1] is exactly t12 f[t_kk, t_k+1,k+1]; t12 = 0 gives 0, not 0 * inf
            t12 = scale * self.T[k, k + 1]
            dd = _divided_difference(scale * self.diagonal[k], scale * self.diagonal[k + 1])
            X[k, k + 1] = np.where(t12 == 0, 0.0, t12 * dd)
        for j in self.twos:
            block = _expm_2x2(scale * self.T[j : j + 2, j : j + 2])
            if block is not None:
                X[j : j + 2, j : j + 2] = block


def _divided_difference(l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """``(e^l2 - e^l1) / (l2 - l1)`` elementwise (``e^l1`` where equal), without cancellation.

    Anchored at the one of larger real part, so ``expm1`` of a real part ``<= 0`` stays
    bounded and nothing overflows before the result does.
    """
    swap = l2.real > l1.real
    l1, l2 = np.where(swap, l2, l1), np.where(swap, l1, l2)
    delta = l2 - l1
    ratio = np.ones_like(delta)
    np.divide(np.expm1(delta), delta, out=ratio, where=delta != 0)
    return np.exp(l1) * ratio


def _expm_2x2(B: np.ndarray) -> np.ndarray | None:
    """``e^B`` of a real 2x2 block in closed form; None for a complex block.

    With ``mu`` half the trace and ``half = (a - d) / 2``, ``(B - mu I)^2 = q I``,
    ``q = half^2 + b c``. Complex eigenvalues ``mu +- i nu`` (``q < 0``):
    ``e^B = e^mu (cos(nu) I + sin(nu)/nu (B - mu I))``. Real ones: see :func:`_expm_2x2_real`.
    A complex block is left to the Pade approximant.
    """
    if np.iscomplexobj(B):
        return None
    a, b, c, d = (float(x) for x in B.ravel())
    mu, half = (a + d) / 2, (a - d) / 2
    q = half * half + b * c
    if q >= 0:
        return _expm_2x2_real(a, b, c, d, q)
    nu = np.sqrt(-q)
    e = np.exp(mu)
    C, S = e * np.cos(nu), e * np.sin(nu) / nu
    return np.array([[C + S * half, S * b], [S * c, C - S * half]])


def _expm_2x2_real(a: float, b: float, c: float, d: float, q: float) -> np.ndarray:
    """``e^B`` of ``B = [[a, b], [c, d]]`` with real eigenvalues ``l1 >= l2`` (``q >= 0``).

    Newton's form ``e^B = e^l1 I + f[l1, l2] (B - l1 I)`` with the divided difference of
    :func:`_divided_difference`; ``l1 = mu + r``, ``r = sqrt(q)``. The cancellations of the
    textbook ``mu +- r`` are avoided: the eigenvalue of larger magnitude is
    ``mu + sign(mu) r``, the other ``det / that`` (the stable quadratic formula) unless the
    determinant's own cancellation costs more than ``mu - sign(mu) r`` does; of the
    diagonal entries of ``B - l1 I``, ``half - r`` and ``-(half + r)``, the one without
    cancellation is computed directly and the other from their product ``-b c``.
    """
    mu, half, r = (a + d) / 2, (a - d) / 2, np.sqrt(q)
    big = mu + np.copysign(r, mu)
    # det / big errs by about u (|a d| + |b c|) / |big|, mu - sign(mu) r by u (|mu| + r)
    if big != 0 and abs(a * d) + abs(b * c) < abs(big) * (abs(mu) + r):
        other = (a * d - b * c) / big
    else:
        other = mu - np.copysign(r, mu)
    l1, l2 = max(big, other), min(big, other)
    if half >= 0:
        plus = half + r
        minus = -b * c / plus if plus != 0 else 0.0
    else:
        minus = half - r
        plus = -b * c / minus
    e1, dd = np.exp(l1), float(_divided_difference(np.array(l1), np.array(l2)))
    return np.array([[e1 + dd * minus, dd * b], [dd * c, e1 - dd * plus]])
