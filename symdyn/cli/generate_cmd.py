"""``symdyn generate MODEL|--all --target T --out DIR``: write or check generated code."""

from __future__ import annotations

import json
import os
import shlex
from pathlib import Path
from typing import Any

import click

from ..codegen import TARGETS, OutputError, check, generate, get_target
from ..model import Model
from ..registry import list_models
from ._common import build_option, load, param_option, usage_errors, with_options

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


def output_folder(path: Path, *, writable: bool) -> Path:
    """``path`` if it is an existing (writable) folder, else a usage error saying what to do."""
    hint = "'--out'"
    if not path.exists():
        raise click.BadParameter(
            f"output folder {path} does not exist; create it first (mkdir -p {path})",
            param_hint=hint,
        )
    if not path.is_dir():
        raise click.BadParameter(f"{path} is not a folder", param_hint=hint)
    if writable and not os.access(path, os.W_OK | os.X_OK):
        raise click.BadParameter(f"output folder {path} is not writable", param_hint=hint)
    return path


def _repeat(flag: str, pairs: dict[str, Any]) -> list[str]:
    # the KEY=VALUE options as they would be typed again (values as JSON, like -o reads them)
    out: list[str] = []
    for key, value in pairs.items():
        text = value if isinstance(value, str) else json.dumps(value)
        out += [flag, f"{key}={text}"]
    return out


def _subfolder(out_dir: Path, name: str) -> Path:
    folder = out_dir / name
    try:
        folder.mkdir(exist_ok=True)
    except OSError as exc:
        raise click.UsageError(f"cannot create {folder}: {exc.strerror or exc}") from None
    return folder


def _write(
    model: Model, target: str, folder: Path, params: dict[str, float], force: bool
) -> list[Path]:
    try:
        return generate(model, target, folder, params=params, force=force)
    except OutputError:
        raise  # a usage error (missing folder, files without --force): exit 2
    except OSError as exc:  # the disk, not the user: exit 1; the writes left nothing behind
        raise click.ClickException(f"cannot write into {folder}: {exc}") from None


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


@click.command("generate")
@click.argument("model_name", metavar="[MODEL]", required=False)
@with_options(
    click.option("--all", "all_models", is_flag=True,
                 help="Every built-in model, each into DIR/<model>/."),
    click.option("--target", type=click.Choice(list(TARGETS)), required=True,
                 help="Which code to generate (one target per call)."),
    click.option("--out", "out_dir", required=True, metavar="DIR",
                 type=click.Path(readable=False, path_type=Path),
                 help="An existing, writable folder."),
    click.option("--check", "check_only", is_flag=True,
                 help="Write nothing: print the diff against DIR, exit 1 if stale."),
    click.option("--force", is_flag=True, help="Replace existing files."),
    param_option(),
    build_option(),
)  # fmt: skip
@click.pass_context
def generate_command(
    ctx: click.Context,
    model_name: str | None,
    all_models: bool,
    target: str,
    out_dir: Path,
    check_only: bool,
    force: bool,
    params: dict[str, float],
    options: dict[str, Any],
) -> None:
    """Generate TARGET code for MODEL (or --all built-in models) into DIR.

    MODEL is a built-in name or a model file. --target is required, one per call, so that
    every call says which files it writes (symdyn pipeline runs every target). Parameters
    are runtime arguments of the generated code where the target allows; --param sets the
    values it is generated with. Existing files are replaced only with --force; writes are
    atomic. With --check nothing is written: the unified diff against DIR is printed and
    the exit code is 1 when anything is stale or missing, 0 ("fresh") otherwise.

    \b
    symdyn generate quadrotor --target python --out build/
    symdyn generate --all --target c --out generated --force
    symdyn generate --all --target python --out generated --check
    """
    if all_models and (params or options):
        raise click.UsageError("--param and -o apply to one MODEL, not to --all")
    jobs = _jobs(model_name, all_models, options)
    require_target(target)
    output_folder(out_dir, writable=not check_only)
    diffs: list[str] = []
    for name, build_options in jobs:
        model: Model = load(name, build_options)
        folder = out_dir / model.name if all_models else out_dir
        with usage_errors():
            if check_only:
                diffs.append(check(model, target, folder, params=params))
                continue
            if all_models:
                folder = _subfolder(out_dir, model.name)
            for path in _write(model, target, folder, params, force):
                click.echo(str(path))
    if not check_only:
        return
    stale = "".join(diffs)
    if stale:
        click.echo(stale, nl=False)
        again = ["--all" if all_models else str(model_name), "--target", target,
                 "--out", str(out_dir), *_repeat("--param", params), *_repeat("-o", options),
                 "--force"]  # fmt: skip
        click.echo(f"stale: regenerate with `symdyn generate {shlex.join(again)}`", err=True)
        ctx.exit(1)
    click.echo("fresh")
