"""``symdyn montecarlo run|report|compare|lincov|convert``: campaigns from the command line.

Exit codes (also in each command's help): 0 done; 2 a usage error (bad options, a folder that
is not a campaign, another live writer holding the folder's lock, a chunk size too large for
the memory); 1 a chunk that could not be written mid-run (disk full, read-only folder: the
finished chunks are kept, ``--resume`` continues) or a damaged campaign file named by
``report`` (``--resume`` recomputes a damaged chunk); 130 after Ctrl-C (SIGINT) and 143 after
SIGTERM, the finished chunks kept, with the resume hint.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
import numpy as np

from ..errors import CampaignDataError, CampaignInterrupted, CampaignWriteError, SymdynError
from ._boundary import CommandError
from ._common import (
    Choice,
    build_option,
    figure_file,
    force_option,
    format_option,
    load,
    out_option,
    output_folder,
    plot_option,
    progress_option,
    usage_errors,
)
from ._output import echo_formatted

if TYPE_CHECKING:
    from ..montecarlo import CampaignData

__all__ = ["montecarlo"]

_RUN_EXITS = """\b
Exit codes: 0 done; 2 usage (bad options, a folder that is not this campaign, another live
writer holding its lock, a chunk too large for the memory); 1 a chunk that could not be
written (disk full, read-only folder: finished chunks kept, --resume continues); 130 Ctrl-C,
143 SIGTERM (finished chunks kept; --resume continues)."""

_REPORT_EXITS = """\b
Exit codes: 0 done; 2 usage (not a campaign, unknown columns, an unfinished campaign without
--partial); 1 a damaged file (named; `montecarlo run ... --resume` recomputes a damaged chunk)
or a figure that could not be drawn. The status table is printed first, whatever else fails."""


_COMPARE_EXITS = """\b
Exit codes: 0 done; 2 usage (fewer than two campaigns, a folder that is not a campaign,
unknown columns, labels that do not match); 1 a damaged file (named)."""

_CONVERT_EXITS = """\b
Exit codes: 0 converted (or nothing to convert: already Parquet); 2 usage (not a campaign,
an unfinished NPZ campaign, another live writer holding its lock); 1 a damaged chunk (named;
nothing is removed) or a folder that cannot be written."""


@click.group("montecarlo")
def montecarlo() -> None:
    """Monte-Carlo campaigns: run, report, compare, LinCov, convert."""


@montecarlo.command("run", epilog=_RUN_EXITS)
@click.argument("model_name", metavar="MODEL")
@click.option(
    "--spec",
    "spec_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="The dispersion spec, a TOML file (see symdyn.montecarlo.spec).",
)
@click.option("--n", "n", required=True, type=int, help="Number of samples (>= 1).")
@out_option(required=True, extra="Here: the campaign folder (Parquet chunk files, _manifest.json).")
@click.option(
    "--chunk",
    type=int,
    default=None,
    help="Samples per chunk (default 4096; a resumed run keeps its own).",
)
@click.option(
    "--workers",
    type=int,
    default=1,
    show_default=True,
    help="Local worker processes (or LocalCluster workers with --scheduler local).",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run on Dask distributed: a scheduler address, or 'local' for a "
    "LocalCluster of --workers workers (pip install 'symdyn[dist]').",
)
@click.option(
    "--backend",
    type=Choice(["auto", "c", "numpy"]),
    default="auto",
    show_default=True,
    help="The batch kernel (c), NumPy, or the fastest available.",
)
@click.option("--resume", is_flag=True, help="Finish an interrupted campaign in --out.")
@force_option(
    extra="Here: delete the campaign in --out (its manifest and chunks; only a "
    "folder with symdyn's _manifest.json) and start again."
)
@progress_option()
@click.option(
    "--allow-unstable",
    "allow_unstable",
    is_flag=True,
    help="Run even if the spec's dt is outside RK4's stability region along the nominal "
    "trajectory (refused by default, with the largest stable dt).",
)
@build_option()
def run_command(
    model_name: str, spec_path: Path, n: int, out: Path, chunk: int | None, workers: int,
    scheduler: str | None, backend: str, resume: bool, force: bool, progress: bool | None,
    allow_unstable: bool, options: dict[str, Any],
) -> None:  # fmt: skip
    """Run N samples of the dispersion SPEC of MODEL into the folder --out (created).

    Samples are reproducible one by one (the spec's seed): the result does not depend on
    --chunk, --workers or --scheduler, and an interrupted run (Ctrl-C, SIGTERM) finishes
    with --resume to the same bits; --resume also verifies the chunks on disk and recomputes
    damaged ones. --force deletes only a symdyn campaign (a folder with symdyn's
    _manifest.json): run_campaign refuses any other folder that is not empty. One writer at a
    time: a folder another live run is writing (its _writer.lock) is refused.
    """
    from ..montecarlo import dask_executor, load_spec, run_campaign

    model = load(model_name, options)
    with usage_errors():
        spec = load_spec(spec_path)
        spec.validate(model)
        output_folder(out, create=True)
        scale = dask_executor(scheduler, n_workers=workers) if scheduler else nullcontext(None)
        try:
            with scale as executor:
                result = run_campaign(
                    model, spec, n, out, chunk=chunk, workers=1 if scheduler else workers,
                    executor=executor, backend=backend, resume=resume, force=force,  # type: ignore[arg-type]
                    progress=progress, allow_unstable=allow_unstable,
                )  # fmt: skip
        except CampaignInterrupted as exc:
            click.echo(f"{exc}", err=True)
            raise SystemExit(128 + exc.signum) from None  # as a shell reports the signal
        except CampaignWriteError as exc:  # the system's refusal mid-run: not a usage error
            raise CommandError(str(exc)) from None
    click.echo(f"backend: {result.backend} ({result.backend_description})")

    def chunks(k: int) -> str:
        return f"{k} chunk{'' if k == 1 else 's'}"

    click.echo(
        f"{result.n} samples in {chunks(result.n_chunks)} of {result.chunk} in {out}: "
        f"{chunks(result.computed)} computed now, {result.n_chunks - result.computed} were "
        f"done; {result.samples_per_second:.4g} samples/s"
    )


@montecarlo.command("report", epilog=_REPORT_EXITS)
@click.argument("out", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@format_option("text", "json")
@click.option(
    "--footprint",
    default=None,
    metavar="X,Y",
    help="The two columns of the footprint (default: the spec's [report] footprint).",
)
@plot_option(check=True, extra="Here: the footprint and the histograms.")
@click.option(
    "--by",
    "by",
    default=None,
    metavar="COLUMN",
    help="Statistics per value of a discrete column (e.g. inputs.sigma).",
)
@click.option("--partial", is_flag=True, help="Report on the finished chunks of an unfinished run.")
@force_option(extra="Here: an existing --plot file.")
def report_command(
    out: Path, fmt: str, footprint: str | None, plot: Path | None, by: str | None,
    partial: bool, force: bool,
) -> None:  # fmt: skip
    """Statistics of the campaign in DIR: status counts, mean, covariance, percentiles, footprint.

    Only samples whose status is 'event' (or 'no_event' for a campaign without an event)
    enter the statistics; the others are counted, never averaged.
    """
    from ..montecarlo import load_campaign
    from ..montecarlo.report import campaign_report

    figure_file(plot, force=force)  # an existing figure needs --force, before any work
    with usage_errors():
        try:
            data = load_campaign(out, allow_partial=partial)
        except CampaignDataError as exc:  # a damaged file: not a usage error
            raise CommandError(str(exc)) from None
        pair = _pair(footprint)
        try:
            report = campaign_report(data, footprint=pair, by=by)
        except SymdynError:
            _echo_status(data, fmt)  # the status table first, whatever else fails
            raise
    echo_formatted(report, fmt, allow_nan=True)
    if plot is not None:
        _write_figure(data, plot, pair)
        click.echo(f"wrote {plot}", err=True)


@montecarlo.command("lincov")
@click.argument("model_name", metavar="MODEL")
@click.option("--spec", "spec_path", required=True,
              type=click.Path(dir_okay=False, path_type=Path),
              help="The dispersion spec, a TOML file or a built-in spec's name.")  # fmt: skip
@click.option("--compare", "campaign", default=None, metavar="DIR",
              type=click.Path(file_okay=False, exists=True, path_type=Path),
              help="A campaign of MODEL and this spec: its end states' mean and std beside "
                   "LinCov's.")  # fmt: skip
@format_option("text", "json")
@plot_option(check=True, extra="Here: the campaign's footprint (--compare) with LinCov's "
             "ellipses dashed.")  # fmt: skip
@click.option("--footprint", default=None, metavar="X,Y",
              help="The two states of the --plot footprint (default: the spec's).")  # fmt: skip
@force_option(extra="Here: an existing --plot file.")
@build_option()
def lincov_command(
    model_name: str, spec_path: Path, campaign: Path | None, fmt: str, plot: Path | None,
    footprint: str | None, force: bool, options: dict[str, Any],
) -> None:  # fmt: skip
    """Linear covariance analysis of a spec: its end state's spread, in one run.

    The spec's dispersions (initial states, parameters, constant inputs) are propagated to
    t_final along the nominal trajectory by the exact derivative of each RK4 step, under the
    spec's [control] if it has one; with a terminal event, to where each sample meets it
    (through the event time's sensitivity), with the event time's standard deviation.
    """
    from ..montecarlo import load_campaign, load_spec
    from ..montecarlo.closed_loop import closed_loop, needs_closed_loop
    from ..montecarlo.lincov import lincov

    model = load(model_name, options)
    with usage_errors():
        spec = load_spec(spec_path)
        if needs_closed_loop(spec):  # as the campaign ran it: its closed-loop model
            model, spec = closed_loop(model, spec, model.bind())
        result = lincov(model, spec)
        end = None
        if campaign is not None:
            try:
                data = load_campaign(campaign)
            except CampaignDataError as exc:  # a damaged file: not a usage error
                raise CommandError(str(exc)) from None
            if data.manifest["spec"] != spec.to_dict() or (
                data.manifest["model"]["name"] != model.name
            ):
                raise click.UsageError(f"the campaign in {campaign} was not run with model "
                                       f"{model.name!r} and this spec")  # fmt: skip
            end = np.column_stack([data.columns[s] for s in model.state_names])
    times = None if end is None or spec.event is None else data.columns["t_end"]
    echo_formatted(result.compared(end, times), fmt, allow_nan=True)
    if plot is not None:
        _lincov_plot(model, spec, result, end, plot, footprint, force)


def _lincov_plot(
    model: Any, spec: Any, result: Any, end: np.ndarray | None, plot: Path,
    footprint: str | None, force: bool,
) -> None:  # fmt: skip
    """The footprint of the compared campaign with LinCov's ellipses, written to ``plot``."""
    from ..montecarlo.plots import lincov_figure

    figure_file(plot, force=force)
    with usage_errors():
        if end is None:
            raise click.UsageError("--plot draws the campaign's footprint: give --compare DIR")
        names = spec.footprint if footprint is None else tuple(
            s.strip() for s in footprint.split(","))  # fmt: skip
        if names is None or len(names) != 2 or not all(n in model.state_names for n in names):
            raise click.BadParameter(f"give two states, e.g. {','.join(model.state_names[:2])}",
                                     param_hint="'--footprint'")  # fmt: skip
        j = [model.state_names.index(n) for n in names]
        xy = end[:, j][np.isfinite(end[:, j]).all(axis=1)]
        units = {s.name: s.unit for s in model.states}
        labels = (f"{names[0]} [{units[names[0]]}]", f"{names[1]} [{units[names[1]]}]")
        lincov_figure(xy, result.ellipses(tuple(names)), plot, labels=labels)
    click.echo(f"wrote {plot}", err=True)


@montecarlo.command("compare", epilog=_COMPARE_EXITS)
@click.argument("folders", metavar="DIR...", nargs=-1, required=True,
                type=click.Path(file_okay=False, path_type=Path))  # fmt: skip
@click.option("--label", "labels", multiple=True, metavar="TEXT",
              help="A name per campaign, in order (default: the folders' names).")  # fmt: skip
@click.option("--footprint", default=None, metavar="X,Y",
              help="The two columns (default: the first spec's [report] footprint).")  # fmt: skip
@format_option("text", "json")
@plot_option(check=True, extra="Here: the campaigns' samples and 2-sigma ellipses.")
@force_option(extra="Here: an existing --plot file.")
def compare_command(
    folders: tuple[Path, ...], labels: tuple[str, ...], footprint: str | None, fmt: str,
    plot: Path | None, force: bool,
) -> None:  # fmt: skip
    """Footprints of campaigns side by side: std ratios to the first.

    Each campaign's counted samples (status 'event', or 'no_event' without an event): the
    mean and std of the two footprint columns, and each std's ratio to the first campaign's
    with its 99 % interval (F distribution, normal samples): open loop against guided.
    """
    from ..montecarlo import load_campaign
    from ..montecarlo.comparison import compare_footprints

    figure_file(plot, force=force)  # an existing figure needs --force, before any work
    with usage_errors():
        if labels and len(labels) != len(folders):
            raise click.BadParameter(f"{len(labels)} labels for {len(folders)} campaigns: give "
                                     "one per DIR, or none", param_hint="'--label'")  # fmt: skip
        campaigns = []
        for folder in folders:
            try:
                campaigns.append(load_campaign(folder))
            except CampaignDataError as exc:  # a damaged file: not a usage error
                raise CommandError(str(exc)) from None
        comparison = compare_footprints(campaigns, labels or [f.name for f in folders],
                                        _pair(footprint))  # fmt: skip
        if plot is not None:
            comparison.figure(plot)
    echo_formatted(comparison, fmt, allow_nan=True)
    if plot is not None:
        click.echo(f"wrote {plot}", err=True)


def _pair(footprint: str | None) -> tuple[str, str] | None:
    """``--footprint X,Y`` as two names (None without it)."""
    if footprint is None:
        return None
    names = [s.strip() for s in footprint.split(",")]
    if len(names) != 2 or not all(names):
        raise click.BadParameter("give two column names, e.g. s,V", param_hint="'--footprint'")
    return names[0], names[1]


@montecarlo.command("convert", epilog=_CONVERT_EXITS)
@click.argument("out", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
def convert_command(out: Path) -> None:
    """Rewrite the campaign in DIR, written by an older symdyn in its NPZ format, as Parquet.

    Every chunk is checked against its checksum record first and written again with the same
    columns and values; the NPZ files and manifest.json are removed only once the Parquet
    chunks and _manifest.json are in place. A Parquet campaign is left as it is.
    """
    from ..montecarlo.convert import convert_campaign

    with usage_errors():
        try:
            converted = convert_campaign(out)
        except CampaignDataError as exc:  # a damaged file: not a usage error
            raise CommandError(str(exc)) from None
    what = f"converted {converted} chunks" if converted else "nothing to convert (Parquet already)"
    click.echo(f"{out}: {what}")


def _echo_status(data: CampaignData, fmt: str) -> None:
    """Print the status table alone (the statistics could not be computed)."""
    import json

    from ..montecarlo.report import status_table, status_text

    if fmt == "json":
        table = [{"code": c, "name": n, "count": k} for c, n, k in status_table(data)]
        click.echo(json.dumps({"n_samples": int(data.status.size), "statuses": table}, indent=2))
    else:
        click.echo(status_text(data))


def _write_figure(data: CampaignData, plot: Path, footprint: tuple[str, str] | None) -> None:
    """Write the report's figure: symdyn's refusals (the path, the columns) are usage errors
    (exit 2); anything else that fails while drawing is not (exit 1, the cause named)."""
    from ..montecarlo import campaign_figure

    with usage_errors():
        try:
            campaign_figure(data, plot, footprint=footprint)
        except SymdynError:
            raise
        except Exception as exc:  # matplotlib's, numpy's: whatever fails inside the drawing
            cause = f"{type(exc).__name__}: {exc}"
            raise click.ClickException(f"cannot plot the report: {cause}") from exc
