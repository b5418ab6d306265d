"""The batched linearisation-accuracy report against the scalar algorithm it replaced.

References: the scalar algorithm itself (``Model.evaluate`` at one perturbation at a time, a
60-step bisection, one ``scipy.linalg.expm`` per time and offset), written out here as it was
in symdyn/linear/accuracy.py before the batched version; Model.evaluate for the rules at a
singularity and where f is not finite.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import symdyn.linear.accuracy
from symdyn import Model, State, load_model
from symdyn.cli import main
from symdyn.errors import GimbalLockError, NonFiniteError
from symdyn.linear import accuracy_sweep
from symdyn.linear.accuracy import linearization_accuracy
from symdyn.linear.accuracy_sweep import Sweep
from symdyn.linear.linearize import linearize
from symdyn.numeric.numpy import numpy_rhs

# The batched code and Model.evaluate print the same lowering (bit for bit equal on the
# machine this was written on); NumPy's ufuncs and libm may differ by an ulp elsewhere, which
# moves a bisection of a smooth error by a few ulps of eps: 1e-12 relative is far above that
# and far below any algorithmic change (a different bracket or threshold moves it by >1e-6).
ENVELOPE_RTOL = 1e-12


def _scalar_envelope(model, lin, index, kind, params, threshold, sides, eps_max):
    """The envelope as the scalar algorithm computed it (Model.evaluate, point by point)."""
    column = lin.A[:, index] if kind == "state" else lin.B[:, index]
    moves = (column != 0) | (lin.f0 != 0)

    def f(eps):
        x, u = lin.x0.copy(), lin.u0.copy()
        (x if kind == "state" else u)[index] += eps
        return model.evaluate(x, u, params, t=lin.t0), lin.f0 + eps * column

    def rel(eps):
        worst = (0.0, None)
        for sign in sides:
            nonlinear, linear = f(sign * eps)
            value = (0.0, None)
            for i in np.flatnonzero(moves):
                err, ref = abs(nonlinear[i] - linear[i]), abs(nonlinear[i])
                r = err / ref if ref > 0 else (0.0 if err == 0 else math.inf)
                if r > value[0]:
                    value = (r, int(i))
            worst = max(worst, value, key=lambda v: v[0])
        return worst

    grid = np.geomspace(1e-6, eps_max, 80)
    uncaptured = set()
    for eps in grid[::8]:
        for sign in sides:
            nonlinear, _ = f(sign * eps)
            uncaptured |= {int(i) for i in np.flatnonzero(~moves & (nonlinear != 0))}
    previous = 0.0
    for eps in grid:
        value, where = rel(eps)
        if value > threshold:
            lo, hi = previous, eps
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if rel(mid)[0] > threshold:
                    hi = mid
                else:
                    lo = mid
            return float(lo), where, uncaptured
        previous = eps
    return math.inf, None, uncaptured


def _sweep(model, point, name):
    bound = model.bind(None)
    lin = linearize(model, point, params=bound, warn=False)
    kind = "state" if name in model.state_names else "input"
    index = (model.state_names if kind == "state" else model.input_names).index(name)
    sweep = Sweep(model, lin, numpy_rhs(model, bound), bound, index, kind,
                  model.input_bounds(bound))  # fmt: skip
    return sweep, lin, index, kind, bound


@pytest.mark.parametrize(
    ("name", "point", "direction", "sides", "eps_max"),
    [("bicycle", "straight", "theta", [1.0, -1.0], 10.0),
     ("bicycle", "straight", "delta", [1.0, -1.0], 0.5),
     ("quadrotor", "hover", "phi", [1.0, -1.0], 10.0),
     ("quadrotor", "hover", "T1", [1.0], 1.0),
     ("mars_entry", "entry", "gamma", [1.0, -1.0], 10.0)],
)  # fmt: skip
def test_batched_envelope_is_the_scalar_algorithms(name, point, direction, sides, eps_max):
    model = load_model(name)
    sweep, lin, index, kind, bound = _sweep(model, point, direction)
    batched = accuracy_sweep.envelope(sweep, 0.01, sides, eps_max)
    scalar = _scalar_envelope(model, lin, index, kind, bound, 0.01, sides, eps_max)
    assert batched[1:] == scalar[1:]  # the limiting component and the uncaptured ones
    if math.isinf(scalar[0]):
        assert math.isinf(batched[0])
    else:
        assert batched[0] == pytest.approx(scalar[0], rel=ENVELOPE_RTOL, abs=0.0)


class _Decisions:
    """A stand-in sweep whose 'error' at eps is an arbitrary deterministic decision."""

    def __init__(self, decide):
        self.decide, self.batches = decide, 0

    def relative_errors(self, eps, sides, judged):
        self.batches += 1
        values = np.array([2.0 if self.decide(e) else 0.0 for e in eps.tolist()])
        return values, [None] * eps.size, np.zeros((eps.size, len(sides)), dtype=bool)


@pytest.mark.parametrize("seed", range(20))
def test_speculative_bisection_takes_the_scalar_decisions(seed):
    """Any decision sequence, monotone or not: the walk through the batched tree ends where
    60 scalar halvings end, bit for bit, with one batch per DEPTH halvings at most."""
    rng = random.Random(seed)
    lo, hi = sorted((rng.uniform(0, 1), rng.uniform(0, 1)))
    if seed % 2:  # a threshold crossing (the smooth case)
        cut = rng.uniform(lo, hi)
        decide = lambda e: e > cut  # noqa: E731
    else:  # decisions at random, but fixed per eps (the scalar algorithm's re-evaluations)
        decide = lambda e: e >= hi or (e > lo and hash((seed, e)) % 2 == 1)  # noqa: E731
    a, b = lo, hi
    for _ in range(60):
        mid = 0.5 * (a + b)
        if decide(mid):
            b = mid
        else:
            a = mid
    stub = _Decisions(decide)
    result = accuracy_sweep._bisect(stub, 1.0, [1.0], np.ones(1, dtype=bool), lo, hi)
    assert result == a
    assert stub.batches <= math.ceil(accuracy_sweep.HALVINGS / accuracy_sweep.DEPTH)


def test_a_point_at_the_singularity_is_marked_as_model_evaluate_refuses_it():
    model = load_model("quadrotor")
    sweep, lin, *_ = _sweep(model, "hover", "theta")
    eps = np.array([0.1, math.pi / 2, -math.pi / 2, 0.2])
    ev = sweep.evaluate(eps)
    assert ev.singular.tolist() == [False, True, True, False]
    with pytest.raises(GimbalLockError):
        sweep.raise_at(*(a[0] for a in sweep.points(eps[1:2])))
    x, u = sweep.points(eps[[0, 3]])
    expected = [model.evaluate(xi, ui, sweep.params) for xi, ui in zip(x, u)]
    assert np.array_equal(ev.nonlinear[[0, 3]], expected)  # the same code as Model.evaluate
    values, where, _ = sweep.relative_errors(eps, [1.0], np.ones(12, dtype=bool))
    assert math.isinf(values[1]) and where[1] is None  # as the scalar loop counted it


def test_a_perturbation_where_f_is_not_finite_raises_model_evaluates_error():
    """sqrt(1 + x) below x = -1: the scalar algorithm's Model.evaluate raised NonFiniteError at
    the first such point its scan of the uncaptured components reached (x = -2.39743, its
    message), and the batched one raises it at the same point."""
    x = sp.Symbol("x")
    model = Model("root", [State("x")], [], [], [sp.sqrt(1 + x)])
    with pytest.raises(NonFiniteError, match=r"not finite at x = -2\.39743 "):
        linearization_accuracy(model, None, x={"x": 0.0})


def test_the_response_error_is_the_scalar_algorithms_to_rounding():
    """One exponential of [[A, B, f0], 0] instead of one of [[A, f0 + B du], 0] per input step:
    the same affine solution, rounded differently (each is accurate to a few ulps of the state
    and the deviation), and the same DOP853 solutions of the same right-hand side."""
    model = load_model("quadrotor")
    bound = model.bind(None)
    lin = linearize(model, "hover", params=bound, warn=False)
    report = linearization_accuracy(model, "hover", directions=["phi", "T1"])
    times = np.linspace(0.0, 1.0, 21)
    n = len(lin.x0)
    for d in report.directions:
        kind = d.kind
        index = (model.state_names if kind == "state" else model.input_names).index(d.name)
        dx0, du = np.zeros(n), np.zeros(len(lin.u0))
        (dx0 if kind == "state" else du)[index] = 1e-3

        def solve(x0, u):
            rhs = lambda t, x: model.evaluate(x, u, bound, t=lin.t0)  # noqa: B023, E731
            return solve_ivp(rhs, (0.0, 1.0), x0, method="DOP853", t_eval=times, rtol=1e-12,
                             atol=1e-14).y  # fmt: skip

        def affine(z0, offset):
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n], aug[:n, n] = lin.A, offset
            return np.array([lin.x0 + (expm(aug * t) @ z0)[:n] for t in times]).T

        linear = affine(np.append(dx0, 1.0), lin.f0 + lin.B @ du)
        nominal = affine(np.append(np.zeros(n), 1.0), lin.f0)
        gap = np.max(np.abs((solve(lin.x0 + dx0, lin.u0 + du) - solve(lin.x0, lin.u0))
                            - (linear - nominal)))  # fmt: skip
        size = 1.0 + np.max(np.abs(linear), initial=0.0)
        assert d.response_error == pytest.approx(gap, rel=0.0, abs=1e-13 * size)


def test_progress_bar_on_request_and_silent_otherwise(monkeypatch, capsys):
    bicycle = load_model("bicycle")
    linearization_accuracy(bicycle, "straight")  # stderr is not a terminal under pytest
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(symdyn.linear.accuracy, "PROGRESS_DELAY", 0.0)  # no wait for a second
    linearization_accuracy(bicycle, "straight", progress=True)
    err = capsys.readouterr().err
    assert "bicycle envelope" in err and "0/4 [" in err  # the bar over the 4 directions
    linearization_accuracy(bicycle, "straight", progress=False)
    assert capsys.readouterr().err == ""


def test_the_cli_passes_progress_on(monkeypatch):
    monkeypatch.setattr(symdyn.linear.accuracy, "PROGRESS_DELAY", 0.0)
    result = CliRunner().invoke(main, ["envelope", "bicycle", "--progress"])
    assert result.exit_code == 0, result.output
    assert "bicycle envelope" in result.stderr and "state theta" in result.stdout
    quiet = CliRunner().invoke(main, ["envelope", "bicycle", "--no-progress"])
    assert quiet.exit_code == 0 and quiet.stderr == ""
