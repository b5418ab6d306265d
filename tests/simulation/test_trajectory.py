"""The simulation result: checked shapes, views, CSV and NPZ files, plots, unwritable paths."""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import time

import numpy as np
import pytest

from symdyn import ModelError, ShapeError, load_model, simulate
from symdyn.simulation.trajectory import NPZ_FORMAT, Trajectory, TrajectoryFileError

RNG = np.random.default_rng(3)
K1 = 11  # grid times


def make(batch: int | None = None, **changes) -> Trajectory:
    """A bicycle-like trajectory: states x, y [m], theta [rad]; input delta [rad]."""
    lead = (K1,) if batch is None else (K1, batch)
    saturated = np.zeros((*lead, 1), bool)
    saturated[2:5] = True
    if batch is not None:
        saturated[:, 0] = False  # run 0 never saturates
    fields = dict(
        t=np.linspace(0.0, 1.0, K1),
        x=RNG.normal(size=(*lead, 3)),
        u=RNG.normal(size=(*lead, 1)),
        state_names=("x", "y", "theta"),
        input_names=("delta",),
        state_units=("m", "m", "rad"),
        input_units=("rad",),
        model="bicycle",
        method="rk4",
        dt=0.1,
        saturated=saturated,
        n_evals=40,
        wall_time=0.0123,
        notes=("first note", "second: ünïcode"),
    )
    fields.update(changes)
    return Trajectory(**fields)


def assert_same(a: Trajectory, b: Trajectory) -> None:
    """Every field equal but wall_time (a measurement of the run, not stored in files)."""
    for f in dataclasses.fields(Trajectory):
        if f.name == "wall_time":
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            assert va.dtype == vb.dtype and va.shape == vb.shape, f.name
            np.testing.assert_array_equal(va, vb, err_msg=f.name, strict=True)
        else:
            assert type(va) is type(vb) and va == vb, f.name


# ---------------------------------------------------------------------- construction and views
def test_views_of_a_single_run():
    """Reference: the arrays the trajectory was built from."""
    tr = make()
    assert tr.n_steps == K1 - 1 and not tr.is_batch and tr.batch_size == 1
    np.testing.assert_array_equal(tr.x_final, tr.x[-1])
    np.testing.assert_array_equal(tr.state("theta"), tr.x[:, 2])
    np.testing.assert_array_equal(tr.input("delta"), tr.u[:, 0])
    assert tr.u_saturated == 3 and isinstance(tr.u_saturated, int)
    assert "bicycle" in repr(tr) and "10 steps" in repr(tr)


def test_views_of_a_batch():
    """Reference: the arrays, per run (run 0 never saturates, the others 3 times)."""
    tr = make(batch=4)
    assert tr.is_batch and tr.batch_size == 4 and tr.x_final.shape == (4, 3)
    assert tr.state("y").shape == (K1, 4)
    np.testing.assert_array_equal(tr.u_saturated, [0, 3, 3, 3])


def test_the_trajectory_is_immutable_and_owns_its_data():
    """Reference: frozen dataclass; arrays are read-only copies."""
    x = RNG.normal(size=(K1, 3))
    tr = make(x=x)
    x[0, 0] = 1e9
    assert tr.x[0, 0] != 1e9
    with pytest.raises(ValueError):
        tr.x[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        tr.model = "other"


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"x": np.zeros((K1, 2))}, r"x must have shape \(11, 3\)"),
        ({"u": np.zeros((K1 - 1, 1))}, "u must have shape"),
        ({"saturated": np.zeros((K1, 2), bool)}, "saturated must have shape"),
        ({"state_units": ("m",)}, "one unit per state"),
        ({"t": np.zeros((0,)), "x": np.zeros((0, 3))}, "non-empty"),
    ],
)
def test_inconsistent_shapes_are_refused(changes, message):
    """Reference: the documented shapes (K+1, n), (K+1, m), (K+1, N, ...)."""
    with pytest.raises(ShapeError, match=message):
        make(**changes)


def test_unknown_state_names_list_the_states():
    """Reference: the state names of the trajectory."""
    with pytest.raises(ModelError, match="states are x, y, theta"):
        make().state("psi")


# ---------------------------------------------------------------------- CSV
def test_csv_of_a_single_run(tmp_path):
    """Reference: the arrays, read back with csv and numpy.loadtxt (17 digits: exact)."""
    tr = make()
    path = tr.to_csv(tmp_path / "run.csv")
    with open(path, newline="") as fh:
        header = next(csv.reader(fh))
    assert header == ["t [s]", "x [m]", "y [m]", "theta [rad]", "delta [rad]"]
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table, np.hstack([tr.t[:, None], tr.x, tr.u]))


def test_csv_of_a_batch_is_long_format(tmp_path):
    """Reference: rows of run 0, then run 1, ...; first column run."""
    tr = make(batch=3)
    path = tr.to_csv(tmp_path / "batch.csv")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["run", "t [s]", "x [m]", "y [m]", "theta [rad]", "delta [rad]"]
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (3 * K1, 6)
    for r in range(3):
        block = table[table[:, 0] == r]
        np.testing.assert_array_equal(block[:, 1], tr.t)
        np.testing.assert_array_equal(block[:, 2:5], tr.x[:, r])
        np.testing.assert_array_equal(block[:, 5:], tr.u[:, r])


# ---------------------------------------------------------------------- NPZ
@pytest.mark.parametrize("batch", [None, 5])
def test_npz_round_trip_is_exact(tmp_path, batch):
    """Reference: every field of the original, compared exactly (values, dtypes, types)."""
    tr = make(batch=batch)
    path = tr.to_npz(tmp_path / "run.npz")
    assert_same(tr, Trajectory.from_npz(path))


def test_npz_round_trip_without_inputs_or_notes(tmp_path):
    """Reference: empty name tuples survive as empty tuples."""
    tr = make(u=np.zeros((K1, 0)), saturated=np.zeros((K1, 0), bool), input_names=(),
              input_units=(), notes=())  # fmt: skip
    assert_same(tr, Trajectory.from_npz(tr.to_npz(tmp_path / "none.npz")))


def test_the_same_run_gives_the_same_bytes(tmp_path, monkeypatch):
    """Nothing written depends on elapsed time: two simulations of the same inputs write
    byte-identical NPZ and CSV files, also when the clock has moved on (numpy.savez would stamp
    the zip members with it, and the run's wall time differs). Reference: the first files."""
    model = load_model("bicycle")
    runs = [simulate(model, {"y": 1.0}, {"delta": 0.1}, t_final=1.0, dt=0.1) for _ in range(2)]
    first = [runs[0].to_npz(tmp_path / "0.npz"), runs[0].to_csv(tmp_path / "0.csv")]
    clock = time.time
    monkeypatch.setattr(time, "time", lambda: clock() + 10 * 86400.0)  # ten days later
    again = [runs[1].to_npz(tmp_path / "1.npz"), runs[1].to_csv(tmp_path / "1.csv")]
    for a, b in zip(first, again):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert math.isnan(Trajectory.from_npz(first[0]).wall_time)


def test_npz_holds_no_pickles(tmp_path):
    """Reference: numpy.load(allow_pickle=False) reads every array; none has dtype object."""
    path = make(batch=2).to_npz(tmp_path / "run.npz")
    with np.load(path, allow_pickle=False) as data:
        assert int(data["format"]) == NPZ_FORMAT
        for key in data.files:
            assert data[key].dtype.kind != "O", key
        assert data["state_names"].tolist() == ["x", "y", "theta"]
        assert str(data["model"]) == "bicycle"
    assert path.name == "run.npz"


def test_npz_written_exactly_at_the_path(tmp_path):
    """Reference: the path given (numpy.savez would append .npz)."""
    path = make().to_npz(tmp_path / "result")
    assert path == tmp_path / "result" and path.is_file()
    assert not (tmp_path / "result.npz").exists()


def test_reading_files_that_are_not_trajectories(tmp_path):
    """Reference: TrajectoryFileError for other npz files, pickles, text and .npy files."""
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, a=np.array([{"evil": 1}], dtype=object))
    text = tmp_path / "text.npz"
    text.write_text("t,x\n0,1\n")
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    for path in (other, pickled, text, single, empty):
        with pytest.raises(TrajectoryFileError, match="not a trajectory|npy"):
            Trajectory.from_npz(path)
    with np.load(make().to_npz(tmp_path / "now.npz")) as data:
        contents = {key: data[key] for key in data.files}
    future = tmp_path / "future.npz"
    np.savez(future, **(contents | {"format": np.array(NPZ_FORMAT + 1)}))
    with pytest.raises(TrajectoryFileError, match=f"format {NPZ_FORMAT + 1}"):
        Trajectory.from_npz(future)


# ---------------------------------------------------------------------- unwritable paths
@pytest.mark.parametrize("writer", ["to_csv", "to_npz"])
def test_unwritable_paths_give_clear_errors_and_no_files(tmp_path, writer):
    """Reference: the brief (an OSError naming the path; nothing left behind)."""
    tr = make()
    missing = tmp_path / "no_such_dir" / "out.file"
    with pytest.raises(FileNotFoundError, match="no_such_dir") as info:
        getattr(tr, writer)(missing)
    assert info.value.filename == str(missing)
    with pytest.raises(IsADirectoryError, match=str(tmp_path)):
        getattr(tr, writer)(tmp_path)
    assert os.listdir(tmp_path) == []


def test_unwritable_directory_names_the_target(tmp_path, monkeypatch):
    """Reference: PermissionError naming the target path (as a read-only directory gives).

    The refusal is simulated: tests may run as root, whom permissions do not stop.
    """
    import tempfile

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied", kwargs.get("dir"))

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    target = tmp_path / "out.csv"
    with pytest.raises(PermissionError, match="cannot write in") as info:
        make().to_csv(target)
    assert info.value.filename == str(target)
    assert os.listdir(tmp_path) == []


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    """Reference: the atomic-write contract (temporary file, then os.replace)."""
    target = tmp_path / "run.csv"
    target.write_text("old contents\n")

    def broken(fh, *args, **kwargs):
        fh.write(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(np, "savetxt", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        make().to_csv(target)
    assert target.read_text() == "old contents\n"
    assert os.listdir(tmp_path) == ["run.csv"]


# ---------------------------------------------------------------------- plots
@pytest.fixture
def plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot

    yield pyplot
    pyplot.close("all")


def test_plot_groups_states_by_unit(plt):
    """Reference: units m (x, y) and rad (theta): two subplots, labelled with their units."""
    axes = make().plot()
    assert len(axes) == 2
    assert "[m]" in axes[0].get_ylabel() and "x, y" in axes[0].get_ylabel()
    assert "[rad]" in axes[1].get_ylabel() and "theta" in axes[1].get_ylabel()
    assert [len(a.get_lines()) for a in axes] == [2, 1]
    assert axes[-1].get_xlabel() == "t [s]"
    assert axes[0].get_shared_x_axes().joined(axes[0], axes[1])
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["x", "y"]
    assert axes[0].figure.get_suptitle() == "bicycle (rk4)"


def test_plot_selected_states_and_inputs(plt):
    """Reference: theta and the input delta share the unit rad; delta is drawn as steps."""
    axes = make().plot(states=["theta"], inputs=["delta"])
    assert len(axes) == 1 and len(axes[0].get_lines()) == 2
    assert axes[0].get_lines()[1].get_drawstyle() == "steps-post"
    assert axes[0].get_ylabel() == "theta, delta [rad]"
    with pytest.raises(ModelError, match="no state 'psi'"):
        make().plot(states=["psi"])
    with pytest.raises(ModelError, match="nothing to plot"):
        make().plot(states=[])


def test_plot_into_a_given_axes(plt):
    """Reference: one Axes holds every selected state; the title names model and method."""
    fig, ax = plt.subplots()
    axes = make().plot(ax=ax, states=["x", "theta"])
    assert axes == (ax,) and len(ax.get_lines()) == 2
    assert "[m]" in ax.get_ylabel() and "[rad]" in ax.get_ylabel()
    assert ax.get_title() == "bicycle (rk4)" and ax.get_xlabel() == "t [s]"


def test_plot_a_batch(plt):
    """Reference: one line per run and state; one legend entry per state; run= picks one."""
    tr = make(batch=4)
    axes = tr.plot()
    assert [len(a.get_lines()) for a in axes] == [8, 4]
    assert len(axes[0].get_legend().get_texts()) == 2
    axes = tr.plot(run=2)
    assert [len(a.get_lines()) for a in axes] == [2, 1]
    np.testing.assert_array_equal(axes[1].get_lines()[0].get_ydata(), tr.state("theta")[:, 2])
    with pytest.raises(ShapeError, match="run must be"):
        tr.plot(run=4)
