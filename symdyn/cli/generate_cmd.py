"""``symdyn generate MODEL|--all --target T --out DIR``: write or check generated code."""

from __future__ import annotations

import json
import shlex
from pathlib import Path
from typing import Any

import click

from ..codegen import TARGETS, check, generate, get_target
from ..model.model import Model
from ..model.registry import list_models
from ..progress import progress_bar
from ._common import (
    Choice,
    build_option,
    force_option,
    load,
    out_option,
    output_folder,
    param_option,
    progress_option,
    usage_errors,
    with_options,
)

__all__ = ["generate_command", "output_folder", "require_target"]


def require_target(name: str) -> None:
    """Import target ``name``, or fail with a usage error saying why it is not available."""
    try:
        get_target(name)
    except (ImportError, AttributeError) as exc:  # its module missing, or lacking TARGET
        raise click.BadParameter(
            f"target {name!r} is not available in this installation ({exc})",
            param_hint="'--target'",
        ) from None


def _repeat(flag: str, pairs: dict[str, Any]) -> list[str]:
    # the KEY=VALUE options as they would be typed again (values as JSON, like -o reads them)
    out: list[str] = []
    for key, value in pairs.items():
        text = value if isinstance(value, str) else json.dumps(value)
        out += [flag, f"{key}={text}"]
    return out


def _jobs(
    model_name: str | None, all_models: bool, options: dict[str, Any]
) -> list[tuple[str, dict[str, Any]]]:
    """(model name or path, build options) for each model to generate."""
    if all_models and model_name is not None:
        raise click.UsageError("give either MODEL or --all, not both")
    if not all_models and model_name is None:
        raise click.UsageError("give a MODEL (a built-in name or a model file) or --all")
    if all_models:
        return [(info.name, {}) for info in list_models()]
    return [(model_name, options)]  # type: ignore[list-item]


def _write(
    models: list[Model], target: str, out_dir: Path, all_models: bool, params: dict[str, float],
    force: bool, progress: bool | None,
) -> None:  # fmt: skip
    """Generate ``target`` for each model, printing the paths written (the bar on stderr)."""
    with progress_bar(total=len(models), desc=f"generate {target}", unit="model",
                      enabled=progress) as bar:  # fmt: skip
        for model in models:
            bar.set_postfix_str(model.name)
            with usage_errors():
                bound = model.bind(params)
                folder = output_folder(out_dir / model.name, create=True) if all_models else out_dir
                # a refusal (files without --force) is a usage error, exit 2; a failed write (a
                # full disk) exit 1 with its path (the error boundary); the writes are atomic
                paths = generate(model, target, folder, params=bound, force=force)
            with bar.external_write_mode():  # the paths on stdout, not through the bar
                for path in paths:
                    click.echo(str(path))
            bar.update(1)


def _check(
    models: list[Model], targets: list[str], out_dir: Path, all_models: bool,
    params: dict[str, float], progress: bool | None, every: bool,
) -> dict[str, str]:  # fmt: skip
    """Target -> the diff of every model's stale files of that target (the bar on stderr);
    with ``every`` (no --target given) a target with nothing to write for a model (the
    ``ekf-c`` filter of a model without measurements) is not checked for it."""
    stale_targets: dict[str, str] = {}
    with progress_bar(total=len(models) * len(targets), desc="check", unit="target",
                      enabled=progress) as bar:  # fmt: skip
        for model in models:
            folder = out_dir / model.name if all_models else out_dir
            with usage_errors():
                bound = model.bind(params)  # checked once per model, for every target
                for each in targets:
                    bar.set_postfix_str(f"{model.name} {each}")
                    skip = get_target(each).unavailable
                    if every and skip is not None and skip(model) is not None:
                        bar.update(1)
                        continue
                    diff = check(model, each, folder, params=bound)
                    if diff:
                        stale_targets[each] = stale_targets.get(each, "") + diff
                    bar.update(1)
    return stale_targets


@click.command("generate")
@click.argument("model_name", metavar="[MODEL]", required=False)
@with_options(
    click.option("--all", "all_models", is_flag=True,
                 help="Every built-in model, each into PATH/<model>/."),
    click.option("--target", type=Choice(list(TARGETS)), default=None,
                 help="Which code to generate (one target per call); with --check, the "
                      "target to check (default: every target)."),
    out_option("out_dir", required=True,
               extra="Here: a folder (with --check it must exist: it is only read)."),
    click.option("--check", "check_only", is_flag=True,
                 help="Write nothing: print the diff against PATH, exit 1 if stale."),
    force_option(extra="Here: files with the \"generated by symdyn\" header."),
    param_option(),
    build_option(),
    progress_option(extra="Here: over the models and targets."),
)  # fmt: skip
@click.pass_context
def generate_command(
    ctx: click.Context,
    model_name: str | None,
    all_models: bool,
    target: str | None,
    out_dir: Path,
    check_only: bool,
    force: bool,
    params: dict[str, float],
    options: dict[str, Any],
    progress: bool | None,
) -> None:
    """Generate TARGET code for MODEL (or --all built-in models) into the folder --out.

    MODEL is a built-in name or a model file. To write, --target is required, one per call,
    so that every call says which files it writes (symdyn pipeline runs every target).
    Parameters are runtime arguments of the generated code where the target allows; --param
    sets the values it is generated with. The --out folder is created when missing. Existing
    files are replaced only with --force, and
    only files that symdyn generated (never the model's own source, never a file without the
    "generated by symdyn" header); writes are atomic. With --check nothing is written: the
    unified diff against --out is printed and the exit code is 1 when anything is stale or
    missing, 0 ("fresh") otherwise; without --target it checks every target.

    \b
    symdyn generate quadrotor --target python --out build/
    symdyn generate --all --target c --out generated --force
    symdyn generate --all --out generated --check
    """
    if all_models and (params or options):
        raise click.UsageError("--param and -o apply to one MODEL, not to --all")
    jobs = _jobs(model_name, all_models, options)
    if target is None and not check_only:
        raise click.UsageError(
            "give --target (one of: " + ", ".join(TARGETS) + "); only --check may leave it "
            "out, to check every target"
        )
    targets = [target] if target is not None else list(TARGETS)
    for name in targets:
        require_target(name)
    # every model is loaded before --out is created: a bad MODEL leaves nothing behind
    models: list[Model] = [load(name, build_options) for name, build_options in jobs]
    output_folder(out_dir, create=not check_only, writable=not check_only)
    if not check_only:
        _write(models, targets[0], out_dir, all_models, params, force, progress)
        return
    stale_targets = _check(models, targets, out_dir, all_models, params, progress,
                           every=target is None)  # fmt: skip
    if stale_targets:
        click.echo("".join(stale_targets.values()), nl=False)
        for each in stale_targets:
            again = ["--all" if all_models else str(model_name), "--target", each,
                     "--out", str(out_dir), *_repeat("--param", params),
                     *_repeat("-o", options), "--force"]  # fmt: skip
            click.echo(f"stale: regenerate with `symdyn generate {shlex.join(again)}`", err=True)
        ctx.exit(1)
    click.echo("fresh")
