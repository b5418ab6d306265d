"""Expression laws and the growth guard in the C simulator (issue 14 item 1).

Expression laws are printed into the simulator's source through the model's lowering (one
compiled simulator per (model, law)); the reference is the NumPy path evaluating the same
expressions (:class:`~symdyn.simulation.inputs.Expression`). Tolerance 1e-12 relative, per
state against its largest magnitude (``test_simulator.assert_agrees``): the same expressions
and method, the fast build's FMA contraction and ``sincos`` merging change roundings only.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_simulator import (  # noqa: F401 (private_cache: an autouse fixture)
    NEEDS_COMPILER,
    STEPS,
    assert_agrees,
    private_cache,
    scenarios,
)

import symdyn
from symdyn.errors import DivergenceError
from symdyn.simulation.inputs import Expression, LinearFeedback

pytestmark = NEEDS_COMPILER
METHODS = ("euler", "rk2", "rk4", "backward-euler")


def _laws():
    """State-feedback expression laws: bicycle steering with a time term, quadrotor attitude."""
    bicycle = symdyn.load_model("bicycle")
    quad, x_quad, _, _ = scenarios()["quadrotor"]
    uh = quad.operating_point_values("hover")[1]
    attitude = {
        "T1": f"{uh[0]} - 0.05*phi - 0.02*p", "T2": f"{uh[1]} - 0.05*theta - 0.02*q",
        "T3": f"{uh[2]} + 0.05*phi + 0.02*p", "T4": f"{uh[3]} + 0.05*theta + 0.02*q",
    }  # fmt: skip
    return {
        "bicycle": (bicycle, [0.0, 0.5, 0.1], {"delta": "-0.5*y - 0.8*theta + 0.1*sin(t/L)"},
                    1e-2),
        "quadrotor": (quad, x_quad, attitude, 1e-3),
    }  # fmt: skip


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", ["bicycle", "quadrotor"])
def test_expression_law_agrees_with_numpy(name, method):
    model, x0, law, dt = _laws()[name]
    kwargs = dict(t_final=STEPS * dt, dt=dt, method=method)
    ref = symdyn.simulate(model, x0, law, **kwargs)
    got = symdyn.simulate(model, x0, law, backend="c", **kwargs)
    assert Expression(model, law).closed_loop  # state feedback: the law runs on every stage
    assert_agrees(got.x, ref.x, 1e-12)
    assert_agrees(got.u, ref.u, 1e-12)
    np.testing.assert_array_equal(got.saturated, ref.saturated)
    assert got.n_evals == ref.n_evals


@pytest.mark.filterwarnings("ignore::symdyn.SaturationWarning")  # the same on both paths
def test_saturated_expression_law_agrees_with_numpy():
    """Thrusts that leave their bounds: clipped in C as by Saturated, and recorded."""
    quad, x0, _, dt = scenarios()["quadrotor"]
    law = {f"T{i}": f"{(-1) ** i} * 2 * sin(20*t) + 0.5*phi" for i in range(1, 5)}
    for method in ("rk4", "backward-euler"):
        kwargs = dict(t_final=STEPS * dt, dt=dt, method=method)
        ref = symdyn.simulate(quad, x0, law, **kwargs)
        got = symdyn.simulate(quad, x0, law, backend="c", **kwargs)
        assert ref.saturated.any()
        np.testing.assert_array_equal(got.saturated, ref.saturated)
        assert_agrees(got.x, ref.x, 1e-12)


def test_each_law_is_its_own_source():
    """The source (and so the disk cache key) differs per law; a second call reuses it."""
    from symdyn.compiled.simulator import simulator_for

    model, _, law, _ = _laws()["bicycle"]
    a = simulator_for(model, law=Expression(model, law).expressions)
    b = simulator_for(model, law=Expression(model, {"delta": "-y"}).expressions)
    assert a.source != b.source and a.library != b.library
    assert simulator_for(model, law=Expression(model, law).expressions) is a


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_growth_guard_raises_the_numpy_divergence_error(method):
    """allow_unstable: both backends stop at the same step once the states pass 1e8 times
    their initial scale, with the same message (the method, the time, the reason)."""
    model = symdyn.load_model("double_integrator")
    law = LinearFeedback([0.0], [[1e4, 10.0]], [0.0, 0.0])  # lambda = -5 +- 99.9j
    run = dict(t_final=100.0, dt=0.05, method=method, allow_unstable=True)
    errors = []
    for backend in ("numpy", "c"):
        with pytest.raises(DivergenceError) as info:
            symdyn.simulate(model, [1.0, 0.0], law, backend=backend, **run)
        errors.append(info.value)
    assert "grew past 1e+08 times their initial scale" in str(errors[0])
    assert str(errors[1]) == str(errors[0])
    assert errors[1].t == errors[0].t
    assert errors[1].stability_limit == errors[0].stability_limit


def test_non_finite_with_allow_unstable_names_the_reason_as_numpy_does():
    """A state that overflows in one step (before the growth guard can see it grow): the
    non-finite error, with the instability's reason appended on both paths."""
    model = symdyn.load_model("double_integrator")
    law = LinearFeedback([0.0], [[0.0, 1e300]], [0.0, 0.0])
    run = dict(t_final=1.0, dt=0.1, method="euler", allow_unstable=True)
    messages = []
    for backend in ("numpy", "c"):
        with np.errstate(all="ignore"), pytest.raises(DivergenceError) as info:
            symdyn.simulate(model, [0.0, 1e10], law, backend=backend, **run)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


@pytest.mark.parametrize("method", METHODS)
def test_event_under_an_expression_law_agrees_with_numpy(method):
    """mars_entry's deployment under a bank law of the state and time: C evaluates the law
    at every grid state for the event function; the located time agrees to the issue's
    1e-9 s (it is ~1e-14 s here: roundings over ~3900 steps), the states to 1e-12."""
    mars, xm, _, dt = scenarios()["mars_entry"]
    law = {"sigma": "1.0 + 0.5*gamma + 0.001*t"}
    run = dict(t_final=600.0, dt=dt, method=method, event="deploy")
    ref = symdyn.simulate(mars, xm, law, **run)
    got = symdyn.simulate(mars, xm, law, backend="c", **run)
    assert got.notes == ref.notes and got.notes[0].startswith("event 'deploy' at")
    assert abs(got.t[-1] - ref.t[-1]) <= 1e-9
    assert_agrees(got.x, ref.x, 1e-12)
    assert got.n_evals == ref.n_evals
