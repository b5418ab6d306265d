"""The plot in a trajectory's Jupyter display: an inline PNG after the summary tables.

References: the HTML parsed as XML (:mod:`xml.etree.ElementTree`: the markup stays valid),
the PNG file format (its signature and the IHDR chunk's size: the figure's inches times
:data:`PLOT_DPI`), the same drawing of a batch cut to its first :data:`MAX_RUNS` runs, and a
fresh interpreter for what the display must not touch (pyplot).
"""

from __future__ import annotations

import base64
import struct
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from symdyn.simulation.trajectory import Trajectory
from symdyn.simulation.trajectory_display import MAX_RUNS, PLOT_DPI, trajectory_png

pytest.importorskip("matplotlib")

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DATA_URI = "data:image/png;base64,"
K1 = 9


def make(batch: int | None = None, **changes) -> Trajectory:
    """Two states in m, one in rad, one input in rad: three panels (m, rad for both)."""
    rng = np.random.default_rng(15)
    lead = (K1,) if batch is None else (K1, batch)
    fields = dict(
        t=np.linspace(0.0, 0.8, K1), x=rng.normal(size=(*lead, 3)), u=rng.normal(size=(*lead, 1)),
        state_names=("x", "y", "theta"), input_names=("delta",), state_units=("m", "m", "rad"),
        input_units=("rad",), model="bicycle", method="rk4", dt=0.1,
        saturated=np.zeros((*lead, 1), bool), n_evals=32,
    )  # fmt: skip
    fields.update(changes)
    return Trajectory(**fields)


def png_size(png: bytes) -> tuple[int, int]:
    """(width, height) in pixels from the PNG's IHDR chunk, the first after the signature."""
    assert png[:8] == PNG_SIGNATURE and png[12:16] == b"IHDR"
    return struct.unpack(">II", png[16:24])


def images(markup: str) -> list[ET.Element]:
    return list(ET.fromstring(markup).iter("img"))


def test_html_ends_with_an_inline_png_after_the_tables():
    markup = make()._repr_html_()
    root = ET.fromstring(markup)  # valid XML, the img tag closed
    (img,) = images(markup)
    src = img.attrib["src"]
    assert src.startswith(DATA_URI)
    png = base64.b64decode(src[len(DATA_URI) :], validate=True)
    assert png[:8] == PNG_SIGNATURE
    assert "bicycle" in img.attrib["alt"]
    children = list(root)
    tables = [i for i, child in enumerate(children) if child.tag == "table"]
    (holder,) = [i for i, child in enumerate(children) if child.find("img") is not None]
    assert holder > max(tables) and holder == len(children) - 1
    assert [child.findtext("caption") for child in children if child.tag == "table"][-1] == (
        "final state"
    )


def test_the_png_is_the_one_trajectory_png_draws_at_plot_dpi():
    tr = make()
    (img,) = images(tr._repr_html_())
    png = base64.b64decode(img.attrib["src"][len(DATA_URI) :])
    assert png == trajectory_png(tr)
    width, height = png_size(png)
    # 6 inches wide; 0.6 inch plus 1.3 per panel, one panel per unit (m, rad)
    assert width == 6 * PLOT_DPI
    assert height == round((0.6 + 1.3 * 2) * PLOT_DPI)
    assert png_size(trajectory_png(tr, dpi=2 * PLOT_DPI)) == (2 * width, 2 * height)


def test_one_panel_per_unit_inputs_included():
    one_unit = make(state_units=("m", "m", "m"), input_units=("m",))
    three_units = make(input_units=("N",))
    assert png_size(trajectory_png(one_unit))[1] == round((0.6 + 1.3) * PLOT_DPI)
    assert png_size(trajectory_png(three_units))[1] == round((0.6 + 1.3 * 3) * PLOT_DPI)


def test_the_same_trajectory_gives_the_same_bytes():
    # no software or date metadata in the PNG: the display is a function of the values
    assert make()._repr_html_() == make()._repr_html_()
    assert b"Software" not in trajectory_png(make())
    assert trajectory_png(make()) != trajectory_png(make(x=np.ones((K1, 3))))


def test_a_batch_draws_its_first_max_runs_runs():
    big = make(batch=MAX_RUNS + 3)
    cut = make(batch=MAX_RUNS, x=big.x[:, :MAX_RUNS], u=big.u[:, :MAX_RUNS])
    assert trajectory_png(big) == trajectory_png(cut)
    assert trajectory_png(big) != trajectory_png(make(batch=MAX_RUNS, x=big.x[:, 1 : MAX_RUNS + 1],
                                                      u=big.u[:, 1 : MAX_RUNS + 1]))  # fmt: skip
    (img,) = images(big._repr_html_())
    assert f"the first {MAX_RUNS} runs" in img.attrib["alt"]


def test_non_finite_values_are_drawn_without_error():
    x = make().x.copy()
    x[3, 0], x[4, 1] = np.nan, np.inf
    assert trajectory_png(make(x=x))[:8] == PNG_SIGNATURE


def test_names_matplotlib_hides_from_legends_draw_without_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "No artists with labels found to put in legend"
        png = trajectory_png(make(state_names=("_x", "_y", "_theta"), input_names=("_d",)))
    assert png[:8] == PNG_SIGNATURE


def test_nothing_to_draw_gives_no_image():
    empty = make(x=np.zeros((K1, 0)), u=np.zeros((K1, 0)), state_names=(), input_names=(),
                 state_units=(), input_units=(), saturated=np.zeros((K1, 0), bool))  # fmt: skip
    assert trajectory_png(empty) is None
    assert images(empty._repr_html_()) == []


def test_without_matplotlib_the_summary_comes_alone(monkeypatch):
    tr = make()
    with_plot = ET.fromstring(tr._repr_html_())
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.setitem(sys.modules, name, None)  # every import of it raises ImportError
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert trajectory_png(tr) is None
    markup = tr._repr_html_()
    root = ET.fromstring(markup)
    assert images(markup) == [] and "data:image" not in markup
    # the same summary, less the plot's paragraph
    assert len(root) == len(with_plot) - 1
    assert [ET.tostring(c) for c in root] == [ET.tostring(c) for c in with_plot][:-1]


def test_the_display_leaves_pyplot_alone():
    # a fresh interpreter: whether pyplot (and with it a backend) gets imported is global
    code = (
        "import sys, numpy as np\n"
        "from symdyn.simulation.trajectory import Trajectory\n"
        "tr = Trajectory(np.array([0.0, 0.1]), np.array([[0.0], [0.1]]), np.ones((2, 1)),"
        " ('x',), ('u',), ('m',), ('m/s',), 'toy', 'euler', 0.1, np.zeros((2, 1), bool))\n"
        "assert 'data:image/png' in tr._repr_html_()\n"
        "print(sorted(m for m in sys.modules if m.startswith('matplotlib.pyplot')))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


def test_markdown_has_no_image():
    assert "data:image" not in make()._repr_markdown_()
