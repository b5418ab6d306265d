"""Rich display of linear results: ``Linearization`` and ``Discretization`` in Jupyter.

Reference: the HTML is read back with the standard library's XML parser (which also proves it
well formed) and compared entry by entry with the result's own matrices written with C's
``%.6g``; the LaTeX of a symbolic result with its ``to_latex()``; the closed form of the
double integrator's ZOH (``Ad = [[1, dt], [0, 1]]``, ``Bd = [dt^2/2, dt]``); and IPython's own
display formatter says which forms a notebook receives.
"""

from __future__ import annotations

import html
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sympy as sp

from symdyn import (
    discretize,
    discretize_linearization,
    discretize_symbolic,
    linearize,
    linearize_symbolic,
    load_model,
)
from symdyn.linear.display import discretization_html, discretization_repr, linearization_html


def tables(page: str) -> dict[str, list[list[str]]]:
    """Caption -> rows (header first) of every captioned table, as text."""
    root = ET.fromstring(f"<root>{page}</root>")
    out = {}
    for table in root.iter("table"):
        rows = table.findall("thead/tr") + table.findall("tbody/tr")
        out[table.find("caption").text] = [["".join(c.itertext()) for c in tr] for tr in rows]
    return out


def g6(value: float) -> str:
    return "0" if value == 0 else "%.6g" % value  # noqa: UP031 - C's %g is the reference


def assert_matrix(rows: list[list[str]], matrix, row_names, col_names) -> None:
    """A table shows ``matrix`` with its rows and columns named."""
    assert rows[0] == ["", *col_names]
    assert [r[0] for r in rows[1:]] == list(row_names)
    values = np.asarray(matrix, dtype=float).reshape(len(row_names), len(col_names))
    assert [r[1:] for r in rows[1:]] == [[g6(v) for v in row] for row in values]


@pytest.fixture(scope="module")
def quadrotor():
    return load_model("quadrotor")


def test_linearization_tables_are_named_and_exact_to_six_digits(quadrotor) -> None:
    lin = linearize(quadrotor, "hover")
    found = tables(lin._repr_html_())
    x, u = quadrotor.state_names, quadrotor.input_names
    assert_matrix(found["A = df/dx"], lin.A, x, x)
    assert_matrix(found["B = df/du"], lin.B, x, u)
    assert_matrix(found["states"], lin.x0, x, ["x0"])  # f0 = 0 exactly: no f0 column
    assert_matrix(found["inputs"], lin.u0, u, ["u0"])
    assert found["A = df/dx"][4][8] == "-9.81"  # vx' = -g theta
    text = "".join(ET.fromstring(lin._repr_html_()).itertext())
    assert "an equilibrium: f0 = 0" in text and "m = 1, g = 9.81, l = 0.2" in text
    assert "numeric" in text and "at t0 = 0" in text


def test_f0_at_rounding_level_is_shown_and_called_an_equilibrium(quadrotor) -> None:
    lin = linearize(quadrotor, "hover", params={"m": 1.234567891, "g": 9.80665})
    assert lin.is_equilibrium and np.any(lin.f0 != 0)  # vz' = g - 4 (m g / 4) / m, rounded
    found = tables(lin._repr_html_())
    assert_matrix(found["states"], np.column_stack([lin.x0, lin.f0]), quadrotor.state_names,
                  ["x0", "f0"])  # fmt: skip
    assert found["inputs"][1][1] == "3.02674"  # m g / 4 = 1.234567891 * 9.80665 / 4
    text = "".join(ET.fromstring(lin._repr_html_()).itertext())
    assert "an equilibrium: f0 = 0 to rounding" in text and "m = 1.23457" in text


def test_a_non_equilibrium_shows_f0() -> None:
    lin = linearize(load_model("bicycle"), "straight", warn=False)
    found = tables(lin._repr_html_())
    assert_matrix(found["states"], np.column_stack([lin.x0, lin.f0]), lin.state_names,
                  ["x0", "f0"])  # fmt: skip
    assert "not an equilibrium: f0 != 0" in "".join(ET.fromstring(lin._repr_html_()).itertext())


def test_a_symbolic_linearization_gives_its_latex() -> None:
    lin = linearize_symbolic(load_model("double_integrator"), "rest")
    page = lin._repr_html_()
    found = tables(page)
    assert found["B = df/du"] == [["", "u"], ["x", "0"], ["v", "1/m"]]
    latex = html.unescape(page[page.index("$$") : page.rindex("$$") + 2])
    assert latex == f"$${lin.to_latex()}$$"
    assert r"B = \begin{bmatrix}0\\\frac{1}{m}\end{bmatrix}" in latex
    text = "".join(ET.fromstring(page).itertext())
    assert "symbolic" in text and "parameters:" not in text


def test_a_symbolic_linearization_at_the_general_point() -> None:
    lin = linearize_symbolic(load_model("bicycle"))
    found = tables(lin._repr_html_())
    assert found["states"][0] == ["", "x0", "f0"]
    assert found["states"][1] == ["x", "x", "v*cos(theta)"]


def test_a_linearization_of_a_model_without_inputs_has_no_input_tables() -> None:
    from symdyn import Model, State

    x = sp.Symbol("x")
    lin = linearize(Model("decay", [State("x")], [], [], [-2 * x]), x={"x": 0.0})
    found = tables(linearization_html(lin))
    assert set(found) == {"states", "A = df/dx"}
    assert found["A = df/dx"] == [["", "x"], ["x", "-2"]]


def test_discretization_tables_are_named_after_the_linearization(quadrotor) -> None:
    lin = linearize(quadrotor, "hover")
    d = discretize_linearization(lin, 0.01)
    found = tables(d._repr_html_())
    x, u = quadrotor.state_names, quadrotor.input_names
    assert_matrix(found["Ad"], d.Ad, x, x)
    assert_matrix(found["Bd"], d.Bd, x, u)
    assert set(found) == {"Ad", "Bd"}
    root = ET.fromstring(d._repr_html_())
    assert root.get("class") == "symdyn symdyn-discretization"
    assert root.find("strong").text == "zoh discretisation of quadrotor"
    assert "numeric, dt = 0.01: x_{k+1} = Ad x_k + Bd u_k" in "".join(root.itertext())


def test_foh_and_offset_tables() -> None:
    lin = linearize(load_model("bicycle"), "straight", warn=False)
    d = discretize_linearization(lin, 0.5, "foh")
    found = tables(d._repr_html_())
    x, u = lin.state_names, lin.input_names
    assert_matrix(found["Bd1 (foh: xi = x - Bd1 u)"], d.Bd1, x, u)
    assert_matrix(found["offset"], d.offset, x, ["offset"])
    assert found["offset"][1] == ["x", "0.5"]  # x advances by v dt = 1 * 0.5


def test_an_unnamed_discretization_uses_x1_u1() -> None:
    d = discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1)
    assert (d.state_names, d.input_names) == (("x1", "x2"), ("u1",))
    found = tables(discretization_html(d))
    assert found["Bd"] == [["", "u1"], ["x1", "0.005"], ["x2", "0.1"]]  # dt^2/2, dt
    assert found["Ad"] == [["", "x1", "x2"], ["x1", "1", "0.1"], ["x2", "0", "1"]]
    assert "not named" in "".join(ET.fromstring(d._repr_html_()).itertext())


def test_a_symbolic_discretization_gives_its_latex() -> None:
    dt, m = sp.symbols("dt m", positive=True)
    lin = linearize_symbolic(load_model("double_integrator"), "rest")
    d = discretize_linearization(lin, dt)
    page = d._repr_html_()
    found = tables(page)
    assert found["Ad"] == [["", "x", "v"], ["x", "1", "dt"], ["v", "0", "1"]]
    assert found["Bd"] == [["", "u"], ["x", "dt**2/(2*m)"], ["v", "dt/m"]]
    latex = html.unescape(page[page.index("$$") : page.rindex("$$") + 2])
    assert latex == f"$${d.to_latex()}$$"
    assert "symbolic, dt = dt" in "".join(ET.fromstring(page).itertext())


def test_repr_is_short_with_shapes_method_step_and_names(quadrotor) -> None:
    d = discretize([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], 0.1)
    assert repr(d) == "Discretization('zoh', dt=0.1: Ad 2x2, Bd 2x1)"
    lin = linearize(quadrotor, "hover")
    named = repr(discretize_linearization(lin, 0.02, "tustin"))
    assert named.startswith("Discretization('tustin', dt=0.02: Ad 12x12, Bd 12x4, model ")
    assert f"states {list(lin.state_names)}, inputs {list(lin.input_names)})" in named
    assert "array" not in named and "\n" not in named
    moving = linearize(load_model("bicycle"), "straight", warn=False)
    foh = repr(discretize_linearization(moving, 0.5, "foh"))
    assert "Bd1 3x1, offset 3, model 'bicycle'" in foh


def test_repr_of_a_symbolic_discretization() -> None:
    dt, m = sp.symbols("dt m", positive=True)
    d = discretize_symbolic(sp.Matrix([[0, 1], [0, 0]]), sp.Matrix([0, 1 / m]), dt, "foh")
    assert (
        discretization_repr(d) == "Discretization('foh', dt=dt, symbolic: Ad 2x2, Bd 2x1, Bd1 2x1)"
    )
    numeric = d.evaluate({"dt": 0.5, "m": 2.0})
    assert repr(numeric) == "Discretization('foh', dt=0.5: Ad 2x2, Bd 2x1, Bd1 2x1)"


def test_ipython_shows_the_html() -> None:
    formatter = pytest.importorskip("IPython.core.formatters")
    lin = linearize(load_model("double_integrator"), "rest")
    d = discretize_linearization(lin, 0.1)
    for obj, html_of in ((lin, linearization_html), (d, discretization_html)):
        data, _ = formatter.DisplayFormatter().format(obj)
        assert data["text/html"] == html_of(obj)
    assert formatter.DisplayFormatter().format(d)[0]["text/plain"] == repr(d)
