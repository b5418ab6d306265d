"""Which exact method each block of ``e^{At}`` gets, decided by structure before any work.

:func:`plan` splits ``A`` into independent blocks (the connected components of its sparsity
graph) and gives each the first rule that applies, in this order; every rule does bounded
work (no search, no unbounded simplification):

- ``"nilpotent"``: ``A^k = 0`` for some ``k <= n`` (the series stops);
- ``"triangular"``: triangular after a permutation (the resolvent by back substitution,
  inverted term by term after partial fractions in linear factors);
- ``"spectral"``: rational entries whose characteristic polynomial factors over the
  rationals into linear and quadratic factors (:mod:`symdyn.linear.expm_closed_form`);
- ``"block-triangular"``: block triangular after a permutation with diagonal blocks of size
  1 and 2, entries symbolic or not (a symbolic 2x2 block on its own is the smallest case):
  the resolvent by block back substitution, each 2x2 diagonal block inverted by its
  adjugate, inverted term by term after partial fractions in linear and quadratic
  factors over the field of the entries.

A block that matches none is refused, up front, by :func:`refusal` (a sentence naming the
block, the rule it fails and the alternatives), never by how long sympy would take. Sympy's
general path (``Matrix.exp``: eigenvectors and Jordan forms) runs only on request
(``method="sympy"``).
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ..errors import NoClosedFormError
from .expm_closed_form import spectral_factors
from .expm_structured import block_order

__all__ = ["EXPM_METHODS", "ExpmBlock", "nilpotent_powers", "plan", "topological_order"]

#: The names ``method=`` accepts in :func:`~symdyn.linear.expm.expm_symbolic`, in the order
#: ``"auto"`` tries them; ``"sympy"`` is never chosen by ``"auto"``, only on request.
EXPM_METHODS: tuple[str, ...] = (
    "auto", "nilpotent", "triangular", "spectral", "block-triangular", "sympy",
)  # fmt: skip

#: The method of a block that no rule covers (``ExpmBlock.reason`` says why).
REFUSED = "refused"

#: Above this size a refused block's characteristic polynomial is not factored for the message
#: (multivariate factorisation: a dense symbolic 4x4 takes a quarter of a second).
_FACTOR_LIMIT = 4

_S = sp.Dummy("s")


@dataclass(frozen=True)
class ExpmBlock:
    """One independent block of ``A`` and the exact method :func:`~symdyn.linear.expm.expm_symbolic`
    uses for it.

    ``indices`` are the block's rows (and columns) of ``A``. For ``"triangular"`` and
    ``"block-triangular"`` they are in the order that makes ``A[indices, indices]`` (block)
    upper triangular; otherwise ascending. ``method`` is ``"refused"`` where no structural
    rule applies; ``reason`` then says which rule fails and what to do instead.
    """

    indices: tuple[int, ...]
    method: str
    reason: str = field(default="", repr=False, compare=False)


# ---------------------------------------------------------------------------------- graphs


def _nonzero(entry: sp.Expr) -> bool:
    # Structural test: an entry that is zero only after simplification counts as an edge,
    # which is conservative (a larger block, never a wrong one).
    return entry.is_zero is not True


def _components(A: sp.Matrix) -> list[tuple[int, ...]]:
    """Connected components of the undirected sparsity graph, each sorted, by smallest index."""
    parent = list(range(A.rows))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for (i, j), entry in A.todok().items():
        if i != j and _nonzero(entry):
            parent[root(i)] = root(j)
    groups: dict[int, list[int]] = {}
    for i in range(A.rows):
        groups.setdefault(root(i), []).append(i)
    return sorted(tuple(g) for g in groups.values())


def topological_order(A: sp.Matrix) -> list[int] | None:
    """An order making ``A`` upper triangular (edge i -> j for ``A[i, j] != 0``), or None.

    None when the directed graph has a cycle other than self-loops, i.e. a strongly connected
    component with more than one node.
    """
    n = A.rows
    successors: list[list[int]] = [[] for _ in range(n)]
    indegree = [0] * n
    for (i, j), entry in A.todok().items():
        if i != j and _nonzero(entry):
            successors[i].append(j)
            indegree[j] += 1
    ready = [i for i in range(n) if indegree[i] == 0]
    heapq.heapify(ready)  # smallest index first: keeps the given order where it can
    order: list[int] = []
    while ready:
        i = heapq.heappop(ready)
        order.append(i)
        for j in successors[i]:
            indegree[j] -= 1
            if indegree[j] == 0:
                heapq.heappush(ready, j)
    return order if len(order) == n else None


def _strong_blocks(A: sp.Matrix) -> tuple[list[int], list[tuple[int, ...]]]:
    """A permutation making ``A`` block upper triangular and its diagonal blocks (positions)."""
    pattern = np.zeros(A.shape)
    for (i, j), entry in A.todok().items():
        if _nonzero(entry):
            pattern[i, j] = 1.0
    order, blocks = block_order(pattern)
    return [int(i) for i in order], blocks


# ------------------------------------------------------------------------------- nilpotent


def _is_exact_zero(entry: sp.Expr) -> bool:
    if entry == 0:
        return True
    expanded = sp.expand(entry)
    if expanded == 0:
        return True
    if expanded.is_rational_function():
        return sp.cancel(expanded) == 0  # canonical for rational functions: the test is exact
    return sp.simplify(expanded) == 0


def nilpotent_powers(A: sp.Matrix, order: Sequence[int] | None) -> list[sp.Matrix] | None:
    """``[I, A, ..., A^(k-1)]`` when ``A^k = 0`` for some ``k <= n``, else None.

    ``order`` is :func:`topological_order` of ``A`` (None where ``A`` has a cycle).
    """
    n = A.rows
    if order is not None:
        # triangular: the eigenvalues are the diagonal, so nilpotent iff the diagonal is zero
        if not all(_is_exact_zero(A[i, i]) for i in range(n)):
            return None
    elif not _is_exact_zero(A.trace()):  # the trace is the sum of the eigenvalues
        return None
    powers = [sp.eye(n)]
    power = A
    for _ in range(n):
        if all(_is_exact_zero(e) for e in power):
            return powers
        powers.append(power)
        power = (power * A).applyfunc(lambda e: sp.S.Zero if _is_exact_zero(e) else sp.expand(e))
    return None


# ------------------------------------------------------------------------------------ plan


def plan(A: sp.Matrix, method: str) -> tuple[ExpmBlock, ...]:
    """The blocks of ``A`` and their methods (``method`` in :data:`EXPM_METHODS`).

    Raises
    ------
    NoClosedFormError
        A forced method does not apply to a block.
    """
    return tuple(_plan_block(A, comp, method) for comp in _components(A))


def _plan_block(A: sp.Matrix, comp: tuple[int, ...], method: str) -> ExpmBlock:
    if method == "sympy":  # on request only: sympy's general path, no structure needed
        return ExpmBlock(comp, "sympy")
    sub = A.extract(list(comp), list(comp))
    order = topological_order(sub)
    if method in ("auto", "nilpotent"):
        if nilpotent_powers(sub, order) is not None:
            return ExpmBlock(comp, "nilpotent")
        _refuse_forced(method, "nilpotent", f"A[{list(comp)}] is not nilpotent")
    if method in ("auto", "triangular"):
        if order is not None:
            return ExpmBlock(tuple(comp[i] for i in order), "triangular")
        _refuse_forced(method, "triangular", f"A[{list(comp)}] is not triangular under any "
                       "permutation")  # fmt: skip
    if method in ("auto", "spectral"):
        if spectral_factors(sub) is not None:
            return ExpmBlock(comp, "spectral")
        _refuse_forced(
            method, "spectral", f"A[{list(comp)}] holds symbols or non-rational numbers, or its "
            "characteristic polynomial has an irreducible factor of degree 3 or more over the "
            "rationals",
        )  # fmt: skip
    strong_order, blocks = _strong_blocks(sub)
    if max(len(b) for b in blocks) <= 2:
        return ExpmBlock(tuple(comp[i] for i in strong_order), "block-triangular")
    _refuse_forced(method, "block-triangular", f"A[{list(comp)}] has a strongly coupled "
                   "sub-block of 3 or more states")  # fmt: skip
    local = [strong_order[k] for k in max(blocks, key=len)]
    core = sub.extract(local, local)  # the largest strongly coupled sub-block
    return ExpmBlock(comp, REFUSED, refusal(core, [comp[i] for i in local]))


def _refuse_forced(method: str, name: str, why: str) -> None:
    if method == name:
        raise NoClosedFormError(f"{why}; use method='auto'")


def refusal(sub: sp.Matrix, states: list[int]) -> str:
    """Why no structural rule covers a block (a sentence, without the alternatives).

    ``sub`` is the block's largest strongly coupled sub-block, ``states`` its indices in ``A``.
    """
    size = len(states)
    symbols = sorted(str(s) for s in sub.free_symbols)
    what = (
        f"the states {states} are coupled in a cycle (a strongly connected block of size {size}: "
        "not nilpotent, not triangular or block triangular with blocks of size 1 and 2 under "
        "any permutation)"
    )
    if not symbols:
        if sub.has(sp.Float):
            return (
                f"{what}, and it holds floating-point numbers, which the spectral closed form "
                "cannot factor exactly (pass exact rationals, e.g. sympy.nsimplify(A))"
            )
        return f"{what}, {_numeric_refusal(sub)}"
    detail = ""
    if sub.has(sp.Float):
        detail = " and floating-point numbers"
    elif size <= _FACTOR_LIMIT:
        degree = _largest_factor_degree(sub)
        if degree >= 3:
            word = {3: "cubic", 4: "quartic"}.get(degree, f"degree-{degree}")
            detail = (
                f": its characteristic polynomial has an irreducible {word} factor with "
                "symbolic coefficients, whose roots (radicals at best) are no useful closed form"
            )
        else:
            detail = (
                ": its characteristic polynomial factors into linear and quadratic factors, "
                "but the spectral closed form is implemented for rational entries only"
            )
    return f"{what}, with entries that depend on the symbols {', '.join(symbols)}{detail}"


def _numeric_refusal(sub: sp.Matrix) -> str:
    """Why the spectral rule fails on the whole block although ``sub`` holds numbers only."""
    if not all(isinstance(entry, sp.Rational) for entry in sub):
        return (
            "and it holds numbers that are not rational, which the spectral closed form "
            "cannot factor exactly"
        )
    if spectral_factors(sub) is not None:
        return (
            "whose own characteristic polynomial factors into linear and quadratic factors, "
            "but the rest of the block holds symbols or numbers that are not rational (the "
            "spectral closed form needs the whole block rational)"
        )
    return (
        "and its characteristic polynomial has an irreducible factor of degree 3 or more "
        "over the rationals, whose roots have no useful closed form"
    )


def _largest_factor_degree(sub: sp.Matrix) -> int:
    """The largest degree in ``s`` of an irreducible factor of the characteristic polynomial
    over the field of the entries (small blocks only: multivariate factorisation)."""
    # factored in every symbol (with ``s`` alone as generator sympy returns an irreducible
    # polynomial as the "coefficient" and no factors); ``s`` is the polynomial's own
    # generator (charpoly may replace a given Dummy by a fresh one)
    charpoly = sub.charpoly(_S)
    _, factors = sp.factor_list(charpoly.as_expr())
    return max((sp.degree(q, charpoly.gen) for q, _ in factors), default=sub.rows)
