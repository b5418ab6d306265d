"""The batch-c kernel: N trajectories at once, against symdyn's single-trajectory RK4.

References, each test saying which:

- ``symdyn.simulate(model, x0_i, law, method="rk4", params=params_i)`` per trajectory, with
  the equivalent law (``LinearFeedback``, constants), saturation as in the kernel;
- for input tables held over each step (which ``simulate``'s ``Sampled`` law does not do at
  the last RK4 stage, see :mod:`symdyn.compiled.batch`): symdyn's own RK4 stepper
  (``get_stepper("rk4")``) on ``numpy_rhs(model, params_i)`` with ``u_k`` held;
- the strict scalar build for the fast vectorised one.

Agreement is measured per trajectory, relative to the size of its state:
``max |x - x_ref| / max |x_ref|``. N = 37 is not a multiple of the block size.
"""

from __future__ import annotations

import os
import platform
import re
import shutil
import subprocess
import warnings

import numpy as np
import pytest
import sympy as sp

import symdyn
from symdyn.codegen import check, generate, render_files
from symdyn.codegen.targets import batch_c
from symdyn.codegen.targets.batch_c.printer import UnsupportedExpressionError
from symdyn.compiled import CompilerNotFoundError, find_compiler
from symdyn.compiled.batch import BatchError, BatchKernel
from symdyn.errors import (
    DivergenceError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    TimeStepError,
    UnstableStepError,
)
from symdyn.numeric.numpy import numpy_rhs
from symdyn.simulation.integrators import get_stepper

try:
    find_compiler()
    NO_COMPILER = ""
except CompilerNotFoundError as exc:
    NO_COMPILER = str(exc)

needs_compiler = pytest.mark.skipif(
    bool(NO_COMPILER), reason=f"the batch kernel is compiled C: {NO_COMPILER}"
)

N = 37
DT = 1e-3
STEPS = 300
TOL = 1e-12


def relative_error(x: np.ndarray, reference: np.ndarray) -> float:
    """The largest, over trajectories, of max |x - ref| / max |ref| (rows are trajectories)."""
    x, reference = np.atleast_2d(x), np.atleast_2d(reference)
    scale = np.abs(reference).max(axis=-1)
    return float((np.abs(x - reference).max(axis=-1) / scale).max())


def _glibc(*least: int) -> bool:
    """Whether the C library is glibc of at least this version (os.confstr knows; musl has
    no CS_GNU_LIBC_VERSION)."""
    try:
        text = os.confstr("CS_GNU_LIBC_VERSION") or ""
    except (ValueError, OSError, AttributeError):
        return False
    name, _, version = text.partition(" ")
    try:
        return name == "glibc" and tuple(map(int, version.split(".")[:2])) >= least
    except ValueError:
        return False


def rows(params: dict[str, np.ndarray], i: int) -> dict[str, float]:
    return {name: float(values[i]) for name, values in params.items()}


def rk4_held(model, params, x0, table, dt, lower, upper):
    """symdyn's RK4 stepper on numpy_rhs, u_k = clip(table[k]) held over step k."""
    f = numpy_rhs(model, params)
    rk4 = get_stepper("rk4")
    x, X = np.asarray(x0, dtype=float), [np.asarray(x0, dtype=float)]
    for k, u_k in enumerate(table):
        u = np.clip(u_k, lower, upper)
        x, _ = rk4.step(lambda t, y, u=u: f(t, y, u), k * dt, x, dt)
        X.append(x)
    return np.array(X)


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def quad():
    return symdyn.load_model("quadrotor")


@pytest.fixture(scope="module")
def bike():
    return symdyn.load_model("bicycle")


@pytest.fixture(scope="module")
def hover(quad):
    lin = symdyn.linearize(quad, "hover")
    K, _, _ = symdyn.lqr(lin, np.eye(12), np.eye(4))
    return symdyn.LinearFeedback(lin.u0, K, lin.x0)


@pytest.fixture(scope="module")
def dispersion():
    """Per-trajectory quadrotor parameters (mass, inertia, yaw coefficient) and states."""
    rng = np.random.default_rng(7)
    Ix = 0.01 * (1 + 0.03 * rng.standard_normal(N))
    Iy = 0.01 * (1 + 0.03 * rng.standard_normal(N))
    params = {
        "m": 1.0 + 0.03 * rng.standard_normal(N),
        "Ix": Ix,
        "Iy": Iy,
        "Iz": (Ix + Iy) * rng.uniform(0.94, 0.98, N),  # the triangle inequality holds
        "k": 0.02 * (1 + 0.03 * rng.standard_normal(N)),
    }
    scale = np.array([0.5, 0.5, 0.5, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.5, 0.5, 0.5])
    return params, scale * rng.standard_normal((N, 12))


@pytest.fixture(scope="module")
def fast_quad(quad):
    return BatchKernel.build(quad)


@pytest.fixture(scope="module")
def strict_quad(quad):
    return BatchKernel.build(quad, fast=False)


@pytest.fixture(scope="module")
def fast_bike(bike):
    return BatchKernel.build(bike)


@pytest.fixture(scope="module")
def quad_feedback(quad, hover, dispersion, fast_quad):
    """The fast kernel with LQR feedback, and simulate's trajectory of every row."""
    params, x0 = dispersion
    result = fast_quad.run(x0, params, dt=DT, n_steps=STEPS, feedback=hover, every=25,
                           reduce=True)  # fmt: skip
    with warnings.catch_warnings():
        # a dispersed row may touch a thrust bound for a step: compared clipped as it is
        warnings.simplefilter("ignore", symdyn.SaturationWarning)
        references = [
            symdyn.simulate(quad, x0[i], hover, t_final=STEPS * DT, dt=DT, method="rk4",
                            params=rows(params, i))
            for i in range(N)
        ]  # fmt: skip
    return result, references


# ---------------------------------------------------------------------------- rendering
def test_rendered_kernel_calls_sin_and_cos_once_per_angle(quad):
    """Reference: the quadrotor's f has sin/cos of phi, theta, psi and tan(theta).

    The gimbal-lock guard adds one cos(theta) of its own, once per step (not per stage).
    """
    source = next(f.text for f in render_files(quad, "batch-c") if f.name.endswith(".c"))
    rhs = source[source.index("static inline void rhs_block") :]
    rhs = rhs[: rhs.index("\n}\n")]
    calls = re.findall(r"\b(sin|cos)\((x_\w+)\)", rhs)
    guard = source[source.index("static void guard_block") :]
    assert re.findall(r"\b(sin|cos)\((x_\w+)\)", guard[: guard.index("\n}\n")]) == [
        ("cos", "x_theta")
    ]
    assert not re.search(r"\b(tan|sincos|pow)\(", source)
    assert sorted(calls) == sorted(
        (fn, f"x_{angle}") for fn in ("sin", "cos") for angle in ("phi", "theta", "psi")
    )
    assert "#pragma omp declare simd notinbranch" in source
    assert source.startswith("// generated by symdyn from models/quadrotor.py; do not edit")
    assert "quadrotor_batch_param_defaults[8]" in source


def test_bicycle_tan_is_sin_over_cos(bike):
    """Reference: f = [v cos(theta), v sin(theta), v tan(delta) / L]."""
    code = batch_c.printer.rhs_code(bike)
    assert code.calls("sin") == ["x_theta", "u_delta"]
    assert code.calls("cos") == ["x_theta", "u_delta"]
    assert code.calls("tan") == [] and code.per_trajectory == (("q0", "p_v/p_L"),)


def test_a_function_without_c_is_refused():
    """Reference: C99's math library has no Bessel functions."""
    x, v = sp.symbols("x v")
    model = symdyn.Model("bessel", [symdyn.State("x"), symdyn.State("v")], [], [],
                         [v, sp.besselj(0, x)])  # fmt: skip
    with pytest.raises(UnsupportedExpressionError, match="cannot print besselj"):
        render_files(model, "batch-c")


def test_generate_writes_fresh_files(quad, tmp_path):
    """Reference: check() of what generate() wrote is empty (regenerating is a no-op)."""
    written = generate(quad, "batch-c", tmp_path)
    assert sorted(p.name for p in written) == ["quadrotor_batch.c", "quadrotor_batch.h"]
    assert check(quad, "batch-c", tmp_path) == ""


# ---------------------------------------------------------------------------- numerics
@needs_compiler
def test_quadrotor_feedback_matches_simulate(quad_feedback):
    """Reference: simulate(..., LinearFeedback, method="rk4") per trajectory."""
    result, references = quad_feedback
    assert not result.diverged.any()
    reference = np.array([r.x_final for r in references])
    assert relative_error(result.final, reference) < TOL


@needs_compiler
def test_every_kth_state_matches_simulate(quad_feedback):
    """Reference: simulate's trajectory at steps 0, 25, 50, ..."""
    result, references = quad_feedback
    assert result.samples.shape == (STEPS // 25 + 1, N, 12)
    np.testing.assert_allclose(result.sample_times, np.arange(0, STEPS + 1, 25) * DT)
    for i, ref in enumerate(references):
        assert relative_error(result.samples[:, i], ref.x[::25]) < TOL


@needs_compiler
def test_running_extremes_match_numpy(quad_feedback):
    """Reference: numpy min/max over simulate's whole trajectory."""
    result, references = quad_feedback
    for i, ref in enumerate(references):
        assert relative_error(result.x_min[i], ref.x.min(axis=0)) < TOL
        assert relative_error(result.x_max[i], ref.x.max(axis=0)) < TOL


@needs_compiler
def test_strict_build_equals_fast_build(quad, hover, dispersion, fast_quad, strict_quad):
    """Reference: the strict scalar IEEE build, 1000 quadrotor steps."""
    params, x0 = dispersion
    fast = fast_quad.run(x0, params, dt=DT, n_steps=1000, feedback=hover)
    strict = strict_quad.run(x0, params, dt=DT, n_steps=1000, feedback=hover)
    assert not fast.diverged.any() and not strict.diverged.any()
    assert relative_error(fast.final, strict.final) < TOL


@needs_compiler
def test_threads_give_identical_results(hover, dispersion, fast_quad):
    """Reference: the same kernel on one thread (trajectories are independent)."""
    params, x0 = dispersion
    one = fast_quad.run(x0, params, dt=DT, n_steps=50, feedback=hover, n_threads=1)
    two = fast_quad.run(x0, params, dt=DT, n_steps=50, feedback=hover, n_threads=2)
    assert np.array_equal(one.final, two.final)


@needs_compiler
def test_quadrotor_table_matches_rk4_with_held_input(quad, dispersion, fast_quad):
    """Reference: symdyn's RK4 stepper with u_k held over step k, per trajectory."""
    params, x0 = dispersion
    steps = 200
    t = np.arange(steps) * DT
    m = params["m"][:, None, None]
    # hover thrust of each trajectory's mass, with a differential sine on rotors 1 and 3
    table = m * 9.81 / 4 * (1 + 0.05 * np.sin(20 * t)[None, :, None] * np.array([1, 0, -1, 0]))
    result = fast_quad.run(x0, params, dt=DT, n_steps=steps, u_table=table)
    lower, upper = quad.input_bounds()
    for i in range(N):
        ref = rk4_held(quad, rows(params, i), x0[i], table[i], DT, lower, upper)
        assert relative_error(result.final[i], ref[-1]) < TOL


@needs_compiler
def test_bicycle_shared_table_matches_rk4_with_held_input(bike, fast_bike):
    """Reference: symdyn's RK4 stepper with u_k held, one table for every trajectory."""
    rng = np.random.default_rng(3)
    params = {"v": rng.uniform(0.5, 2.0, N), "L": rng.uniform(0.8, 1.2, N)}
    x0 = rng.normal(0.0, 0.5, (N, 3))
    dt, steps = 0.01, 300
    table = 0.4 * np.sin(0.05 * np.arange(steps))[:, None]
    result = fast_bike.run(x0, params, dt=dt, n_steps=steps, u_table=table, every=30)
    lower, upper = bike.input_bounds()
    for i in range(N):
        ref = rk4_held(bike, rows(params, i), x0[i], table, dt, lower, upper)
        assert relative_error(result.samples[:, i], ref[::30]) < TOL
        assert relative_error(result.final[i], ref[-1]) < TOL


@needs_compiler
def test_bicycle_constant_input_and_feedback_match_simulate(bike, fast_bike):
    """Reference: simulate with constants, and with LinearFeedback (delta = -K x)."""
    rng = np.random.default_rng(4)
    params = {"v": rng.uniform(0.5, 2.0, N), "L": rng.uniform(0.8, 1.2, N)}
    x0 = rng.normal(0.0, 0.2, (N, 3))
    dt, steps = 0.01, 200
    delta = rng.uniform(-0.3, 0.3, N)
    table = np.broadcast_to(delta[:, None, None], (N, steps, 1))
    K = np.array([[0.0, 0.5, 1.0]]) * rng.uniform(0.5, 1.5, (N, 1, 1))
    feedback = (np.zeros((N, 1)), K, np.zeros((N, 3)))
    constant = fast_bike.run(x0, params, dt=dt, n_steps=steps, u_table=table)
    closed = fast_bike.run(x0, params, dt=dt, n_steps=steps, feedback=feedback)
    for i in range(N):
        kw = dict(t_final=steps * dt, dt=dt, method="rk4", params=rows(params, i))
        ref = symdyn.simulate(bike, x0[i], [delta[i]], **kw)
        assert relative_error(constant.final[i], ref.x_final) < TOL
        law = symdyn.LinearFeedback([0.0], K[i], np.zeros(3))
        ref = symdyn.simulate(bike, x0[i], law, **kw)
        assert relative_error(closed.final[i], ref.x_final) < TOL


@needs_compiler
@pytest.mark.filterwarnings("ignore::symdyn.SaturationWarning")  # saturating is the point here
def test_saturated_rotors_match_simulate(quad, hover, dispersion, fast_quad):
    """Reference: simulate with saturation (T_i >= 0); without bounds the result differs."""
    params, x0 = dispersion
    steps = 150
    x0 = x0.copy()
    x0[:, 6] = np.linspace(-0.8, 0.8, N)  # large roll: the feedback asks for negative thrust
    x0[:, 9] = np.linspace(-3.0, 3.0, N)
    result = fast_quad.run(x0, params, dt=DT, n_steps=steps, feedback=hover)
    unbounded = fast_quad.run(x0, params, dt=DT, n_steps=steps, feedback=hover, bounds=False)
    checked = [*range(0, 32, 3), *range(32, N)]  # every third, and the whole last block
    saturated = 0
    for i in checked:
        ref = symdyn.simulate(quad, x0[i], hover, t_final=steps * DT, dt=DT, method="rk4",
                              params=rows(params, i))  # fmt: skip
        saturated += bool(ref.saturated.any())
        assert relative_error(result.final[i], ref.x_final) < TOL
    assert saturated > len(checked) // 2
    assert relative_error(unbounded.final, result.final) > 1e-3


@needs_compiler
def test_diverging_trajectory_is_flagged_and_the_others_are_unaffected(
    quad, hover, dispersion, fast_quad, quad_feedback
):
    """Reference: simulate per trajectory (DivergenceError for the unstable one)."""
    params, x0 = dispersion
    bad = 11
    K = np.repeat(hover.K[None], N, axis=0)
    K[bad] *= 300.0  # closed-loop modes far outside RK4's stability region at dt = 1 ms
    feedback = (np.tile(hover.u0, (N, 1)), K, np.tile(hover.x0, (N, 1)))
    with pytest.raises(UnstableStepError, match=f"batch row {bad} of {N}"):  # checked first
        fast_quad.run(x0, params, dt=DT, n_steps=STEPS, feedback=feedback)
    result = fast_quad.run(x0, params, dt=DT, n_steps=STEPS, feedback=feedback, every=25,
                           reduce=True, allow_unstable=True)  # fmt: skip
    assert np.flatnonzero(result.diverged).tolist() == [bad]
    assert np.isnan(result.final[bad]).all()
    assert np.isnan(result.x_min[bad]).all() and np.isnan(result.x_max[bad]).all()
    assert np.isfinite(result.samples[0, bad]).all() and np.isnan(result.samples[-1, bad]).all()
    law = symdyn.LinearFeedback(hover.u0, K[bad], hover.x0)
    with pytest.raises(DivergenceError):
        symdyn.simulate(quad, x0[bad], law, t_final=STEPS * DT, dt=DT, method="rk4",
                        params=rows(params, bad), allow_unstable=True)  # fmt: skip
    _, references = quad_feedback
    good = [i for i in range(N) if i != bad]
    reference = np.array([references[i].x_final for i in good])
    assert relative_error(result.final[good], reference) < TOL
    x_min = np.array([references[i].x.min(axis=0) for i in good])
    assert relative_error(result.x_min[good], x_min) < TOL


@needs_compiler
def test_fast_build_uses_vector_sin_and_cos(fast_quad):
    """Reference: libmvec's vector variants (_ZGV<isa>N<lanes>v_sin) among the imports."""
    # the kernel declares the vector variants only for x86-64 glibc (>= 2.22): not on musl
    if platform.system() != "Linux" or platform.machine() != "x86_64" or not _glibc(2, 22):
        pytest.skip("libmvec's vector sin/cos are for x86-64 glibc")
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm (binutils) is not installed")
    symbols = subprocess.run([nm, "-D", "--undefined-only", str(fast_quad.library)],
                             capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert re.search(r"_ZGV[bcde]N\d+v_sin\b", symbols), symbols
    assert re.search(r"_ZGV[bcde]N\d+v_cos\b", symbols), symbols
    assert not re.search(r"\bsincos\b", symbols)


@needs_compiler
@pytest.mark.parametrize("name", ["point_mass_spacecraft", "double_integrator"])
def test_other_models_compile_strict_and_match_simulate(name):
    """Reference: simulate with constant inputs (the -Wall -Wextra -Werror strict build)."""
    model = symdyn.load_model(name)
    kernel = BatchKernel.build(model, fast=False)
    rng = np.random.default_rng(5)
    x0 = rng.normal(0.0, 1.0, (3, model.n_states))
    u = rng.uniform(0.0, 2.0, model.n_inputs)
    result = kernel.run(x0, dt=0.01, n_steps=50, u_table=np.tile(u, (50, 1)))
    reference = symdyn.simulate(model, x0, u, t_final=0.5, dt=0.01, method="rk4").x_final
    assert relative_error(result.final, reference) < TOL


@needs_compiler
@pytest.mark.parametrize("fast", [False, True])
def test_model_without_inputs_or_parameters_depending_on_time(fast):
    """Reference: simulate of x'' = -x + sin(t) (no inputs, no parameters, f of t)."""
    x, v, t = sp.symbols("x v t")
    model = symdyn.Model("forced", [symdyn.State("x"), symdyn.State("v")], [], [],
                         [v, -x + sp.sin(t)])  # fmt: skip
    kernel = BatchKernel.build(model, fast=fast)
    x0 = np.random.default_rng(6).normal(0.0, 1.0, (N, 2))
    result = kernel.run(x0, dt=0.01, n_steps=100, every=10, reduce=True)
    reference = symdyn.simulate(model, x0, None, t_final=1.0, dt=0.01, method="rk4")
    assert relative_error(result.final, reference.x_final) < TOL
    assert relative_error(result.samples, reference.x[::10]) < TOL


# ---------------------------------------------------------------------------- bad input
@needs_compiler
def test_bad_arguments_are_refused(quad, hover, dispersion, fast_quad):
    """Reference: the errors symdyn raises elsewhere for the same mistakes."""
    params, x0 = dispersion
    run = fast_quad.run
    with pytest.raises(ShapeError, match=r"x0 must have shape \(N, 12\)"):
        run(x0[0], dt=DT, n_steps=10)
    with pytest.raises(NonFiniteError):
        run(np.where(np.eye(N, 12) > 0, np.nan, x0), dt=DT, n_steps=10)
    with pytest.raises(ShapeError, match="params must have shape"):
        run(x0, np.ones((N, 3)), dt=DT, n_steps=10)
    with pytest.raises(ParameterError, match="must be finite"):
        run(x0, {"m": np.full(N, np.nan)}, dt=DT, n_steps=10)
    with pytest.raises(ParameterError, match="trajectory 3: .*mass"):
        run(x0, {"m": np.where(np.arange(N) == 3, -1.0, 1.0)}, dt=DT, n_steps=10)
    with pytest.raises(ParameterError, match="trajectory 0: inertia"):
        run(x0, {"Iz": np.full(N, 0.03)}, dt=DT, n_steps=10)
    with pytest.raises(ParameterError, match="no parameter 'mass'"):
        run(x0, {"mass": 1.0}, dt=DT, n_steps=10)
    for dt in (0.0, -1e-3, np.nan, np.inf, True):
        with pytest.raises(TimeStepError):
            run(x0, dt=dt, n_steps=10)
    for steps in (0, 1.5, True):
        with pytest.raises(TimeStepError):
            run(x0, dt=DT, n_steps=steps)
    with pytest.raises(TimeStepError):
        run(x0, dt=DT, n_steps=10, every=0)
    with pytest.raises(ShapeError, match="u_table must have shape"):
        run(x0, dt=DT, n_steps=10, u_table=np.zeros((9, 4)))
    with pytest.raises(NonFiniteError):
        run(x0, dt=DT, n_steps=10, u_table=np.full((10, 4), np.inf))
    with pytest.raises(ShapeError, match="feedback K"):
        run(x0, dt=DT, n_steps=10, feedback=(hover.u0, hover.K.T, hover.x0))
    with pytest.raises(ShapeError, match=r"offsets of feedback u0\) must have shape"):
        run(x0, dt=DT, n_steps=10, u_table=np.zeros((10, 4)), feedback=hover)  # (N, 10, 4)
    with pytest.raises(BatchError):
        run(x0, dt=DT, n_steps=10, n_threads=0)


@pytest.mark.parametrize("n_runs", [1, 5])
def test_run_leaves_the_callers_initial_states_alone(n_runs):
    """Found by the benchmark: a single row's transpose is contiguous, so it used to be
    written in place."""
    try:
        find_compiler()
    except CompilerNotFoundError as exc:
        pytest.skip(f"no C compiler: {exc}")
    model = symdyn.load_model("quadrotor")
    kernel = BatchKernel.build(model)
    x0, u0 = model.operating_point_values("hover")
    X = np.tile(x0 + 0.01, (n_runs, 1))
    before = X.copy()
    kernel.run(X, None, dt=1e-3, n_steps=10, u_table=np.tile(u0, (10, 1)), bounds=False,
               n_threads=1)  # fmt: skip
    np.testing.assert_array_equal(X, before)


@needs_compiler
def test_a_kernel_cache_compiles_once_and_keys_on_the_source(tmp_path, monkeypatch):
    model = symdyn.load_model("double_integrator")
    first = BatchKernel.build(model, cache=tmp_path)
    assert first.library.parent.parent == tmp_path
    stamp = first.library.stat().st_mtime_ns

    def no_compiler(*args, **kwargs):
        raise AssertionError("the cached library should have been loaded, not compiled")

    monkeypatch.setattr("symdyn.compiled.library_cache.compile_shared", no_compiler)
    again = BatchKernel.build(model, cache=tmp_path)
    assert again.library == first.library and again.library.stat().st_mtime_ns == stamp
    x0 = np.array([[0.0, 1.0], [1.0, -1.0]])
    runs = [k.run(x0, dt=0.1, n_steps=5, u_table=np.ones((5, 1))).final for k in (first, again)]
    assert runs[0].tobytes() == runs[1].tobytes()
    monkeypatch.undo()
    other = BatchKernel.build(model, params={"m": 2.0}, cache=tmp_path)  # other C defaults
    assert other.library.parent != first.library.parent
    assert not list(tmp_path.glob(".build-*"))  # no private build folder left behind
    with pytest.raises(BatchError, match="workdir or cache"):
        BatchKernel.build(model, workdir=tmp_path / "w", cache=tmp_path)


@needs_compiler
def test_views_give_the_same_numbers_without_copies(tmp_path):
    kernel = BatchKernel.build(symdyn.load_model("double_integrator"), cache=tmp_path)
    x0 = np.array([[0.0, 1.0], [1.0, -1.0], [2.0, 0.5]])
    kw = dict(dt=0.1, n_steps=6, u_table=np.ones((6, 1)), every=2)
    copied, viewed = kernel.run(x0, **kw), kernel.run(x0, views=True, **kw)
    assert np.array_equal(copied.final, viewed.final)
    assert np.array_equal(copied.samples, viewed.samples)
    assert copied.samples.flags.c_contiguous and not viewed.samples.flags.c_contiguous
    assert viewed.samples.base is not None and viewed.final.base is not None


# ---------------------------------------------------------------------------- flags
@needs_compiler
@pytest.mark.parametrize("build", ["fast_quad", "strict_quad"])
def test_singular_and_clipped_flags(build, request):
    """Row 1 starts at gimbal lock (cos(theta) = 6e-17 < 1e-6): singular, frozen at NaN from
    t = 0, not diverged; with feedback asking for T1 = -1 N on rows 2 and 3 (a rotor cannot
    pull), those two are flagged clipped, the others not."""
    kernel = request.getfixturevalue(build)
    x0 = np.zeros((4, 12))
    x0[1, 7] = np.pi / 2
    u0 = np.full((4, 4), 9.81 / 4)
    u0[2:, 0] = -1.0
    result = kernel.run(x0, dt=0.01, n_steps=5, feedback=(u0, np.zeros((4, 12)), np.zeros(12)),
                        every=1)  # fmt: skip
    assert result.singular.tolist() == [False, True, False, False]
    assert not result.diverged.any()
    assert result.clipped.tolist() == [False, False, True, True]
    assert np.isnan(result.samples[:, 1]).all() and np.isfinite(result.samples[:, [0, 2, 3]]).all()
