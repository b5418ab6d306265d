"""Comparison harness: one model and scenario through every integrator, against a reference.

For each method and step size the table gives the maximum error over the grid against a
high-accuracy reference (scipy's DOP853 at rtol = atol = 1e-12, evaluated on the same grid),
the number of right-hand-side evaluations and the wall time. For a scenario whose input is an
expression of time, two analytic rows are added where they exist: ``analytic`` (the exact LTI
solution, for linear models) and ``linearised`` (the exact solution of the linearisation at
an operating point, for nonlinear ones: its error is the model error of the linearisation,
as in the lecture's "linearised and analytical vs nonlinear and Euler" bicycle figure).
Neither is added when the inputs saturate along the reference: the closed forms know no
bounds.

An explicit method whose step is outside its stability region at the start point
(:func:`symdyn.simulation.step_check.check_step`) is not run: its row stays in the table, with
no error (``inf``; ``None`` in JSON) and the reason in its note (``unstable at the start: use
dt < ...``). A comparison is a sweep over methods and steps, and "this method cannot take
this step" is one of its answers; refusing the whole table would hide the rows that do run.
With ``allow_unstable=True`` the run is made, and its row shows the error it reached, or
``diverged at t = ...`` when the growth guard stopped it.
"""

from __future__ import annotations

import csv
import io
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from ..errors import DivergenceError, SymdynError, UnstableStepError
from ..linear.linearize import linearize_symbolic
from ..linear.lti import lti_response_of
from ..model.lowering import numeric_function
from ..model.model import TIME, Model
from ..model.params import BoundParams
from ..numeric.numpy import numpy_rhs
from ..progress import progress_bar
from ..tables import aligned_rows
from .inputs import AbstractInput, Saturated, as_input, symbolic_law
from .simulate import (
    CASADI_METHODS,
    HAND_WRITTEN_METHODS,
    SaturationWarning,
    check_method,
    initial_state,
    simulate,
    time_grid,
)

__all__ = ["ComparisonRow", "Comparison", "compare", "DEFAULT_METHODS"]

DEFAULT_METHODS: tuple[str, ...] = HAND_WRITTEN_METHODS + CASADI_METHODS
#: Seconds before the progress bar appears (a quick comparison prints none).
PROGRESS_DELAY = 1.0


@dataclass(frozen=True)
class ComparisonRow:
    """One method at one step size."""

    method: str
    dt: float
    max_error: float
    n_evals: int
    wall_time: float
    note: str = ""


@dataclass(frozen=True)
class Comparison:
    """The rows of a comparison, the trajectories behind them and the reference."""

    model: str
    reference: str
    rows: tuple[ComparisonRow, ...]
    trajectories: Mapping[tuple[str, float], np.ndarray] = field(repr=False)
    grids: Mapping[float, np.ndarray] = field(repr=False)
    references: Mapping[float, np.ndarray] = field(repr=False)
    state_names: tuple[str, ...] = ()
    state_units: tuple[str, ...] = ()

    def to_text(self) -> str:
        """What ``symdyn compare`` prints: a title, then one row per method and step size
        (max error to 4 significant digits, wall time in ms; the rows' ``note``)."""
        header = ("method", "dt", "max error", "f evals", "wall [ms]", "note")
        rows = [header] + [
            (r.method, f"{r.dt:g}", f"{r.max_error:.3e}", str(r.n_evals),
             f"{1e3 * r.wall_time:.2f}", r.note)
            for r in self.rows
        ]  # fmt: skip
        lines = aligned_rows(header, rows[1:])
        title = f"{self.model}: max error against {self.reference}"
        return "\n".join([title, *lines])

    def table(self) -> str:
        """:meth:`to_text` and a final newline (its older name)."""
        return self.to_text() + "\n"

    def __str__(self) -> str:
        return self.to_text()

    def to_csv(self) -> str:
        """The rows as CSV: ``method, dt, max_error, n_evals, wall_time, note``.

        Numbers are written with ``repr`` (they read back as the same floats; a failed run's
        ``max_error`` is ``inf``), ``wall_time`` in seconds.
        """
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([f.name for f in fields(ComparisonRow)])
        writer.writerows(
            (
                r.method,
                *(repr(float(v)) for v in (r.dt, r.max_error)),
                r.n_evals,
                repr(float(r.wall_time)),
                r.note,
            )
            for r in self.rows
        )
        return buffer.getvalue()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: ``model``, ``reference`` and the ``rows`` (the fields of
        :class:`ComparisonRow`; a failed run's ``max_error`` as ``None``)."""
        return {
            "model": self.model,
            "reference": self.reference,
            "rows": [
                {**r.__dict__, "max_error": r.max_error if math.isfinite(r.max_error) else None}
                for r in self.rows
            ],
        }

    def plot_error(self, ax: Any = None) -> Any:
        """Maximum error against dt on log-log axes, one line per method; returns the axes."""
        import matplotlib.pyplot as plt  # headless machines fall back to Agg by themselves

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4.5))
        for method in dict.fromkeys(r.method for r in self.rows):
            pts = [(r.dt, r.max_error) for r in self.rows if r.method == method and r.max_error > 0]
            if pts:
                ax.loglog(*zip(*pts), "o-", label=method)
        ax.set_xlabel("dt [s]")
        ax.set_ylabel("max error against reference")
        ax.set_title(f"{self.model}: error against step size")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax

    def plot_trajectories(
        self, x_state: str | None = None, y_state: str | None = None, dt: float | None = None,
        ax: Any = None,
    ) -> Any:  # fmt: skip
        """The methods' trajectories at one step size in one plot (y against x, or against t).

        With ``x_state`` and ``y_state`` (e.g. the bicycle's ``"x"`` and ``"y"``) the path is
        drawn in that plane; with only ``y_state``, against time. Returns the axes.
        """
        import matplotlib.pyplot as plt  # headless machines fall back to Agg by themselves

        if ax is None:
            _, ax = plt.subplots(figsize=(7, 4.5))
        dt = dt if dt is not None else max(self.grids)
        names = list(self.state_names)
        yi = names.index(y_state or names[0])
        grid = self.grids[dt]
        reference = self.references[dt]
        series = [(f"reference: {self.reference}", reference)]
        linearised = any(m.startswith("linearised") for m, _ in self.trajectories)
        series += [
            (f"{m} (nonlinear)" if linearised and not m.startswith("linearised") else m, X)
            for (m, step), X in self.trajectories.items()
            if step == dt
        ]
        for label, X in series:
            X = X if X.ndim == 2 else X[:, 0, :]
            if x_state is not None:
                ax.plot(X[:, names.index(x_state)], X[:, yi], label=label)
            else:
                ax.plot(grid, X[:, yi], label=label)
        units = dict(zip(names, self.state_units))
        ax.set_xlabel(f"{x_state} [{units.get(x_state, '')}]" if x_state else "t [s]")
        ax.set_ylabel(f"{names[yi]} [{units.get(names[yi], '')}]")
        ax.set_title(f"{self.model}: trajectories, dt = {dt:g} s")
        ax.grid(True, alpha=0.3)
        ax.legend()
        return ax


def _rewarn(caught: list[warnings.WarningMessage], saturated_runs: list[str], run: str) -> None:
    """Pass on the warnings of one run, but note its SaturationWarning for one summary."""
    for message in caught:
        if issubclass(message.category, SaturationWarning):
            saturated_runs.append(run)
        else:
            warnings.warn_explicit(message.message, message.category, message.filename,
                                   message.lineno)  # fmt: skip


def _failure(exc: SymdynError) -> str:
    """The note of a run that gave no trajectory."""
    if isinstance(exc, UnstableStepError):
        limit = f"use dt < {exc.dt_max:.6g}" if exc.dt_max else "no dt is stable"
        return f"unstable at the start: {limit} (allow_unstable runs it)"
    if isinstance(exc, DivergenceError) and exc.t is not None:
        return f"diverged at t = {exc.t:.6g}"
    return type(exc).__name__


def _reference(
    model: Model, x_start: np.ndarray, law: AbstractInput, grid: np.ndarray, params: BoundParams
) -> np.ndarray:
    f = numpy_rhs(model, params)

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return f(t, x, law(t, x))

    batch = x_start if x_start.ndim == 2 else x_start[None, :]
    runs = []
    for row in batch:
        sol = solve_ivp(rhs, (grid[0], grid[-1]), row, method="DOP853", t_eval=grid,
                        rtol=1e-12, atol=1e-12)  # fmt: skip
        if not sol.success:
            raise SymdynError(f"the reference integration failed: {sol.message}")
        runs.append(sol.y.T)
    return np.stack(runs, axis=1) if x_start.ndim == 2 else runs[0]


def _analytic(
    model: Model,
    lin_point: str | None,
    x_start: np.ndarray,
    law: AbstractInput,
    grid: np.ndarray,
    params: BoundParams,
) -> tuple[str, np.ndarray] | None:
    """The exact solution of the (linearised) model on the grid, when it has one."""
    if law.closed_loop or x_start.ndim != 1:
        return None
    try:
        u_exprs = symbolic_law(model, law, params, allow_saturation=False)
    except SymdynError:
        return None
    if any(e.free_symbols - {TIME} for e in u_exprs):
        return None
    # the affine model (f0 kept) is what is compared: a non-equilibrium point is no news here
    linear = lin_point is None
    if not linear:
        lin = linearize_symbolic(model, lin_point, warn=False)
    else:
        # LTI only if the Jacobians at the general point hold no state, input or time
        general = linearize_symbolic(model)
        varying = set(model.x) | set(model.u) | {TIME}
        if any(e.free_symbols & varying for e in (*general.A, *general.B)):
            return None  # nonlinear: only a linearisation at a named point is offered
        lin = linearize_symbolic(model, x=dict.fromkeys(model.state_names, 0),
                                 u=dict.fromkeys(model.input_names, 0), warn=False)  # fmt: skip
    values = {sp.Symbol(k): sp.Float(v) for k, v in model.bind(params).values.items()}
    t = sp.Symbol("t_analytic", positive=True)
    u_t = [e.xreplace({TIME: t}) for e in u_exprs]
    response = lti_response_of(lin, sp.Matrix(x_start.tolist()), u_t, t)
    fn = numeric_function([t], list(response.xreplace(values)))
    X = np.array([np.asarray(fn(float(tk)), dtype=float).reshape(-1) for tk in grid])
    return ("analytic" if linear else f"linearised at {lin_point}"), X


def _run(
    model: Model, x_start: np.ndarray, law: AbstractInput, t_final: float, step: float,
    method: str, params: BoundParams, allow_unstable: bool, reference: np.ndarray,
    saturated_runs: list[str],
) -> tuple[ComparisonRow, np.ndarray | None]:  # fmt: skip
    """One method at one step: its row, and its states on the grid (None: it did not run)."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", SaturationWarning)
            traj = simulate(model, x_start, law, t_final=t_final, dt=step, method=method,
                            params=params, allow_unstable=allow_unstable)  # fmt: skip
        _rewarn(caught, saturated_runs, f"{method} at dt = {step:g}")
    except SymdynError as exc:
        return ComparisonRow(method, step, math.inf, 0, 0.0, _failure(exc)), None
    error = float(np.max(np.abs(traj.x - reference)))
    row = ComparisonRow(method, step, error, traj.n_evals, traj.wall_time, "; ".join(traj.notes))
    return row, traj.x


def compare(
    model: Model,
    x0: Mapping[str, float] | np.ndarray | None = None,
    u: Any = None,
    *,
    t_final: float,
    dt: float | Sequence[float],
    methods: Sequence[str] = DEFAULT_METHODS,
    params: Mapping[str, Any] | BoundParams | None = None,
    at: str | None = None,
    linearized_at: str | None = None,
    allow_unstable: bool = False,
    progress: bool | None = None,
) -> Comparison:
    """Run one scenario through several integrators and step sizes and tabulate the errors.

    Parameters
    ----------
    model, x0, u, t_final, params, at
        The scenario, as in :func:`symdyn.simulation.simulate.simulate`.
    dt : float or sequence of float
        Step sizes; each must divide ``t_final``.
    methods : sequence of str
        Any of :data:`DEFAULT_METHODS`.
    linearized_at : str, optional
        For a nonlinear model, also compare the exact solution of its linearisation at this
        operating point (the lecture's bicycle figure).
    allow_unstable : bool
        Also run the explicit methods whose ``dt`` is unstable at the start point (see the
        module docstring); by default their rows only say so.
    progress : bool, optional
        Show a progress bar over the runs (methods x steps) once the comparison takes longer
        than :data:`PROGRESS_DELAY` seconds (:func:`symdyn.progress.progress_bar`); default:
        only where somebody watches (a terminal or a Jupyter kernel, not CI).

    Returns
    -------
    Comparison

    Raises
    ------
    UnknownMethodError
        A name in ``methods`` no integrator has (with its close matches), before any run.

    Examples
    --------
    >>> from symdyn import load_model
    >>> c = compare(load_model("double_integrator"), {"v": 1.0}, {"u": "sin(t)"},
    ...             t_final=1.0, dt=[0.1], methods=["euler", "rk4"])
    >>> [r.method for r in c.rows]
    ['euler', 'rk4', 'analytic']
    """
    for method in methods:  # an unknown name is a typo to report, not a failed run
        check_method(method)
    steps = [float(dt)] if isinstance(dt, (int, float)) else [float(d) for d in dt]
    params = model.bind(params)  # checked once, for every run below
    x_start = initial_state(model, x0, at, params)
    default_u = model.operating_point_values(at, params)[1] if u is None and at else u
    law = as_input(model, default_u, params=params)
    lower, upper = model.input_bounds(params)
    saturated = Saturated(law, lower, upper)
    rows: list[ComparisonRow] = []
    trajectories: dict[tuple[str, float], np.ndarray] = {}
    grids: dict[float, np.ndarray] = {}
    references: dict[float, np.ndarray] = {}
    saturated_runs: list[str] = []
    with progress_bar(total=len(steps) * len(methods), desc=f"{model.name} compare",
                      unit="run", enabled=progress, delay=PROGRESS_DELAY,
                      leave=False) as bar:  # fmt: skip
        for step in steps:
            grid, _ = time_grid(t_final, step)
            grids[step] = grid
            references[step] = reference = _reference(model, x_start, saturated, grid, params)
            for method in methods:
                row, x = _run(model, x_start, law, t_final, step, method, params,
                              allow_unstable, reference, saturated_runs)  # fmt: skip
                rows.append(row)
                if x is not None:
                    trajectories[method, step] = x
                bar.update(1)
            begin = time.perf_counter()
            # the closed forms know nothing of input bounds: only where the inputs stay inside
            clipped = any(np.any(saturated.mask(t, x)) for t, x in zip(grid, reference))
            analytic = None if clipped else _analytic(model, linearized_at, x_start, law, grid,
                                                       params)  # fmt: skip
            if analytic is not None:
                label, X = analytic
                trajectories[label, step] = X
                rows.append(ComparisonRow(label, step, float(np.max(np.abs(X - reference))), 0,
                                          time.perf_counter() - begin, "closed form"))  # fmt: skip
    if saturated_runs:  # once for the whole comparison, not once per run
        warnings.warn(
            f"model {model.name!r}: inputs clipped to their bounds in {len(saturated_runs)} "
            f"of the compared runs ({', '.join(saturated_runs)}); every run, and the reference, "
            "is of the saturated system",
            SaturationWarning,
            stacklevel=2,
        )
    return Comparison(model.name, "scipy DOP853 (rtol 1e-12)", tuple(rows), trajectories, grids,
                      references, model.state_names,
                      tuple(s.unit for s in model.states))  # fmt: skip
