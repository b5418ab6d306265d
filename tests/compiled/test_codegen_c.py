"""The ``c`` target: CasADi's generated C, compiled and loaded back (symdyn.compiled.casadi_c).

References, per test: the interpreted CasADi Functions of the same model
(``casadi_rhs`` / ``casadi_jacobians`` with symbolic parameters), the NumPy backend
(``numpy_rhs``), symdyn's own RK4 (``get_stepper("rk4")``), the numeric Van Loan ZOH
(``discretize`` / ``discretize_linearization`` of ``linearize``), a second rendering
(determinism) and the compiler's own stderr (warnings).

"Relative" differences of a vector or matrix are measured against its largest entry. Each
library is compiled once per module; without a C compiler those tests skip.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn.codegen import render_files
from symdyn.compiled import CompilerNotFoundError, find_compiler
from symdyn.compiled.casadi_c import CompiledModel, MissingFunctionError
from symdyn.compiled.compile import STRICT_FLAGS, WARNING_FLAGS
from symdyn.errors import ModelError, ShapeError
from symdyn.numeric import casadi_jacobians, casadi_rhs, numpy_rhs
from symdyn.simulation.integrators import get_stepper

MODELS = [info.name for info in symdyn.list_models()]

# A fixed test program (not generated): it prints <model>_info() and f at a known point.
# MODEL is the model's name, passed with -DMODEL=... together with the header's name.
C_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include MODEL_HEADER

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

int main(void) {
  const CAT(MODEL, _info_t)* info = CAT(MODEL, _info)();
  casadi_int sz_arg, sz_res, sz_iw, sz_w, i;
  const casadi_real** arg;
  casadi_real** res;
  casadi_int* iw;
  casadi_real *w, *x, *u, *xdot, t = 0.5;
  printf("sizes %d %d %d %d\n", info->nx, info->nu, info->np, info->n_steps);
  printf("states");
  for (i = 0; info->state_names[i]; ++i) printf(" %s", info->state_names[i]);
  printf("\ninputs");
  for (i = 0; info->input_names[i]; ++i) printf(" %s", info->input_names[i]);
  printf("\nparams");
  for (i = 0; info->param_names[i]; ++i) printf(" %s", info->param_names[i]);
  printf("\ndefault_p");
  for (i = 0; i < info->np; ++i) printf(" %.17g", info->default_p[i]);
  printf("\nhash %s\n", info->model_hash);
  CAT(MODEL, _f_work)(&sz_arg, &sz_res, &sz_iw, &sz_w);
  arg = malloc(sizeof(*arg) * (size_t)sz_arg);
  res = malloc(sizeof(*res) * (size_t)sz_res);
  iw = malloc(sizeof(*iw) * (size_t)(sz_iw + 1));
  w = malloc(sizeof(*w) * (size_t)(sz_w + 1));
  x = malloc(sizeof(*x) * (size_t)info->nx);
  u = malloc(sizeof(*u) * (size_t)(info->nu + 1));
  xdot = malloc(sizeof(*xdot) * (size_t)info->nx);
  for (i = 0; i < info->nx; ++i) x[i] = 0.1 * (double)(i + 1);
  for (i = 0; i < info->nu; ++i) u[i] = 0.25 * (double)(i + 1);
  arg[0] = &t; arg[1] = x; arg[2] = u; arg[3] = info->default_p;
  res[0] = xdot;
  if (CAT(MODEL, _f)(arg, res, iw, w, 0)) return 1;
  printf("xdot");
  for (i = 0; i < info->nx; ++i) printf(" %.17g", xdot[i]);
  printf("\n");
  free(arg); free(res); free(iw); free(w); free(x); free(u); free(xdot);
  return 0;
}
"""


def assert_close(actual, reference, rtol: float) -> None:
    """``max |actual - reference| <= rtol * max |reference|`` (exact where the reference is 0)."""
    actual, reference = np.asarray(actual, dtype=float), np.asarray(reference, dtype=float)
    assert actual.shape == reference.shape
    scale = float(np.max(np.abs(reference), initial=0.0))
    error = float(np.max(np.abs(actual - reference), initial=0.0))
    assert error <= rtol * scale, f"max error {error:.3g} > {rtol:g} * {scale:.3g}"


def build(model: symdyn.Model, **kwargs) -> CompiledModel:
    try:
        return CompiledModel.build(model, **kwargs)
    except CompilerNotFoundError as exc:
        pytest.skip(f"no C compiler: {exc}")


@pytest.fixture(scope="module")
def compiled():
    """``compiled(name)``: the built-in model's library, compiled on first use only."""
    cache: dict[str, CompiledModel] = {}

    def get(name: str) -> CompiledModel:
        if name not in cache:
            cache[name] = build(symdyn.load_model(name))
        return cache[name]

    return get


def oscillator(points=(symdyn.OperatingPoint("rest", {"x": 0, "v": 0}, {}),)) -> symdyn.Model:
    """No inputs and no parameters, and f depends on t; its ZOH is rotations (sin, cos)."""
    x, v, t = sp.symbols("x v t")
    return symdyn.Model(
        "forced_oscillator", [symdyn.State("x"), symdyn.State("v")], [], [],
        [v, -x + sp.sin(3 * t)], operating_points=points,
    )  # fmt: skip


def random_points(model: symdyn.Model, count: int, seed: int):
    """``(t, x, u, p)``: states in [-1, 1] (far from pitch and steering +-pi/2), inputs in
    [0, 2], parameters within 50 % of their defaults."""
    rng = np.random.default_rng(seed)
    defaults = np.array(list(model.defaults.values()))
    for _ in range(count):
        yield (
            float(rng.uniform(0, 10)),
            rng.uniform(-1, 1, model.n_states),
            rng.uniform(0, 2, model.n_inputs),
            defaults * rng.uniform(0.5, 1.5, defaults.size),
        )


# ------------------------------------------------------------------------ f and Jacobians


# random points leave the input bounds (a steering angle past pi/2): the math is compared there
@pytest.mark.filterwarnings("ignore::symdyn.model.bounds.InputBoundsWarning")
@pytest.mark.parametrize("name", MODELS)
def test_f_and_jacobians_match_interpreted_casadi(compiled, name):
    """Reference: casadi_rhs / casadi_jacobians(params="symbolic"), interpreted, at random
    parameters (p is a runtime input of the C code)."""
    lib = compiled(name)
    f = casadi_rhs(lib.model, params="symbolic")
    jac = casadi_jacobians(lib.model, params="symbolic")
    for t, x, u, p in random_points(lib.model, 20, seed=1):
        assert_close(lib.f(t, x, u, p), f(t, x, u, p).full().ravel(), 1e-12)
        A, B = lib.jacobians(t, x, u, p)
        A_ref, B_ref = (M.full() for M in jac(t, x, u, p))
        assert_close(A, A_ref, 1e-12)
        assert_close(B, B_ref.reshape(B.shape), 1e-12)


# random points leave the input bounds (a steering angle past pi/2): the math is compared there
@pytest.mark.filterwarnings("ignore::symdyn.model.bounds.InputBoundsWarning")
@pytest.mark.parametrize("name", MODELS)
def test_f_and_jacobians_match_numpy_backend(compiled, name):
    """Reference: numpy_rhs (lambdified sympy) at the default parameters, and once more at
    other parameter values passed as a mapping."""
    lib = compiled(name)
    model = lib.model
    rhs = numpy_rhs(model)
    for t, x, u, _ in random_points(model, 20, seed=2):
        assert_close(lib.f(t, x, u), rhs(t, x, u), 1e-12)
        A, B = lib.jacobians(t, x, u)
        assert_close(A, rhs.jacobian_x(t, x, u), 1e-12)
        assert_close(B, rhs.jacobian_u(t, x, u), 1e-12)
    changed = {name: 1.25 * value for name, value in model.defaults.items()}
    if name == "quadrotor":  # keep the inertia on its triangle inequality Ix + Iy >= Iz
        changed["Iz"] = model.defaults["Iz"]
    rhs = numpy_rhs(model, changed)
    t, x, u, _ = next(random_points(model, 1, seed=3))
    assert_close(lib.f(t, x, u, changed), rhs(t, x, u), 1e-12)


# ------------------------------------------------------------------------ integration


def handwritten_rk4(model: symdyn.Model, t: float, x, u, dt: float, params=None):
    rhs = numpy_rhs(model, params, check_singularities=False)
    x_next, _ = get_stepper("rk4").step(lambda s, y: rhs(s, y, u), t, np.asarray(x), dt)
    return x_next


# random points leave the input bounds (a steering angle past pi/2): the math is compared there
@pytest.mark.filterwarnings("ignore::symdyn.model.bounds.InputBoundsWarning")
@pytest.mark.parametrize("name", MODELS)
def test_rk4_step_matches_symdyn_rk4(compiled, name):
    """Reference: get_stepper("rk4").step of numpy_rhs with u held constant."""
    lib = compiled(name)
    for t, x, u, _ in random_points(lib.model, 5, seed=4):
        expected = handwritten_rk4(lib.model, t, x, u, 0.01)
        assert_close(lib.rk4_step(t, x, u, dt=0.01), expected, 1e-12)


def test_trajectory_matches_1000_rk4_steps(compiled):
    """Reference: 1000 steps of get_stepper("rk4") on numpy_rhs, quadrotor from hover with a
    small thrust perturbation, dt = 1e-3 (t from 0)."""
    lib = compiled("quadrotor")
    model = lib.model
    x0, u0 = model.operating_point_values("hover")
    assert lib.n_steps == 1000
    k = np.arange(lib.n_steps)
    U = u0[:, None] * (1 + 0.01 * np.sin(0.01 * k[None, :] + np.arange(4)[:, None]))
    dt = 1e-3
    rhs = numpy_rhs(model, check_singularities=False)
    rk4 = get_stepper("rk4")
    x, expected = x0.copy(), np.empty((model.n_states, lib.n_steps))
    for step in range(lib.n_steps):
        x, _ = rk4.step(lambda s, y: rhs(s, y, U[:, step]), step * dt, x, dt)
        expected[:, step] = x
    assert_close(lib.trajectory(x0, U, dt=dt), expected, 1e-10)
    assert np.abs(expected[:, -1] - x0).max() > 1e-4  # the perturbation did move it


def test_time_dependent_model_without_inputs_or_parameters():
    """Reference: symdyn's RK4 of numpy_rhs (stage times t, t + dt/2, t + dt matter here),
    discretize of linearize for the ZOH (rotation matrices), and the empty parts of the
    templates: no u, no p."""
    model = oscillator()
    lib = build(model)
    t, x, dt = 0.7, np.array([0.3, -0.2]), 0.05
    assert_close(lib.f(t, x), numpy_rhs(model)(t, x), 1e-12)
    assert_close(lib.rk4_step(t, x, dt=dt), handwritten_rk4(model, t, x, [], dt), 1e-12)
    A, B = lib.jacobians(t, x)
    assert A.tolist() == [[0.0, 1.0], [-1.0, 0.0]] and B.shape == (2, 0)
    X = lib.trajectory(x, np.zeros((0, lib.n_steps)), dt=1e-3)
    assert X.shape == (2, lib.n_steps) and np.isfinite(X).all()
    for step in (1e-6, 0.3, 10.0):
        lin = symdyn.linearize(model, "rest")
        assert_close(lib.zoh(dt=step).Ad, symdyn.discretize(lin.A, lin.B, step).Ad, 1e-12)
    header = (lib.library.parent / "forced_oscillator.h").read_text()
    assert "#define FORCED_OSCILLATOR_NP 0" in header
    assert 'operating point "rest", at t = 0:' in header


def test_without_operating_point_the_header_says_there_is_no_zoh():
    """Reference: the rendered header (no compilation needed)."""
    header = render_files(oscillator(points=()), "c")[0].text
    assert "forced_oscillator_zoh is not generated: model 'forced_oscillator' declares no" in header
    assert "#define FORCED_OSCILLATOR_HAS_ZOH 0" in header


def test_a_library_without_zoh_says_so(compiled):
    """Reference: the MissingFunctionError of CompiledModel.zoh for a library without it."""
    lib = compiled("double_integrator")
    functions = {k: v for k, v in lib.functions.items() if k != "zoh"}
    stripped = CompiledModel(lib.model, lib.library, functions, lib.default_p.copy())
    assert not stripped.has_zoh
    with pytest.raises(MissingFunctionError, match="double_integrator_zoh"):
        stripped.zoh(dt=0.1)


# ------------------------------------------------------------------------ ZOH


@pytest.mark.parametrize("dt", [1e-4, 0.01, 0.1, 1.0])
@pytest.mark.parametrize("drag", [0.1, 0.0])
def test_zoh_matches_numeric_discretization(compiled, dt, drag):
    """Reference: discretize(linearize(quadrotor, "hover").A, .B, dt), Van Loan with scipy's
    expm. At small dt the exact closed form cancels (7 digits lost at dt = 1e-4) and at
    D = 0 it is singular (m/D); the code replaces those entries by its series."""
    lib = compiled("quadrotor")
    params = {"D": drag}
    lin = symdyn.linearize(lib.model, "hover", params=params)
    expected = symdyn.discretize(lin.A, lin.B, dt)
    got = lib.zoh(params, dt=dt)
    assert got.offset is None and got.method == "zoh" and got.dt == dt
    assert_close(np.hstack([got.Ad, got.Bd]), np.hstack([expected.Ad, expected.Bd]), 1e-12)


def test_zoh_matches_the_exact_zoh_at_30_digits(compiled):
    """Reference: the exact ZOH (linearize_symbolic, discretize_linearization) evaluated with
    30 digits by Discretization.evaluate; at dt = 100 s it is scipy's expm that is off
    (by 2e-12 relative), not the generated code."""
    lib = compiled("quadrotor")
    dt = sp.Symbol("dt", positive=True)
    exact = symdyn.discretize_linearization(symdyn.linearize_symbolic(lib.model, "hover"), dt)
    for step in (1e-4, 1.0, 100.0):
        expected = exact.evaluate({**lib.model.defaults, "dt": step})
        got = lib.zoh(dt=step)
        assert_close(np.hstack([got.Ad, got.Bd]), np.hstack([expected.Ad, expected.Bd]), 1e-13)


def test_zoh_keeps_the_offset_of_a_non_equilibrium(compiled):
    """Reference: discretize_linearization(linearize(bicycle, "straight")), offset included,
    at parameters other than the defaults."""
    lib = compiled("bicycle")
    params = {"v": 3.0, "L": 2.0}
    lin = symdyn.linearize(lib.model, "straight", params=params, warn=False)
    expected = symdyn.discretize_linearization(lin, 0.2)
    got = lib.zoh(params, dt=0.2)
    assert_close(got.Ad, expected.Ad, 1e-12)
    assert_close(got.Bd, expected.Bd, 1e-12)
    assert_close(got.offset, expected.offset, 1e-12)


@pytest.mark.parametrize("dt", [0.01, 0.1, 1.0])
def test_zoh_without_closed_form_is_the_series_everywhere(compiled, dt):
    """mars_entry's h, V, gamma form a cycle, so no closed form is attempted (a decision by
    structure, not by how long sympy takes); the series alone must still give the ZOH.
    Reference: discretize_linearization of the numeric linearisation (Van Loan, scipy's expm),
    offset included. Both are double-precision exponentials of the same matrix: 1e-12 of the
    largest entry leaves three orders of magnitude above their rounding (~1e-15)."""
    lib = compiled("mars_entry")
    header = (lib.library.parent / "mars_entry.h").read_text()
    assert "#define MARS_ENTRY_HAS_ZOH 1" in header
    assert "No closed form is used: the block of states h, V, gamma, s has a cycle" in header
    lin = symdyn.linearize(lib.model, "entry", warn=False)
    expected = symdyn.discretize_linearization(lin, dt)
    got = lib.zoh(dt=dt)
    for part in ("Ad", "Bd", "offset"):
        assert_close(getattr(got, part), getattr(expected, part), 1e-12)


# ------------------------------------------------------------------------ the files


def test_generation_is_deterministic():
    """Reference: a second rendering, in the same process (CasADi prints no timestamps)."""
    quad = symdyn.load_model("quadrotor")
    first, second = render_files(quad, "c"), render_files(quad, "c")
    assert [f.name for f in first] == ["quadrotor.h", "quadrotor.c", "quadrotor_meta.c"]
    assert [f.text for f in first] == [f.text for f in second]
    header = first[0].text
    assert header.startswith("// generated by symdyn from models/quadrotor.py; do not edit\n")
    for define in ("QUADROTOR_NX 12", "QUADROTOR_NU 4", "QUADROTOR_NP 8", "QUADROTOR_N_STEPS 1000"):
        assert f"#define {define}\n" in header
    assert "static const casadi_real quadrotor_default_p[QUADROTOR_NP]" in first[2].text


def test_generation_is_deterministic_across_processes():
    """Reference: the same rendering in two fresh interpreters with different hash seeds."""
    script = (
        "import hashlib, symdyn; from symdyn.codegen import render_files; "
        "files = render_files(symdyn.load_model('bicycle'), 'c'); "
        "print(hashlib.sha256(''.join(f.text for f in files).encode()).hexdigest())"
    )
    digests = {
        subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, check=True,
            env={**os.environ, "PYTHONHASHSEED": seed},
        ).stdout
        for seed in ("1", "4242")
    }  # fmt: skip
    assert len(digests) == 1


def test_compiles_without_warnings_and_runs_from_c(tmp_path):
    """Reference: the compiler's stderr (empty with -Wall -Wextra -Werror and the strict
    flags), and a plain C program printing <model>_info() and f, against numpy_rhs."""
    try:
        compiler = find_compiler()
    except CompilerNotFoundError as exc:
        pytest.skip(f"no C compiler: {exc}")
    model = symdyn.load_model("double_integrator").with_defaults(m=2.5)
    for f in render_files(model, "c"):
        (tmp_path / f.name).write_text(f.text)
    (tmp_path / "driver.c").write_text(C_DRIVER)
    sources = [str(tmp_path / n) for n in ("double_integrator.c", "double_integrator_meta.c")]
    flags = [*WARNING_FLAGS, *STRICT_FLAGS]
    commands = {
        "library": [compiler, "-shared", "-fPIC", *flags, *sources, "-o",
                    str(tmp_path / "lib.so"), "-lm"],
        "program": [compiler, *flags, "-DMODEL=double_integrator",
                    '-DMODEL_HEADER="double_integrator.h"', f"-I{tmp_path}", *sources,
                    str(tmp_path / "driver.c"), "-o", str(tmp_path / "driver"), "-lm"],
    }  # fmt: skip
    for what, command in commands.items():
        result = subprocess.run(command, capture_output=True, text=True)
        assert result.returncode == 0 and result.stderr == "", (what, result.stderr)
    out = subprocess.run([str(tmp_path / "driver")], capture_output=True, text=True, check=True)
    lines = dict((line + " ").split(" ", 1) for line in out.stdout.splitlines())
    lines = {key: value.strip() for key, value in lines.items()}
    assert lines["sizes"] == "2 1 1 1000"
    assert (lines["states"], lines["inputs"], lines["params"]) == ("x v", "u", "m")
    assert float(lines["default_p"]) == 2.5
    xdot = np.array(lines["xdot"].split(), dtype=float)
    assert_close(xdot, numpy_rhs(model)(0.5, [0.1, 0.2], [0.25]), 1e-15)


def test_load_checks_the_model(compiled):
    """Reference: the library built by the fixture, loaded again; a different model is refused."""
    lib = compiled("double_integrator")
    again = CompiledModel.load(lib.library, lib.model, params={"m": 4.0})
    assert again.default_p.tolist() == [4.0]
    assert again.f(0.0, [0.0, 1.0], [2.0]).tolist() == [1.0, 0.5]
    other = symdyn.Model(
        "double_integrator", [symdyn.State("x")], [symdyn.Input("u")], [], [sp.Symbol("u")]
    )
    with pytest.raises(ModelError, match="does not match model"):
        CompiledModel.load(lib.library, other)


def test_bad_shapes_are_refused(compiled):
    """Reference: the ShapeError messages (a wrong size is never broadcast silently)."""
    lib = compiled("bicycle")
    with pytest.raises(ShapeError, match=r"x must have shape \(3,\)"):
        lib.f(0.0, [0.0, 0.0], [0.1])
    with pytest.raises(ShapeError, match=r"U must have shape"):
        lib.trajectory([0.0, 0.0, 0.0], np.zeros((1, 10)), dt=0.1)
    with pytest.raises(ShapeError, match=r"p must have shape \(2,\)"):
        lib.rk4_step(0.0, [0.0, 0.0, 0.0], [0.1], [1.0], dt=0.1)


# ------------------------------------------------------------------------ no compiler


def test_missing_compiler_is_named(monkeypatch):
    """Reference: find_compiler's message; build() raises before rendering anything."""
    model = symdyn.load_model("double_integrator")
    monkeypatch.setenv("CC", "symdyn-no-such-compiler")
    with pytest.raises(CompilerNotFoundError, match="symdyn-no-such-compiler"):
        CompiledModel.build(model)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", "")
    with pytest.raises(CompilerNotFoundError, match="cc, gcc, clang on PATH"):
        CompiledModel.build(model)
