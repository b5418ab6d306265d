"""The result of a simulation: states and applied inputs on a time grid, with their names.

A :class:`Trajectory` holds one run, ``x`` of shape (K+1, n), or a batch of N runs on the same
grid, ``x`` of shape (K+1, N, n). It writes CSV (long format for a batch, units in the
header) and NPZ files (no pickles: names and metadata are stored as string arrays) and reads
NPZ back exactly, plots its states grouped by unit, and goes to pandas, xarray, Parquet and
netCDF (:mod:`symdyn.simulation.trajectory_export`) and to Jupyter's rich display
(:mod:`symdyn.simulation.trajectory_display`).

Files are written atomically (:func:`symdyn.files.atomic_write`: a temporary file in the
target directory, then renamed), so a failed write never leaves a partial file.
"""

from __future__ import annotations

import io
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, overload

import numpy as np

from ..errors import ModelError, ShapeError, TrajectoryFileError
from ..files import atomic_write, write_npz
from ..suggest import with_hint
from ..tables import array_json
from . import trajectory_export as _export

__all__ = ["Trajectory", "TrajectoryFileError", "NPZ_FORMAT"]

#: Version of the NPZ layout written by :meth:`Trajectory.to_npz`.
NPZ_FORMAT: int = 1

_ARRAYS = ("t", "x", "u", "saturated")
_NAMES = ("state_names", "input_names", "state_units", "input_units", "notes")
_SCALARS = {"model": str, "method": str, "dt": float, "n_evals": int}


def _json_float(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _readonly(value: Any, dtype: type) -> np.ndarray:
    arr: np.ndarray = np.array(value, dtype=dtype)  # a copy: the trajectory owns its data
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False, repr=False)
class Trajectory:
    """States and applied inputs of one simulation run, or of a batch of runs, on a time grid.

    Parameters
    ----------
    t : ndarray, shape (K+1,)
        Grid times.
    x : ndarray, shape (K+1, n), or (K+1, N, n) for a batch of N runs
        States at the grid times.
    u : ndarray, shape (K+1, m) or (K+1, N, m)
        Inputs applied at each grid time, after saturation.
    state_names, input_names, state_units, input_units : tuple of str
    model, method : str
        Model name and integration method.
    dt : float
        Time step (``nan`` for an adaptive method).
    saturated : ndarray of bool, shape like ``u``
        Which inputs were clipped to their bounds.
    n_evals : int
        Evaluations of ``f``.
    wall_time : float
        Seconds the simulation took: a measurement of the run, not part of its result, so it
        is not written to files (a trajectory read back has ``nan``), and the same inputs
        give the same bytes.
    notes : tuple of str
        Warnings raised on the way.

    Examples
    --------
    >>> tr = Trajectory(np.array([0.0, 0.1]), np.array([[0.0], [0.1]]), np.ones((2, 1)),
    ...                 ("x",), ("u",), ("m",), ("m/s",), "toy", "euler", 0.1,
    ...                 np.zeros((2, 1), bool))
    >>> tr.n_steps, tr.x_final.tolist(), tr.state("x").tolist()
    (1, [0.1], [0.0, 0.1])
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_units: tuple[str, ...]
    model: str
    method: str
    dt: float
    saturated: np.ndarray
    n_evals: int = 0
    wall_time: float = 0.0
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in _NAMES:
            object.__setattr__(self, name, tuple(str(s) for s in getattr(self, name)))
        for name, kind in (*_SCALARS.items(), ("wall_time", float)):
            object.__setattr__(self, name, kind(getattr(self, name)))
        for name in _ARRAYS:
            dtype = bool if name == "saturated" else float
            object.__setattr__(self, name, _readonly(getattr(self, name), dtype))
        n, m = len(self.state_names), len(self.input_names)
        if len(self.state_units) != n or len(self.input_units) != m:
            raise ShapeError("there must be one unit per state and one per input")
        if self.t.ndim != 1 or self.t.size == 0:
            raise ShapeError(f"t must be a non-empty vector, got shape {self.t.shape}")
        grid = (self.t.size,) + ((self.x.shape[1],) if self.x.ndim == 3 else ())
        for name, width in (("x", n), ("u", m), ("saturated", m)):
            shape = getattr(self, name).shape
            if shape != (*grid, width):
                raise ShapeError(f"{name} must have shape {(*grid, width)}, got {shape}")

    # ------------------------------------------------------------------ views
    @property
    def x_final(self) -> np.ndarray:
        """The last state, shape (n,) or (N, n)."""
        return self.x[-1]

    @property
    def n_steps(self) -> int:
        """Number of steps K (the grid has K + 1 times)."""
        return self.t.size - 1

    @property
    def is_batch(self) -> bool:
        """Whether this holds a batch of runs."""
        return self.x.ndim == 3

    @property
    def batch_size(self) -> int:
        """Number of runs N: 1 for a single run."""
        return self.x.shape[1] if self.is_batch else 1

    @property
    def u_saturated(self) -> int | np.ndarray:
        """Number of grid times at which any input was saturated; shape (N,) for a batch."""
        counts = self.saturated.any(axis=-1).sum(axis=0)
        return counts if self.is_batch else int(counts)

    def state(self, name: str) -> np.ndarray:
        """The history of one state, shape (K+1,) or (K+1, N)."""
        return self.x[..., self._index(name, self.state_names, "state")]

    def input(self, name: str) -> np.ndarray:
        """The history of one applied input, shape (K+1,) or (K+1, N)."""
        return self.u[..., self._index(name, self.input_names, "input")]

    def _index(self, name: str, names: tuple[str, ...], what: str) -> int:
        if name not in names:
            message = (
                f"trajectory of {self.model!r} has no {what} {name!r}; {what}s are "
                f"{', '.join(names) or 'none'}"
            )
            raise ModelError(with_hint(message, str(name), names))
        return names.index(name)

    def __repr__(self) -> str:
        runs = f", {self.batch_size} runs" if self.is_batch else ""
        return (
            f"Trajectory({self.model!r}, {self.method}, {self.n_steps} steps of dt={self.dt:g}"
            f"{runs}, states {list(self.state_names)}, inputs {list(self.input_names)})"
        )

    # ------------------------------------------------------------------ rendering
    def to_text(self) -> str:
        """A summary, what ``symdyn simulate`` prints: the run, its notes, the final state.

        Final values to 10 significant digits; for a batch, one column per run.

        Examples
        --------
        >>> tr = Trajectory(np.array([0.0, 0.1]), np.array([[0.0], [0.1]]), np.ones((2, 1)),
        ...                 ("x",), ("u",), ("m",), ("m/s",), "toy", "euler", 0.1,
        ...                 np.zeros((2, 1), bool), n_evals=1)
        >>> print(tr)
        toy: euler, dt = 0.1 s, 1 steps to t = 0.1 s, 1 f evaluations
          x   0.1
        """
        runs = f", {self.batch_size} runs" if self.is_batch else ""
        lines = [f"{self.model}: {self.method}, dt = {self.dt:g} s, {self.n_steps} steps to "
                 f"t = {float(self.t[-1]):.9g} s, {self.n_evals} f evaluations{runs}"]  # fmt: skip
        lines += [f"  {note}" for note in self.notes]
        width = max((len(n) for n in self.state_names), default=0)
        final = np.atleast_2d(self.x_final)  # (1, n), or (N, n) for a batch
        for j, name in enumerate(self.state_names):
            lines.append(f"  {name.ljust(width)}" + "".join(f"  {v: .10g}" for v in final[:, j]))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_text()

    def summary_dict(self, t_final: float | None = None) -> dict[str, Any]:
        """The run in a few JSON-ready numbers, what ``symdyn simulate --format json`` prints.

        Keys: ``model, method, dt, t_final`` (the horizon asked for, as given; ``None`` when
        not given: a run stopped by an event ends before it), ``steps, states, x_final``
        (a list, or a list per run), ``u_saturated`` (grid times with a clipped input),
        ``t_end`` and ``notes``. See :meth:`to_dict` for the whole trajectory.
        """
        return {
            "model": self.model, "method": self.method, "dt": _json_float(self.dt),
            "t_final": t_final, "steps": self.n_steps, "states": list(self.state_names),
            "x_final": array_json(self.x_final),
            "u_saturated": np.asarray(self.u_saturated).tolist(),
            "t_end": float(self.t[-1]), "notes": list(self.notes),
        }  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The whole trajectory, JSON-ready: names, units (``""`` where none is known), the
        metadata and the arrays as (nested) lists of floats, ``None`` where not finite.

        Keys: ``model, method, dt`` (``None`` for an adaptive method), ``n_evals, notes,
        states, inputs, state_units, input_units, t, x, u, saturated`` (lists of bools).
        ``wall_time`` is left out: it measures the run, it is not part of its result.
        """
        return {
            "model": self.model, "method": self.method, "dt": _json_float(self.dt),
            "n_evals": self.n_evals, "notes": list(self.notes),
            "states": list(self.state_names), "inputs": list(self.input_names),
            "state_units": list(self.state_units), "input_units": list(self.input_units),
            "t": array_json(self.t), "x": array_json(self.x), "u": array_json(self.u),
            "saturated": array_json(self.saturated),
        }  # fmt: skip

    # ------------------------------------------------------------------ files
    @overload
    def to_csv(self, path: None = None) -> str: ...

    @overload
    def to_csv(self, path: str | os.PathLike[str]) -> Path: ...

    def to_csv(self, path: str | os.PathLike[str] | None = None) -> Path | str:
        """Write a CSV file: header ``t [s], states..., inputs...`` (and a first ``run`` for a
        batch), each title ``name [unit]`` (``name`` where no unit is known).

        ``pandas.read_csv(path)`` reads it (its columns are the titles). A batch is written in
        long format: the rows of run 0, then run 1, ... Numbers are written with 17
        significant digits, so they read back exactly.

        Parameters
        ----------
        path : path-like, optional
            The file to write; without it the CSV text is returned (the file's contents).

        Returns
        -------
        pathlib.Path or str
            The file written, or the CSV text when no ``path`` is given.
        """
        header = _export.csv_header(self)
        if self.is_batch:
            N, K1 = self.batch_size, self.t.size
            runs = np.repeat(np.arange(N), K1)[:, None]
            times = np.tile(self.t, N)[:, None]
            # (K+1, N, n) -> rows ordered by run, then time
            xs = self.x.transpose(1, 0, 2).reshape(N * K1, -1)
            us = self.u.transpose(1, 0, 2).reshape(N * K1, -1)
            table = np.hstack([runs, times, xs, us])
        else:
            table = np.hstack([self.t[:, None], self.x, self.u])

        def write(fh: IO[bytes]) -> None:
            np.savetxt(fh, table, fmt="%.17g", delimiter=",", header=",".join(header),
                       comments="", encoding="utf-8")  # fmt: skip

        if path is None:
            buffer = io.BytesIO()
            write(buffer)
            return buffer.getvalue().decode("utf-8")
        return atomic_write(path, write)

    def to_npz(self, path: str | os.PathLike[str]) -> Path:
        """Write an NPZ file (exactly at ``path``: no ``.npz`` is appended) that
        :meth:`from_npz` reads back exactly, but for ``wall_time``. It holds no pickled
        objects, and the same trajectory always gives the same bytes.

        Returns
        -------
        pathlib.Path
            The file written.
        """
        arrays: dict[str, np.ndarray] = {"format": np.array(NPZ_FORMAT)}
        arrays |= {name: np.asarray(getattr(self, name)) for name in _ARRAYS}
        arrays |= {name: np.array(getattr(self, name), dtype=str) for name in _NAMES}
        arrays |= {name: np.array(getattr(self, name)) for name in _SCALARS}
        return atomic_write(path, lambda fh: write_npz(fh, arrays))

    @classmethod
    def from_npz(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a trajectory written by :meth:`to_npz` (never unpickling anything).

        Raises
        ------
        TrajectoryFileError
            If the file is not such a trajectory.
        """
        try:
            loaded = np.load(path, allow_pickle=False)
        except (ValueError, EOFError) as exc:  # pickled data, or not a NumPy file at all
            raise TrajectoryFileError(f"{str(path)!r} is not a trajectory file: {exc}") from None
        if not hasattr(loaded, "files"):  # a single .npy array
            raise TrajectoryFileError(f"{str(path)!r} is an .npy array, not a trajectory file")
        try:
            with loaded as data:
                contents = {key: data[key] for key in data.files}
        except ValueError as exc:  # an object array inside
            raise TrajectoryFileError(f"{str(path)!r} is not a trajectory file: {exc}") from None
        missing = sorted({"format", *_ARRAYS, *_NAMES, *_SCALARS} - set(contents))
        if missing:
            raise TrajectoryFileError(f"{str(path)!r} is not a trajectory file; missing {missing}")
        if int(contents["format"]) != NPZ_FORMAT:
            raise TrajectoryFileError(
                f"{str(path)!r} has trajectory format {int(contents['format'])}; this symdyn "
                f"reads format {NPZ_FORMAT}"
            )
        fields: dict[str, Any] = {name: contents[name] for name in _ARRAYS}
        fields |= {name: tuple(contents[name].tolist()) for name in _NAMES}
        fields |= {name: kind(contents[name][()]) for name, kind in _SCALARS.items()}
        return cls(**fields, wall_time=math.nan)  # not stored: see the class docstring

    # ------------------------------------------------------------------ data stack, Jupyter
    def to_dataframe(self) -> Any:
        """A pandas DataFrame indexed by ``t`` (``(run, t)`` for a batch), units in ``attrs``;
        see :func:`~symdyn.simulation.trajectory_export.trajectory_dataframe`."""
        return _export.trajectory_dataframe(self)

    def to_xarray(self, model: Any = None) -> Any:
        """An xarray Dataset, dims ``time`` (``run, time`` for a batch), units in ``attrs``;
        see :func:`~symdyn.simulation.trajectory_export.trajectory_dataset`."""
        return _export.trajectory_dataset(self, model)

    def to_netcdf(
        self, path: str | os.PathLike[str], *, model: Any = None, engine: str | None = None
    ) -> Path:
        """Write :meth:`to_xarray` to a netCDF file (netCDF-3 through scipy unless netCDF4 or
        h5netcdf is installed); see :func:`~symdyn.simulation.trajectory_export.write_netcdf`."""
        return _export.write_netcdf(self, path, model=model, engine=engine)

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_dataframe` to a Parquet file (pyarrow); see
        :func:`~symdyn.simulation.trajectory_export.write_parquet`."""
        return _export.write_parquet(self, path)

    def _repr_html_(self) -> str:
        from .trajectory_display import trajectory_html

        return trajectory_html(self)

    def _repr_markdown_(self) -> str:
        from .trajectory_display import trajectory_markdown

        return trajectory_markdown(self)

    # ------------------------------------------------------------------ plotting
    def plot(
        self,
        ax: Any = None,
        states: Sequence[str] | None = None,
        *,
        inputs: Sequence[str] = (),
        run: int | None = None,
    ) -> tuple[Any, ...]:
        """Plot states (and inputs) against time, one subplot per unit.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Plot everything on this one Axes instead of a new figure.
        states : sequence of str, optional
            Which states; all when omitted (``[]`` for none).
        inputs : sequence of str
            Which applied inputs to add, drawn as steps (held over each step).
        run : int, optional
            For a batch, plot only this run; all runs when omitted (one legend entry each).

        Returns
        -------
        tuple of matplotlib.axes.Axes
            The subplots, top to bottom (or ``(ax,)``).
        """
        selected = list(self.state_names if states is None else states)
        series = [(n, self.state_units[self._index(n, self.state_names, "state")], self.state(n),
                   "default") for n in selected]  # fmt: skip
        series += [(n, self.input_units[self._index(n, self.input_names, "input")], self.input(n),
                    "steps-post") for n in inputs]  # fmt: skip
        if not series:
            raise ModelError("nothing to plot: select at least one state or input")
        if self.is_batch and run is not None:
            if not 0 <= run < self.batch_size:
                raise ShapeError(f"run must be in 0..{self.batch_size - 1}, got {run}")
            series = [(n, unit, y[:, run], style) for n, unit, y, style in series]
        units = list(dict.fromkeys(unit for _, unit, _, _ in series))
        title = f"{self.model} ({self.method})"
        if ax is None:
            plt = _pyplot()
            fig, axes = plt.subplots(len(units), 1, sharex=True, squeeze=False,
                                     figsize=(7.0, 1.0 + 2.0 * len(units)))  # fmt: skip
            axes_of = {unit: a for unit, a in zip(units, axes[:, 0])}
            fig.suptitle(title)
        else:
            axes_of = dict.fromkeys(units, ax)
            if not ax.get_title():
                ax.set_title(title)
        for name, unit, y, style in series:
            a = axes_of[unit]
            lines = a.plot(self.t, y, drawstyle=style)
            lines[0].set_label(name)
            for line in lines[1:]:  # the other runs of a batch share the first one's colour
                line.set_color(lines[0].get_color())
                line.set_alpha(0.5)
        shown = tuple(dict.fromkeys(axes_of.values()))
        for a in shown:
            here = [u for u in units if axes_of[u] is a]
            a.set_ylabel("; ".join(
                f"{', '.join(n for n, unit, _, _ in series if unit == u)} [{u or '-'}]"
                for u in here))  # fmt: skip
            a.legend(loc="best", fontsize="small")
            a.grid(True, alpha=0.3)
        shown[-1].set_xlabel("t [s]")
        return shown


def _pyplot() -> Any:
    import matplotlib

    # Headless (CI, servers): choose Agg before pyplot picks an interactive backend. An
    # explicit choice (MPLBACKEND, an earlier matplotlib.use) is left alone.
    headless = not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ) and sys.platform.startswith("linux")
    if headless and "matplotlib.pyplot" not in sys.modules and "MPLBACKEND" not in os.environ:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
