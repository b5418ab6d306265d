"""Exact ``e^{At}`` of a matrix of rational numbers from its eigen-structure, in real form.

The characteristic polynomial ``p(s)`` of a rational ``A`` has rational coefficients. Where it
factors over the rationals into linear and quadratic factors, ``p = prod_i q_i^{m_i}``, the
exponential is a sum over those factors with *rational* matrices and a few scalar functions of
``t``; no eigenvector, no complex number and no ``simplify`` is needed:

- The primary projectors ``P_i = e_i(A)``, with ``e_i = 1 mod q_i^{m_i}`` and
  ``e_i = 0 mod q_j^{m_j}`` (``j != i``) by the Chinese remainder theorem, split ``C^n`` into the
  generalised eigenspaces; ``sum_i P_i = I`` (block decoupling by the spectrum).
- A linear factor ``s - lam`` (multiplicity ``m``): ``e^{At} P = e^{lam t} sum_{j<m} t^j / j!
  (A - lam I)^j P`` (confluent interpolation: Putzer's formula on one eigenvalue).
- A quadratic factor ``(s - a)^2 - delta`` (irreducible: ``delta`` is not a rational square):
  with ``K = A - a I`` and ``N = K^2 - delta I`` (nilpotent on the range of ``P``),
  ``e^{Kt} = C(K^2) + K S(K^2)`` where ``C(x) = cosh(t sqrt(x))`` and
  ``S(x) = sinh(t sqrt(x)) / sqrt(x)`` are entire in ``x``, so
  ``C(delta I + N) = sum_{j<m} C^(j)(delta) N^j / j!`` (and the same for ``S``). For
  ``delta = -b^2 < 0`` (the complex pair ``a +- i b``) ``C = cos(b t)`` and ``S = sin(b t) / b``:
  the 2x2 case is the closed form ``e^{at} (cos(bt) I + sin(bt) / b (A - a I))``. For
  ``delta = r^2 > 0`` (the real pair ``a +- r``) the functions are written with the
  exponentials ``e^{(a +- r) t}``, never as ``cosh`` and ``sinh``.

Each entry is then collected by the products of ``exp``, ``cos`` and ``sin`` it holds, the
polynomial in ``t`` in front of each factored. The cost is polynomial in ``n`` (a
characteristic polynomial, a factorisation over the rationals, a few products of rational
matrices). Irreducible factors of degree 3 or more (roots by Cardano's or Ferrari's radicals,
useless as closed forms) and matrices with symbols are left to the other methods of
:mod:`symdyn.linear.expm`.
"""

from __future__ import annotations

import math

import sympy as sp
from sympy.simplify.fu import TR8

__all__ = ["collect_exponentials", "expm_spectral", "spectral_factors"]

_S = sp.Dummy("s")
_X = sp.Dummy("x")


def _is_rational_matrix(A: sp.Matrix) -> bool:
    return all(isinstance(entry, sp.Rational) for entry in A)


def spectral_factors(A: sp.Matrix) -> list[tuple[sp.Poly, int]] | None:
    """The irreducible factors of ``A``'s characteristic polynomial, where the spectral method
    applies.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)

    Returns
    -------
    list of (sympy.Poly, int) or None
        The monic irreducible factors over Q and their multiplicities, when ``A`` holds
        rational numbers only and every factor has degree 1 or 2; otherwise None.

    Examples
    --------
    >>> [(q.as_expr(), k) for q, k in spectral_factors(sp.Matrix([[0, 1], [-4, 0]]))]
    [(_s**2 + 4, 1)]
    >>> spectral_factors(sp.Matrix([[0, 1], [-sp.Symbol("k"), 0]])) is None
    True
    """
    if not _is_rational_matrix(A):
        return None
    p = sp.Poly.from_list(A.charpoly().all_coeffs(), _S, domain=sp.QQ)
    _, factors = p.factor_list()
    if any(q.degree() > 2 for q, _ in factors):
        return None
    return [(q.monic(), mult) for q, mult in factors]


def _poly_at(q: sp.Poly, A: sp.Matrix) -> sp.Matrix:
    """``q(A)`` by Horner's rule (rational matrices: exact and cheap)."""
    result = sp.zeros(A.rows, A.cols)
    for coefficient in q.all_coeffs():
        result = result * A + coefficient * sp.eye(A.rows)
    return result


def _projectors(A: sp.Matrix, factors: list[tuple[sp.Poly, int]]) -> list[sp.Matrix]:
    """The primary projectors ``P_i = e_i(A)`` of the factors (Chinese remainder theorem)."""
    if len(factors) == 1:
        return [sp.eye(A.rows)]
    powers = [q**mult for q, mult in factors]
    p = math.prod(powers[1:], start=powers[0])
    projectors = []
    for f in powers:
        g = p.exquo(f)
        e = (g.invert(f) * g).rem(p)  # 1 mod f, 0 mod every other prime power
        projectors.append(_poly_at(e, A))
    return projectors


def _shifted(expr: sp.Expr, shift: sp.Expr) -> sp.Expr:
    """``e^{shift} expr`` with ``shift`` added to the argument of every exponential in it."""
    return expr.xreplace({e: sp.exp(e.args[0] + shift) for e in expr.atoms(sp.exp)})


def _quadratic_functions(
    a: sp.Rational, delta: sp.Rational, t: sp.Expr, count: int
) -> list[tuple[sp.Expr, sp.Expr]]:
    """``e^{at} (C^(j)(delta) / j!, S^(j)(delta) / j!)`` for ``j < count`` (see the module)."""
    if delta < 0:  # the complex pair a +- i b, b = sqrt(-delta)
        root = sp.sqrt(-_X)
        C, S = sp.cos(t * root), sp.sin(t * root) / root
    else:  # the real pair a +- r, r = sqrt(delta), as two exponentials
        root = sp.sqrt(_X)
        up, down = sp.exp(t * root), sp.exp(-t * root)
        C, S = (up + down) / 2, (up - down) / (2 * root)
    out = []
    for j in range(count):
        pair = [f.subs(_X, delta) / math.factorial(j) for f in (C, S)]
        if delta < 0:
            pair = [sp.exp(a * t) * f for f in pair]
        else:
            pair = [_shifted(sp.expand(f), a * t) for f in pair]
        out.append((pair[0], pair[1]))
        C, S = C.diff(_X), S.diff(_X)
    return out


def _terms(
    A: sp.Matrix, q: sp.Poly, mult: int, P: sp.Matrix, t: sp.Expr
) -> list[tuple[sp.Expr, sp.Matrix]]:
    """``e^{At} P`` as ``[(scalar function of t, rational matrix), ...]``."""
    eye = sp.eye(A.rows)
    if q.degree() == 1:
        lam = -q.all_coeffs()[1]
        K, power, out = A - lam * eye, P, []
        for j in range(mult):
            out.append((sp.exp(lam * t) * t**j / math.factorial(j), power))
            power = K * power
        return out
    _, c1, c0 = q.all_coeffs()
    a = -c1 / 2
    delta = a**2 - c0  # q(s) = (s - a)^2 - delta
    K = A - a * eye
    N = K * K - delta * eye
    out, power = [], P
    for Cj, Sj in _quadratic_functions(a, delta, t, mult):
        out += [(Cj, power), (Sj, K * power)]
        power = N * power
    return out


def _function_part(term: sp.Expr) -> tuple[sp.Expr, int]:
    """The product of the ``exp``, ``cos`` and ``sin`` factors of ``term``, and its degree in
    ``cos`` and ``sin``."""
    functions, trig_degree = [], 0
    for factor in sp.Mul.make_args(term):
        base, exponent = factor.as_base_exp()
        if isinstance(base, (sp.exp, sp.cos, sp.sin)) and exponent.is_Integer:
            functions.append(factor)
            if not isinstance(base, sp.exp):
                trig_degree += abs(int(exponent))
    return sp.Mul(*functions), trig_degree


def collect_exponentials(entry: sp.Expr) -> sp.Expr:
    """``sum_k c_k(t) F_k``: ``F_k`` the distinct products of one ``exp`` and at most one
    ``cos`` or ``sin``, each ``c_k`` factored (far cheaper than ``sympy.simplify``).

    Products of ``cos`` and ``sin`` (``e^{A t}`` times its integral, in the first-order hold)
    become sums by the product-to-sum rules, so that like terms cancel.
    """
    terms = []
    for term in sp.Add.make_args(sp.expand(entry, power_exp=False)):
        if _function_part(term)[1] > 1:
            terms += sp.Add.make_args(sp.expand(TR8(term), power_exp=False))
        else:
            terms.append(term)
    groups: dict[sp.Expr, list[sp.Expr]] = {}
    for term in sp.Add.make_args(sp.powsimp(sp.Add(*terms), combine="exp")):
        key = _function_part(term)[0]
        groups.setdefault(key, []).append(term / key)
    return sp.Add(*(sp.factor(sp.Add(*c)) * key for key, c in groups.items()))


def expm_spectral(A: sp.Matrix, t: sp.Expr) -> sp.Matrix | None:
    """Exact ``e^{A t}`` of a rational ``A`` from its eigen-structure, in real form.

    Parameters
    ----------
    A : sympy.Matrix, shape (n, n)
        Rational numbers.
    t : sympy expression or number

    Returns
    -------
    sympy.Matrix, shape (n, n), or None
        None where :func:`spectral_factors` is None.

    Examples
    --------
    >>> t = sp.Symbol("t")
    >>> expm_spectral(sp.Matrix([[0, 1], [-4, 0]]), t)  # cos(bt) I + sin(bt) / b A, b = 2
    Matrix([
    [   cos(2*t), sin(2*t)/2],
    [-2*sin(2*t),   cos(2*t)]])
    """
    factors = spectral_factors(A)
    if factors is None:
        return None
    pieces: list[tuple[sp.Expr, sp.Matrix]] = []
    for (q, mult), P in zip(factors, _projectors(A, factors)):
        pieces += _terms(A, q, mult, P, t)
    result = sp.zeros(A.rows, A.cols)
    for i in range(A.rows):
        for j in range(A.cols):
            entry = sp.Add(*(f * M[i, j] for f, M in pieces if M[i, j] != 0))
            result[i, j] = collect_exponentials(entry)
    return result
