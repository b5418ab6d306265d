"""symdyn.model.clipping: Min/Max that fold numbers only, and the passes that walk shared
subexpressions once. References: sympy's own Min/Max (the same values, derivatives and
printed code), and sympy's xreplace/replace (the same rebuilt expressions)."""

from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter

from symdyn.model.clipping import Max, Min, quick_clipping
from symdyn.model.passes import FreeSymbols, bottom_up, prepare

x, y = sp.symbols("x y")


def test_numbers_fold_and_symbolic_arguments_stay():
    assert Min(3, 2, 5) == 2 and Max(3, 2, 5) == 5
    assert Min(x, 3, 2).args == sp.Min(x, 2).args
    positive = sp.Symbol("p", positive=True)
    assert sp.Max(positive + 1, -1) == positive + 1  # sympy proves it ...
    assert isinstance(Max(positive + 1, -1), Max)  # ... this one does not try


def test_values_derivatives_and_code_are_sympys():
    """The same function: values at random points, the derivative (Heaviside of the
    difference, equal as expressions after swapping the class), and the C text."""
    ours, theirs = Min(Max(x * y, -1), 1), sp.Min(sp.Max(x * y, -1), 1)
    f, g = sp.lambdify((x, y), ours), sp.lambdify((x, y), theirs)
    rng = np.random.default_rng(3)
    for a, b in rng.uniform(-3, 3, (20, 2)):
        assert f(a, b) == g(a, b)
    assert quick_clipping(sp.diff(theirs, x)) == sp.diff(ours, x)
    assert C99CodePrinter().doprint(ours) == C99CodePrinter().doprint(theirs)


def test_quick_clipping_converts_nested_min_and_max():
    e = sp.cos(sp.Min(sp.Max(x, -1), 1)) + sp.Max(y, 0)
    out = quick_clipping(e)
    kinds = {type(a) for a in sp.preorder_traversal(out)}
    assert Min in kinds and Max in kinds
    assert sp.Min not in kinds and sp.Max not in kinds
    assert out.xreplace({x: 0.5, y: -2.0}) == e.xreplace({x: 0.5, y: -2.0})


def test_bottom_up_equals_xreplace_and_replace_on_shared_subexpressions():
    """A deep expression built from one shared subexpression (as a filter's covariance
    entries are): the memoised walk gives the very expression sympy's walks give."""
    shared = sp.sin(x) * y + sp.tan(x * y)
    e = shared
    for k in range(6):
        e = e * shared + sp.tan(e + k)
    rename = {x: sp.Symbol("x_"), y: sp.Symbol("y_")}
    assert bottom_up(e, lambda a: rename.get(a, a), {}) == e.xreplace(rename)
    expected = e.xreplace(rename).replace(
        lambda a: isinstance(a, sp.tan), lambda a: sp.sin(a.args[0]) / sp.cos(a.args[0])
    )
    assert prepare([e], rename)[0] == expected.xreplace(
        {a: a for a in expected.atoms(sp.Float)}
    )  # no float to fold here


def test_free_symbols_remembered_equal_sympys():
    e = sp.exp(-x / y) * sp.Min(x, 2) + sp.Float(1.5)
    free = FreeSymbols()
    assert free(e) == e.free_symbols and free(sp.Integer(3)) == frozenset()
