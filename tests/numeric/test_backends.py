"""Numeric backends (symdyn.numeric): NumPy and CasADi code from the same symbolic model.

References, per test: ``Model.evaluate`` (the model's own numeric f), sympy's symbolic
Jacobians evaluated with 30-digit arithmetic, central finite differences, and sympy's
``evalf`` for the expression-by-expression translation to CasADi.

"Relative" differences of a vector or matrix are measured against its largest entry: entries
such as ``vz' = g - T cos(phi) cos(theta) / m`` cancel, and an entry near zero has no
meaningful relative error of its own.
"""

from __future__ import annotations

import re
from functools import cache

import casadi as ca
import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn.errors import GimbalLockError, ParameterError, ShapeError, UndeclaredSymbolError
from symdyn.numeric import (
    UntranslatableError,
    casadi_jacobians,
    casadi_rhs,
    casadi_symbols,
    numpy_rhs,
    to_casadi,
)
from symdyn.numeric.casadi import supported

VARIANTS = [(info.name, ()) for info in symdyn.list_models()] + [
    ("quadrotor", (("layout", "x"),)),
    ("quadrotor", (("tilt", (0.05, -0.1)),)),
    ("quadrotor", (("attitude", "small_angle"),)),
]
IDS = [name + "".join(f"-{k}={v}" for k, v in opts) for name, opts in VARIANTS]

# The backends are compared at random points, whose inputs may leave the bounds (negative
# thrust): Model.evaluate warns there and evaluates as given (symdyn.model.bounds).
pytestmark = pytest.mark.filterwarnings("ignore::symdyn.model.bounds.InputBoundsWarning")


@cache
def model(name: str, options: tuple = ()) -> symdyn.Model:
    return symdyn.load_model(name, **dict(options))


@cache
def backends(name: str, options: tuple = ()):
    m = model(name, options)
    return numpy_rhs(m), casadi_rhs(m), casadi_jacobians(m)


def points(m: symdyn.Model, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Points around the model's first operating point (or 0): each entry +-(1 + 10 %) of it.

    At the origin-centred points of the lecture models this is [-1, 1] (angles far from pitch
    +-pi/2 and steering +-pi/2); around the entry interface of mars_entry it keeps the speed
    far from its singularity at V = 0.
    """
    rng = np.random.default_rng(seed)
    x0, u0 = np.zeros(m.n_states), np.zeros(m.n_inputs)
    if m.operating_points:
        x0, u0 = m.operating_point_values(m.operating_points[0].name)
    x = x0 + rng.uniform(-1, 1, (count, m.n_states)) * (1 + 0.1 * np.abs(x0))
    u = u0 + rng.uniform(-1, 1, (count, m.n_inputs)) * (1 + 0.1 * np.abs(u0))
    return x, u


def assert_close(actual, reference, rtol: float) -> None:
    actual, reference = np.asarray(actual, dtype=float), np.asarray(reference, dtype=float)
    assert actual.shape == reference.shape
    scale = max(float(np.abs(reference).max(initial=0.0)), 1e-300)
    error = float(np.abs(actual - reference).max(initial=0.0))
    assert error <= rtol * scale, f"relative error {error / scale:.3g} > {rtol:g}"


@pytest.mark.parametrize(("name", "options"), VARIANTS, ids=IDS)
def test_f_matches_model_evaluate(name, options):
    """numpy_rhs and casadi_rhs against Model.evaluate at 20 random points, to 1e-13."""
    m = model(name, options)
    rhs, f, _ = backends(name, options)
    X, U = points(m, 20)
    for t, (x, u) in enumerate(zip(X, U)):
        reference = m.evaluate(x, u, t=0.1 * t)
        assert_close(rhs(0.1 * t, x, u), reference, 1e-13)
        assert_close(np.asarray(f(0.1 * t, x, u)).ravel(), reference, 1e-13)


@pytest.mark.parametrize(("name", "options"), VARIANTS, ids=IDS)
def test_batch_matches_points(name, options):
    """A batch of 64 against single-point calls (1e-15) and row-by-row Model.evaluate.

    Against evaluate the bound is 4e-15 (18 ulp of the largest entry; 2.1e-15 seen): the
    parameters are folded into the numbers ((Iy - Iz)/Ix, l*sqrt(2)/2, sin(tilt)) before the
    code is generated, so the rounding differs from evaluate's arithmetic at run time.
    """
    m = model(name, options)
    rhs, f, _ = backends(name, options)
    X, U = points(m, 64, seed=1)
    batch = rhs(0.0, X, U)
    assert batch.shape == (64, m.n_states)
    for x, u, row in zip(X, U, batch):
        assert_close(row, rhs(0.0, x, u), 1e-15)
        assert_close(row, m.evaluate(x, u), 4e-15)
    # one u for the whole batch, and one x for a batch of inputs
    assert_close(rhs(0.0, X, U[0]), rhs(0.0, X, np.tile(U[0], (64, 1))), 0.0)
    assert_close(rhs(0.0, X[0], U), rhs(0.0, np.tile(X[0], (64, 1)), U), 0.0)
    # CasADi's map over the same batch
    assert_close(np.asarray(f.map(64)(0.0, X.T, U.T)).T, batch, 1e-13)


@cache
def symbolic_jacobians(name: str, options: tuple = ()):
    m = model(name, options)
    f = sp.Matrix(m.f)
    B = f.jacobian(m.u) if m.inputs else sp.zeros(m.n_states, 0)
    return f.jacobian(m.x), B


def evaluate_30_digits(matrix: sp.Matrix, m: symdyn.Model, x, u) -> np.ndarray:
    values = {**m.defaults, **dict(zip(m.state_names, x)), **dict(zip(m.input_names, u))}
    subs = {m.symbol(k): sp.Float(v, 30) for k, v in values.items()}
    return np.array(matrix.xreplace(subs).evalf(30), dtype=float).reshape(matrix.shape)


@pytest.mark.parametrize(("name", "options"), VARIANTS, ids=IDS)
def test_jacobians(name, options):
    """A and B from NumPy and CasADi against sympy's Jacobians of the model (1e-12) and
    central finite differences of numpy_rhs (1e-7)."""
    m = model(name, options)
    rhs, _, jac = backends(name, options)
    A_sym, B_sym = symbolic_jacobians(name, options)
    X, U = points(m, 4, seed=2)
    A_batch, B_batch = rhs.jacobian_x(0.0, X, U), rhs.jacobian_u(0.0, X, U)
    assert A_batch.shape == (4, m.n_states, m.n_states)
    assert B_batch.shape == (4, m.n_states, m.n_inputs)
    for k, (x, u) in enumerate(zip(X, U)):
        A_ref, B_ref = evaluate_30_digits(A_sym, m, x, u), evaluate_30_digits(B_sym, m, x, u)
        A_ca, B_ca = (np.asarray(out) for out in jac(0.0, x, u))
        for A in (rhs.jacobian_x(0.0, x, u), A_batch[k], A_ca):
            assert_close(A, A_ref, 1e-12)
        for B in (rhs.jacobian_u(0.0, x, u), B_batch[k], B_ca):
            assert_close(B, B_ref, 1e-12)
        # central differences, all 2 (n + m) perturbed points in one batched call, steps
        # relative to each variable's size; compared row by row (each row of A and B with
        # its own scale: mars_entry's rows differ by orders of magnitude)
        n, nm = m.n_states, m.n_states + m.n_inputs
        h = 1e-6 * (1 + np.abs(np.concatenate([x, u])))
        steps = np.vstack([np.diag(h), -np.diag(h)])
        values = rhs(0.0, x + steps[:, :n], u + steps[:, n:])
        fd = ((values[:nm] - values[nm:]) / (2 * h[:, None])).T
        for row in range(n):
            assert_close(fd[row, :n], A_ref[row], 1e-7)
            assert_close(fd[row, n:], B_ref[row], 1e-7)


def test_parameter_overrides_and_symbolic_parameters():
    """Overrides are checked once and agree with Model.evaluate; CasADi's p input too."""
    m = model("quadrotor")
    override = {"m": 1.3, "Ix": 0.012, "D": 0.0}
    rhs = numpy_rhs(m, override)
    assert rhs.params["m"] == 1.3 and rhs.params["g"] == 9.81
    X, U = points(m, 5, seed=3)
    f_num = casadi_rhs(m, values=override)
    f_sym = casadi_rhs(m, params="symbolic")
    p = list(m.param_values(override).values())
    assert f_sym.name_in() == ["t", "x", "u", "p"] and f_sym.name_out() == ["xdot"]
    for x, u in zip(X, U):
        reference = m.evaluate(x, u, params=override)
        assert_close(rhs(0.0, x, u), reference, 1e-13)
        assert_close(np.asarray(f_num(0.0, x, u)).ravel(), reference, 1e-13)
        assert_close(np.asarray(f_sym(0.0, x, u, p)).ravel(), reference, 1e-13)
    with pytest.raises(ParameterError, match="'m'"):
        numpy_rhs(m, {"m": -1.0})
    with pytest.raises(ParameterError, match="symbolic"):
        casadi_rhs(m, params="exact")
    with pytest.raises(ParameterError, match="numeric"):
        casadi_rhs(m, params="symbolic", values={"m": 2.0})
    jac = casadi_jacobians(m, params="symbolic")
    assert jac.name() == "jac_f" and jac.name_out() == ["A", "B"]


def test_casadi_symbols_carry_model_names():
    """The SX symbols are named like the model's states (reference: the model's names)."""
    m = model("quadrotor")
    syms = casadi_symbols(m)
    assert [str(s) for s in ca.vertsplit(syms.x)] == list(m.state_names)
    assert [str(s) for s in ca.vertsplit(syms.u)] == list(m.input_names)
    assert casadi_rhs(m).name() == "f"


# ---------------------------------------------------------------------- generated source
@pytest.mark.parametrize("layout", ["plus", "x"])
def test_generated_source_computes_each_sin_cos_once(layout):
    """CSE: in the quadrotor's NumPy code sin and cos of each angle appear exactly once, and
    tan(theta) is rewritten as sin(theta)/cos(theta) (reference: counting the source)."""
    source = numpy_rhs(model("quadrotor", (("layout", layout),))).source
    for fn in ("sin", "cos"):
        for angle in ("phi", "theta", "psi"):
            assert len(re.findall(rf"\b{fn}\({angle}\)", source)) == 1, (fn, angle, source)
    assert "tan(" not in source
    assert len(re.findall(r"\b(sin|cos)\(", source)) == 6


def test_rotor_tilt_constants_are_folded():
    """sin(1/20), cos(1/10), ... of a fixed tilt are numbers in the code, not calls."""
    source = numpy_rhs(model("quadrotor", (("tilt", (0.05, -0.1)),))).source
    assert len(re.findall(r"\b(sin|cos)\(", source)) == 6, source


def test_names_that_shadow_numpy_are_renamed():
    """A state called ``e`` next to Euler's number (reference: the closed form)."""
    e, w = sp.symbols("e w")
    m = symdyn.Model(
        "osc",
        [symdyn.State("x"), symdyn.State("e")],
        [],
        [symdyn.Parameter("w", 2.0)],
        [e, -(w**2) * sp.Symbol("x") + sp.E * sp.exp(-e)],
    )
    rhs = numpy_rhs(m)
    expected = [0.5, -4.0 * 0.25 + np.e * np.exp(-0.5)]
    assert_close(rhs(0.0, [0.25, 0.5]), expected, 1e-15)
    assert_close(rhs(0.0, [[0.25, 0.5]] * 3, np.zeros((3, 0))), [expected] * 3, 1e-15)
    assert rhs.jacobian_u(0.0, [0.25, 0.5]).shape == (2, 0)


# ---------------------------------------------------------------------- bad input
def test_shape_errors():
    """Wrong shapes raise ShapeError with the expected shape (reference: the model's n, m)."""
    rhs = backends("quadrotor")[0]
    x, u = np.zeros(12), np.zeros(4)
    with pytest.raises(ShapeError, match=r"\(12,\) or \(N, 12\).*\(11,\)"):
        rhs(0.0, np.zeros(11), u)
    with pytest.raises(ShapeError, match=r"\(4,\) or \(N, 4\).*\(3,\)"):
        rhs(0.0, x, np.zeros(3))
    with pytest.raises(ShapeError, match=r"\(2, 3, 12\)"):
        rhs.jacobian_x(0.0, np.zeros((2, 3, 12)), u)
    with pytest.raises(ShapeError, match="64 states needs one input"):
        rhs(0.0, np.zeros((64, 12)), np.zeros((63, 4)))
    with pytest.raises(ShapeError, match="scalar"):
        rhs(np.zeros(3), x, u)
    with pytest.raises(ShapeError, match="numeric"):
        rhs(0.0, ["a"] * 12, u)


def test_gimbal_lock_in_a_batch_names_the_row():
    """theta = pi/2 in row 17 of 64 raises GimbalLockError naming row 17 (reference: the
    model's declared singularity, |cos(theta)| < 1e-6)."""
    m = model("quadrotor")
    rhs = backends("quadrotor")[0]
    X, U = points(m, 64, seed=4)
    X[17, m.state_names.index("theta")] = np.pi / 2
    for call in (lambda: rhs.check(X, U), lambda: rhs(0.0, X, U), lambda: rhs.jacobian_x(0, X, U)):
        with pytest.raises(GimbalLockError, match=r"batch rows 17 of 64.*theta = 1\.57") as info:
            call()
        assert info.value.rows == (17,)
    with pytest.raises(GimbalLockError):
        rhs(0.0, X[17], U[17])
    unchecked = numpy_rhs(m, check_singularities=False)
    assert np.abs(unchecked(0.0, X, U)[17]).max() > 1e10  # what the guard is for
    small = numpy_rhs(model("quadrotor", (("attitude", "small_angle"),)))
    small.check(X, U)  # no kinematic singularity declared


# ---------------------------------------------------------------------- sympy -> CasADi
x, y = sp.symbols("x y")
TRANSLATION_TABLE = [
    sp.sin(x), sp.cos(x), sp.tan(x), sp.sec(x), sp.csc(x), sp.cot(x),
    sp.asin(x), sp.acos(x), sp.atan(y), sp.atan2(y, x), sp.atan2(-y, -x),
    sp.sinh(y), sp.cosh(y), sp.tanh(x), sp.asinh(y), sp.acosh(y), sp.atanh(x / 2),
    sp.exp(-y), sp.log(y), sp.log(y, 2), sp.erf(x), sp.Abs(x - y), sp.sign(x - y),
    sp.floor(3 * y), sp.ceiling(3 * y), sp.Min(x, y, sp.Rational(3, 5)), sp.Max(x, y**2, 1),
    sp.Heaviside(x - y), sp.Heaviside(x - sp.Rational(1, 2)), sp.Heaviside(x - y, 1),
    sp.sqrt(y), 1 / sp.sqrt(y), x**3, x**-3, 1 / x, y ** sp.Rational(3, 2), y ** sp.Rational(-5, 2),
    sp.cbrt(y), (x + y) ** sp.Rational(2, 3), x**y, 2**x, y**2.5, x ** (-0.5),
    sp.pi * x, sp.E * y, sp.Rational(1, 3) + 0 * x, x / 3, -7 * x / 11, 1 / (3 * y**2), 0.1 * x,
    sp.Integer(2) ** 60 + 0 * x,
    sp.sin(sp.cos(x) ** 2 + sp.exp(-y)) * sp.sqrt(x**2 + y**2) / (1 + sp.atan2(x, y) ** 2),
    sp.Piecewise((x**2, (x > 0) & (y < 1.3)), (sp.sin(y), x >= sp.Rational(3, 5)),
                 (sp.cos(y), sp.Eq(x, sp.Rational(1, 2)) | sp.Ne(y, 2)), (sp.exp(x), True)),
    sp.Piecewise((1, x > y), (2, sp.Not(sp.And(x > sp.Rational(1, 4), y < 2))), (3, y < sp.oo)),
    sp.Piecewise((y, (y > -sp.oo) & (x <= sp.Rational(1, 2))), (0, True)),
]  # fmt: skip
# Every branch of the Piecewise entries is taken at one of these. Eq(x, 1/2) holds at 0.5
# in both; against 7/10 it would not: sympy compares the double 0.7 with the exact 7/10.
POINTS = [(0.3, 1.2), (0.5, 1.5), (0.7, 2.0), (-0.4, 1.1), (0.9, 1.9), (0.2, 2.0)]


def test_translation_table_covers_every_supported_class():
    """Every class to_casadi supports occurs in the table below (or in the constants test)."""
    seen = {"BooleanFalse", "Infinity", "NegativeInfinity", "BooleanTrue"}
    for expr in TRANSLATION_TABLE:
        for node in sp.preorder_traversal(expr):
            seen |= {cls.__name__ for cls in type(node).__mro__}
    assert set(supported()) <= seen, set(supported()) - seen


@pytest.mark.parametrize("expr", TRANSLATION_TABLE, ids=str)
def test_translation_matches_sympy(expr):
    """to_casadi(expr) against sympy's 30-digit evalf at six points, to 1e-14 relative."""
    sx, sy = ca.SX.sym("x"), ca.SX.sym("y")
    fn = ca.Function("g", [sx, sy], [to_casadi(expr, {x: sx, y: sy})])
    for xv, yv in POINTS:
        exact = expr.xreplace({x: sp.Float(xv, 30), y: sp.Float(yv, 30)}).evalf(30)
        if not exact.is_real:  # (-0.4)**y: sympy's principal root is complex; CasADi's NaN
            assert np.isnan(float(fn(xv, yv)))
            continue
        got, reference = float(fn(xv, yv)), float(exact)
        assert abs(got - reference) <= 1e-14 * abs(reference), (xv, yv, got, reference)


def test_translation_of_constants_and_matrices():
    """Constants, booleans and matrices (reference: their exact values and shapes)."""
    sx = ca.SX.sym("x")
    assert float(ca.DM(to_casadi(sp.oo, {}))) == np.inf
    assert float(ca.DM(to_casadi(-sp.oo, {}))) == -np.inf
    assert float(ca.DM(to_casadi(sp.true, {}))) == 1.0
    assert float(ca.DM(to_casadi(sp.false, {}))) == 0.0
    assert float(ca.DM(to_casadi(sp.Rational(1, 3), {}))) == 1 / 3
    assert float(ca.DM(to_casadi(sp.Integer(10) ** 30, {}))) == 1e30
    assert float(ca.DM(to_casadi(sp.pi, {}))) == np.pi
    matrix = to_casadi(sp.Matrix([[x, 2], [sp.sin(x), x**2], [0, 1]]), {x: sx})
    assert matrix.shape == (3, 2)
    value = ca.Function("g", [sx], [matrix])(0.5).full()
    assert value.tolist() == [[0.5, 2.0], [np.sin(0.5), 0.25], [0.0, 1.0]]
    assert to_casadi(sp.zeros(3, 0), {}).shape == (3, 0)
    mx = ca.MX.sym("x")
    assert isinstance(to_casadi(sp.cos(x) + 1, {x: mx}), ca.MX)


@pytest.mark.parametrize(
    ("expr", "name"),
    [
        (sp.gamma(x), "gamma"),
        (sp.besselj(0, x), "besselj"),
        (sp.Function("g")(x), "undefined function g"),
        (sp.sin(x) + sp.Derivative(sp.Function("g")(x), x), "Derivative"),
        (sp.Integral(x, x), "Integral"),
        (sp.I * x, "ImaginaryUnit"),
        (sp.Mod(x, 2), "Mod"),
    ],
    ids=str,
)
def test_untranslatable_expressions_are_refused(expr, name):
    """No approximation: the error names the sympy class and lists what is supported."""
    with pytest.raises(UntranslatableError, match=f"{name}.*supported: .*Piecewise") as info:
        to_casadi(expr, {x: ca.SX.sym("x")})
    assert isinstance(info.value, TypeError)


def test_unmapped_symbol_is_named():
    """A free symbol without a CasADi counterpart is an error naming it."""
    with pytest.raises(UndeclaredSymbolError, match=r"symbol y .*it maps: x"):
        to_casadi(x + sp.sin(y), {x: ca.SX.sym("x")})
    with pytest.raises(UntranslatableError, match="strings"):
        to_casadi("x + 1", {x: ca.SX.sym("x")})
