"""The generated RK4 steps (c and python targets) are the RK4 tableau's, stage for stage.

Both targets build their step from :data:`symdyn.simulation.integrators.RK4` with the stage loop of
the
interpreted steppers, :func:`symdyn.simulation.integrators.explicit_step` (the c target runs it on
CasADi
expressions, the python target writes it out as text), so on the same ``f`` they do the same
floating-point operations in the same order as ``get_stepper("rk4").step``.
"""

from __future__ import annotations

import importlib.util
from fractions import Fraction
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn.codegen import render_files
from symdyn.codegen.targets.python import _step_lines
from symdyn.compiled import CompilerNotFoundError
from symdyn.compiled.casadi_c import CompiledModel
from symdyn.simulation.integrators import HEUN, RK4, explicit_step, get_stepper
from symdyn.simulation.integrators.tableau import ButcherTableau

T0, DT, V, K = 0.75, 0.5, 0.3, -1.5


def quadrature_model() -> symdyn.Model:
    """``f = (v, t, t^2, t^3, t^4, k y)``: RK4 is Simpson's rule on the first five."""
    t, y, v, k = symdyn.TIME, sp.Symbol("y"), sp.Symbol("v"), sp.Symbol("k")
    states = [symdyn.State(n) for n in ("a", "b", "c", "d", "e", "y")]
    return symdyn.Model(
        "quadrature", states, [symdyn.Input("v")], [symdyn.Parameter("k", 2.0)],
        [v, t, t**2, t**3, t**4, k * y],
    )  # fmt: skip


def exact_rk4(x0: np.ndarray) -> np.ndarray:
    """One RK4 step of :func:`quadrature_model` at ``(T0, DT, V, K)``, in exact arithmetic.

    u is held (``a + h v``); the nodes 0, 1/2, 1/2, 1 with weights 1/6, 1/3, 1/3, 1/6 integrate
    t, t^2 and t^3 exactly and overshoot the integral of t^4 by h^5/120 (Simpson's error); on
    ``y' = k y`` the step multiplies by the degree-4 Taylor polynomial of ``exp(k h)``.
    """
    t0, h, v, k = (Fraction(q) for q in (T0, DT, V, K))
    a, b, c, d, e, y = (Fraction(float(q)) for q in x0)
    z = k * h

    def integral(n: int) -> Fraction:
        return ((t0 + h) ** (n + 1) - t0 ** (n + 1)) / (n + 1)

    taylor = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    exact = [a + h * v, b + integral(1), c + integral(2), d + integral(3),
             e + integral(4) + h**5 / 120, y * taylor]  # fmt: skip
    return np.array([float(q) for q in exact])


def assert_close(actual, reference, rtol: float) -> None:
    actual, reference = np.asarray(actual, dtype=float), np.asarray(reference, dtype=float)
    error = float(np.max(np.abs(actual - reference)))
    assert error <= rtol * float(np.max(np.abs(reference))), f"max error {error:.3g}"


def python_module(model: symdyn.Model, folder: Path) -> ModuleType:
    (file,) = render_files(model, "python", None)
    path = folder / file.name
    path.write_text(file.text, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(f"stages_{model.name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compiled(model: symdyn.Model) -> CompiledModel:
    try:
        return CompiledModel.build(model)
    except CompilerNotFoundError as exc:
        pytest.skip(f"no C compiler: {exc}")


X0 = np.array([0.5, -0.25, 1.0, 0.125, -0.75, 1.5])
#: About 20 roundings of 2^-53 each, relative to values of size max|x|: a few ulp.
QUADRATURE_RTOL = 1e-15


def test_interpreted_rk4_is_the_tableau():
    model = quadrature_model()
    rhs = symdyn.numeric.numpy_rhs(model, {"k": K})
    x, _ = get_stepper("rk4").step(lambda t, x: rhs(t, x, [V]), T0, X0, DT)
    assert_close(x, exact_rk4(X0), QUADRATURE_RTOL)


def test_python_rk4_step_is_the_tableau(tmp_path):
    module = python_module(quadrature_model(), tmp_path)
    assert_close(module.rk4_step(T0, X0, [V], DT, [K]), exact_rk4(X0), QUADRATURE_RTOL)


def test_c_rk4_step_is_the_tableau():
    lib = compiled(quadrature_model())
    assert_close(lib.rk4_step(T0, X0, [V], [K], dt=DT), exact_rk4(X0), QUADRATURE_RTOL)


def random_points(model: symdyn.Model, count: int):
    rng = np.random.default_rng(5)
    defaults = np.array(list(model.defaults.values()))
    for _ in range(count):
        yield (float(rng.uniform(0, 10)), rng.uniform(-1, 1, model.n_states),
               rng.uniform(0, 2, model.n_inputs), defaults * rng.uniform(0.5, 1.5, defaults.size),
               float(rng.choice([1e-3, 1e-2, 5e-2])))  # fmt: skip


def test_python_step_is_the_interpreted_step_bit_for_bit(tmp_path):
    """The same operations in the same order on the module's own f: equal, not close."""
    module = python_module(symdyn.load_model("quadrotor"), tmp_path)
    rk4 = get_stepper("rk4")
    for t, x, u, p, dt in random_points(symdyn.load_model("quadrotor"), 20):
        expected, _ = rk4.step(lambda s, y: module.f(s, y, u, p), t, x, dt)
        np.testing.assert_array_equal(module.rk4_step(t, x, u, dt, p), expected)


def test_c_step_is_the_interpreted_step_to_rounding():
    """The same operations on the library's own f, compiled without FMA contraction: equal
    in practice (measured), 1e-15 leaves room for CasADi to reorder an operation."""
    lib = compiled(symdyn.load_model("quadrotor"))
    rk4 = get_stepper("rk4")
    for t, x, u, p, dt in random_points(lib.model, 20):
        expected, _ = rk4.step(lambda s, y: lib.f(s, y, u, p), t, x, dt)
        assert_close(lib.rk4_step(t, x, u, p, dt=dt), expected, 1e-15)


@pytest.mark.parametrize("tableau", [
    RK4, HEUN,
    ButcherTableau("kutta3", [[0, 0, 0], [Fraction(1, 2), 0, 0], [-1, 2, 0]],
                   [Fraction(1, 6), Fraction(2, 3), Fraction(1, 6)], [0, Fraction(1, 2), 1], 3),
], ids=lambda tableau: tableau.name)  # fmt: skip
def test_python_step_text_is_explicit_step(tableau):
    """The python target's text of a tableau (negative and integer a_ij included) computes
    explicit_step's floats exactly."""
    body = "\n".join(f"    {line}" for line in _step_lines(tableau))
    namespace: dict = {}
    exec(f"def step(f, t, x, u, dt, p):\n{body}\n", namespace)

    def f(t, x, u, p):
        return np.sin(t * x) + u * p * x**2

    x, u, p = np.array([0.3, -1.1, 2.5]), 0.7, 1.3
    expected = explicit_step(tableau, lambda t, y: f(t, y, u, p), 0.4, x, 0.1)
    np.testing.assert_array_equal(namespace["step"](f, 0.4, x, u, 0.1, p), expected)
