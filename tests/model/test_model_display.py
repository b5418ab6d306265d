"""A model's rich display in Jupyter: ``Model._repr_html_`` and ``Model._repr_latex_``.

Reference: the HTML is read back with the standard library's XML parser (which also proves it
well formed) and compared with the model's own declarations; numbers with C's ``%.6g``; the
equations with ``sympy.latex`` of each ``f_i``; and IPython's own display formatter says which
forms a notebook receives.
"""

from __future__ import annotations

import html
import xml.etree.ElementTree as ET

import pytest
import sympy as sp

from symdyn import Input, Model, OperatingPoint, Parameter, State, list_models, load_model
from symdyn.model.display import latex_unit, model_html, model_latex

BUILTIN = [info.name for info in list_models()]
NASTY = "<script>alert('x & y')</script>"


def tables(page: str) -> dict[str, list[list[str]]]:
    """Caption -> rows (header first) of every captioned table, as text."""
    root = ET.fromstring(f"<root>{page}</root>")
    out = {}
    for table in root.iter("table"):
        caption = table.find("caption")
        if caption is not None:
            rows = table.findall("thead/tr") + table.findall("tbody/tr")
            out[caption.text] = [["".join(c.itertext()) for c in tr] for tr in rows]
    return out


def text_of(page: str) -> str:
    return "".join(ET.fromstring(f"<root>{page}</root>").itertext())


def _odd_model() -> Model:
    """Units, descriptions and conventions with HTML's and LaTeX's special characters."""
    x, v, u, k, m = sp.symbols("x v u k m")
    return Model(
        "odd", [State("x", "m<1>", NASTY), State("v", "m/s & more", "speed \"v\"")],
        [Input("u", "N_0", "force <u>", lower=-k, upper=2.0)],
        [Parameter("k", 2.5e-7, "100%", "gain & co"),
         Parameter("m", 1 / 3, "kg", "mass", positive=True)],
        [v, (u - k * x) / m], description="a <b>bold</b> model & more",
        conventions="x > 0 <east>", operating_points=[
            OperatingPoint("rest", {"x": 0, "v": 0}, {"u": 0}, "at rest <here>"),
            OperatingPoint("pushed", {"x": 1 / m, "v": 0}, {"u": k / m}),
        ],
    )  # fmt: skip


@pytest.mark.parametrize("name", BUILTIN)
def test_html_tables_list_every_quantity_with_its_unit(name: str) -> None:
    model = load_model(name)
    found = tables(model._repr_html_())
    assert found["States"][0] == ["name", "unit", "description"]
    assert found["States"][1:] == [[s.name, s.unit, s.description] for s in model.states]
    if model.inputs:
        assert [r[:2] for r in found["Inputs"][1:]] == [[i.name, i.unit] for i in model.inputs]
    assert [[r[0], r[1], r[2]] for r in found.get("Parameters", [[]])[1:]] == [
        [p.name, "%.6g" % p.default, p.unit]  # noqa: UP031 - C's %g is the reference
        for p in model.params
    ]


@pytest.mark.parametrize("name", BUILTIN)
def test_operating_points_are_columns_by_name_at_the_defaults(name: str) -> None:
    model = load_model(name)
    found = tables(model._repr_html_())
    if not model.operating_points:
        assert "Operating points: none" in text_of(model._repr_html_())
        return
    rows = found["Operating points (at the default parameters)"]
    assert rows[0] == ["", *(op.name for op in model.operating_points)]
    assert [r[0] for r in rows[1:]] == [*model.state_names, *model.input_names]
    for j, op in enumerate(model.operating_points, start=1):
        x0, u0 = model.operating_point_values(op.name)
        for row, value in zip(rows[1:], [*x0, *u0]):
            number = row[j].rpartition(" = ")[2]  # "g*m/4 = 2.4525" or "2.4525"
            assert number == ("0" if value == 0 else "%.6g" % value)  # noqa: UP031


@pytest.mark.parametrize("name", BUILTIN)
def test_html_equations_are_sympys_latex_of_each_f(name: str) -> None:
    model = load_model(name)
    shown = text_of(model._repr_html_())
    names = model.latex_names
    for sym, expr in zip(model.x, model.f):
        assert f"&= {sp.latex(expr, symbol_names=names)}" in shown, sym
    assert "$$\\begin{aligned}" in shown and "\\end{aligned}$$" in shown


def test_special_characters_are_escaped_and_read_back() -> None:
    model = _odd_model()
    page = model._repr_html_()
    assert "<script>" not in page and "<b>bold" not in page and "<east>" not in page
    found = tables(page)
    assert found["States"][1] == ["x", "m<1>", NASTY]
    assert found["States"][2] == ["v", "m/s & more", 'speed "v"']
    assert found["Inputs"][1] == ["u", "N_0", "-k", "2", "force <u>"]
    assert found["Parameters"][1:] == [
        ["k", "2.5e-07", "100%", "", "gain & co"],
        ["m", "0.333333", "kg", "> 0", "mass"],
    ]
    text = text_of(page)
    assert "a <b>bold</b> model & more" in text and "x > 0 <east>" in text
    assert "at rest <here>" in text


def test_bounds_are_numbers_or_expressions() -> None:
    rows = tables(load_model("mars_entry")._repr_html_())["Inputs"]
    assert rows[1][:4] == ["sigma", "rad", "-pi", "pi"]
    rows = tables(load_model("quadrotor")._repr_html_())["Inputs"]
    assert [r[2:4] for r in rows[1:]] == [["0", "∞"]] * 4
    rows = tables(load_model("bicycle")._repr_html_())["Inputs"]
    assert rows[1][2:4] == ["-pi/2", "pi/2"]
    x = sp.Symbol("x")
    free = Model("free", [State("x")], [Input("u")], [], [sp.Symbol("u") - x])
    assert tables(free._repr_html_())["Inputs"][1][2:4] == ["-∞", "∞"]


def test_expressions_at_operating_points_show_with_their_values() -> None:
    rows = tables(_odd_model()._repr_html_())["Operating points (at the default parameters)"]
    assert rows == [["", "rest", "pushed"], ["x", "0", "1/m = 3"], ["v", "0", "0"],
                    ["u", "0", "k/m = 7.5e-07"]]  # fmt: skip


def test_a_point_without_a_value_at_the_defaults_still_shows() -> None:
    x, u, m = sp.symbols("x u m")
    point = OperatingPoint("p", {"x": 0}, {"u": 1 / (m - 1)})
    model = Model("a", [State("x")], [Input("u")], [Parameter("m", 1.0)], [u - x],
                  operating_points=[point])  # fmt: skip
    rows = tables(model._repr_html_())["Operating points (at the default parameters)"]
    assert rows[1:] == [["x", "0"], ["u", "1/(m - 1)"]]


def test_events_and_constraints_are_listed() -> None:
    model = load_model("mars_entry")
    found = tables(model._repr_html_())
    assert found["Events"][1] == [
        "deploy",
        "h - h_deploy falls through 0",
        "True",
        model.event("deploy").description,
    ]
    assert found["Parameter constraints"][1:] == [[str(c)] for c in model.constraints]


def test_a_model_without_inputs_or_parameters() -> None:
    x = sp.Symbol("x")
    page = Model("decay", [State("x", "1")], [], [], [-x])._repr_html_()
    text = text_of(page)
    assert "Inputs: none" in text and "Parameters: none" in text
    assert "Operating points: none" in text
    assert tables(page)["States"] == [["name", "unit", "description"], ["x", "1", ""]]


def test_the_title_and_description() -> None:
    root = ET.fromstring(load_model("quadrotor")._repr_html_())
    assert root.get("class") == "symdyn symdyn-model"
    assert root.find("strong").text == "Model quadrotor"
    assert root.find("p").text == load_model("quadrotor").description
    assert root.find("details/summary").text == "Conventions"


@pytest.mark.parametrize("name", BUILTIN)
def test_latex_has_the_equations_units_and_defaults(name: str) -> None:
    model = load_model(name)
    latex = model._repr_latex_()
    assert latex.startswith("$$\\begin{aligned}\n") and latex.endswith("\n\\end{aligned}$$")
    names = model.latex_names
    for expr in model.f:
        assert sp.latex(expr, symbol_names=names) in latex
    for decl in (*model.states, *model.inputs, *model.params):
        symbol = names.get(decl.symbol) or sp.latex(decl.symbol)
        assert symbol in latex
        if decl.unit:
            assert f"[{latex_unit(decl.unit)}]" in latex
    assert latex.count("\\begin{") == latex.count("\\end{")


def test_latex_of_the_double_integrator() -> None:
    assert model_latex(load_model("double_integrator")) == (
        "$$\\begin{aligned}\n"
        "&\\textbf{Model}\\ \\mathrm{double\\_integrator} \\\\\n"
        "\\dot{x} &= v \\\\\n"
        "\\dot{v} &= \\frac{u}{m} \\\\\n"
        "&\\text{states:}\\ x\\ [\\mathrm{m}],\\ v\\ [\\mathrm{m/s}] \\\\\n"
        "&\\text{inputs:}\\ u\\ [\\mathrm{N}] \\\\\n"
        "&\\text{parameters:}\\ m = 1\\ [\\mathrm{kg}]\n"
        "\\end{aligned}$$"
    )


def test_latex_numbers_and_long_lists_wrap() -> None:
    latex = _odd_model()._repr_latex_()
    assert r"k = 2.5 \cdot 10^{-7}\ [\mathrm{100\%}]" in latex
    assert r"m = 0.333333\ [\mathrm{kg}]" in latex
    assert r"x\ [\mathrm{m<1>}]" in latex  # < and > are ordinary in math mode
    quad = load_model("quadrotor")._repr_latex_()
    assert quad.count(r"&\text{states:}") == 1 and quad.count(r"&\text{}\ ") == 2  # 6 a row


@pytest.mark.parametrize(
    ("unit", "expected"),
    [
        ("m", r"\mathrm{m}"),
        ("m/s^2", r"\mathrm{m/s^{2}}"),
        ("1/s^-1", r"\mathrm{1/s^{-1}}"),
        ("kg  m^2", r"\mathrm{kg\,m^{2}}"),
        ("N_0 & 5% #1 $", r"\mathrm{N\_0\,\&\,5\%\,\#1\,\$}"),
        ("{a}~b\\", r"\mathrm{\{a\}{\sim}b{\backslash}}"),
        ("x^", r"\mathrm{x{\wedge}}"),
        ("", ""),
        ("  ", ""),
    ],
)
def test_latex_unit(unit: str, expected: str) -> None:
    assert latex_unit(unit) == expected


def test_ipython_shows_html_and_latex() -> None:
    formatter = pytest.importorskip("IPython.core.formatters")
    model = load_model("double_integrator")
    data, _ = formatter.DisplayFormatter().format(model)
    assert data["text/html"] == model_html(model)
    assert data["text/latex"] == model_latex(model)
    assert data["text/plain"] == repr(model)


def test_html_is_deterministic_and_escapes_the_latex_ampersands() -> None:
    model = load_model("bicycle")
    page = model._repr_html_()
    assert page == model_html(load_model("bicycle"))
    equations = page[page.index("$$") : page.rindex("$$") + 2]
    assert "&amp;=" in equations and html.unescape(equations).count("&=") == model.n_states
