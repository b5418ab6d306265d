"""A campaign read back is a table by column: subscript, keys, len, a pandas DataFrame; and a
campaign summary shows itself in Jupyter as HTML with units.

References: the chunk files read with numpy.load (the storage format is unchanged), the
manifest's columns and units, and :mod:`html.parser` for what a browser would show.
"""

from __future__ import annotations

import sys
from html.parser import HTMLParser

import numpy as np
import pyarrow.parquet as pq
import pytest

from symdyn.montecarlo import load_campaign, run_campaign
from symdyn.montecarlo.propagate import STATUS
from symdyn.montecarlo.report import campaign_summary
from symdyn.montecarlo.stats import summarize
from symdyn.montecarlo.storage import chunk_files

N, CHUNK = 12, 5  # three chunks, the last one short


@pytest.fixture(scope="module")
def campaign(decay, decay_fast_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("data") / "c"
    run_campaign(decay, decay_fast_spec, N, out, chunk=CHUNK, backend="numpy", progress=False)
    return out


@pytest.fixture(scope="module")
def data(campaign):
    return load_campaign(campaign)


def test_columns_by_subscript_are_those_of_the_chunk_files(campaign, data):
    names = [c["name"] for c in data.manifest["columns"]]
    assert data.keys() == names and list(data) == names
    assert "x0.x" in data and "nonsense" not in data
    for name in names:
        files = chunk_files(campaign).values()  # read by pyarrow itself, not by symdyn
        stacked = np.concatenate([pq.read_table(f).column(name).to_numpy() for f in files])
        np.testing.assert_array_equal(data[name], stacked, strict=True)
        assert data[name] is data.columns[name]
    assert len(data) == N
    np.testing.assert_array_equal(data["index"], np.arange(N))


def test_an_unknown_column_is_a_key_error_listing_the_columns(data):
    with pytest.raises(KeyError, match=r"no column 'h'; columns are index, status, t_end"):
        data["h"]


def test_to_dataframe_equals_the_columns_with_units_in_attrs(data):
    pd = pytest.importorskip("pandas")
    df = data.to_dataframe()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == data.keys()
    assert df.index.name == "sample" and len(df) == len(data)
    np.testing.assert_array_equal(df.index.to_numpy(), data["index"])
    for name in data:
        assert df[name].dtype == data[name].dtype
        np.testing.assert_array_equal(df[name].to_numpy(), data[name], strict=True)
    assert df.attrs["units"] == {c["name"]: c.get("unit", "") for c in data.manifest["columns"]}
    assert df.attrs["units"]["t_end"] == "s"
    assert (
        df.attrs["status_names"] == dict(STATUS) == data.status_names
        and df.attrs["complete"] is True
    )
    assert df.attrs["model"] == "decay"
    df.iloc[0, df.columns.get_loc("t_end")] = -1.0  # the frame owns its data
    assert data["t_end"][0] != -1.0


def test_to_dataframe_without_pandas_says_what_to_install(data, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"pip install 'symdyn\[data\]'"):
        data.to_dataframe()


# ---------------------------------------------------------------------- Jupyter
class _Text(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.cells: list[str] = []

    def handle_data(self, data: str) -> None:
        self.cells.append(data)


def shown(markup: str) -> list[str]:
    parser = _Text()
    parser.feed(markup)
    return parser.cells


def test_a_campaign_summary_shows_statistics_with_units_as_html(data):
    summary = campaign_summary(data)
    text = shown(summary._repr_html_())
    for name, unit in zip(summary.names, summary.units):
        row = text.index(name)
        assert text[row + 1] == (unit or "-")
        assert text[row + 2] == f"{summary.mean[summary.names.index(name)]:.6g}"
    for _, status, count in summary.statuses:
        assert status in text
    assert f"{N} samples" in text


def test_summary_html_escapes_names_and_units_and_shows_the_footprint():
    rng = np.random.default_rng(2)
    columns = {"<a>": rng.normal(size=50), "b&c": rng.normal(size=50)}
    summary = summarize(columns, np.zeros(50, np.int8), {0: "ok"},
                        units={"<a>": "m<s>", "b&c": "m"}, footprint=("<a>", "b&c"))  # fmt: skip
    markup = summary._repr_html_()
    assert "<a>" not in markup and "m<s>" not in markup and "b&c" not in markup
    text = shown(markup)
    assert "<a>" in text and "m<s>" in text and "b&c" in text
    assert "footprint (<a>, b&c)" in text and "+-<a> [m<s>]" in text
    assert f"{100 * summary.footprint[0].probability:.2f}%" in text
