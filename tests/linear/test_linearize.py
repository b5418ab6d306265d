"""Linearisation: exact Jacobians against hand-derived closed forms and finite differences.

References: the hover Jacobian derived by hand from the quadrotor's equations (small
perturbations of the 3-2-1 DCM and Euler's equation), entries of the off-hover Jacobian
derived by hand (gyroscopic and Euler-rate terms), central finite differences of the model's
numeric f, and the lecture's bicycle linearisation A = [[0, v], [0, 0]], B = [0, v/L].
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import sympy as sp
from references import hover_jacobians

from symdyn import (
    GimbalLockError,
    Linearization,
    ModelError,
    NonEquilibriumWarning,
    ParameterError,
    ShapeError,
    linearize,
    linearize_symbolic,
    load_model,
)


@pytest.fixture(scope="module")
def quad():
    return load_model("quadrotor")


def central_differences(model, x0, u0, h=1e-4, params=None):
    """Fourth-order central differences (5-point stencil) of model.evaluate."""

    def derivative(fun, z0, j):
        e = np.zeros(len(z0))
        e[j] = h
        return (-fun(z0 + 2 * e) + 8 * fun(z0 + e) - 8 * fun(z0 - e) + fun(z0 - 2 * e)) / (12 * h)

    def fx(z):
        return model.evaluate(z, u0, params)

    def fu(w):
        return model.evaluate(x0, w, params)

    A = np.column_stack([derivative(fx, x0, j) for j in range(len(x0))])
    B = np.column_stack([derivative(fu, u0, j) for j in range(len(u0))])
    return A, B


hover_closed_form = hover_jacobians  # by hand: see tests/references.py


def test_hover_jacobians_match_closed_form_and_finite_differences(quad):
    lin = linearize(quad, "hover")
    A_ref, B_ref = (np.array(M, dtype=float) for M in hover_closed_form(**quad.defaults))
    np.testing.assert_allclose(lin.A, A_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lin.B, B_ref, rtol=0, atol=1e-12)
    A_fd, B_fd = central_differences(quad, lin.x0, lin.u0)
    np.testing.assert_allclose(lin.A, A_fd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(lin.B, B_fd, rtol=0, atol=1e-9)
    assert lin.is_equilibrium
    np.testing.assert_allclose(lin.f0, 0.0, atol=1e-12)


def test_hover_jacobians_symbolic(quad):
    lin = linearize_symbolic(quad, "hover")
    s = quad.namespace
    A_ref, B_ref = hover_closed_form(*(s[n] for n in quad.param_names))
    assert sp.simplify(lin.A - A_ref) == sp.zeros(12, 12)
    assert sp.simplify(lin.B - B_ref) == sp.zeros(12, 4)
    assert lin.is_equilibrium and lin.params is None


def test_off_hover_jacobians_match_finite_differences_and_hand_derived_terms(quad):
    """A point with non-zero angles and body rates, where gyroscopic and Euler-rate terms show."""
    x = dict.fromkeys(quad.state_names, 0.0)
    x.update(vx=1.2, vy=-0.4, vz=0.3, phi=0.3, theta=-0.25, psi=0.8, p=0.5, q=-0.7, r=1.1)
    u = {"T1": 2.0, "T2": 2.6, "T3": 2.3, "T4": 2.9}
    params = {"Ix": 0.011, "Iy": 0.013, "Iz": 0.02}
    lin = linearize(quad, x=x, u=u, params=params, warn=False)
    A_fd, B_fd = central_differences(quad, lin.x0, lin.u0, params=params)
    np.testing.assert_allclose(lin.A, A_fd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(lin.B, B_fd, rtol=0, atol=1e-9)
    Ix, Iy, Iz = params["Ix"], params["Iy"], params["Iz"]
    phi, th, p, q, r = x["phi"], x["theta"], x["p"], x["q"], x["r"]
    i = {n: k for k, n in enumerate(quad.state_names)}
    # Euler's equation: p' = ((Iy - Iz) q r + l (T4 - T2)) / Ix, etc.
    assert lin.A[i["p"], i["q"]] == pytest.approx((Iy - Iz) * r / Ix, rel=1e-14)
    assert lin.A[i["p"], i["r"]] == pytest.approx((Iy - Iz) * q / Ix, rel=1e-14)
    assert lin.A[i["q"], i["p"]] == pytest.approx((Iz - Ix) * r / Iy, rel=1e-14)
    assert lin.A[i["r"], i["q"]] == pytest.approx((Ix - Iy) * p / Iz, rel=1e-14)
    # Euler rates: phi' = p + (q sin phi + r cos phi) tan theta
    assert lin.A[i["phi"], i["phi"]] == pytest.approx(
        (q * math.cos(phi) - r * math.sin(phi)) * math.tan(th), rel=1e-14
    )
    assert lin.A[i["phi"], i["theta"]] == pytest.approx(
        (q * math.sin(phi) + r * math.cos(phi)) / math.cos(th) ** 2, rel=1e-14
    )
    assert lin.A[i["psi"], i["theta"]] == pytest.approx(
        (q * math.sin(phi) + r * math.cos(phi)) * math.sin(th) / math.cos(th) ** 2, rel=1e-14
    )
    assert not lin.is_equilibrium
    # Two lambdified trees of f (linearize's, with CSE over A, B and f together, and
    # evaluate's) call the same NumPy functions on the same numbers but order the arithmetic
    # differently: 1 to 2 ulps apart here (p', r'). Each entry is some ten operations
    # without severe cancellation, so any evaluation order (another sympy's CSE) stays
    # within ~10 ulps, 2.2e-15; 1e-14 covers that.
    np.testing.assert_allclose(lin.f0, quad.evaluate(x, u, params), rtol=1e-14)


def test_non_equilibrium_warns_and_keeps_the_offset():
    """python-control drops f(x0, u0) silently; symdyn warns and keeps it."""
    bike = load_model("bicycle")
    with pytest.warns(NonEquilibriumWarning, match="d/dt of x"):
        lin = linearize(bike, "straight")
    np.testing.assert_array_equal(lin.f0, [1.0, 0.0, 0.0])  # x' = v at theta = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        linearize(bike, "straight", warn=False)


def test_symbolic_non_equilibrium_warns_as_the_numeric_path():
    """Reference: the bicycle driving straight has x' = v, so f0 = [v, 0, 0] != 0 (lecture 2):
    linearize_symbolic keeps f0 and says so with linearize's own warning, word for word."""
    bike = load_model("bicycle")
    with pytest.warns(NonEquilibriumWarning) as numeric:
        linearize(bike, "straight")
    with pytest.warns(NonEquilibriumWarning) as symbolic:
        lin = linearize_symbolic(bike, "straight")
    assert lin.f0 == sp.Matrix([bike.symbol("v"), 0, 0])
    assert [str(w.message) for w in symbolic] == [str(w.message) for w in numeric]
    assert symbolic[0].filename == __file__  # points at the caller, as linearize's does


def test_symbolic_linearization_is_silent_at_an_equilibrium_or_when_asked(quad):
    """Hover is an equilibrium exactly (f0 = 0 in closed form); the general point is no point."""
    bike = load_model("bicycle")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert linearize_symbolic(quad, "hover").is_equilibrium
        linearize_symbolic(bike)
        assert not linearize_symbolic(bike, "straight", warn=False).is_equilibrium


def test_bicycle_equals_lecture_on_the_reduced_state():
    """Lecture: about straight driving,
    d/dt [y, theta] = [[0, v], [0, 0]] [y, theta] + [0, v/L] delta."""
    bike = load_model("bicycle")
    v, L = bike.symbol("v"), bike.symbol("L")
    lin = linearize_symbolic(bike, "straight", warn=False).reduce(["y", "theta"])
    assert lin.A == sp.Matrix([[0, v], [0, 0]])
    assert lin.B == sp.Matrix([0, v / L])
    assert lin.is_equilibrium
    assert lin.A**2 == sp.zeros(2, 2)  # the lecture's note: A^2 = O
    numeric = linearize(bike, "straight", params={"v": 3.0, "L": 2.0}, warn=False)
    small = numeric.reduce(["y", "theta"])
    np.testing.assert_array_equal(small.A, [[0.0, 3.0], [0.0, 0.0]])
    np.testing.assert_array_equal(small.B, [[0.0], [1.5]])
    with pytest.raises(ModelError, match="d\\(x\\)/dt on theta"):
        linearize_symbolic(bike, x={"x": 0, "y": 0, "theta": sp.Rational(1, 10)},
                           u={"delta": 0}, warn=False).reduce(["x", "y"])  # fmt: skip


def test_general_point_jacobian_is_symbolic_in_states():
    bike = load_model("bicycle")
    lin = linearize_symbolic(bike)
    v, theta = bike.symbol("v"), bike.symbol("theta")
    assert lin.A[0, 2] == -v * sp.sin(theta)
    assert lin.A[1, 2] == v * sp.cos(theta)


def test_operating_point_by_values_and_overrides(quad):
    base = linearize(quad, "hover")
    tilted = linearize(quad, "hover", x={"theta": 0.2}, warn=False)
    assert tilted.x0[7] == 0.2 and base.x0[7] == 0.0
    by_sequence = linearize(quad, x=base.x0, u=base.u0)
    np.testing.assert_array_equal(by_sequence.A, base.A)
    assert isinstance(base, Linearization) and base.params == quad.defaults


def test_bad_operating_points(quad):
    with pytest.raises(ModelError, match="no operating point 'cruise'; it has: hover"):
        linearize(quad, "cruise")
    with pytest.raises(ModelError, match="no state 'alpha'"):
        linearize(quad, "hover", x={"alpha": 1.0})
    with pytest.raises(ModelError, match="no input 'T5'"):
        linearize(quad, "hover", u={"T5": 1.0})
    with pytest.raises(ShapeError, match="12 states"):
        linearize(quad, x=np.zeros(11), u=np.zeros(4))
    with pytest.raises(ShapeError, match="4 inputs"):
        linearize(quad, x=np.zeros(12), u=np.zeros(3))
    with pytest.raises(ModelError, match="no value for T1, T2, T3, T4"):
        linearize(quad, x=np.zeros(12))
    with pytest.raises(ParameterError, match="no parameter 'mass'"):
        linearize(quad, "hover", params={"mass": 2.0})
    with pytest.raises(GimbalLockError):
        linearize(quad, "hover", x={"theta": math.pi / 2})
    with pytest.raises(ModelError, match="not 'fast'"):
        linearize(quad, "hover", x={"vx": "fast"})
