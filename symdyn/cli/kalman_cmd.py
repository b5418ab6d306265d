"""``symdyn kalman MODEL --dt DT``: the steady-state Kalman filter at an operating point."""

from __future__ import annotations

from typing import Any

import click

from ._common import (
    checked_dt,
    dt_option,
    format_option,
    load,
    parse_numbers,
    point_options,
    usage_errors,
)
from ._output import echo_formatted

__all__ = ["kalman_command"]


def _psd(ctx: click.Context, param: click.Parameter, value: float | None) -> float | None:
    if value is not None and (not value > 0 or value == float("inf")):
        raise click.BadParameter(f"the power spectral density must be positive, got {value}")
    return value


@click.command("kalman")
@click.argument("model_name", metavar="MODEL")
@dt_option(required=True, callback=checked_dt, extra="Here: the sampling interval of the readings.")
@point_options
@click.option("--measure", "measurements", multiple=True, metavar="NAME",
              help="A measurement the filter reads (symdyn show MODEL lists them); all by "
                   "default. Repeatable.")  # fmt: skip
@click.option("--noise", "noise_inputs", multiple=True, metavar="INPUT",
              help="An input a white disturbance enters with; by default the inputs that "
                   "declare a noise density (symdyn show MODEL), else all. "
                   "Repeatable.")  # fmt: skip
@click.option("--psd", type=float, default=None, callback=_psd,
              help="The disturbance's power spectral density on each --noise input "
                   "(input unit^2 s); by default each input's declared one.")  # fmt: skip
@click.option("--sigma", "sigmas", multiple=True, metavar="NAME=VALUE", callback=parse_numbers,
              help="A measurement's noise standard deviation instead of the declared one. "
                   "Repeatable.")  # fmt: skip
@format_option("text", "json",
               extra="Labelled tables (Qc, Ad, Qd, H, R, the gain K and covariance P) and the "
                     "observability rank, or JSON.")  # fmt: skip
def kalman_command(
    model_name: str,
    dt: float,
    at: str | None,
    x_values: dict[str, float],
    u_values: dict[str, float],
    params: dict[str, float],
    options: dict[str, Any],
    measurements: tuple[str, ...],
    noise_inputs: tuple[str, ...],
    psd: float | None,
    sigmas: dict[str, float],
    fmt: str,
) -> None:
    """Design MODEL's steady-state Kalman filter at a point, sampled every --dt.

    The model is linearised at --at and/or the --x0, --u values and discretised with a
    zero-order hold; the process noise (white, of each --noise input's declared density or
    --psd) by Van Loan's method; the readings are the --measure measurements with their
    declared noise (or --sigma). Prints Qc, Ad, Qd, H, R, the observability rank (naming the
    states no reading sees) and, where every unstable mode is seen, the steady-state gain and
    covariance.

    \b
    symdyn kalman double_integrator --at rest --dt 0.1
    symdyn kalman quadrotor --at hover --dt 0.02 --measure x_fix --measure psi_att
    """
    from ..estimation.design import kalman_design

    model = load(model_name, options)
    with usage_errors():
        design = kalman_design(
            model, dt, at=at, x=x_values, u=u_values, params=params,
            measurements=list(measurements) or None, noise_inputs=list(noise_inputs) or None,
            psd=psd, sigmas=sigmas,
        )  # fmt: skip
    echo_formatted(design, fmt)
