"""``symdyn simulate MODEL`` and ``symdyn compare MODEL``: one scenario, stepped and compared."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..errors import SymdynError
from ..files import save_figure
from ..model.params import BoundParams
from ..simulation.compare import DEFAULT_METHODS, compare
from ..simulation.inputs import Expression
from ..simulation.simulate import CASADI_METHODS, HAND_WRITTEN_METHODS, simulate
from ..simulation.trajectory import Trajectory
from ..simulation.trajectory_export import check_column_names
from ..suggest import with_hint
from ._boundary import debugging
from ._common import (
    Choice,
    at_option,
    build_option,
    deprecated_list,
    dt_option,
    figure_file,
    figure_suffix,
    force_option,
    format_option,
    input_option,
    load,
    method_option,
    out_option,
    output_file,
    param_option,
    plot_option,
    progress_option,
    state_option,
    usage_errors,
    with_options,
)
from ._output import echo_formatted
from ._paths import trajectory_packages, trajectory_suffix

__all__ = ["simulate_command", "compare_command"]

_METHODS = (*HAND_WRITTEN_METHODS, *CASADI_METHODS)


scenario_options = with_options(
    state_option("x0"),
    input_option("laws", laws=True,
                 extra="E.g. 'delta=0.1*sin(0.5*t)' or 'delta=-0.5*y' (closed loop)."),
    at_option(),
    click.option("--t-final", "t_final", type=float, required=True, help="Horizon [s]."),
    param_option(),
    build_option(),
)  # fmt: skip
"""The scenario options shared by simulate and compare."""

allow_unstable_option = click.option(
    "--allow-unstable", "allow_unstable", is_flag=True,
    help="Run an explicit method (euler, rk2, rk4, casadi-rk) even where dt is outside its "
    "stability region at the start point (refused by default, exit 2); a run that then "
    "diverges is stopped with an error.",
)  # fmt: skip


def _write(traj: Trajectory, path: Path, model: Any) -> None:
    """Write the trajectory in the format its suffix names (checked by trajectory_suffix)."""
    suffix = path.suffix.lower()
    if suffix == ".npz":
        traj.to_npz(path)
    elif suffix == ".parquet":
        traj.to_parquet(path)
    elif suffix == ".nc":
        traj.to_netcdf(path, model=model)  # the model's descriptions become long_name
    else:
        traj.to_csv(path)


#: The table layout (:data:`~symdyn.simulation.trajectory_export.RESERVED_COLUMNS`) of the
#: --out formats that refuse some state and input names (CSV and NPZ refuse none).
_LAYOUTS = {".parquet": "dataframe", ".nc": "dataset"}


def _check_columns(model: Any, out: Path | None) -> None:
    """Refuse, before the run, a model whose names the --out writer would refuse after it."""
    layout = _LAYOUTS.get(out.suffix.lower()) if out is not None else None
    if layout is None:
        return
    try:
        check_column_names(model.name, model.state_names, model.input_names, layout)
    except SymdynError as exc:
        if debugging():
            raise
        raise click.BadParameter(str(exc), param_hint="'--out'") from None


def _law(model: Any, laws: dict[str, str], at: str | None, params: BoundParams) -> Any:
    """The --u laws as one input law; a law symdyn refuses is a usage error naming --u."""
    if not laws:
        return None
    try:
        return Expression(model, laws, defaults=at, params=params)
    except SymdynError as exc:
        if debugging():
            raise
        raise click.BadParameter(str(exc), param_hint="'--u'") from None


@click.command("simulate")
@click.argument("model_name", metavar="MODEL")
@scenario_options
@dt_option(required=True)
@method_option(_METHODS, "rk4")
@out_option(
    extra="Here: the trajectory, a .csv, .npz, .parquet or .nc (netCDF) file; "
    ".parquet and .nc need pip install 'symdyn[data]'."
)
@plot_option(extra="Here: the states, grouped by unit.")
@force_option(extra="Here: an existing --out or --plot file.")
@format_option("text", "json")
@click.option(
    "--event",
    default=None,
    metavar="NAME",
    help="Stop at this terminal event of the model (e.g. deploy of mars_entry).",
)
@allow_unstable_option
@click.option(
    "--backend",
    type=Choice(["numpy", "c", "auto"]),
    default="numpy",
    show_default=True,
    help="Where the fixed-step loop runs: NumPy, the whole loop in generated C (euler, rk2, "
    "rk4, backward-euler; constant, sampled, feedback or expression inputs; needs a C "
    "compiler, cached builds), or auto: C where it runs the request, else NumPy.",
)
def simulate_command(
    model_name: str, x0: dict[str, float], laws: dict[str, str], at: str | None,
    t_final: float, params: dict[str, float], options: dict[str, Any], dt: float,
    method: str, out: Path | None, plot: Path | None, force: bool, fmt: str, event: str | None,
    allow_unstable: bool, backend: str,
) -> None:  # fmt: skip
    """Simulate MODEL from --x0 under the input laws --u on the grid 0, dt, ..., t_final.

    States not given start at --at's values, or 0; inputs without a law take --at's values,
    or 0. With --event the run stops at the model's terminal event, its last point the
    located crossing. --out and --plot are files; their folders are created when missing,
    and both are checked before the run (a .parquet or .nc --out also for its packages and
    for the names its table reserves: no state or input t or run in .parquet, time or run in
    .nc); an existing file is replaced only with --force.
    """
    trajectory_suffix(out)
    trajectory_packages(out)
    figure_suffix(plot)
    model = load(model_name, options)
    _check_columns(model, out)
    if out is not None:
        output_file(out, create=True, hint="'--out'", force=force)
    figure_file(plot, force=force)
    with usage_errors():
        bound = model.bind(params)  # checked once, for the law and the run
        law = _law(model, laws, at, bound)
        traj = simulate(model, x0, law, t_final=t_final, dt=dt, method=method, params=bound,
                        at=at, event=event, allow_unstable=allow_unstable,
                        backend=backend)  # fmt: skip
    if out is not None:
        _write(traj, out, model)
    if plot is not None:
        axes = traj.plot()
        save_figure(axes[0].figure, plot, dpi=120, tight=True)
    if fmt == "json":
        click.echo(json.dumps(traj.summary_dict(t_final), indent=2, allow_nan=False))
    else:
        click.echo(traj.to_text())
    # a clipped run was reported by simulate's SaturationWarning, on stderr (usage_errors)


@click.command("compare")
@click.argument("model_name", metavar="MODEL")
@scenario_options
@dt_option("dts", multiple=True, required=True, extra="Here: a table row per method and step.")
@method_option(_METHODS, tuple(DEFAULT_METHODS), "methods", multiple=True,
               extra="E.g. --method rk4 --method euler.")  # fmt: skip
@deprecated_list("--methods", "--method", "methods", _METHODS)
@click.option(
    "--linearized-at",
    "linearized_at",
    metavar="NAME",
    default=None,
    help="Also the exact solution of the linearisation at this operating point.",
)
@plot_option(extra="Here: the trajectories of the methods at the largest dt in one figure.")
@click.option("--plot-x", "plot_x", default=None, help="State on the horizontal axis of --plot.")
@click.option("--plot-y", "plot_y", default=None, help="State on the vertical axis of --plot.")
@click.option("--plot-error", "plot_error", metavar="PATH", default=None,
              type=click.Path(readable=False, path_type=Path),
              help="The max error against dt, log-log, to a figure file (as --plot).")  # fmt: skip
@force_option(extra="Here: an existing --plot or --plot-error file.")
@format_option("text", "json")
@allow_unstable_option
@progress_option(extra="Here: over the runs, once they take over a second.")
def compare_command(
    model_name: str, x0: dict[str, float], laws: dict[str, str], at: str | None,
    t_final: float, params: dict[str, float], options: dict[str, Any], dts: tuple[float, ...],
    methods: tuple[str, ...], linearized_at: str | None, plot: Path | None, plot_x: str | None,
    plot_y: str | None, plot_error: Path | None, force: bool, fmt: str, allow_unstable: bool,
    progress: bool | None,
) -> None:  # fmt: skip
    """Run one scenario through several integrators; tabulate the errors against DOP853.

    --plot and --plot-error are checked before the runs; an existing file is replaced only
    with --force. An explicit method whose dt is unstable at the start point is not run: its
    row says so and gives the largest stable dt (--allow-unstable runs it).
    """
    chosen = list(methods)
    figure_suffix(plot)
    figure_suffix(plot_error, "'--plot-error'")
    model = load(model_name, options)
    for name in (plot_x, plot_y):
        if name is not None and name not in model.state_names:
            message = f"{name!r} is not a state of {model.name}"
            raise click.BadParameter(with_hint(message, name, model.state_names))
    figure_file(plot, force=force)
    figure_file(plot_error, "'--plot-error'", force=force)
    with usage_errors():
        bound = model.bind(params)  # checked once, for the law and every run
        law = _law(model, laws, at, bound)
        result = compare(model, x0, law, t_final=t_final, dt=list(dts), methods=chosen,
                         params=bound, at=at, linearized_at=linearized_at,
                         allow_unstable=allow_unstable, progress=progress)  # fmt: skip
    if plot is not None:
        ax = result.plot_trajectories(plot_x, plot_y)
        save_figure(ax.figure, plot, dpi=120, tight=True)
    if plot_error is not None:
        ax = result.plot_error()
        save_figure(ax.figure, plot_error, dpi=120, tight=True)
    echo_formatted(result, fmt)
