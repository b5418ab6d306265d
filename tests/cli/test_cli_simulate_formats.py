"""``symdyn simulate --out`` in the formats of the data stack: Parquet and netCDF.

References: the same run written by ``--out run.npz`` (read back by
:meth:`Trajectory.from_npz`, exact), and the readers that symdyn does not control,
``pandas.read_parquet`` and ``xarray.open_dataset``; the model's own units and descriptions.
Without the packages of the ``data`` extra the command is a usage error (exit 2) that names
``pip install 'symdyn[data]'`` before anything runs.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from click.testing import CliRunner

from symdyn import load_model
from symdyn.cli import main, simulate_cmd
from symdyn.cli._paths import TRAJECTORY_PACKAGES, TRAJECTORY_SUFFIXES
from symdyn.errors import ModelError
from symdyn.simulation.trajectory import Trajectory
from symdyn.simulation.trajectory_export import RESERVED_COLUMNS, check_column_names

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")
pytest.importorskip("pyarrow")

BICYCLE = ("bicycle", "--x0", "y=1", "--x0", "theta=0.1", "--u", "delta=0.1*sin(0.5*t)",
           "--t-final", "2", "--dt", "0.1")  # fmt: skip


def run(*args: str):
    return CliRunner().invoke(main, ["simulate", *args])


def bitwise(a, b) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape
    assert a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The bicycle run written as .npz, .parquet and .nc: {suffix: path}."""
    folder = tmp_path_factory.mktemp("formats")
    paths = {suffix: folder / f"run{suffix}" for suffix in (".npz", ".parquet", ".nc")}
    for path in paths.values():
        result = run(*BICYCLE, "--out", str(path))
        assert result.exit_code == 0, result.output
    return paths


def test_parquet_reads_back_through_pandas_as_the_npz_values(written):
    reference = Trajectory.from_npz(written[".npz"])
    frame = pd.read_parquet(written[".parquet"])
    assert frame.index.name == "t" and list(frame.columns) == ["x", "y", "theta", "delta"]
    bitwise(frame.index.to_numpy(), reference.t)
    for name in reference.state_names:
        bitwise(frame[name].to_numpy(), reference.state(name))
    bitwise(frame["delta"].to_numpy(), reference.input("delta"))
    assert frame.attrs["units"] == {"t": "s", "x": "m", "y": "m", "theta": "rad", "delta": "rad"}
    assert frame.attrs["model"] == "bicycle" and frame.attrs["method"] == "rk4"


def test_netcdf_reads_back_through_xarray_with_units_and_the_models_descriptions(written):
    reference = Trajectory.from_npz(written[".npz"])
    model = load_model("bicycle")
    with xr.open_dataset(written[".nc"]) as ds:
        assert ds["x"].dims == ("time",)
        bitwise(ds["time"].to_numpy(), reference.t)
        assert ds["time"].attrs["units"] == "s"
        for variable in (*model.states, *model.inputs):
            data = ds[variable.name]
            values = (
                reference.u[:, 0] if variable.name == "delta" else reference.state(variable.name)
            )
            bitwise(data.to_numpy(), values)
            assert data.attrs["units"] == variable.unit
            assert data.attrs["long_name"] == variable.description != variable.name
        assert ds.attrs["model"] == "bicycle" and ds.attrs["dt"] == 0.1


def test_the_suffix_is_read_case_blind(tmp_path):
    path = tmp_path / "RUN.NC"
    result = run(*BICYCLE, "--out", str(path))
    assert result.exit_code == 0, result.output
    with xr.open_dataset(path) as ds:
        assert ds.attrs["model"] == "bicycle"


def test_an_existing_parquet_file_needs_force(tmp_path):
    path = tmp_path / "run.parquet"
    path.write_bytes(b"old")
    result = run(*BICYCLE, "--out", str(path))
    assert result.exit_code == 2 and "--force" in result.output
    assert path.read_bytes() == b"old"
    result = run(*BICYCLE, "--out", str(path), "--force")
    assert result.exit_code == 0, result.output
    assert pd.read_parquet(path).shape == (21, 4)


@pytest.mark.parametrize(
    ("suffix", "module"),
    [(".parquet", "pandas"), (".parquet", "pyarrow"), (".nc", "xarray")],
)
def test_a_missing_package_exits_2_before_the_run_naming_the_extra(
    tmp_path, monkeypatch, suffix, module
):
    monkeypatch.setitem(sys.modules, module, None)  # find_spec says None: not installed

    def never(*args, **kwargs):
        raise AssertionError("the model was loaded or simulated before --out was checked")

    monkeypatch.setattr(simulate_cmd, "load", never)
    monkeypatch.setattr(simulate_cmd, "simulate", never)
    path = tmp_path / "new" / f"run{suffix}"
    result = run(*BICYCLE, "--out", str(path))
    assert result.exit_code == 2, result.output
    assert "'--out'" in result.output and module in result.output
    assert "pip install 'symdyn[data]'" in result.output
    assert "Traceback" not in result.output
    assert not path.parent.exists()  # not even the folder


def test_csv_and_npz_need_no_optional_package(tmp_path, monkeypatch):
    for module in ("pandas", "pyarrow", "xarray"):
        monkeypatch.setitem(sys.modules, module, None)
    for suffix in (".csv", ".npz"):
        result = run(*BICYCLE, "--out", str(tmp_path / f"run{suffix}"))
        assert result.exit_code == 0, result.output


def test_every_suffix_is_written_and_listed_in_the_help():
    assert set(TRAJECTORY_PACKAGES) <= set(TRAJECTORY_SUFFIXES)
    help_text = " ".join(CliRunner().invoke(main, ["simulate", "--help"]).output.split())
    assert "a .csv, .npz, .parquet or .nc (netCDF) file" in help_text
    assert ".parquet and .nc need pip install 'symdyn[data]'" in help_text


NAMED_MODEL = '''\
"""x' = u, with a state and an input named {state!r} and {input!r}."""

import sympy as sp

from symdyn import Input, Model, State


def build():
    return Model("named", [State({state!r}, "m")], [Input({input!r}, "m/s")], [],
                 [sp.Symbol({input!r})])
'''


def named_model(tmp_path, state: str, input_: str) -> str:
    path = tmp_path / f"named_{state}_{input_}.py"
    path.write_text(NAMED_MODEL.format(state=state, input=input_), encoding="utf-8")
    return str(path)


def writer_message(suffix: str, state: str, input_: str, tmp_path) -> str:
    """What the writer itself says of such a trajectory (the reference for the CLI's check)."""
    traj = Trajectory(np.zeros(2), np.zeros((2, 1)), np.zeros((2, 1)), (state,), (input_,),
                      ("m",), ("m/s",), "named", "rk4", 0.1, np.zeros((2, 1), bool))  # fmt: skip
    write = traj.to_parquet if suffix == ".parquet" else traj.to_netcdf
    with pytest.raises(ModelError) as caught:
        write(tmp_path / f"reference{suffix}")
    return str(caught.value)


@pytest.mark.parametrize(
    ("suffix", "state", "input_"),
    [(".parquet", "run", "u"), (".nc", "run", "u"), (".nc", "x", "time"), (".parquet", "x", "run")],
)
def test_a_name_the_table_reserves_exits_2_before_the_run(
    tmp_path, monkeypatch, suffix, state, input_
):
    def never(*args, **kwargs):
        raise AssertionError("simulated before the names were checked against --out")

    monkeypatch.setattr(simulate_cmd, "simulate", never)
    model = named_model(tmp_path, state, input_)
    path = tmp_path / "new" / f"run{suffix}"
    result = run(model, "--t-final", "1", "--dt", "0.5", "--out", str(path))
    assert result.exit_code == 2, result.output
    assert "'--out'" in result.output and "Traceback" not in result.output
    expected = writer_message(suffix, state, input_, tmp_path)
    assert expected in " ".join(result.output.split()), (expected, result.output)
    assert not path.parent.exists()  # not even the folder


@pytest.mark.parametrize(
    ("suffix", "state", "input_"),
    [(".parquet", "x", "time"), (".csv", "run", "time"), (".npz", "run", "time")],  # x = 2 t
)
def test_a_name_only_another_table_reserves_is_written(tmp_path, suffix, state, input_):
    model = named_model(tmp_path, state, input_)
    path = tmp_path / f"run{suffix}"
    result = run(model, "--u", f"{input_}=2", "--t-final", "1", "--dt", "0.5", "--out", str(path))
    assert result.exit_code == 0, result.output
    if suffix == ".parquet":  # pandas' own reader: the column "time" is the input
        frame = pd.read_parquet(path)
        np.testing.assert_allclose(frame[state].to_numpy(), [0.0, 1.0, 2.0], atol=1e-14)
        np.testing.assert_array_equal(frame["time"].to_numpy(), [2.0, 2.0, 2.0])
    elif suffix == ".npz":
        back = Trajectory.from_npz(path)
        assert back.state_names == (state,) and back.input_names == (input_,)
        np.testing.assert_allclose(back.x[:, 0], [0.0, 1.0, 2.0], atol=1e-14)


def test_the_reserved_names_are_the_writers_index_names():
    assert RESERVED_COLUMNS == {"dataframe": ("t", "run"), "dataset": ("time", "run")}
    check_column_names("ok", ["x", "v"], ["u", "time"], "dataframe")  # no error
    with pytest.raises(ModelError, match="'time' names the index"):
        check_column_names("m", ["x"], ["time"], "dataset")
    with pytest.raises(ModelError, match="'x' is both a state and an input"):
        check_column_names("m", ["x"], ["x"], "dataframe")
    with pytest.raises(ValueError, match="layout 'table'"):
        check_column_names("m", ["x"], [], "table")
