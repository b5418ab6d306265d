"""A trajectory in the formats of the Python data stack: pandas, xarray, Parquet and netCDF.

The :class:`~symdyn.simulation.trajectory.Trajectory` methods ``to_dataframe``,
``to_xarray``, ``to_parquet`` and ``to_netcdf`` delegate here. pandas, xarray and pyarrow are
optional (``pip install 'symdyn[data]'``): they are imported when a function needs them, and
a missing one is an :class:`ImportError` that says what to install.

Layouts, the same in every format:

- one column (pandas) or data variable (xarray) per state, then one per input, each named as
  the model names it; inputs as they were applied, after saturation;
- a single run is indexed by time, ``t`` (pandas) or ``time`` (xarray), in seconds;
- a batch of N runs is indexed by run, then time: a pandas ``MultiIndex`` ``(run, t)`` in
  long format (the rows of run 0, then run 1, ... as in the CSV file: ``df.loc[2]`` is run
  2), an xarray Dataset with dims ``("run", "time")``;
- units: ``df.attrs["units"]`` (column -> unit, ``t`` included), and each xarray variable's
  ``attrs["units"]``; the run's metadata (model, method, dt, n_evals, notes) in ``attrs``.

Files are written atomically (:func:`symdyn.files.atomic_write`) and, like the CSV and NPZ
writers, replace an existing file: a failed write leaves the old one.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ModelError
from ..files import atomic_write
from ..optional import import_optional

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = [
    "NETCDF_ENGINES", "RESERVED_COLUMNS", "check_column_names", "csv_header",
    "netcdf_engine", "trajectory_dataframe", "trajectory_dataset", "write_netcdf",
    "write_parquet",
]  # fmt: skip

#: The names a state or input may not have, per table layout: they name the index
#: (``dataframe``: pandas and Parquet; ``dataset``: xarray and netCDF).
RESERVED_COLUMNS: dict[str, tuple[str, ...]] = {
    "dataframe": ("t", "run"),
    "dataset": ("time", "run"),
}

#: The netCDF writers of xarray, in the order :func:`netcdf_engine` prefers them: the module
#: each needs, and the engine name.
NETCDF_ENGINES: tuple[tuple[str, str], ...] = (
    ("netCDF4", "netcdf4"), ("h5netcdf", "h5netcdf"), ("scipy", "scipy"),
)  # fmt: skip

_TIME_UNIT = "s"


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def csv_header(traj: Trajectory) -> list[str]:
    """The column titles of a trajectory's CSV file: ``t [s]``, then ``name [unit]`` per state
    and input (just ``name`` where the unit is unknown), a first ``run`` for a batch.

    Raises
    ------
    ModelError
        Two titles are the same (a state named ``run`` without a unit in a batch, a state and
        an input of one name and unit): a reader would see one column twice.

    Examples
    --------
    >>> from symdyn.simulation.trajectory import Trajectory
    >>> tr = Trajectory(np.zeros(1), np.zeros((1, 2)), np.zeros((1, 1)), ("x", "n"), ("u",),
    ...                 ("m", ""), ("N",), "toy", "euler", 0.1, np.zeros((1, 1), bool))
    >>> csv_header(tr)
    ['t [s]', 'x [m]', 'n', 'u [N]']
    """
    names = (*traj.state_names, *traj.input_names)
    units = (*traj.state_units, *traj.input_units)
    header = [_label("t", _TIME_UNIT), *(_label(n, u) for n, u in zip(names, units))]
    header = ["run", *header] if traj.is_batch else header
    twice = sorted({title for title in header if header.count(title) > 1})
    if twice:
        raise ModelError(
            f"trajectory of {traj.model!r}: the CSV column {twice[0]!r} would be written "
            "twice; rename the state or input to export it as CSV"
        )
    return header


def check_column_names(
    model: str, state_names: Sequence[str], input_names: Sequence[str], layout: str
) -> None:
    """Refuse names that cannot be columns of the table ``layout``: unique, none reserved.

    Parameters
    ----------
    model : str
        The model's name, for the message.
    state_names, input_names : sequence of str
        The names of the states and of the inputs.
    layout : str
        A key of :data:`RESERVED_COLUMNS`: ``"dataframe"`` (pandas, Parquet) or ``"dataset"``
        (xarray, netCDF).

    Raises
    ------
    ModelError
        A state and an input share a name, or one is a reserved name of ``layout``.
    ValueError
        ``layout`` is not a key of :data:`RESERVED_COLUMNS`.

    Examples
    --------
    >>> check_column_names("toy", ["x", "v"], ["u"], "dataframe")
    >>> check_column_names("toy", ["t"], [], "dataframe")
    Traceback (most recent call last):
    ...
    symdyn.errors.ModelError: trajectory of 'toy': state 't' names the index; rename it to \
export the trajectory as a table
    """
    if layout not in RESERVED_COLUMNS:
        raise ValueError(f"layout {layout!r}: expected one of {sorted(RESERVED_COLUMNS)}")
    reserved = RESERVED_COLUMNS[layout]
    seen: set[str] = set()
    named = [("state", n) for n in state_names] + [("input", n) for n in input_names]
    for kind, name in named:
        if name in seen or name in reserved:
            why = "names the index" if name in reserved else "is both a state and an input"
            raise ModelError(f"trajectory of {model!r}: {kind} {name!r} {why}; "
                             "rename it to export the trajectory as a table")  # fmt: skip
        seen.add(name)


def _columns(traj: Trajectory, layout: str) -> list[tuple[str, str, str, int]]:
    """(name, unit, kind, index) of every state, then every input; names checked unique."""
    check_column_names(traj.model, traj.state_names, traj.input_names, layout)
    return [
        (name, unit, kind, j)
        for kind, names, units in (("state", traj.state_names, traj.state_units),
                                   ("input", traj.input_names, traj.input_units))
        for j, (name, unit) in enumerate(zip(names, units))
    ]  # fmt: skip


def _metadata(traj: Trajectory) -> dict[str, Any]:
    return {"model": traj.model, "method": traj.method, "dt": float(traj.dt),
            "n_evals": int(traj.n_evals)}  # fmt: skip


def trajectory_dataframe(traj: Trajectory) -> Any:
    """The trajectory as a pandas DataFrame (see the module docstring for the layout).

    Parameters
    ----------
    traj : Trajectory

    Returns
    -------
    pandas.DataFrame
        Index ``t`` (a single run) or ``MultiIndex`` ``(run, t)`` (a batch, run-major); one
        float64 column per state, then per input. ``attrs``: ``units`` (column -> unit, ``t``
        included), ``model``, ``method``, ``dt``, ``n_evals`` and ``notes`` (a list).

    Raises
    ------
    ImportError
        pandas is not installed.
    ModelError
        A state and an input share a name, or one is named ``t`` or ``run``.
    """
    pd = import_optional("pandas")
    columns = _columns(traj, "dataframe")
    data = np.concatenate([traj.x, traj.u], axis=-1)  # a copy: the frame owns its data
    if traj.is_batch:
        N, K1 = traj.batch_size, traj.t.size
        data = data.transpose(1, 0, 2).reshape(N * K1, -1)  # rows by run, then time
        index = pd.MultiIndex.from_arrays([np.repeat(np.arange(N), K1), np.tile(traj.t, N)],
                                          names=["run", "t"])  # fmt: skip
    else:
        index = pd.Index(traj.t.copy(), name="t")
    frame = pd.DataFrame(data, index=index, columns=[c[0] for c in columns])
    frame.attrs = {"units": {"t": _TIME_UNIT, **{c[0]: c[1] for c in columns}},
                   **_metadata(traj), "notes": list(traj.notes)}  # fmt: skip
    return frame


def _descriptions(model: Any) -> dict[str, str]:
    if model is None:
        return {}
    variables = (*getattr(model, "states", ()), *getattr(model, "inputs", ()))
    return {v.name: v.description for v in variables if getattr(v, "description", "")}


def trajectory_dataset(traj: Trajectory, model: Any = None) -> Any:
    """The trajectory as an xarray Dataset (see the module docstring for the layout).

    Parameters
    ----------
    traj : Trajectory
    model : Model, optional
        The model simulated: its states' and inputs' descriptions become the variables'
        ``long_name`` (the name otherwise).

    Returns
    -------
    xarray.Dataset
        Dims ``("time",)``, or ``("run", "time")`` for a batch; coordinate ``time`` (units
        ``s``) and ``run``; one float64 variable per state and input with ``attrs`` ``units``
        (where known), ``long_name`` and ``kind`` (``state`` or ``input``). Dataset ``attrs``
        (netCDF-safe: str, float, int): ``model``, ``method``, ``dt`` (``nan`` for an adaptive
        method), ``n_evals``, ``notes`` (one per line) and ``source``.

    Raises
    ------
    ImportError
        xarray is not installed.
    ModelError
        A state and an input share a name, or one is named ``time`` or ``run``.
    """
    xr = import_optional("xarray")
    described = _descriptions(model)
    dims: tuple[str, ...] = ("run", "time") if traj.is_batch else ("time",)
    variables = {}
    for name, unit, kind, j in _columns(traj, "dataset"):
        values = (traj.x if kind == "state" else traj.u)[..., j]
        attrs = {"units": unit} if unit else {}
        attrs |= {"long_name": described.get(name, name), "kind": kind}
        variables[name] = (dims, np.array(values.T if traj.is_batch else values), attrs)
    coords = {"time": ("time", traj.t.copy(), {"units": _TIME_UNIT, "long_name": "time"})}
    if traj.is_batch:
        coords["run"] = ("run", np.arange(traj.batch_size), {"long_name": "run"})
    attrs = {**_metadata(traj), "notes": "\n".join(traj.notes), "source": "symdyn simulate"}
    return xr.Dataset(variables, coords=coords, attrs=attrs)


def netcdf_engine() -> str:
    """The netCDF writer :func:`write_netcdf` uses: ``netcdf4`` or ``h5netcdf`` (netCDF-4)
    when installed, else ``scipy`` (netCDF-3 classic, always there: scipy is a dependency of
    symdyn).

    Examples
    --------
    >>> netcdf_engine() in ("netcdf4", "h5netcdf", "scipy")
    True
    """
    return next(engine for module, engine in NETCDF_ENGINES if importlib.util.find_spec(module))


def write_netcdf(
    traj: Trajectory,
    path: str | os.PathLike[str],
    *,
    model: Any = None,
    engine: str | None = None,
) -> Path:
    """Write :func:`trajectory_dataset` to a netCDF file with xarray, atomically.

    Parameters
    ----------
    traj : Trajectory
    path : path-like
        The file (replaced if it exists; a failed write leaves the old one).
    model : Model, optional
        For the variables' descriptions (see :func:`trajectory_dataset`).
    engine : str, optional
        xarray's writer; :func:`netcdf_engine` when omitted: netCDF-4 through netCDF4 or
        h5netcdf when one is installed, else netCDF-3 through scipy. float64 values read
        back bit for bit with any of them.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ImportError
        xarray (or the engine's module) is not installed.
    OSError
        The folder is missing or not writable, or ``path`` is a folder (as the CSV writer).
    """
    dataset = trajectory_dataset(traj, model)
    engine = engine or netcdf_engine()
    # netCDF4 writes to a path only: write a scratch file, then hand its bytes to the atomic
    # writer (which checks the target, writes beside it and renames)
    with tempfile.TemporaryDirectory(prefix="symdyn-nc-") as scratch:
        staged = Path(scratch) / "trajectory.nc"
        dataset.to_netcdf(staged, engine=engine)
        return atomic_write(path, staged.read_bytes())


def write_parquet(traj: Trajectory, path: str | os.PathLike[str]) -> Path:
    """Write :func:`trajectory_dataframe` to a Parquet file (pandas with pyarrow), atomically.

    ``pandas.read_parquet(path)`` gives the frame back, index and ``attrs`` (units) included;
    polars, DuckDB and pyarrow read the columns (the index as columns ``t``, or ``run`` and
    ``t``).

    Parameters
    ----------
    traj : Trajectory
    path : path-like
        The file (replaced if it exists; a failed write leaves the old one).

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ImportError
        pandas or pyarrow is not installed.
    OSError
        The folder is missing or not writable, or ``path`` is a folder (as the CSV writer).
    """
    frame = trajectory_dataframe(traj)
    import_optional("pyarrow")
    return atomic_write(path, lambda fh: frame.to_parquet(fh, engine="pyarrow"))
