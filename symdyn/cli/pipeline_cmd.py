"""``symdyn pipeline MODEL``: derive, linearise, discretise, generate and compile, timed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..checks import time_step
from ..errors import UnknownModelError
from ..pipeline import run_pipeline
from ._common import build_option, output_folder, param_option, usage_errors, with_options

__all__ = ["pipeline_command"]


def _dt_option(ctx: click.Context, param: click.Parameter, value: float) -> float:
    return time_step(value, name="the time step", error=click.BadParameter)


@click.command("pipeline")
@click.argument("model_name", metavar="MODEL")
@with_options(
    click.option("--at", "at", metavar="NAME", default=None,
                 help="The operating point (default: the model's first one)."),
    click.option("--dt", type=float, default=0.01, show_default=True, callback=_dt_option,
                 help="Time step of the zero-order-hold discretisation, in seconds."),
    click.option("--out", "out_dir", metavar="DIR", default=None,
                 type=click.Path(readable=False, path_type=Path),
                 help="An existing, writable folder for the code (default: a new temporary one)."),
    click.option("--force", is_flag=True, help="Replace existing files in DIR."),
    param_option(),
    build_option(),
    click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
                 show_default=True, help="A short summary, or the whole report as JSON."),
)  # fmt: skip
def pipeline_command(
    model_name: str,
    at: str | None,
    dt: float,
    out_dir: Path | None,
    force: bool,
    params: dict[str, float],
    options: dict[str, Any],
    fmt: str,
) -> None:
    """Run MODEL through symdyn: derive, linearise, discretise, generate code, compile.

    Prints the sizes, whether the operating point is an equilibrium, the largest real part
    of A's eigenvalues, Ad's spectral radius, the files written and each stage's time.

    \b
    symdyn pipeline quadrotor
    symdyn pipeline bicycle --at straight --dt 0.05 --out build/ --format json
    """
    if out_dir is not None:
        output_folder(out_dir, writable=True)
    with usage_errors():
        try:
            report = run_pipeline(
                model_name, at=at, dt=dt, out_dir=out_dir, params=params, options=options,
                force=force,
            )  # fmt: skip
        except UnknownModelError as exc:
            raise click.BadParameter(str(exc), param_hint="MODEL") from None
    if fmt == "json":
        click.echo(json.dumps(report.to_dict(), indent=2, allow_nan=False))
        return
    click.echo(report.summary(), nl=False)
