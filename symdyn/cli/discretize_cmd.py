"""``symdyn discretize MODEL --dt DT``: Ad, Bd of the linearisation at an operating point."""

from __future__ import annotations

import json
from typing import Any

import click
import numpy as np
import sympy as sp

from ..checks import time_step
from ..linear.discretize import METHODS, discretize_linearization
from ..tables import matrix_json, matrix_latex, matrix_text, vector_json
from ._common import format_option, linearization, load, point_options, usage_errors

__all__ = ["discretize_command"]


def _dt_option(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    if value is None:
        return None
    return time_step(value, name="the time step", error=click.BadParameter)


@click.command("discretize")
@click.argument("model_name", metavar="MODEL")
@click.option(
    "--dt",
    type=float,
    default=None,
    callback=_dt_option,
    help="Time step in seconds (> 0). With --symbolic it may be omitted: Ad(dt, p).",
)
@click.option("--method", type=click.Choice(sorted(METHODS)), default="zoh", show_default=True)
@point_options
@click.option("--symbolic", is_flag=True, help="Exact Ad, Bd in the parameters (and dt).")
@format_option("text", "latex", "json", extra="Labelled tables, LaTeX bmatrix, or JSON.")
def discretize_command(
    model_name: str,
    dt: float | None,
    method: str,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    params: dict[str, float],
    options: dict[str, Any],
    symbolic: bool,
    fmt: str,
) -> None:
    """Discretise MODEL's linearisation: x_{k+1} = Ad x_k + Bd u_k (+ offset).

    The linearisation is at --at and/or the --x0, --u values; states and inputs not given
    take --at's values, or 0.

    \b
    symdyn discretize quadrotor --at hover --dt 0.02
    symdyn discretize double_integrator --dt 0.1
    """
    if dt is None and not symbolic:
        raise click.UsageError("give the time step with --dt (or use --symbolic for Ad(dt))")
    model = load(model_name, options)
    with usage_errors():
        if symbolic and "dt" in model.namespace:
            raise click.UsageError(f"model {model.name!r} already has a quantity named dt")
        lin = linearization(model, at, x_values, u_values, params, symbolic)
        step: Any = dt
        if symbolic:
            step = sp.Symbol("dt", positive=True) if dt is None else sp.Rational(repr(dt))
        d = discretize_linearization(lin, step, method)
    if fmt == "json":
        data = lin.to_dict()
        data.update(
            dt=float(d.dt) if not symbolic or dt is not None else str(d.dt),
            method=d.method, Ad=matrix_json(d.Ad), Bd=matrix_json(d.Bd),
        )  # fmt: skip
        if d.Bd1 is not None:
            data["Bd1"] = matrix_json(d.Bd1)
        if d.offset is not None:
            data["offset"] = vector_json(d.offset)
        click.echo(json.dumps(data, indent=2, allow_nan=False))
        return
    what = {"A_d": d.Ad, "B_d": d.Bd}
    if d.Bd1 is not None:
        what["B_{d1}"] = d.Bd1
    if d.offset is not None:
        what["c_d"] = d.offset
    if fmt == "latex":
        names = model.latex_names
        click.echo(",\\quad\n".join(matrix_latex(k, m, names) for k, m in what.items()))
        return
    text = f"{lin.model}: {d.method} discretisation, dt = {d.dt}\n"
    text += "x_{k+1} = Ad x_k + Bd u_k" + (" + offset" if d.offset is not None else "")
    text += " (deviations from x0, u0)\n"
    text += matrix_text("Ad", d.Ad, lin.state_names, lin.state_names)
    text += matrix_text("Bd", d.Bd, lin.state_names, lin.input_names)
    if d.Bd1 is not None:
        text += matrix_text("Bd1 (foh: xi = x - Bd1 u)", d.Bd1, lin.state_names, lin.input_names)
    if d.offset is not None:
        column = sp.Matrix(d.offset) if symbolic else np.asarray(d.offset).reshape(-1, 1)
        text += matrix_text("offset", column, lin.state_names, ["offset"])
    click.echo(text, nl=False)
