"""The ``python`` code target: the generated NumPy module against symdyn's interpreted numerics."""

from __future__ import annotations

import ast
import doctest
import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import sympy as sp

from symdyn import Input, Model, Parameter, Singularity, State, list_models, load_model
from symdyn.codegen import generate, render_files
from symdyn.codegen.targets.python import UnsupportedExpressionError
from symdyn.errors import SymdynError
from symdyn.numeric.numpy import numpy_rhs

BUILTIN = [info.name for info in list_models()]
TOL = {"rtol": 1e-12, "atol": 1e-12}


def import_path(path: Path) -> ModuleType:
    """Import a generated file by its path, under a name of its own."""
    spec = importlib.util.spec_from_file_location(f"generated_{path.stem}_{id(path)}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def modules(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ModuleType]:
    out = tmp_path_factory.mktemp("python_target")
    found = {}
    for name in BUILTIN:
        (path,) = generate(load_model(name), "python", out)
        found[name] = import_path(path)
    return found


def random_point(name: str, rng: np.random.Generator, size: tuple[int, ...] = ()) -> tuple:
    """States and inputs near the model's first operating point (clear of singularities)."""
    model = load_model(name)
    x0, u0 = model.operating_point_values(model.operating_points[0].name)
    x = x0 + rng.uniform(-0.5, 0.5, size + x0.shape)
    u = u0 + rng.uniform(-0.5, 0.5, size + u0.shape)
    return x, u


@pytest.mark.parametrize("name", BUILTIN)
def test_f_and_jacobians_equal_the_numpy_backend(name: str, modules: dict[str, ModuleType]) -> None:
    module, model = modules[name], load_model(name)
    rhs = numpy_rhs(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, u = random_point(name, rng)
        t = float(rng.uniform(0, 10))
        np.testing.assert_allclose(module.f(t, x, u), rhs(t, x, u), **TOL)
        A, B = module.jacobians(t, x, u)
        np.testing.assert_allclose(A, rhs.jacobian_x(t, x, u), **TOL)
        np.testing.assert_allclose(B, rhs.jacobian_u(t, x, u), **TOL)


@pytest.mark.parametrize("name", BUILTIN)
def test_batches_and_runtime_parameters(name: str, modules: dict[str, ModuleType]) -> None:
    module, model = modules[name], load_model(name)
    rng = np.random.default_rng(1)
    x, u = random_point(name, rng, (7,))
    rhs = numpy_rhs(model)
    dx = module.f(0.0, x, u)
    A, B = module.jacobians(0.0, x, u)
    assert dx.shape == (7, model.n_states)
    assert A.shape == (7, model.n_states, model.n_states)
    assert B.shape == (7, model.n_states, model.n_inputs)
    np.testing.assert_allclose(dx, rhs(0.0, x, u), **TOL)
    np.testing.assert_allclose(A, rhs.jacobian_x(0.0, x, u), **TOL)
    np.testing.assert_allclose(B, rhs.jacobian_u(0.0, x, u), **TOL)
    # one u for a batch of x, and a batch of u for one x
    np.testing.assert_allclose(module.f(0.0, x, u[0]), rhs(0.0, x, u[0]), **TOL)
    np.testing.assert_allclose(module.f(0.0, x[0], u), rhs(0.0, x[0], u), **TOL)
    # p is a runtime argument, batched too: scaling every parameter keeps the constraints
    scales = np.array([1.0, 1.25])
    p = module.DEFAULT_P * scales[:, None]
    got = module.f(0.0, x[:2], u[:2], p)
    for row, scale in enumerate(scales):
        other = numpy_rhs(model, {k: v * scale for k, v in model.defaults.items()})
        np.testing.assert_allclose(got[row], other(0.0, x[row], u[row]), **TOL)


@pytest.mark.parametrize("name", BUILTIN)
def test_rk4_step_is_the_classic_four_stage_step(name: str, modules: dict[str, ModuleType]) -> None:
    module, model = modules[name], load_model(name)
    rhs = numpy_rhs(model)
    x, u = random_point(name, np.random.default_rng(2), (3,))
    t, dt = 0.3, 0.05
    k1 = rhs(t, x, u)
    k2 = rhs(t + dt / 2, x + dt / 2 * k1, u)
    k3 = rhs(t + dt / 2, x + dt / 2 * k2, u)
    k4 = rhs(t + dt, x + dt * k3, u)
    expected = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(module.rk4_step(t, x, u, dt), expected, **TOL)
    np.testing.assert_allclose(module.rk4_step(t, x[0], u[0], dt), expected[0], **TOL)


@pytest.mark.parametrize("name", BUILTIN)
def test_constants_describe_the_model(name: str, modules: dict[str, ModuleType]) -> None:
    module, model = modules[name], load_model(name)
    assert module.STATES == model.state_names
    assert module.INPUTS == model.input_names
    assert module.PARAMS == model.param_names
    assert module.DEFAULT_P.tolist() == list(model.defaults.values())
    with pytest.raises(ValueError):
        module.DEFAULT_P[0] = 2.0  # read-only: a shared default argument
    assert doctest.testmod(module).failed == 0  # the module docstring's example


def test_header_and_file_name() -> None:
    (file,) = render_files(load_model("quadrotor"), "python")
    lines = file.text.splitlines()
    assert file.name == "quadrotor.py"
    assert lines[0] == "# generated by symdyn from models/quadrotor.py; do not edit"
    assert lines[1].startswith("# target: python; model hash: ")
    assert render_files(load_model("quadrotor"), "python")[0].text == file.text  # deterministic


def test_the_module_imports_only_numpy(modules: dict[str, ModuleType]) -> None:
    for module in modules.values():
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                    for alias in node.names}  # fmt: skip
        imported |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
        assert imported == {"numpy"}
    # ... and runs where sympy and symdyn cannot be imported
    path = modules["quadrotor"].__file__
    code = (
        "import sys, importlib.util\n"
        "sys.modules['sympy'] = sys.modules['symdyn'] = None\n"
        f"spec = importlib.util.spec_from_file_location('quad', {path!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "print(m.f(0.0, [0.0] * 12, [2.4525] * 4)[5])\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert float(result.stdout) == pytest.approx(0.0, abs=1e-12)  # hover: T = m g / 4


def test_singularities_raise(modules: dict[str, ModuleType]) -> None:
    quad = modules["quadrotor"]
    x = np.zeros((3, 12))
    x[1, 7] = np.pi / 2  # pitch at 90 degrees: gimbal lock
    with pytest.raises(quad.SingularityError, match="gimbal lock"):
        quad.f(0.0, x, np.zeros(4))
    with pytest.raises(ArithmeticError):
        quad.jacobians(0.0, x[1], np.zeros(4))
    with pytest.raises(ValueError, match=r"x must have shape \(12,\)"):
        quad.f(0.0, np.zeros(11), np.zeros(4))


def _model(f: list[sp.Expr], names: tuple[str, ...], **kwargs) -> Model:
    return Model("tricky", [State(n) for n in names], [Input("u")],
                 [Parameter("p", 2.0), Parameter("dt", 0.5), Parameter("c0", 3.0)], f,
                 **kwargs)  # fmt: skip


def test_names_that_collide_with_the_template_are_renamed(tmp_path: Path) -> None:
    """States called x and numpy, parameters p, dt and c0 (a CSE temporary's name)."""
    x, numpy_, u, p, dt, c0 = sp.symbols("x numpy u p dt c0")
    model = _model(
        [numpy_ * sp.sin(x) ** 2 + p, dt * sp.sin(x) ** 2 * u + c0 * sp.cos(numpy_)],
        ("x", "numpy"),
        singularities=[Singularity(sp.cos(numpy_), "numpy at pi/2")],
    )
    (path,) = generate(model, "python", tmp_path)
    module = import_path(path)
    rhs = numpy_rhs(model)
    point = np.array([[0.3, -0.2], [1.1, 0.4]]), np.array([0.7])
    np.testing.assert_allclose(module.f(0.0, *point), rhs(0.0, *point), **TOL)
    np.testing.assert_allclose(module.jacobians(0.0, *point)[0], rhs.jacobian_x(0.0, *point), **TOL)
    with pytest.raises(ArithmeticError, match="numpy at pi/2"):
        module.f(0.0, [0.0, np.pi / 2], [0.0])


@pytest.mark.parametrize("fn", [sp.besselj(0, sp.Symbol("x")), sp.gamma(sp.Symbol("x"))])
def test_functions_numpy_lacks_are_refused(fn: sp.Expr) -> None:
    model = _model([fn, sp.Symbol("u")], ("x", "y"))
    with pytest.raises(UnsupportedExpressionError, match="python target cannot print") as caught:
        render_files(model, "python")
    assert isinstance(caught.value, SymdynError)
