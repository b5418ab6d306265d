"""Input laws: open loop, samples, expressions, feedback, saturation and the as_input shorthand."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symdyn import (
    TIME,
    ModelError,
    NoClosedFormError,
    NonFiniteError,
    ShapeError,
    UndeclaredSymbolError,
    load_model,
)
from symdyn.errors import UnknownMethodError
from symdyn.model.expressions import ExpressionError
from symdyn.simulation.inputs import (
    AbstractInput,
    ClosedLoop,
    Expression,
    InputSpecError,
    LinearFeedback,
    OpenLoop,
    Sampled,
    Saturated,
    as_input,
    saturate,
    symbolic_law,
)

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def bike():
    return load_model("bicycle")


@pytest.fixture(scope="module")
def craft():
    return load_model("point_mass_spacecraft")


def finite_difference(law: AbstractInput, t: float, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = [(law(t, x + h * e) - law(t, x - h * e)) / (2 * h) for e in np.eye(x.size)]
    return np.stack(cols, axis=-1)


# ---------------------------------------------------------------------- OpenLoop
def test_open_loop_scalar_and_vector_functions_broadcast_over_a_batch():
    """Reference: u = fn(t) evaluated by hand; a batch repeats it per row."""
    one = OpenLoop(lambda t: 2.0 * t, 1)
    assert one(1.5, np.zeros(3)).tolist() == [3.0]
    two = OpenLoop(lambda t: (np.sin(t), t**2), 2)
    batch = two(0.5, np.zeros((4, 3)))
    assert batch.shape == (4, 2)
    np.testing.assert_array_equal(batch, np.tile([np.sin(0.5), 0.25], (4, 1)))
    assert not one.closed_loop and one.jacobian(0.0, np.zeros(3)) is None
    np.testing.assert_array_equal(OpenLoop.constant([1.0, -2.0])(9.0, np.zeros(2)), [1.0, -2.0])


def test_open_loop_checks_what_the_function_returns():
    """Reference: the documented contract (m values, finite) and the shape of x."""
    with pytest.raises(ShapeError, match="must return 2 input values"):
        OpenLoop(lambda t: [1.0], 2)(0.0, np.zeros(1))
    with pytest.raises(NonFiniteError, match="non-finite"):
        OpenLoop(lambda t: np.nan, 1)(0.0, np.zeros(1))
    with pytest.raises(NonFiniteError, match="time t"):
        OpenLoop(lambda t: 0.0, 1)(np.inf, np.zeros(1))
    with pytest.raises(ShapeError, match="x must have shape"):
        OpenLoop(lambda t: 0.0, 1)(0.0, np.zeros((2, 2, 2)))
    with pytest.raises(InputSpecError):
        OpenLoop(3.0, 1)


# ---------------------------------------------------------------------- Sampled
def test_zero_order_hold_at_between_and_beyond_the_samples():
    """Reference: the hold rule by hand: last sample at or before t, end values held."""
    law = Sampled([0.0, 1.0, 2.0], [[10.0, 0.0], [20.0, 1.0], [30.0, 2.0]])
    cases = {-1.0: [10, 0], 0.0: [10, 0], 0.5: [10, 0], 1.0: [20, 1], 1.999: [20, 1],
             2.0: [30, 2], 5.0: [30, 2]}  # fmt: skip
    for t, expected in cases.items():
        assert law(t, np.zeros(1)).tolist() == expected, t
    assert law(0.5, np.zeros((3, 1))).shape == (3, 2)
    assert law.m == 2 and not law.closed_loop and law.jacobian(0.0, np.zeros(1)) is None


def test_linear_hold_matches_numpy_interp():
    """Reference: numpy.interp (which also holds the end values)."""
    times = np.array([0.0, 0.3, 1.0, 2.5])
    values = RNG.normal(size=(4, 3))
    law = Sampled(times, values, hold="linear")
    for t in np.linspace(-1.0, 3.5, 91):
        expected = [np.interp(t, times, values[:, j]) for j in range(3)]
        np.testing.assert_allclose(law(t, np.zeros(2)), expected, rtol=0, atol=1e-15)


def test_one_sample_and_one_input_as_a_vector():
    """Reference: a single sample is a constant; values of shape (K,) mean one input."""
    assert Sampled([1.0], [[4.0]])(-3.0, np.zeros(1)).tolist() == [4.0]
    assert Sampled([0.0, 1.0], [1.0, 3.0], "linear")(0.5, np.zeros(1)).tolist() == [2.0]


@pytest.mark.parametrize(
    ("times", "values", "hold", "error", "message"),
    [
        ([0.0, 0.0], [1.0, 2.0], "zoh", ShapeError, "strictly increasing"),
        ([1.0, 0.0], [1.0, 2.0], "zoh", ShapeError, "strictly increasing"),
        ([0.0, 1.0], [1.0, 2.0, 3.0], "zoh", ShapeError, "to match 2 times"),
        ([0.0, np.nan], [1.0, 2.0], "zoh", NonFiniteError, "finite"),
        ([0.0, 1.0], [1.0, np.inf], "zoh", NonFiniteError, "finite"),
        ([], [], "zoh", ShapeError, "non-empty"),
        ([0.0, 1.0], [1.0, 2.0], "cubic", UnknownMethodError, "zoh, linear"),
    ],
)
def test_sampled_validation(times, values, hold, error, message):
    """Reference: the brief's validation rules for samples."""
    with pytest.raises(error, match=message):
        Sampled(times, values, hold)


# ---------------------------------------------------------------------- Expression
def test_open_loop_expression_on_the_bicycle(bike):
    """Reference: 0.1 sin(0.5 t) computed with numpy."""
    law = Expression(bike, {"delta": "0.1*sin(0.5*t)"})
    assert not law.closed_loop and law.jacobian(0.3, np.zeros(3)) is None
    for t in (0.0, 0.7, 3.0):
        np.testing.assert_allclose(law(t, np.zeros(3)), [0.1 * np.sin(0.5 * t)], rtol=1e-15)
    assert law.expressions["delta"] == 0.1 * sp.sin(0.5 * sp.Symbol("t"))


def test_closed_loop_expression_and_its_exact_jacobian(bike):
    """Reference: u = -0.5 y by hand; du/dx = [0, -0.5, 0]."""
    law = Expression(bike, {"delta": "-0.5*y"})
    assert law.closed_loop
    assert law(0.0, np.array([3.0, 0.4, 1.0])).tolist() == [-0.2]
    np.testing.assert_array_equal(law.jacobian(0.0, np.array([3.0, 0.4, 1.0])), [[0, -0.5, 0]])


def test_parameters_in_expressions_take_the_checked_values(bike):
    """Reference: u = -y / L with the default L = 1 and an override L = 2."""
    x = np.array([0.0, 0.4, 0.0])
    assert Expression(bike, {"delta": "-y/L"})(0.0, x).tolist() == [-0.4]
    assert Expression(bike, {"delta": "-y/L"}, params={"L": 2.0})(0.0, x).tolist() == [-0.2]
    assert Expression(bike, {"delta": -sp.Symbol("y") * sp.Symbol("v")})(0.0, x).tolist() == [-0.4]
    from symdyn import ParameterError

    with pytest.raises(ParameterError, match="must be positive"):
        Expression(bike, {"delta": "-y/L"}, params={"L": -1.0})


NONLINEAR = "0.3*sin(theta)*y + atan2(y, x) - abs(x)*L + max(y, 0.1) + exp(-t)*cos(theta)**2"


def test_batched_evaluation_equals_row_by_row(bike):
    """Reference: evaluating each row of the batch on its own."""
    law = Expression(bike, {"delta": NONLINEAR})
    X = RNG.normal(size=(50, 3))
    batch = law(0.4, X)
    assert batch.shape == (50, 1)
    rows = np.array([law(0.4, row) for row in X])
    np.testing.assert_allclose(batch, rows, rtol=1e-15)
    J = law.jacobian(0.4, X)
    assert J.shape == (50, 1, 3)
    np.testing.assert_allclose(J, np.array([law.jacobian(0.4, row) for row in X]), rtol=1e-15)
    constant = Expression(bike, {"delta": "0.2"})
    assert constant(0.0, X).shape == (50, 1) and np.all(constant(0.0, X) == 0.2)


def test_expression_jacobian_against_finite_differences(bike):
    """Reference: central finite differences (h = 1e-6) away from the kinks of abs and max."""
    law = Expression(bike, {"delta": NONLINEAR})
    for x in (np.array([0.7, 0.5, 0.3]), np.array([-1.2, 0.9, 2.0])):
        np.testing.assert_allclose(law.jacobian(0.4, x), finite_difference(law, 0.4, x),
                                   rtol=1e-7, atol=1e-8)  # fmt: skip


def test_jacobian_of_steps_is_zero_almost_everywhere(bike):
    """Reference: d floor(y)/dy = d sign(y)/dy = 0 away from the jumps."""
    law = Expression(bike, {"delta": "floor(y) + sign(y) + ceil(y) + y"})
    np.testing.assert_array_equal(law.jacobian(0.0, np.array([0.0, 0.3, 0.0])), [[0, 1, 0]])


def test_defaults_and_operating_points(craft):
    """Reference: the hover operating point, f_zp = m g; the rest zero."""
    law = Expression(craft, {"f_xp": "max(-x, 0)"}, defaults="hover")
    u = law(0.0, np.array([-2.0, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(u, [2.0, 0, 0, 0, 9.81, 0])
    law = Expression(craft, {"f_xp": 1}, defaults=[0, 0, 0, 0, 5, 0])
    assert law(0.0, np.zeros(6)).tolist() == [1, 0, 0, 0, 5, 0]
    assert Expression(craft, {})(0.0, np.zeros(6)).tolist() == [0.0] * 6


def test_expression_errors(bike, craft):
    """Reference: the brief (unknown inputs listed; only t, states and parameters allowed)."""
    with pytest.raises(ModelError, match="no input 'steer'; inputs are delta"):
        Expression(bike, {"steer": "0"})
    with pytest.raises(ExpressionError, match="not declared: f_xm"):
        Expression(craft, {"f_xp": "f_xm"})
    with pytest.raises(UndeclaredSymbolError, match="holds w"):
        Expression(bike, {"delta": sp.Symbol("w")})
    with pytest.raises(InputSpecError):
        Expression(bike, {"delta": [1.0]})
    with pytest.raises(ExpressionError):
        Expression(bike, {"delta": "__import__('os')"})
    with pytest.raises(ShapeError, match=r"\(3,\)"):
        Expression(bike, {"delta": "y"})(0.0, np.zeros(4))


# ---------------------------------------------------------------------- feedback
def test_linear_feedback_values_jacobian_and_shapes():
    """Reference: u0 - K (x - x0) by hand; du/dx = -K."""
    K = np.array([[1.0, 2.0, 0.0], [0.0, 0.5, -1.0]])
    law = LinearFeedback([1.0, -1.0], K, [0.1, 0.2, 0.3])
    x = np.array([1.1, 0.2, 1.3])
    np.testing.assert_allclose(law(0.0, x), [1.0 - 1.0, -1.0 + 1.0])
    np.testing.assert_array_equal(law.jacobian(0.0, x), -K)
    X = RNG.normal(size=(5, 3))
    np.testing.assert_allclose(law(0.0, X), np.array([law(0.0, row) for row in X]))
    assert law.jacobian(0.0, X).shape == (5, 2, 3)
    with pytest.raises(ShapeError, match=r"\(2, 3\)"):
        LinearFeedback([1.0, -1.0], K.T, [0.1, 0.2, 0.3])
    with pytest.raises(NonFiniteError):
        LinearFeedback([np.nan], [[1.0]], [0.0])


def test_closed_loop_user_functions():
    """Reference: fn(t, x) row by row, and the same with a vectorised fn; jacobian as given."""
    law = ClosedLoop(lambda t, x: [-x[0] * t], 1, jacobian=lambda t, x: [[-t, 0.0]])
    X = np.array([[1.0, 0.0], [2.0, 5.0]])
    assert law(2.0, X).tolist() == [[-2.0], [-4.0]]
    assert law.jacobian(2.0, X).tolist() == [[[-2.0, 0.0]], [[-2.0, 0.0]]]
    vec = ClosedLoop(lambda t, x: -x[..., :1] * t, 1, vectorized=True)
    assert vec(2.0, X).tolist() == [[-2.0], [-4.0]] and vec.jacobian(0.0, X) is None
    with pytest.raises(ShapeError, match=r"\(2, 1\)"):
        ClosedLoop(lambda t, x: x, 1, vectorized=True)(0.0, X)
    with pytest.raises(NonFiniteError):
        ClosedLoop(lambda t, x: [np.inf], 1)(0.0, X[0])


# ---------------------------------------------------------------------- saturation
def test_saturate_clips_and_reports_strictly_outside():
    """Reference: numpy.clip; a value exactly at a bound is not saturated."""
    u, mask = saturate(np.array([[-1.0, 0.0, 2.0], [0.5, 1.0, 1.5]]), np.zeros(3),
                       np.array([1.0, 1.0, np.inf]))  # fmt: skip
    assert u.tolist() == [[0.0, 0.0, 2.0], [0.5, 1.0, 1.5]]
    assert mask.tolist() == [[True, False, False], [False, False, False]]


def test_one_sided_thrusters_never_go_negative(craft):
    """Reference: the spacecraft's bounds (every thruster >= 0); mask = (raw law < 0)."""
    x0, u0 = craft.operating_point_values("hover")
    K = RNG.normal(size=(6, 6))
    raw = LinearFeedback(u0, K, x0)
    law = Saturated.from_model(raw, craft)
    X = RNG.normal(scale=3.0, size=(200, 6))
    U = law(0.0, X)
    assert U.shape == (200, 6) and np.all(U >= 0.0)
    mask = law.mask(0.0, X)
    np.testing.assert_array_equal(mask, raw(0.0, X) < 0.0)
    assert mask.any() and not mask.all()
    np.testing.assert_array_equal(U[~mask], raw(0.0, X)[~mask])
    J = law.jacobian(0.0, X)
    assert np.all(J[mask] == 0.0)
    np.testing.assert_array_equal(J[~mask], np.broadcast_to(-K, J.shape)[~mask])
    single = law.jacobian(0.0, X[0])
    np.testing.assert_array_equal(single, np.where(mask[0][:, None], 0.0, -K))
    assert law.closed_loop and law.m == 6


def test_saturated_bounds_are_checked_and_open_loop_jacobian_stays_none():
    """Reference: the brief (lower <= upper, shape (m,)); None passes through."""
    law = Saturated(OpenLoop.constant([2.0]), [0.0], [1.0])
    assert law(0.0, np.zeros(1)).tolist() == [1.0] and law.jacobian(0.0, np.zeros(1)) is None
    with pytest.raises(ModelError, match="lower <= upper"):
        Saturated(OpenLoop.constant([2.0]), [1.0], [0.0])
    with pytest.raises(ShapeError, match=r"shape \(1,\)"):
        Saturated(OpenLoop.constant([2.0]), [0.0, 0.0], [1.0, 1.0])


# ---------------------------------------------------------------------- as_input
def test_as_input_dispatch(bike, craft):
    """Reference: the brief's list of accepted specs and the law each becomes."""
    law = LinearFeedback([0.0], [[0.0, 1.0, 0.0]], np.zeros(3))
    assert as_input(bike, law) is law
    assert isinstance(as_input(bike, lambda t: 0.1 * t), OpenLoop)
    expr = as_input(bike, {"delta": "-0.5*y"})
    assert isinstance(expr, Expression) and expr.closed_loop
    assert as_input(bike, {"delta": 0.3})(0.0, np.zeros(3)).tolist() == [0.3]
    assert as_input(bike, 0.2)(0.0, np.zeros(3)).tolist() == [0.2]
    assert as_input(craft, np.arange(6.0))(0.0, np.zeros(6)).tolist() == list(range(6))
    assert as_input(craft, None)(0.0, np.zeros(6)).tolist() == [0.0] * 6
    hover = as_input(craft, None, defaults="hover")(0.0, np.zeros(6))
    np.testing.assert_allclose(hover, [0, 0, 0, 0, 9.81, 0])
    heavy = as_input(craft, None, defaults="hover", params={"m": 2.0})(0.0, np.zeros(6))
    np.testing.assert_allclose(heavy, [0, 0, 0, 0, 19.62, 0])


@pytest.mark.parametrize("spec", ["0.1*t", b"x", object(), {1, 2}, True])
def test_as_input_refuses_other_kinds_with_a_type_error(bike, spec):
    """Reference: the brief (a clear TypeError-subclass error for anything else)."""
    with pytest.raises(InputSpecError) as info:
        as_input(bike, spec)
    assert isinstance(info.value, TypeError)


def test_as_input_errors_name_what_is_wrong(bike, craft):
    """Reference: ModelError listing the valid inputs; ShapeError for lengths."""
    with pytest.raises(ModelError, match="inputs are f_xp, f_xm, f_yp, f_ym, f_zp, f_zm"):
        as_input(craft, {"f_x+": "1"})
    with pytest.raises(ShapeError, match="6 inputs"):
        as_input(craft, [1.0, 2.0])
    with pytest.raises(ShapeError, match="has 1 input, the input law gives 2"):
        as_input(bike, OpenLoop.constant([1.0, 2.0]))
    with pytest.raises(InputSpecError, match="mapping"):
        as_input(bike, "-0.5*y")


# ---------------------------------------------------------------------- symbolic_law
def _numeric(model, exprs):
    return sp.lambdify([TIME, *model.x], list(exprs), modules="numpy")


def test_symbolic_law_agrees_with_the_numeric_law(craft):
    """Reference: each law's own numeric evaluation at random times and states."""
    x0, u0 = craft.operating_point_values("hover")
    K = RNG.normal(size=(6, 6))
    laws = [
        Expression(craft, {"f_xp": "max(-x, 0) + 0.1*sin(t)", "f_zp": "m*g - zdot"}),
        LinearFeedback(u0, K, x0),
        OpenLoop.constant([1.0, 0.0, 2.0, 0.0, 9.81, 0.5]),
        Saturated.from_model(LinearFeedback(u0, K, x0), craft),
    ]
    for law in laws:
        fn = _numeric(craft, symbolic_law(craft, law))
        for _ in range(5):
            t, x = float(RNG.uniform(0, 3)), RNG.normal(size=6)
            got = np.array([np.broadcast_to(v, ()) for v in fn(t, *x)], dtype=float)
            np.testing.assert_allclose(got, law(t, x), rtol=1e-13, atol=1e-13)


def test_symbolic_law_refuses_laws_without_a_closed_form(bike):
    """Reference: the documented kinds (Python functions and samples have no closed form)."""
    for law in (OpenLoop(lambda t: 0.0, 1), Sampled([0.0], [0.0]),
                ClosedLoop(lambda t, x: [0.0], 1)):  # fmt: skip
        with pytest.raises(NoClosedFormError, match="no closed form"):
            symbolic_law(bike, law)
    saturated = Saturated.from_model(Expression(bike, {"delta": "-y"}), bike)
    with pytest.raises(NoClosedFormError, match="saturated"):
        symbolic_law(bike, saturated, allow_saturation=False)
    free = Saturated(Expression(bike, {"delta": "-y"}), [-np.inf], [np.inf])
    assert symbolic_law(bike, free, allow_saturation=False) == (-sp.Symbol("y"),)


def test_symbolic_law_checks_the_parameters_an_expression_used(bike):
    """Reference: L = 1 (default) in the law against L = 2 in the simulation."""
    law = Expression(bike, {"delta": "-y/L"})
    assert symbolic_law(bike, law) == (-sp.Symbol("y") / 1.0,)
    with pytest.raises(ModelError, match=r"L=1.0 \(not 2.0\)"):
        symbolic_law(bike, law, {"L": 2.0})
    unused = Expression(bike, {"delta": "-y"})
    assert symbolic_law(bike, unused, {"L": 2.0}) == (-sp.Symbol("y"),)
