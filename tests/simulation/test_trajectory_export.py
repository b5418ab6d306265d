"""A trajectory in pandas, xarray, Parquet, netCDF and CSV with units, and in Jupyter.

References: the trajectory's own arrays (every value must come back bit for bit), and the
readers of the data stack, which symdyn does not control: ``xarray.open_dataset``,
``pandas.read_parquet``, ``pyarrow.parquet``, ``pandas.read_csv`` and :mod:`html.parser`.
"""

from __future__ import annotations

import html
import io
import os
import sys
from html.parser import HTMLParser

import numpy as np
import pytest
import sympy as sp

from symdyn import Input, Model, ModelError, SaturationWarning, State, load_model, simulate
from symdyn.simulation import trajectory_export
from symdyn.simulation.trajectory import Trajectory
from symdyn.simulation.trajectory_display import MAX_RUNS

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")
pytest.importorskip("pyarrow")

RNG = np.random.default_rng(15)
K1 = 7  # grid times
STATES, INPUTS = ("x", "y", "theta"), ("delta",)
UNITS = ("m", "m", "rad")


def make(batch: int | None = None, **changes) -> Trajectory:
    """A bicycle-like trajectory with awkward values: full-precision randoms, -0.0, tiny."""
    lead = (K1,) if batch is None else (K1, batch)
    x = RNG.normal(size=(*lead, 3))
    x[0, ..., 0] = -0.0
    x[1, ..., 1] = 5e-324  # the smallest subnormal survives every format
    fields = dict(
        t=np.linspace(0.0, 0.6, K1), x=x, u=RNG.normal(size=(*lead, 1)), state_names=STATES,
        input_names=INPUTS, state_units=UNITS, input_units=("rad",), model="bicycle",
        method="rk4", dt=0.1, saturated=np.zeros((*lead, 1), bool), n_evals=24,
        notes=("first note", "second: ünïcode"),
    )  # fmt: skip
    fields.update(changes)
    return Trajectory(**fields)


def bitwise(a, b) -> None:
    """Equal bit for bit (so -0.0 differs from 0.0), dtypes included."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape
    assert a.tobytes() == b.tobytes()


# ---------------------------------------------------------------------- pandas
def test_dataframe_of_a_single_run_is_indexed_by_t_with_units_in_attrs():
    tr = make()
    df = tr.to_dataframe()
    assert list(df.columns) == [*STATES, *INPUTS] and df.index.name == "t"
    bitwise(df.index.to_numpy(), tr.t)
    bitwise(df[list(STATES)].to_numpy(), tr.x)
    bitwise(df["delta"].to_numpy(), tr.u[:, 0])
    assert df.attrs["units"] == {"t": "s", "x": "m", "y": "m", "theta": "rad", "delta": "rad"}
    assert df.attrs["notes"] == list(tr.notes)
    assert (df.attrs["model"], df.attrs["method"], df.attrs["dt"]) == ("bicycle", "rk4", 0.1)


def test_dataframe_of_a_batch_has_a_run_t_multiindex_in_run_major_order():
    tr = make(batch=3)
    df = tr.to_dataframe()
    assert df.index.names == ["run", "t"] and len(df) == 3 * K1
    for r in range(3):
        run = df.loc[r]  # pandas' own selection of one run
        bitwise(run.index.to_numpy(), tr.t)
        bitwise(run[list(STATES)].to_numpy(), tr.x[:, r])
        bitwise(run["delta"].to_numpy(), tr.u[:, r, 0])
    # the same rows, in the same order, as the CSV file (long format)
    table = pd.read_csv(io.StringIO(tr.to_csv()))
    bitwise(table.iloc[:, 2:].to_numpy(), df.to_numpy())


def test_the_frame_owns_its_data():
    tr = make()
    df = tr.to_dataframe()
    df.iloc[0, 0] = 42.0
    assert tr.x[0, 0] != 42.0


def test_inputs_are_the_applied_ones_after_saturation():
    v, u = sp.symbols("v u")
    model = Model("thruster", [State("v", "m/s")], [Input("u", "N", lower=0, upper=2)], [], [u])
    with pytest.warns(SaturationWarning):
        tr = simulate(model, {"v": 0.0}, {"u": "3*cos(t)"}, t_final=1.0, dt=0.1)
    applied = np.clip(3 * np.cos(tr.t), 0, 2)  # the command, clipped to the bounds
    assert tr.saturated.any()
    bitwise(tr.to_dataframe()["u"].to_numpy(), applied)
    bitwise(tr.to_xarray()["u"].to_numpy(), applied)


@pytest.mark.parametrize("name", ["t", "run"])
def test_a_column_named_like_the_index_is_refused(name):
    with pytest.raises(ModelError, match=f"state '{name}' names the index"):
        make(state_names=(name, "y", "theta")).to_dataframe()


def test_a_state_and_an_input_with_one_name_are_refused():
    with pytest.raises(ModelError, match="'x' is both a state and an input"):
        make(input_names=("x",)).to_xarray()


# ---------------------------------------------------------------------- xarray
def test_dataset_of_a_single_run_has_time_units_and_descriptions():
    model = load_model("bicycle")
    tr = simulate(model, {"y": 1.0, "theta": 0.1}, {"delta": "0.1*sin(t)"}, t_final=1.0, dt=0.1)
    ds = tr.to_xarray(model)
    assert ds.sizes == {"time": tr.t.size} and list(ds.data_vars) == ["x", "y", "theta", "delta"]
    bitwise(ds["time"].to_numpy(), tr.t)
    assert ds["time"].attrs["units"] == "s"
    for j, state in enumerate(model.states):
        bitwise(ds[state.name].to_numpy(), tr.x[:, j])
        assert ds[state.name].attrs["units"] == state.unit
        assert ds[state.name].attrs["long_name"] == state.description
        assert ds[state.name].attrs["kind"] == "state"
    bitwise(ds["delta"].to_numpy(), tr.u[:, 0])
    assert ds["delta"].attrs["kind"] == "input"
    assert ds.attrs["model"] == "bicycle" and ds.attrs["method"] == tr.method
    assert ds.attrs["dt"] == 0.1 and ds.attrs["n_evals"] == tr.n_evals


def test_netcdf_keeps_the_models_descriptions(tmp_path):
    model = load_model("bicycle")
    tr = simulate(model, {"y": 1.0}, None, t_final=0.5, dt=0.1)
    with xr.open_dataset(tr.to_netcdf(tmp_path / "b.nc", model=model)) as back:
        assert [back[s.name].attrs["long_name"] for s in model.states] == [
            s.description for s in model.states
        ]


def test_dataset_without_a_model_names_the_variables_and_joins_the_notes():
    ds = make().to_xarray()
    assert ds["theta"].attrs == {"units": "rad", "long_name": "theta", "kind": "state"}
    assert ds.attrs["notes"] == "first note\nsecond: ünïcode"
    for value in ds.attrs.values():  # netCDF-safe types only
        assert type(value) in (str, int, float)


def test_dataset_of_a_batch_has_run_and_time_dims():
    tr = make(batch=4)
    ds = tr.to_xarray()
    assert ds["x"].dims == ("run", "time") and ds.sizes == {"run": 4, "time": K1}
    bitwise(ds["run"].to_numpy(), np.arange(4))
    for j, name in enumerate(STATES):
        bitwise(ds[name].to_numpy(), tr.x[:, :, j].T)
    # xarray's own selection agrees with the trajectory's run
    bitwise(ds["y"].isel(run=2).to_numpy(), tr.state("y")[:, 2])


# ---------------------------------------------------------------------- netCDF
@pytest.mark.parametrize("batch", [None, 3])
def test_netcdf_round_trip_is_bit_exact_with_units(tmp_path, batch):
    tr = make(batch=batch)
    path = tr.to_netcdf(tmp_path / "run.nc")
    assert path == tmp_path / "run.nc"
    with xr.open_dataset(path) as back:
        back.load()
    for j, name in enumerate(STATES):
        values = tr.x[..., j].T if batch else tr.x[..., j]
        bitwise(back[name].to_numpy(), values)
        assert back[name].attrs["units"] == UNITS[j]
    bitwise(back["time"].to_numpy(), tr.t)
    assert back["time"].attrs["units"] == "s"
    assert back.attrs["model"] == "bicycle" and back.attrs["notes"] == "\n".join(tr.notes)
    xr.testing.assert_identical(back.drop_encoding(), tr.to_xarray())


def test_netcdf_without_netcdf4_or_h5netcdf_is_netcdf3_through_scipy(tmp_path, monkeypatch):
    # as if neither were installed: modules that are nowhere to be found
    absent = (("no_such_netCDF4", "netcdf4"), ("no_such_h5netcdf", "h5netcdf"), ("scipy", "scipy"))
    monkeypatch.setattr(trajectory_export, "NETCDF_ENGINES", absent)
    assert trajectory_export.netcdf_engine() == "scipy"
    path = make().to_netcdf(tmp_path / "run.nc")
    assert path.read_bytes()[:3] == b"CDF"  # the netCDF classic signature (HDF5 for netCDF-4)


def test_an_adaptive_run_has_dt_nan_in_the_netcdf_file(tmp_path):
    with xr.open_dataset(make(dt=float("nan")).to_netcdf(tmp_path / "a.nc")) as back:
        assert np.isnan(back.attrs["dt"])


# ---------------------------------------------------------------------- Parquet
@pytest.mark.parametrize("batch", [None, 2])
def test_parquet_round_trip_through_pandas_and_pyarrow(tmp_path, batch):
    import pyarrow.parquet as pq

    tr = make(batch=batch)
    path = tr.to_parquet(tmp_path / "run.parquet")
    back = pd.read_parquet(path)
    expected = tr.to_dataframe()
    pd.testing.assert_frame_equal(back, expected, check_exact=True)
    bitwise(back.to_numpy(), expected.to_numpy())
    assert back.attrs["units"] == expected.attrs["units"]
    # a reader that knows nothing of pandas' index sees it as columns
    table = pq.read_table(path)
    index = ["run", "t"] if batch else ["t"]
    assert table.column_names == [*STATES, *INPUTS, *index]
    bitwise(table.column("theta").to_numpy(), expected["theta"].to_numpy())


# ---------------------------------------------------------------------- CSV
def test_csv_header_has_units_and_pandas_reads_it_back_exactly(tmp_path):
    tr = make(state_units=("m", "", "rad"))
    path = tr.to_csv(tmp_path / "run.csv")
    table = pd.read_csv(path)
    assert list(table.columns) == ["t [s]", "x [m]", "y", "theta [rad]", "delta [rad]"]
    bitwise(table["t [s]"].to_numpy(), tr.t)
    bitwise(table[["x [m]", "y", "theta [rad]"]].to_numpy(), tr.x)
    # a reader of the old header (skip one line) still reads the numbers
    bitwise(np.loadtxt(path, delimiter=",", skiprows=1)[:, 1:4], tr.x)


def test_csv_refuses_a_title_it_would_write_twice(tmp_path):
    # a batch's first column is "run": a state named run without a unit would repeat it
    tr = make(batch=2, state_names=("run", "y", "theta"), state_units=("", "m", "rad"))
    with pytest.raises(ModelError, match="CSV column 'run' would be written twice"):
        tr.to_csv(tmp_path / "runs.csv")
    assert not (tmp_path / "runs.csv").exists()
    # with a unit its title is "run [m]", distinct: written
    ok = make(batch=2, state_names=("run", "y", "theta"), state_units=("m", "m", "rad"))
    assert pd.read_csv(ok.to_csv(tmp_path / "ok.csv")).columns[:2].tolist() == ["run", "t [s]"]


# ---------------------------------------------------------------------- files
@pytest.mark.parametrize("writer", ["to_netcdf", "to_parquet"])
def test_writers_follow_the_csv_writers_conventions(tmp_path, writer):
    tr = make()
    missing = tmp_path / "no_such_dir" / "out.file"
    with pytest.raises(FileNotFoundError, match="no_such_dir") as info:
        getattr(tr, writer)(missing)
    assert info.value.filename == str(missing)
    with pytest.raises(IsADirectoryError, match=str(tmp_path)):
        getattr(tr, writer)(tmp_path)
    assert os.listdir(tmp_path) == []
    target = tmp_path / "out.file"
    target.write_bytes(b"old")
    getattr(tr, writer)(target)  # replaced, like to_csv and to_npz do
    assert target.read_bytes() != b"old" and os.listdir(tmp_path) == ["out.file"]


def test_a_failed_parquet_write_leaves_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "run.parquet"
    target.write_bytes(b"old")

    def broken(self, fh, *args, **kwargs):
        fh.write(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        make().to_parquet(target)
    assert target.read_bytes() == b"old" and os.listdir(tmp_path) == ["run.parquet"]


# ---------------------------------------------------------------------- missing packages
@pytest.mark.parametrize(
    ("module", "call"),
    [("pandas", lambda tr, p: tr.to_dataframe()), ("xarray", lambda tr, p: tr.to_xarray()),
     ("xarray", lambda tr, p: tr.to_netcdf(p / "a.nc")),
     ("pandas", lambda tr, p: tr.to_parquet(p / "a.parquet")),
     ("pyarrow", lambda tr, p: tr.to_parquet(p / "a.parquet"))],
)  # fmt: skip
def test_a_missing_package_says_what_to_install(tmp_path, monkeypatch, module, call):
    monkeypatch.setitem(sys.modules, module, None)  # import raises ImportError
    with pytest.raises(ImportError, match=rf"{module} is needed.*pip install 'symdyn\[data\]'"):
        call(make(), tmp_path)
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------------------- Jupyter
class _Text(HTMLParser):
    """The text of an HTML fragment, entities decoded: what a browser shows."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: list[str] = []

    def handle_data(self, data: str) -> None:
        self.cells.append(data)


def shown(markup: str) -> list[str]:
    parser = _Text()
    parser.feed(markup)
    return parser.cells


def test_html_shows_the_run_and_the_final_state_with_units():
    tr = make()
    text = shown(tr._repr_html_())
    for word in ("bicycle", "rk4", "0.1 s", "first note", "second: ünïcode", *STATES, *UNITS):
        assert word in text
    row = text.index("theta")
    assert text[row : row + 3] == ["theta", "rad", f"{tr.x_final[2]:.6g}"]


def test_html_escapes_names_units_and_notes():
    tr = make(model="a<b>&c", state_names=("<x>", "y", "theta"), state_units=("m&s", "m", "rad"),
              notes=("<script>alert(1)</script>",))  # fmt: skip
    markup = tr._repr_html_()
    assert "<script>" not in markup and "<x>" not in markup and "m&s" not in markup
    assert html.escape("<script>alert(1)</script>") in markup
    text = shown(markup)
    assert "<x>" in text and "m&s" in text and "<script>alert(1)</script>" in text
    assert "Trajectory of a<b>&c" in text


def test_html_of_a_batch_has_a_column_per_run_up_to_max_runs():
    tr = make(batch=MAX_RUNS + 3)
    text = shown(tr._repr_html_())
    assert "run 0" in text and f"run {MAX_RUNS - 1} (of {MAX_RUNS + 3})" in text
    assert f"run {MAX_RUNS}" not in text and str(MAX_RUNS + 3) in text
    row = text.index("x")
    assert text[row + 2 : row + 2 + MAX_RUNS] == [f"{v:.6g}" for v in tr.x_final[:MAX_RUNS, 0]]


def test_markdown_is_a_table_with_units_and_escapes():
    tr = make(state_names=("a|b", "y", "theta"), notes=("x < y",))
    lines = tr._repr_markdown_().splitlines()
    assert lines[0] == "**Trajectory of bicycle**"
    assert f"| a\\|b | m | {tr.x_final[0]:.6g} |" in lines
    assert "- x &lt; y" in lines
    assert "| theta | rad | " + f"{tr.x_final[2]:.6g} |" in lines
