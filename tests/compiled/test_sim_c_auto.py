"""``backend="auto"``: the C simulator where it runs the request, else NumPy (issue 14 item 1).

Which backend ran is recorded in the trajectory's notes; the results agree with the NumPy
path to the C backend's documented 1e-12 (``test_simulator.assert_agrees``).
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from test_simulator import (  # noqa: F401 (private_cache: an autouse fixture)
    NO_COMPILER,
    assert_agrees,
    private_cache,
)

import symdyn
from symdyn.compiled import compile as compile_module

C = ("backend 'auto' ran 'c'",)


def _run(**kwargs):
    model = symdyn.load_model("bicycle")
    args = dict(t_final=1.0, dt=1e-2, backend="auto")
    args.update(kwargs)
    u = args.pop("u", [0.2])
    x0 = args.pop("x0", [0.0, 0.0, 0.1])
    return symdyn.simulate(model, x0, u, **args)


@pytest.mark.skipif(bool(NO_COMPILER), reason=f"needs a C compiler: {NO_COMPILER}")
@pytest.mark.parametrize("method", ["euler", "rk2", "heun", "rk4", "backward-euler"])
def test_auto_picks_c_for_what_c_runs(method):
    got = _run(method=method)
    assert got.notes == C
    ref = _run(method=method, backend="numpy")
    assert_agrees(got.x, ref.x, 1e-12)
    assert _run(method=method, u={"delta": "-0.5*y"}).notes == C


@pytest.mark.parametrize(
    "kwargs, why",
    [
        (dict(method="cvodes"), "not 'cvodes'"),
        (dict(post_step=lambda t, x: x), "post_step"),
        (dict(x0=np.zeros((2, 3))), "one trajectory"),
        (dict(u=lambda t: [0.1]), "not OpenLoop"),
    ],
)
def test_auto_falls_back_to_numpy_for_what_c_does_not_run(kwargs, why):
    traj = _run(**kwargs)
    (note,) = traj.notes
    assert note.startswith("backend 'auto' ran 'numpy' (not 'c': ") and why in note


def test_auto_without_a_compiler_runs_numpy(monkeypatch):
    monkeypatch.setattr(compile_module, "has_compiler", lambda: False)
    traj = _run(method="rk4")
    assert traj.notes == ("backend 'auto' ran 'numpy' (not 'c': no C compiler was found)",)
    ref = _run(method="rk4", backend="numpy")
    np.testing.assert_array_equal(traj.x, ref.x)  # it is the NumPy path itself


def test_cli_takes_backend_auto():
    from symdyn.cli import main

    result = CliRunner().invoke(main, ["simulate", "bicycle", "--t-final", "0.1", "--dt",
                                       "0.01", "--backend", "auto"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "backend 'auto' ran" in result.output


def test_auto_with_cc_pointing_nowhere_runs_numpy_and_says_why(monkeypatch):
    """``$CC`` naming no compiler: the real probe (not a stub) finds none, in the API and in
    the CLI's printed notes; nothing is compiled, the NumPy path runs."""
    monkeypatch.setenv("CC", "/nonexistent/cc")
    why = "backend 'auto' ran 'numpy' (not 'c': no C compiler was found)"
    assert _run(method="rk4").notes == (why,)
    from symdyn.cli import main

    result = CliRunner().invoke(main, ["simulate", "bicycle", "--t-final", "0.1", "--dt",
                                       "0.01", "--backend", "auto"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert why in result.output
