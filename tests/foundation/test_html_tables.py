"""HTML tables for rich display: escaping, number format, labelled matrices.

Reference: the tables are read back with the standard library's XML parser
(:mod:`xml.etree.ElementTree`, which also proves them well formed), and numbers are compared
with closed forms (``1/3`` to 6 significant digits is ``0.333333``) and with C's ``%g``.
"""

from __future__ import annotations

import math
import random
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sympy as sp

from symdyn.html_tables import (
    Html,
    format_number,
    html_block,
    html_cell,
    html_matrix,
    html_table,
)

NASTY = "<b>&\"'</b> m/s^2"


def parse(html: str) -> ET.Element:
    """The fragment as an XML tree (raises if it is not well formed)."""
    return ET.fromstring(f"<root>{html}</root>")


def table_of(html: str) -> tuple[str | None, list[str], list[list[str]]]:
    """``(caption, header cells, body rows)`` of the one table in ``html``, as text."""
    table = parse(html).find("table")
    assert table is not None
    caption = table.find("caption")

    def texts(row: ET.Element) -> list[str]:
        return ["".join(cell.itertext()) for cell in row]

    header = texts(table.find("thead/tr"))
    rows = [texts(tr) for tr in table.findall("tbody/tr")]
    return (None if caption is None else caption.text), header, rows


@pytest.mark.parametrize(
    ("value", "digits", "expected"),
    [
        (1 / 3, 6, "0.333333"),
        (2 / 3, 3, "0.667"),
        (0.0, 6, "0"),
        (-0.0, 6, "0"),
        (123456789.0, 6, "1.23457e+08"),
        (2.5e-7, 6, "2.5e-07"),
        (-9.81, 6, "-9.81"),
        (math.pi, 1, "3"),
        (math.nan, 6, "nan"),
        (math.inf, 6, "inf"),
        (-math.inf, 6, "-inf"),
        (3, 6, "3"),
    ],
)
def test_format_number_closed_forms(value: float, digits: int, expected: str) -> None:
    assert format_number(value, digits) == expected


def test_format_number_is_cs_g_and_within_half_a_unit_of_the_last_digit() -> None:
    rng = random.Random(15)
    for _ in range(500):
        value = rng.uniform(-1, 1) * 10.0 ** rng.randint(-12, 12)
        text = format_number(value)
        assert text == "%.6g" % value  # noqa: UP031 - C's %g is the reference
        assert abs(float(text) - value) <= 5e-6 * abs(value)


def test_format_number_refuses_no_digits() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        format_number(1.0, 0)


def test_cells_escape_text_and_pass_html() -> None:
    assert html_cell(NASTY) == "&lt;b&gt;&amp;&quot;&#x27;&lt;/b&gt; m/s^2"
    assert html_cell(Html("<i>x</i>")) == "<i>x</i>"
    assert html_cell(None) == ""
    assert html_cell(True) == "True" and html_cell(np.bool_(False)) == "False"
    assert html_cell(np.int64(7)) == "7" and html_cell(10**20) == str(10**20)
    assert html_cell(np.float32(0.5)) == "0.5"
    assert html_cell(sp.Rational(1, 3)) == "0.333333"
    assert html_cell(sp.pi, digits=3) == "3.14"
    assert html_cell(sp.Symbol("x") / 2) == "x/2"
    assert html_cell(sp.Symbol("a") > 1) == "a &gt; 1"


def test_table_reads_back_with_its_caption_and_escaped_text() -> None:
    html = html_table(["name", "unit", "value"], [["h", NASTY, 1 / 3], ["v", "m/s", None]],
                      caption="States <n>")  # fmt: skip
    caption, header, rows = table_of(html)
    assert caption == "States <n>"
    assert header == ["name", "unit", "value"]
    assert rows == [["h", NASTY, "0.333333"], ["v", "m/s", ""]]
    assert "<b>" not in html


def test_table_with_no_rows_and_digits() -> None:
    assert table_of(html_table(["a"], []))[1:] == (["a"], [])
    assert table_of(html_table(["a"], [[2 / 3]], digits=2))[2] == [["0.67"]]


def test_a_ragged_table_is_refused() -> None:
    with pytest.raises(ValueError, match="row 1 has 1 cells, expected 2"):
        html_table(["a", "b"], [["1", "2"], ["3"]])


def test_matrix_rows_and_columns_are_labelled() -> None:
    A = np.array([[0.0, 1.0, -2e-9], [1 / 3, -0.0, 1e6]])
    html = html_matrix(A, ["x", "v<"], ["a", "b", "c&"], caption="A")
    caption, header, rows = table_of(html)
    assert caption == "A"
    assert header == ["", "a", "b", "c&"]
    assert rows == [["x", "0", "1", "-2e-09"], ["v<", "0.333333", "0", "1e+06"]]
    table = parse(html).find("table")
    assert [th.text for th in table.findall("tbody/tr/th")] == ["x", "v<"]  # labels are <th>


def test_matrix_digits_vector_and_symbolic() -> None:
    assert table_of(html_matrix([[1 / 7]], ["r"], ["c"], digits=3))[2] == [["r", "0.143"]]
    assert table_of(html_matrix([1.0, 2.0], ["a", "b"], ["x0"]))[2] == [["a", "1"], ["b", "2"]]
    m = sp.Symbol("m")
    rows = table_of(html_matrix(sp.Matrix([[0, 1 / m], [sp.Rational(1, 2), 1]]), "ab", "cd"))[2]
    assert rows == [["a", "0", "1/m"], ["b", "0.5", "1"]]
    mixed = table_of(html_matrix([["g*m/4 = 2.45", 0.5]], ["T"], ["p", "q"]))[2]
    assert mixed == [["T", "g*m/4 = 2.45", "0.5"]]


def test_an_empty_matrix_keeps_its_labels() -> None:
    _, header, rows = table_of(html_matrix(np.zeros((2, 0)), ["x", "v"], []))
    assert header == [""] and rows == [["x"], ["v"]]


@pytest.mark.parametrize(
    ("matrix", "rows", "cols"),
    [(np.eye(2), ["x"], ["x", "v"]), (np.eye(2), ["x", "v"], ["x"]), ([1.0, 2.0], ["x", "v"], [])],
)
def test_labels_that_do_not_fit_are_refused(matrix, rows, cols) -> None:
    with pytest.raises(ValueError, match="row labels and"):
        html_matrix(matrix, rows, cols)


def test_a_three_dimensional_array_is_refused() -> None:
    with pytest.raises(ValueError, match=r"shape \(1, 1, 1\)"):
        html_matrix(np.zeros((1, 1, 1)), ["a"], ["b"])


def test_block_escapes_its_title_and_keeps_its_parts() -> None:
    html = html_block("Model <x> & y", [html_table(["a"], [["1"]]), "<p>z</p>"], kind="model")
    root = parse(html)
    div = root.find("div")
    assert div.get("class") == "symdyn symdyn-model"
    assert div.find("strong").text == "Model <x> & y"
    assert div.find("table") is not None and div.find("p").text == "z"
    assert parse(html_block("t", [])).find("div").get("class") == "symdyn"
