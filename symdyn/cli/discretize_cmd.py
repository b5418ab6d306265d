"""``symdyn discretize MODEL --dt DT``: Ad, Bd of the linearisation at an operating point."""

from __future__ import annotations

from typing import Any

import click
import sympy as sp

from ..linear.discretize import METHODS, discretize_linearization
from ._common import (
    checked_dt,
    dt_option,
    format_option,
    linearization,
    load,
    method_option,
    point_options,
    usage_errors,
)
from ._output import echo_formatted

__all__ = ["discretize_command"]


@click.command("discretize")
@click.argument("model_name", metavar="MODEL")
@dt_option(callback=checked_dt, extra="With --symbolic it may be omitted: Ad(dt, p).")
@method_option(sorted(METHODS), "zoh")
@point_options
@click.option("--symbolic", is_flag=True, help="Exact Ad, Bd in the parameters (and dt).")
@format_option("text", "latex", "json", "csv",
               extra="Labelled tables, LaTeX bmatrix, JSON, or CSV blocks (Ad, Bd; Bd1 for "
                     "foh; the offset away from an equilibrium) with row and column "
                     "names.")  # fmt: skip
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
    echo_formatted(d, fmt, model.latex_names)
