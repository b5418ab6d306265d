"""Exact ``e^{At}`` of the blocks :mod:`symdyn.linear.expm_rules` plans: series, resolvents.

- Nilpotent ``A``: the series ``sum_j A^j t^j / j!`` stops at ``j < n``.
- Triangular ``U``: the resolvent ``(sI - U)^{-1}`` by back substitution (its entries are
  rational in ``s`` with linear denominators ``s - u_ii``), inverted term by term after
  partial fractions: ``c / (s - lam)^k -> c t^(k-1) e^(lam t) / (k-1)!``.
- Block triangular ``M`` with diagonal blocks of size 1 and 2: the same by block back
  substitution, each 2x2 block ``D`` inverted by its adjugate,
  ``(sI - D)^{-1} = adj(sI - D) / det(sI - D)``. Partial fractions over the field of the
  entries leave linear factors and quadratic ones,
  ``(b1 s + b0) / (a2 ((s - mu)^2 + nu^2))``, inverted by
  ``e^(mu t) (b1 cos(nu t) + (b0 + b1 mu) sin(nu t) / nu) / a2``; both functions of ``nu`` are
  even, so the sign of the square root never matters, and where ``nu^2`` is known to be
  negative (a real pair ``mu +- r``) they are written with ``e^(+-r t)``. A repeated
  quadratic factor (two coupled 2x2 blocks with the same eigenvalues) is that form
  differentiated in ``nu^2``. The 2x2 closed form
  ``e^{mu t} (cos(nu t) I + sin(nu t) / nu (A - mu I))`` of a symbolic 2x2 block is the
  smallest case.
- Sympy's ``Matrix.exp`` (eigenvectors, Jordan forms) on request only.

Each step is bounded: no search and no ``simplify`` of the structured results (entries are
collected by their exponentials and factored).
"""

from __future__ import annotations

import math

import sympy as sp
from sympy.matrices.exceptions import MatrixError

from ..errors import NoClosedFormError
from .expm_closed_form import collect_exponentials
from .expm_rules import nilpotent_powers, topological_order

__all__ = ["expm_block_triangular", "expm_nilpotent", "expm_sympy", "expm_triangular"]


def expm_nilpotent(A: sp.Matrix, t: sp.Expr) -> sp.Matrix:
    """``e^{A t} = sum_j A^j t^j / j!`` of a nilpotent ``A`` (the series stops)."""
    powers = nilpotent_powers(A, topological_order(A))
    assert powers is not None  # the plan chose this method because the test passed
    series = sp.zeros(A.rows, A.cols)
    for j, power in enumerate(powers):
        series += power * t**j / sp.factorial(j)
    return series.applyfunc(lambda e: sp.factor(sp.cancel(e)) if e.is_rational_function() else e)


def expm_triangular(U: sp.Matrix, t: sp.Expr) -> sp.Matrix | None:
    """``e^{U t}`` of an upper-triangular ``U`` through its resolvent, or None if stuck."""
    n = U.rows
    s = sp.Dummy("s")
    resolvent: dict[tuple[int, int], sp.Expr] = {}
    for j in range(n):
        resolvent[j, j] = 1 / (s - U[j, j])
        for i in range(j - 1, -1, -1):
            # row i of (sI - U) R = I, solved for R[i, j] from the rows below it
            terms = [
                U[i, k] * resolvent[k, j]
                for k in range(i + 1, j + 1)
                if (k, j) in resolvent and U[i, k].is_zero is not True
            ]
            if terms:
                resolvent[i, j] = sp.Add(*terms) / (s - U[i, i])
    result = sp.zeros(n, n)
    for (i, j), entry in resolvent.items():
        if i == j:
            result[i, j] = sp.exp(U[i, i] * t)
            continue
        inverse = _inverse_laplace(entry, s, t)
        if inverse is None:
            return None
        result[i, j] = _tidy_exponential_polynomial(inverse)
    return result


def _diagonal_blocks(M: sp.Matrix) -> list[tuple[int, ...]]:
    """The diagonal blocks of a block upper triangular ``M`` whose blocks have size <= 2."""
    blocks: list[tuple[int, ...]] = []
    i = 0
    while i < M.rows:
        if i + 1 < M.rows and M[i + 1, i].is_zero is not True:
            blocks.append((i, i + 1))
            i += 2
        else:
            blocks.append((i,))
            i += 1
    return blocks


def _block_inverse(D: sp.Matrix, s: sp.Symbol) -> sp.Matrix:
    """``(sI - D)^{-1}`` of a 1x1 or 2x2 ``D`` (the adjugate over the determinant)."""
    if D.rows == 1:
        return sp.Matrix([[1 / (s - D[0, 0])]])
    a, b, c, d = D
    det = sp.expand((s - a) * (s - d) - b * c)
    return sp.Matrix([[s - d, b], [c, s - a]]) / det


def expm_block_triangular(M: sp.Matrix, t: sp.Expr) -> sp.Matrix | None:
    """``e^{M t}`` of a block upper triangular ``M`` (diagonal blocks of size 1 and 2) through
    its resolvent, or None where partial fractions leave a form not inverted here."""
    s = sp.Dummy("s")
    blocks = _diagonal_blocks(M)
    resolvent: dict[tuple[int, int], sp.Matrix] = {}
    for J, cols in enumerate(blocks):
        resolvent[J, J] = _block_inverse(M.extract(list(cols), list(cols)), s)
        for I in range(J - 1, -1, -1):
            rows = list(blocks[I])
            total = sp.zeros(len(rows), len(cols))
            for K in range(I + 1, J + 1):
                coupling = M.extract(rows, list(blocks[K]))
                if (K, J) in resolvent and not coupling.is_zero_matrix:
                    total += coupling * resolvent[K, J]
            if not total.is_zero_matrix:
                resolvent[I, J] = resolvent[I, I] * total
    result = sp.zeros(M.rows, M.cols)
    for (I, J), block in resolvent.items():
        for i, row in enumerate(blocks[I]):
            for j, col in enumerate(blocks[J]):
                if block[i, j] == 0:
                    continue
                if I == J and len(blocks[I]) == 1:
                    result[row, col] = sp.exp(M[row, row] * t)
                    continue
                inverse = _inverse_laplace(block[i, j], s, t)
                if inverse is None:
                    return None
                result[row, col] = collect_exponentials(inverse)
    return result


def _inverse_laplace(F: sp.Expr, s: sp.Symbol, t: sp.Expr) -> sp.Expr | None:
    """Inverse Laplace transform of a proper rational ``F(s)``, term by term after partial
    fractions: linear and quadratic factors of any multiplicity."""
    total = []
    for term in sp.Add.make_args(sp.apart(sp.together(F), s)):
        coefficient, rest = term.as_independent(s, as_Add=False)
        numerator, denominator = sp.fraction(rest)
        base, exponent = denominator.as_base_exp()
        if not (exponent.is_Integer and exponent > 0):
            return None
        k = int(exponent)
        top, bottom = sp.Poly(numerator, s), sp.Poly(base, s)
        if bottom.degree() == 1 and top.degree() == 0:
            alpha, beta = bottom.all_coeffs()
            lam = -beta / alpha
            scale = coefficient * top.as_expr() / alpha**k
            total.append(scale * t ** (k - 1) * sp.exp(lam * t) / sp.factorial(k - 1))
        elif bottom.degree() == 2 and top.degree() <= 1:
            total.append(coefficient * _inverse_quadratic(top, bottom, t, k))
        else:
            return None
    return sp.Add(*total)


def _inverse_quadratic(top: sp.Poly, bottom: sp.Poly, t: sp.Expr, k: int = 1) -> sp.Expr:
    """``L^{-1}{(b1 s + b0) / (a2 s^2 + a1 s + a0)^k}`` in real form (see the module).

    With ``q = (s - mu)^2 + X``, ``1 / q^k = (-1)^(k-1) / (k-1)! d^(k-1)/dX^(k-1) (1 / q)``:
    the case ``k = 1`` differentiated ``k - 1`` times in ``X = nu^2`` (as ``d/dX = 1 / (2 nu)
    d/dnu``, or ``-1 / (2 r) d/dr`` with ``X = -r^2`` for a real pair), then ``nu`` (``r``)
    replaced by its value: functions that stay even in it, so its sign never matters.
    """
    a2, a1, a0 = bottom.all_coeffs()
    b1, b0 = ([0] + top.all_coeffs())[-2:]
    mu = sp.cancel(-a1 / (2 * a2))
    nu2 = sp.factor(sp.cancel(a0 / a2 - mu**2))
    real_pair = bool(nu2.is_negative)
    root = sp.Dummy("r", positive=True)
    if real_pair:  # mu +- r
        up, down = sp.exp((mu + root) * t), sp.exp((mu - root) * t)
        C, S = (up + down) / 2, (up - down) / (2 * root)
    else:
        C, S = sp.exp(mu * t) * sp.cos(root * t), sp.exp(mu * t) * sp.sin(root * t) / root
    f = b1 * C + (b0 + b1 * mu) * S
    for _ in range(k - 1):  # d/dX, X = nu^2 (or -r^2)
        f = sp.expand(f.diff(root) / (2 * root) * (-1 if real_pair else 1), power_exp=False)
    value = _even_root(-nu2 if real_pair else nu2)
    return f.xreplace({root: value}) * (-1) ** (k - 1) / (math.factorial(k - 1) * a2**k)


def _even_root(x: sp.Expr) -> sp.Expr:
    """A square root of a rational function ``x``, squares taken out: ``w`` for ``w^2``,
    ``sqrt(4 k m - c^2) / (2 m)`` for ``(4 k m - c^2) / (4 m^2)`` (either sign serves: the
    functions it enters are even in it, see the module)."""
    numerator, denominator = sp.fraction(sp.factor(x))
    return _polynomial_root(numerator) / _polynomial_root(denominator)


def _polynomial_root(p: sp.Expr) -> sp.Expr:
    coefficient, factors = sp.factor_list(p)
    outside = sp.Mul(*(q ** (k // 2) for q, k in factors))
    inside = coefficient * sp.Mul(*(q ** (k % 2) for q, k in factors))
    return sp.sqrt(inside) * outside


def _tidy_exponential_polynomial(entry: sp.Expr) -> sp.Expr:
    """``sum_i p_i(t) e^(lam_i t)`` collected by exponential, each ``p_i`` factored.

    Far cheaper than ``sympy.simplify`` on these sums, and as readable.
    """
    expanded = sp.expand(entry, power_exp=False)
    exponentials = sorted(expanded.atoms(sp.exp), key=sp.default_sort_key)
    if not exponentials:
        return sp.factor(expanded)
    parts = sp.collect(expanded, exponentials, evaluate=False)
    return sp.Add(*(sp.factor(coefficient) * key for key, coefficient in parts.items()))


def expm_sympy(A: sp.Matrix, t: sp.Expr) -> sp.Matrix:
    """Sympy's ``Matrix.exp`` of ``A t``, simplified: no bound on its work (on request only)."""
    try:
        exponential = (A * t).exp()
    except (NotImplementedError, ValueError, MatrixError) as exc:
        raise NoClosedFormError(
            f"sympy found no closed form for e^(A t) ({exc}): use expm_numeric at numeric values"
        ) from None
    return exponential.applyfunc(_tidy_general)


def _tidy_general(entry: sp.Expr) -> sp.Expr:
    if entry.has(sp.I):
        # complex-conjugate eigenvalues come back as exp(+-I w t); real matrices give real
        # entries, which read as cos and sin
        entry = entry.rewrite(sp.cos)
    return sp.simplify(entry)
