"""The one pre-run stability check (symdyn.simulation.step_check) on every explicit route.

References: the stability limits of x' = -a x in closed form (forward Euler and Heun's RK2:
dt = 2/a; RK4: the real root of R(z) = 1, from numpy.roots, over a), the disk of forward
Euler for a complex pair (|1 + lambda dt| = 1 at dt = 2 sigma / |lambda|^2), and the issue's
cases (RK4 at dt = 2.8e-4 on lambda = -1e4: |R| = 1.0224, 1.0224^100 = 9.16; casadi-rk at
dt = 0.1 on lambda = -1000).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner
from scipy.linalg import block_diag

import symdyn
from symdyn import Input, Model, Parameter, State
from symdyn.cli import main
from symdyn.errors import DivergenceError, TimeStepError, UnstableStepError
from symdyn.simulation.compare import compare
from symdyn.simulation.integrators import get_stepper
from symdyn.simulation.integrators.stability import unstable_mode
from symdyn.simulation.step_check import (
    CASADI_RK_STEPS,
    check_step,
    eigenvalue_tolerance,
    method_stepper,
    model_jacobians,
)


def _rk4_real_limit() -> float:
    # 1 + z + z^2/2 + z^3/6 + z^4/24 = 1  <=>  z (1 + z/2 + z^2/6 + z^3/24) = 0
    roots = np.roots([1 / 24, 1 / 6, 1 / 2, 1])
    (real,) = [r.real for r in roots if abs(r.imag) < 1e-12]
    return -real


LIMITS = {"euler": 2.0, "rk2": 2.0, "rk4": _rk4_real_limit()}


def decay(rate: float = 1e4) -> Model:
    """x' = -a x + u: one mode, lambda = -a (open loop)."""
    x, u, a = sp.symbols("x u a")
    return Model("fast_decay", [State("x")], [Input("u")], [Parameter("a", rate, positive=True)],
                 [-a * x + u])  # fmt: skip


def test_the_rk4_reference_is_the_known_constant():
    assert LIMITS["rk4"] == pytest.approx(2.785293563405282, rel=1e-14)  # root to rounding


@pytest.mark.parametrize("method", ["euler", "rk2", "rk4"])
@pytest.mark.parametrize("a", [1.0, 1e3, 1e4])
def test_the_check_refuses_just_past_the_closed_form_limit_and_accepts_just_below(method, a):
    # 1e-6 relative either side: |R| - 1 is then ~1e-6, far above the margin (|R'| dt n eps a
    # ~ 1e-15 for a 1 x 1 Jacobian, whose eigenvalue is exact)
    stepper, limit = get_stepper(method), LIMITS[method] / a
    J = np.array([[-a]])
    assert check_step(stepper, J, limit * (1 - 1e-6)) is None
    with pytest.raises(UnstableStepError) as info:
        check_step(stepper, J, limit * (1 + 1e-6))
    exc = info.value
    assert isinstance(exc, TimeStepError)
    # the largest stable step: Brent's root to ~1e-15 relative, divided by |lambda|
    assert exc.dt_max == pytest.approx(limit, rel=1e-12)
    assert exc.method == method and exc.eigenvalue == -a
    assert f"dt < {limit:.6g}" in str(exc) and "allow_unstable" in str(exc)
    reason = check_step(stepper, J, limit * (1 + 1e-6), allow_unstable=True)
    assert reason is not None and reason in str(exc)


def test_a_complex_pair_is_judged_on_its_own_ray():
    # Euler: |1 + (-s + i w) dt|^2 = 1  <=>  dt = 2 s / (s^2 + w^2)
    s, w = 3.0, 40.0
    J = np.array([[-s, w], [-w, -s]])
    limit = 2 * s / (s**2 + w**2)
    assert check_step(get_stepper("euler"), J, limit * (1 - 1e-6)) is None
    with pytest.raises(UnstableStepError) as info:
        check_step(get_stepper("euler"), J, limit * (1 + 1e-6))
    assert info.value.dt_max == pytest.approx(limit, rel=1e-9)  # Brent on the ray, 2x2 eigvals


def test_a_mode_on_the_boundary_to_rounding_is_accepted():
    # dt = 2/a exactly: |1 - a dt| = 1 to rounding, no growth beyond rounding
    a = 1e3
    J = np.diag([-a, -1.0])
    assert check_step(get_stepper("euler"), J, 2.0 / a) is None


def test_undamped_modes_are_not_a_step_size_problem():
    """An undamped oscillator's eigenvalues come out of eigvals with real parts of +-1e-15
    (V diag V^-1 with a random V); without the margin n eps ||J|| half of them would count as
    decaying, and forward Euler (|1 + i w dt| > 1) would be refused at every dt."""
    rng = np.random.default_rng(0)
    V = rng.standard_normal((4, 4))
    J = V @ block_diag([[0, 3.0], [-3.0, 0]], [[0, 5.0], [-5.0, 0]]) @ np.linalg.inv(V)
    lambdas = np.linalg.eigvals(J)
    assert (lambdas.real < 0).any() and np.abs(lambdas.real).max() < eigenvalue_tolerance(J)
    assert unstable_mode(get_stepper("euler"), lambdas, 0.1) is not None  # no margin: refused
    assert check_step(get_stepper("euler"), J, 0.1) is None
    # and so forward Euler runs the double integrator and the undamped oscillator
    spring = Model("spring", [State("q"), State("v")], [], [], [sp.Symbol("v"), -sp.Symbol("q")])
    traj = symdyn.simulate(spring, {"q": 1.0}, None, t_final=1.0, dt=0.1, method="euler")
    assert np.isfinite(traj.x).all()


def test_growing_modes_and_implicit_methods_are_not_refused():
    assert check_step(get_stepper("euler"), np.array([[5.0]]), 10.0) is None
    assert check_step(get_stepper("backward-euler"), np.array([[-1e9]]), 1.0) is None


def test_method_stepper_knows_casadi_rk_is_rk4_once_per_grid_interval():
    stepper, steps = method_stepper("casadi-rk")
    assert stepper is get_stepper("rk4") and steps == CASADI_RK_STEPS == 1
    assert method_stepper("cvodes") is None and method_stepper("backward-euler") is None
    # two substeps double the largest stable grid step
    with pytest.raises(UnstableStepError) as info:
        check_step(stepper, np.array([[-1.0]]), 6.0, substeps=2, method="casadi-rk")
    assert info.value.dt_max == pytest.approx(2 * LIMITS["rk4"], rel=1e-12)


def test_batched_jacobians_match_the_numpy_backend_row_by_row():
    model = symdyn.load_model("quadrotor")
    x0, u0 = model.operating_point_values("hover")
    rng = np.random.default_rng(3)
    X = x0 + 0.1 * rng.standard_normal((5, model.n_states))
    U = u0 + 0.1 * rng.standard_normal((5, model.n_inputs))
    P = np.tile(model.bind().array, (5, 1))
    P[:, model.param_names.index("m")] = [0.5, 1.0, 1.5, 2.0, 2.5]
    A, B = model_jacobians(model, X, U, P)
    for i in range(5):
        f = symdyn.numeric.numpy.numpy_rhs(model, {"m": P[i, model.param_names.index("m")]})
        # the same lowering, printed twice (parameters as numbers or as arguments): to rounding
        np.testing.assert_allclose(A[i], f.jacobian_x(0.0, X[i], U[i]), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(B[i], f.jacobian_u(0.0, X[i], U[i]), rtol=1e-13, atol=1e-13)


# ----------------------------------------------------------------------------- simulate


def test_rk4_just_past_its_limit_is_refused_before_running():
    model, dt = decay(1e4), 2.8e-4  # |R(-2.8)| = 1.0224: 100 steps give 9.16, not ~0
    with pytest.raises(UnstableStepError, match=r"rk4 .* at the start point: use dt < 0.000278529"):
        symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=100 * dt, dt=dt, method="rk4")
    fine = symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=100 * 2.7e-4, dt=2.7e-4)
    # R(-2.7)^100 = 0.8788^100 (exact: e^-270): decays
    assert 0 < fine.x_final[0] < 1e-5
    allowed = symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=100 * dt, dt=dt,
                              allow_unstable=True)  # fmt: skip
    R = get_stepper("rk4").stability_polynomial(-2.8)
    assert allowed.x_final[0] == pytest.approx(R**100, rel=1e-9)  # what was asked for: 9.16


def test_the_closed_loop_is_judged_not_the_open_loop():
    # x' = -x + u, u = -K x: lambda = -(1 + K) = -1e4
    model = decay(1.0)
    law = symdyn.LinearFeedback([0.0], [[1e4 - 1.0]], [0.0])
    with pytest.raises(UnstableStepError, match="lambda = -10000"):
        symdyn.simulate(model, {"x": 1.0}, law, t_final=0.028, dt=2.8e-4)
    symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=0.028, dt=2.8e-4)  # open loop: fine


def test_every_row_of_a_batch_is_checked():
    model = decay(1.0)
    x0 = np.array([[1.0], [2.0], [3.0]])
    law = symdyn.LinearFeedback([0.0], [[1e4 - 1.0]], [0.0])
    with pytest.raises(UnstableStepError, match="batch row 0 of 3"):
        symdyn.simulate(model, x0, law, t_final=0.028, dt=2.8e-4, method="euler")


def test_casadi_rk_is_refused_and_when_allowed_stopped_by_the_growth_guard():
    model = decay(1e3)
    with pytest.raises(UnstableStepError, match="casadi-rk"):
        symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=1.6, dt=0.1, method="casadi-rk")
    # |R(-100)| = 4.0e6 per step: past 1e8 x the initial scale at step 2, t = 0.2
    with pytest.raises(DivergenceError, match="diverged by t = 0.2 s") as info:
        symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=1.6, dt=0.1, method="casadi-rk",
                        allow_unstable=True)  # fmt: skip
    assert info.value.t == pytest.approx(0.2)
    # cvodes is adaptive: not checked, and right
    traj = symdyn.simulate(model, {"x": 1.0}, [0.0], t_final=1.6, dt=0.1, method="cvodes")
    assert abs(traj.x_final[0]) < 1e-6


def test_compare_keeps_the_unstable_rows_with_the_reason():
    model = decay(1e3)
    c = compare(model, {"x": 1.0}, [0.0], t_final=0.1, dt=[0.01, 0.001],
                methods=["euler", "rk4", "backward-euler"])  # fmt: skip
    rows = {(r.method, r.dt): r for r in c.rows}
    assert rows["euler", 0.01].max_error == np.inf
    assert (
        rows["euler", 0.01].note == "unstable at the start: use dt < 0.002 (allow_unstable runs it)"
    )
    assert rows["rk4", 0.01].note.startswith("unstable at the start: use dt < 0.00278529")
    assert np.isfinite(rows["backward-euler", 0.01].max_error)
    assert np.isfinite(rows["euler", 0.001].max_error) and rows["euler", 0.001].note == ""
    allowed = compare(model, {"x": 1.0}, [0.0], t_final=0.1, dt=0.01, methods=["euler"],
                      allow_unstable=True)  # fmt: skip
    # |1 - 10|^k passes 1e8 at k = 9: the growth guard's row
    assert allowed.rows[0].note == "diverged at t = 0.09"


# ----------------------------------------------------------------------------- the CLI

STIFF = """\
import sympy as sp
from symdyn import Model, Parameter, State


def build():
    x, k = sp.symbols("x k")
    return Model("stiff_decay", [State("x")], [], [Parameter("k", 1000.0, positive=True)], [-k * x])
"""


def test_cli_refuses_with_exit_2_and_writes_nothing(tmp_path):
    model_file = tmp_path / "stiff_decay.py"
    model_file.write_text(STIFF, encoding="utf-8")
    out = tmp_path / "run" / "x.csv"
    args = ["simulate", str(model_file), "--x0", "x=1", "--t-final", "1.6", "--dt", "0.1",
            "--method", "casadi-rk", "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert "stability limit of casadi-rk" in result.output and "dt < 0.00278529" in result.output
    assert "--allow-unstable" in result.output and "Traceback" not in result.output
    assert not out.exists()
    allowed = CliRunner().invoke(main, [*args, "--allow-unstable"])
    assert allowed.exit_code == 2 and "diverged by t = 0.2 s" in allowed.output
    assert not out.exists()
    table = CliRunner().invoke(main, ["compare", str(model_file), "--x0", "x=1", "--t-final",
                                      "0.1", "--dt", "0.01", "--method", "rk4"])  # fmt: skip
    assert table.exit_code == 0 and "unstable at the start: use dt < 0.00278529" in table.output


# ----------------------------------------------------------------------------- compiled C


def _compiler() -> str:
    from symdyn.compiled.compile import CompilerNotFoundError, find_compiler

    try:
        find_compiler()
    except CompilerNotFoundError as exc:
        return str(exc)
    return ""


needs_compiler = pytest.mark.skipif(bool(_compiler()), reason=_compiler() or "compiler found")


@needs_compiler
def test_compiled_trajectory_is_checked_at_x0(tmp_path):
    from symdyn.compiled import CompiledModel

    model = decay(1e4)
    lib = CompiledModel.build(model, workdir=tmp_path)
    U = np.zeros((1, lib.n_steps))
    with pytest.raises(UnstableStepError, match=r"CompiledModel.trajectory \(RK4\).* at x0"):
        lib.trajectory([1.0], U, dt=2.8e-4)
    X = lib.trajectory([1.0], U, dt=2.7e-4)
    assert 0 < X[0, -1] < 1e-40  # 0.8788^n_steps
    # allowed: the growth guard (1.0224^k passes 1e8 at step k = 833 of the 1000)
    R = get_stepper("rk4").stability_polynomial(-2.8)
    k = int(np.ceil(np.log(1e8) / np.log(R)))
    assert lib.n_steps >= k
    with pytest.raises(DivergenceError, match="diverged by t") as info:
        lib.trajectory([1.0], U, dt=2.8e-4, allow_unstable=True)
    assert info.value.t == pytest.approx(k * 2.8e-4)


@needs_compiler
def test_batch_kernel_checks_every_rows_start_point(tmp_path):
    from symdyn.compiled.batch import BatchKernel

    model = decay(1.0)
    kernel = BatchKernel.build(model, fast=False, workdir=tmp_path)
    x0 = np.ones((4, 1))
    K = np.zeros((4, 1, 1))
    K[2] = 1e4 - 1.0  # row 2: lambda = -1e4 in closed loop
    feedback = (np.zeros((4, 1)), K, np.zeros((4, 1)))
    with pytest.raises(UnstableStepError, match="batch row 2 of 4"):
        kernel.run(x0, dt=2.8e-4, n_steps=100, feedback=feedback)
    result = kernel.run(x0, dt=2.8e-4, n_steps=100, feedback=feedback, allow_unstable=True)
    R = get_stepper("rk4").stability_polynomial(-2.8)
    assert result.final[2, 0] == pytest.approx(R**100, rel=1e-9)  # 9.16: as asked
    # per-row parameters: a = 1e4 in row 1 only, inputs from a table
    params = {"a": np.array([1.0, 1e4, 1.0, 1.0])}
    with pytest.raises(UnstableStepError, match="batch row 1 of 4"):
        kernel.run(x0, params, dt=2.8e-4, n_steps=10, u_table=np.zeros((10, 1)))
    ok = kernel.run(x0, params, dt=2.7e-4, n_steps=10, u_table=np.zeros((10, 1)))
    assert np.isfinite(ok.final).all()
    # an input clipped at the start has du/dx = 0: the gain does not count
    bounded = kernel.run(x0, dt=2.8e-4, n_steps=10, feedback=feedback, bounds=([-0.5], [0.5]))
    assert np.isfinite(bounded.final).all()
