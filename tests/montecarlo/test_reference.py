"""symdyn.montecarlo.reference: a nominal quantity as a polynomial of another, as law text.
References: the polynomial a fit must recover (closed form), and NumPy's Chebyshev series."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from symdyn.errors import ShapeError
from symdyn.model.expressions import parse_expression
from symdyn.montecarlo.reference import fit_reference, scaled_variable_text


def _evaluate(text: str, lower: float, upper: float, x: np.ndarray) -> np.ndarray:
    """The text read as a law reads it: z defined from the symbol V, then the profile."""
    V = sp.Symbol("V")
    z = parse_expression(scaled_variable_text("V", lower, upper), {"V": V})
    profile = parse_expression(text, {"z": z})
    return sp.lambdify(V, profile)(x)


def test_a_polynomial_is_recovered_and_its_text_reads_back():
    """y = 3 + 0.002 x - 4e-7 x^2 + 1e-11 x^3 over 400..5400: a degree-3 fit is the
    polynomial itself; the residual and the text's values are rounding (1e-9 of |y| ~ 10)."""
    x = np.linspace(400.0, 5400.0, 300)
    y = 3 + 0.002 * x - 4e-7 * x**2 + 1e-11 * x**3
    text, residual = fit_reference(x, y, lower=400.0, upper=5400.0, degree=3)
    assert residual < 1e-9
    assert np.max(np.abs(_evaluate(text, 400.0, 5400.0, x) - y)) < 1e-9


def test_points_outside_the_range_are_left_out_and_the_text_is_clipped_there():
    x = np.linspace(0.0, 10.0, 101)
    y = np.where(x <= 5.0, x**2, 1e6)  # a jump outside the range fitted
    text, residual = fit_reference(x, y, lower=0.0, upper=5.0, degree=2)
    assert residual < 1e-9
    assert _evaluate(text, 0.0, 5.0, np.array([7.0]))[0] == pytest.approx(25.0, rel=1e-12)


def test_the_fit_is_numpys_chebyshev_least_squares():
    rng = np.random.default_rng(5)
    x = np.sort(rng.uniform(-2.0, 3.0, 200))
    y = np.sin(x) + 0.01 * rng.standard_normal(200)
    text, residual = fit_reference(x, y, lower=-2.0, upper=3.0, degree=6)
    z = (2 * x - 1.0) / 5.0
    expected = np.polynomial.chebyshev.Chebyshev.fit(z, y, 6, domain=[-1, 1])(z)
    # the power-basis text and the Chebyshev series differ by rounding of degree-6 sums
    assert np.max(np.abs(_evaluate(text, -2.0, 3.0, x) - expected)) < 1e-12
    assert residual == pytest.approx(np.max(np.abs(expected - y)), rel=1e-9)


@pytest.mark.parametrize("args, error, match", [
    (([0.0, 1.0], [1.0]), ShapeError, "one length"),
    (([0.0, np.nan], [1.0, 2.0]), ShapeError, "finite"),
    (([0.0, 1.0, 2.0], [1.0, 2.0, 3.0]), ValueError, "at least 3"),
])  # fmt: skip
def test_bad_data_is_refused(args, error, match):
    with pytest.raises(error, match=match):
        fit_reference(*args, lower=0.0, upper=1.5, degree=2)


def test_bad_ranges_and_degrees_are_refused():
    with pytest.raises(ValueError, match="upper > lower"):
        fit_reference([0.0, 1.0], [0.0, 1.0], lower=1.0, upper=1.0, degree=1)
    with pytest.raises(ValueError, match="degree must be 0..20"):
        fit_reference([0.0, 1.0], [0.0, 1.0], lower=0.0, upper=1.0, degree=21)
