"""The one lowering (issue 12): every backend computes f from the same prepared expressions.

References: the NumPy backend's single-point path (:class:`symdyn.numeric.numpy.NumpyRHS` on
one point), which evaluates the lowered ``f`` with Python's ``math`` module. Python floats are
IEEE doubles and ``math.sin``, ``math.exp``, ... call the platform's libm, so this path performs
exactly the operations of the batch kernel's strict C build (``-O2 -fno-fast-math
-ffp-contract=off``: no reassociation, no fused multiply-add, scalar libm), in the same order:
the two agree bit for bit.

NumPy's array functions (the batch path of the NumPy backend, :class:`ParametricRHS`, the
generated python module) are NumPy's own implementations of ``sin``, ``cos``, ``exp``, ...:
on some CPUs (AVX-512) NumPy dispatches them to SIMD code that differs from libm in the last
bits (NumPy documents up to 4 ulp for its float64 SIMD functions). Where, on this machine,
NumPy's functions reproduce libm on every argument of the test, the array paths must agree bit
for bit as well; where they do not, they are held to :data:`SIMD_RTOL`.
"""

from __future__ import annotations

import ast
import ctypes
import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

import symdyn
from symdyn.codegen import render_files
from symdyn.codegen.targets import batch_c
from symdyn.compiled import CompilerNotFoundError, find_compiler
from symdyn.model.code_printer import CorePrinter
from symdyn.model.lowering import lower, numeric_function
from symdyn.numeric.numpy import numpy_rhs, parametric_rhs

# the random points below leave the inputs' bounds on purpose (the paths must agree on the
# formula everywhere); tests/project/test_bad_inputs_routes.py tests that such a point warns
pytestmark = pytest.mark.filterwarnings("ignore::symdyn.InputBoundsWarning")

try:
    find_compiler()
    NO_COMPILER = ""
except CompilerNotFoundError as exc:
    NO_COMPILER = str(exc)

needs_compiler = pytest.mark.skipif(
    bool(NO_COMPILER), reason=f"the batch kernel is compiled C: {NO_COMPILER}"
)

PACKAGE = Path(symdyn.__file__).resolve().parent
MODELS = [info.name for info in symdyn.list_models()]
POINTS = 1000
T = 0.25

#: Where NumPy's SIMD functions are not libm: 4 ulp per call (NumPy's documented bound), grown
#: by the few operations of a model's f after the call; 1e-13 relative to the size of each
#: component leaves a margin of about 100 over 4 ulp (2.2e-16 * 4 = 8.9e-16).
SIMD_RTOL = 1e-13

#: Where ``lambdify`` may appear: nowhere; the lowering prints its own code (the printer core).
LAMBDIFY_ALLOWED: frozenset[str] = frozenset()


def _points(name: str) -> tuple[np.ndarray, np.ndarray]:
    """1000 states and inputs, each component uniform in [-1, 1] (away from every model's
    declared singularity: cos(theta) >= cos(1) for the quadrotor, |V| > 0 almost surely)."""
    model = symdyn.load_model(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    return (rng.uniform(-1.0, 1.0, (POINTS, model.n_states)),
            rng.uniform(-1.0, 1.0, (POINTS, model.n_inputs)))  # fmt: skip


def _reference(name: str) -> np.ndarray:
    model = symdyn.load_model(name)
    rhs = numpy_rhs(model, check_singularities=False)
    X, U = _points(name)
    return np.array([rhs(T, x, u) for x, u in zip(X, U)])


def _python_module(name: str) -> ModuleType:
    model = symdyn.load_model(name)
    (file,) = render_files(model, "python")
    module = ModuleType(f"generated_{name}")
    exec(compile(file.text, file.name, "exec"), module.__dict__)  # noqa: S102 - our own output
    return module


def _numpy_is_libm(name: str) -> bool:
    """Whether NumPy's functions of the model's f give libm's results on the test's arguments."""
    model = symdyn.load_model(name)
    used = {type(fn).__name__ for fn in sp.Matrix(model.f).atoms(sp.Function)}
    X, U = _points(name)
    wide = np.random.default_rng(0).uniform(-10.0, 10.0, 100_000)
    probe = np.concatenate([X.ravel(), U.ravel(), wide])
    pairs = {
        "sin": (np.sin, math.sin),
        "cos": (np.cos, math.cos),
        "exp": (np.exp, math.exp),
        "tan": (np.sin, math.sin),
    }  # fmt: skip  (tan is lowered to sin/cos)
    for fn in used:
        if fn not in pairs:
            return False
        vector, scalar = pairs[fn]
        if not np.array_equal(vector(probe), [scalar(v) for v in probe.tolist()]):
            return False
    return True


def _assert_agree(actual: np.ndarray, reference: np.ndarray, exact: bool, what: str) -> None:
    if exact:
        different = np.flatnonzero((actual != reference).any(axis=1))
        assert different.size == 0, (
            f"{what}: {different.size} of {POINTS} points differ, first row {different[:1]}"
        )
    else:
        # per component: SIMD_RTOL of that component's largest magnitude (plus 1, for
        # components near zero); compared by hand, because np.testing.assert_allclose formats
        # its atol with ':g' and so refuses an array of tolerances (a TypeError on NumPy 2.4)
        tolerance = SIMD_RTOL * (1.0 + np.abs(reference).max(axis=0))
        error = np.abs(actual - reference)
        worst = np.unravel_index(np.argmax(error / tolerance), error.shape)
        assert (error <= tolerance).all(), (
            f"{what}: largest error {error[worst]:.3g} at point {worst[0]}, component "
            f"{worst[1]}, over its tolerance {tolerance[worst[1]]:.3g}"
        )


# ---------------------------------------------------------------------------- bit for bit
@pytest.mark.parametrize("name", MODELS)
def test_model_evaluate_is_the_numpy_backend_bit_for_bit(name):
    """Model.evaluate (parameters as arguments) and NumpyRHS (parameters printed as numbers)
    print the same lowered f: the same bits, point by point."""
    model = symdyn.load_model(name)
    X, U = _points(name)
    reference = _reference(name)
    values = np.array([model.evaluate(x, u, t=T) for x, u in zip(X[:200], U[:200])])
    assert np.array_equal(values, reference[:200])


@pytest.mark.parametrize("name", MODELS)
def test_numpy_array_paths_agree_with_the_math_path(name):
    """NumpyRHS on a batch, ParametricRHS and the generated python module against the
    reference (see the module docstring: bit for bit where NumPy's functions are libm)."""
    model = symdyn.load_model(name)
    X, U = _points(name)
    reference = _reference(name)
    exact = _numpy_is_libm(name)
    P = np.broadcast_to(np.array(list(model.defaults.values())), (POINTS, len(model.params)))
    batch = numpy_rhs(model, check_singularities=False)(T, X, U)
    parametric = parametric_rhs(model)(T, X, U, P)
    module = _python_module(name).f(T, X, U)
    _assert_agree(batch, reference, exact, "NumpyRHS batch")
    _assert_agree(parametric, reference, exact, "ParametricRHS")
    _assert_agree(module, reference, exact, "python module")
    # the three NumPy paths print the same expressions with the same functions: always equal
    # bit for bit to each other, whatever NumPy's sin is, once their operands are laid out
    # alike (contiguous columns)
    columns = np.asfortranarray(X), np.asfortranarray(U)
    assert np.array_equal(_python_module(name).f(T, *columns), parametric)


@needs_compiler
@pytest.mark.parametrize("name", MODELS)
def test_batch_kernel_f_is_the_math_path_bit_for_bit(name, tmp_path):
    """The strict build's ``<model>_batch_f`` (the rhs_block its RK4 step calls) against the
    reference: both IEEE doubles with libm, the same operations in the same order."""
    model = symdyn.load_model(name)
    from symdyn.compiled.batch import BatchKernel

    kernel = BatchKernel.build(model, fast=False, workdir=tmp_path)
    lib = ctypes.CDLL(str(kernel.library))
    fn = getattr(lib, f"{batch_c.prefix(model)}_batch_f")
    pointer = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.c_int64, ctypes.c_double, pointer, pointer, pointer, pointer]
    fn.restype = ctypes.c_int
    X, U = _points(name)
    P = np.array(list(model.defaults.values()))
    x, u = np.ascontiguousarray(X.T), np.ascontiguousarray(U.T)
    p = np.ascontiguousarray(np.broadcast_to(P[:, None], (P.size, POINTS)))
    dx = np.empty((model.n_states, POINTS))
    args = [a.ctypes.data_as(pointer) for a in (x, u, p, dx)]
    assert fn(POINTS, T, *args) == 0
    _assert_agree(dx.T, _reference(name), True, "batch kernel")


# ---------------------------------------------------------------------------- the passes
def test_the_passes_have_one_rule_each():
    """Reference: the module docstring of symdyn.model.lowering, entry by entry."""
    x, m = sp.symbols("x m")
    model = symdyn.Model(
        "passes", [symdyn.State("x")], [], [symdyn.Parameter("m", 2.0)],
        [sp.tan(x) + sp.sqrt(2) * x / 2 + x / 3 + 2.0 * x**2.0 / m + sp.sec(x)],
    )  # fmt: skip
    block = lower(model).f
    assert block.terms == ((sp.Symbol("q0"), 2 / sp.Symbol("m")),)
    text = str(block.outputs[0].subs(dict(block.temporaries)))
    assert "tan" not in text and "sec" not in text and "sqrt" not in text and "/3" not in text
    # the same value, rounded differently (tan as sin/cos, constants folded): a few roundings
    # of 1.1e-16 each on terms of order 1
    assert model.evaluate([0.3]) == pytest.approx(
        math.tan(0.3) + math.sqrt(2) * 0.3 / 2 + 0.1 + 0.09 + 1 / math.cos(0.3), rel=1e-14
    )


def test_printer_core_rules():
    """Reference: the rules in symdyn.model.code_printer's docstring."""
    x, y = sp.symbols("x y")

    class Printer(CorePrinter, PythonCodePrinter):
        pass

    printer = Printer()
    assert printer.doprint(sp.Float(1 / 3)) == "0.3333333333333333"
    assert printer.doprint(x**3) == "(x*x*x)"
    assert printer.doprint(x / y**2) == "x/(y*y)"
    assert printer.expression(1 / x) == "1/x"
    assert printer.doprint(x**5) == "x**5.0"


def test_numeric_function_prepares_like_a_model():
    """Reference: sin(t)/2 and a constant that must broadcast."""
    t = sp.Symbol("t")
    fn = numeric_function([t], [sp.sin(t) / 2 + sp.tan(t), sp.Integer(3)])
    values = fn(np.array([0.0, 0.5]))
    # tan(t) is computed as sin(t)/cos(t): one rounding more than numpy.tan, 1e-15 covers it
    assert np.allclose(values[0], np.sin([0.0, 0.5]) / 2 + np.tan([0.0, 0.5]), rtol=1e-15)
    assert float(values[1]) == 3.0


# ---------------------------------------------------------------------------- one place
def _lambdify_uses(path: Path) -> list[int]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr == "lambdify":
            lines.append(node.lineno)
        elif isinstance(node, ast.Name) and node.id == "lambdify":
            lines.append(node.lineno)
        elif isinstance(node, ast.ImportFrom) and any(a.name == "lambdify" for a in node.names):
            lines.append(node.lineno)
    return lines


def test_lambdify_is_used_in_the_allowed_places_only():
    """The lowering prints every numeric function of symdyn: no second route via lambdify."""
    found = {
        str(path.relative_to(PACKAGE.parent)): lines
        for path in sorted(PACKAGE.rglob("*.py"))
        if (lines := _lambdify_uses(path))
    }
    extra = {k: v for k, v in found.items() if k not in LAMBDIFY_ALLOWED}
    assert not extra, f"lambdify outside {sorted(LAMBDIFY_ALLOWED)}: {extra}"


# ---------------------------------------------------------------------------- one point
def test_a_point_where_math_refuses_is_computed_by_numpy_from_python_floats():
    """``math`` raises at 1/0; the NumPy fallback must then give inf, as the batched call does,
    also when the values are Python floats (whose own 1/0 is a ZeroDivisionError)."""
    x = sp.Symbol("x")
    model = symdyn.Model("inv", [symdyn.State("x")], [], [], [1 / x])
    lowered = lower(model)
    assert lowered.point(lowered.f, "txup", [0.0, 0.0]) == [math.inf]
    assert lowered.point(lowered.f, "txup", [0.0, 2.0]) == [0.5]  # the math path: exact
