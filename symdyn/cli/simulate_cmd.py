"""``symdyn simulate MODEL`` and ``symdyn compare MODEL``: one scenario, stepped and compared."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..files import save_figure
from ..simulation.compare import DEFAULT_METHODS, compare
from ..simulation.inputs import Expression
from ..simulation.simulate import CASADI_METHODS, HAND_WRITTEN_METHODS, simulate
from ._common import (
    at_option,
    build_option,
    format_option,
    input_option,
    load,
    out_option,
    output_file,
    param_option,
    state_option,
    usage_errors,
    with_options,
)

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


def _law(model: Any, laws: dict[str, str], at: str | None, params: dict[str, float]) -> Any:
    if not laws:
        return None
    return Expression(model, laws, defaults=at, params=params)


def _check_output(
    path: Path | None, suffixes: tuple[str, ...], what: str, *, create: bool = False
) -> None:
    if path is None:
        return
    if path.suffix.lower() not in suffixes:
        raise click.BadParameter(f"{path}: {what} must end in {' or '.join(suffixes)}")
    output_file(path, create=create)


@click.command("simulate")
@click.argument("model_name", metavar="MODEL")
@scenario_options
@click.option("--dt", type=float, required=True, help="Time step [s]; must divide --t-final.")
@click.option("--method", type=click.Choice(_METHODS), default="rk4", show_default=True)
@out_option(extra="Here: the trajectory, a .csv or .npz file.")
@click.option("--plot", type=click.Path(path_type=Path), default=None,
              help="Plot the states (grouped by unit) to a .png/.pdf/.svg file.")  # fmt: skip
@format_option("text", "json")
@click.option(
    "--event",
    default=None,
    metavar="NAME",
    help="Stop at this terminal event of the model (e.g. deploy of mars_entry).",
)
def simulate_command(
    model_name: str, x0: dict[str, float], laws: dict[str, str], at: str | None,
    t_final: float, params: dict[str, float], options: dict[str, Any], dt: float,
    method: str, out: Path | None, plot: Path | None, fmt: str, event: str | None,
) -> None:  # fmt: skip
    """Simulate MODEL from --x0 under the input laws --u on the grid 0, dt, ..., t_final.

    States not given start at --at's values, or 0; inputs without a law take --at's values,
    or 0. With --event the run stops at the model's terminal event, its last point the
    located crossing. --out is a file; its folder is created when missing.
    """
    _check_output(out, (".csv", ".npz"), "--out", create=True)
    _check_output(plot, (".png", ".pdf", ".svg"), "--plot")
    model = load(model_name, options)
    with usage_errors():
        law = _law(model, laws, at, params)
        traj = simulate(model, x0, law, t_final=t_final, dt=dt, method=method, params=params,
                        at=at, event=event)  # fmt: skip
    if out is not None:
        traj.to_npz(out) if out.suffix.lower() == ".npz" else traj.to_csv(out)
    if plot is not None:
        axes = traj.plot()
        save_figure(axes[0].figure, plot, dpi=120, tight=True)
    summary = {
        "model": model.name, "method": traj.method, "dt": dt, "t_final": t_final,
        "steps": traj.n_steps, "states": list(model.state_names),
        "x_final": [float(v) for v in traj.x_final], "u_saturated": int(traj.u_saturated),
        "t_end": float(traj.t[-1]), "notes": list(traj.notes),
    }  # fmt: skip
    if fmt == "json":
        click.echo(json.dumps(summary, indent=2, allow_nan=False))
        return
    click.echo(f"{model.name}: {traj.method}, dt = {dt:g} s, {traj.n_steps} steps to "
               f"t = {float(traj.t[-1]):.9g} s, {traj.n_evals} f evaluations")  # fmt: skip
    for note in traj.notes:
        click.echo(f"  {note}")
    width = max(len(n) for n in model.state_names)
    for name, value in zip(model.state_names, traj.x_final):
        click.echo(f"  {name.ljust(width)}  {value: .10g}")
    # a clipped run was reported by simulate's SaturationWarning, on stderr (usage_errors)


@click.command("compare")
@click.argument("model_name", metavar="MODEL")
@scenario_options
@click.option("--dt", "dts", type=float, multiple=True, required=True,
              help="Step size(s) [s], each dividing --t-final; repeatable.")  # fmt: skip
@click.option("--methods", default=",".join(DEFAULT_METHODS), show_default=True,
              help="Comma-separated methods.")  # fmt: skip
@click.option(
    "--linearized-at",
    "linearized_at",
    metavar="NAME",
    default=None,
    help="Also the exact solution of the linearisation at this operating point.",
)
@click.option(
    "--plot",
    type=click.Path(path_type=Path),
    default=None,
    help="The trajectories of the methods at the largest dt in one figure.",
)
@click.option("--plot-x", "plot_x", default=None, help="State on the horizontal axis of --plot.")
@click.option("--plot-y", "plot_y", default=None, help="State on the vertical axis of --plot.")
@click.option("--plot-error", "plot_error", type=click.Path(path_type=Path), default=None,
              help="Max error against dt, log-log.")  # fmt: skip
@format_option("text", "json")
def compare_command(
    model_name: str, x0: dict[str, float], laws: dict[str, str], at: str | None,
    t_final: float, params: dict[str, float], options: dict[str, Any], dts: tuple[float, ...],
    methods: str, linearized_at: str | None, plot: Path | None, plot_x: str | None,
    plot_y: str | None, plot_error: Path | None, fmt: str,
) -> None:  # fmt: skip
    """Run one scenario through several integrators; tabulate the errors against DOP853."""
    chosen = [m.strip() for m in methods.split(",") if m.strip()]
    unknown = [m for m in chosen if m not in _METHODS]
    if unknown:
        raise click.BadParameter(f"unknown methods {unknown}; choose from {list(_METHODS)}",
                                 param_hint="--methods")  # fmt: skip
    for path in (plot, plot_error):
        _check_output(path, (".png", ".pdf", ".svg"), "a plot")
    model = load(model_name, options)
    for name in (plot_x, plot_y):
        if name is not None and name not in model.state_names:
            raise click.BadParameter(f"{name!r} is not a state of {model.name}")
    with usage_errors():
        law = _law(model, laws, at, params)
        result = compare(model, x0, law, t_final=t_final, dt=list(dts), methods=chosen,
                         params=params, at=at, linearized_at=linearized_at)  # fmt: skip
    if plot is not None:
        ax = result.plot_trajectories(plot_x, plot_y)
        save_figure(ax.figure, plot, dpi=120, tight=True)
    if plot_error is not None:
        ax = result.plot_error()
        save_figure(ax.figure, plot_error, dpi=120, tight=True)
    if fmt == "json":
        click.echo(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    else:
        click.echo(result.table(), nl=False)
