"""Backward Euler in the C simulator: Newton with the exact Jacobian, in C (issue 14 item 1).

Its agreement with the NumPy path's :class:`~symdyn.simulation.integrators.implicit.
BackwardEuler` on every built-in model (1e-12, the reason there) is in ``test_simulator.py``
(``ALL_METHODS``); here: a closed form, and the Newton failures and a law that is not finite,
which must raise the NumPy path's error with its message.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_simulator import NEEDS_COMPILER, private_cache  # noqa: F401 (an autouse fixture)

import symdyn
from symdyn.errors import NewtonError, NonFiniteError
from symdyn.simulation.inputs import LinearFeedback

pytestmark = NEEDS_COMPILER


def test_stiff_decay_against_the_closed_form():
    """x' = u, u = -k x (k = 1e4, dt = 0.01: k dt = 100, far past explicit stability):
    backward Euler's x_k = x_0 / (1 + k dt)^k exactly, up to the Newton tolerance."""
    model = symdyn.load_model("double_integrator")
    law = LinearFeedback([0.0], [[0.0, 1e4]], [0.0, 0.0])  # v' = -1e4 v
    traj = symdyn.simulate(model, [0.0, 1.0], law, t_final=0.1, dt=0.01, method="backward-euler",
                           backend="c")  # fmt: skip
    k = np.arange(11)
    # the equation is linear: Newton is exact after one iteration, so only rounding is left;
    # but the update cancels the predictor -99 x_k against the result x_k / 101, so a step
    # carries up to eps (99 + 1) 101 ~ 2.2e-12 relative error, and 10 steps add up to 2.2e-11
    np.testing.assert_allclose(traj.x[:, 1], 101.0**-k, rtol=2.2e-11, atol=0)


def _errors(*args, **kwargs):
    """The (type, message) each backend raises for the same request."""
    out = []
    for backend in ("numpy", "c"):
        with np.errstate(all="ignore"), pytest.raises(Exception) as info:
            symdyn.simulate(*args, backend=backend, **kwargs)
        out.append((type(info.value), str(info.value)))
    return out


def test_singular_newton_matrix_is_the_numpy_newton_error():
    """v' = 2 v at dt = 0.5: I - dt J = [[1, -0.5], [0, 0]], exactly singular on both paths."""
    model = symdyn.load_model("double_integrator")
    law = LinearFeedback([0.0], [[0.0, -2.0]], [0.0, 0.0])
    numpy_error, c_error = _errors(model, [1.0, 0.0], law, t_final=1.0, dt=0.5,
                                   method="backward-euler")  # fmt: skip
    assert numpy_error == c_error
    assert c_error[0] is NewtonError and "singular" in c_error[1]


def test_law_not_finite_in_a_newton_iterate_is_the_numpy_error():
    """An expression law that overflows at the predictor: both raise the law's own
    NonFiniteError with the same point; so does a law whose du/dx is infinite."""
    model = symdyn.load_model("double_integrator")
    run = dict(t_final=1.0, dt=0.1, method="backward-euler")
    for law, what in (({"u": "exp(50*v)"}, "input law"), ({"u": "sqrt(1 - v)"}, "Jacobian")):
        numpy_error, c_error = _errors(model, [0.0, 1.0], law, **run)
        assert numpy_error == c_error
        assert c_error[0] is NonFiniteError and what in c_error[1]
