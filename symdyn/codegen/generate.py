"""Writing a target's files: checked output folder, atomic writes, staleness check.

:func:`generate` renders a target for a model and writes its files; :func:`check` renders
into memory and returns a unified diff against what is on disk (empty when fresh). Writes are
atomic (temporary file in the same folder, then ``os.replace``), the folder is checked for
writability before any work, existing files are only replaced with ``force=True``, and an
error leaves no partial output.
"""

from __future__ import annotations

import difflib
import importlib
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import SymdynError, UnknownMethodError
from ..model import Model
from .header import header_lines
from .target import CodeTarget, GeneratedFile

__all__ = ["TARGETS", "OutputError", "get_target", "render_files", "generate", "check"]

#: Target name -> module under symdyn.codegen.targets defining ``TARGET``.
TARGETS: dict[str, str] = {
    "c": "symdyn.codegen.targets.c",
    "batch-c": "symdyn.codegen.targets.batch_c",
    "python": "symdyn.codegen.targets.python",
}


class OutputError(SymdynError, OSError):
    """The output folder is missing or not writable, or files exist without ``force``."""


def get_target(name: str) -> CodeTarget:
    """The target registered as ``name``."""
    if name not in TARGETS:
        raise UnknownMethodError(f"unknown target {name!r}; targets are {', '.join(TARGETS)}")
    return importlib.import_module(TARGETS[name]).TARGET


def _commented(target: CodeTarget, name: str, header: list[str]) -> str:
    prefix = target.comment.get(Path(name).suffix, "//")
    return "".join(f"{prefix} {line}\n" for line in header)


def render_files(
    model: Model, target: str, params: Mapping[str, Any] | None = None
) -> list[GeneratedFile]:
    """The files of ``target`` for ``model``, rendered in memory, each starting with its header.

    Parameters are checked (``model.param_values``) and baked in; the remaining free symbols of
    ``f`` must be states, inputs or ``t`` (an unsubstituted symbol is an error).
    """
    code_target = get_target(target)
    values = model.param_values(params)
    header = header_lines(model, target, values)
    files = code_target.build(model, values, header)
    out = []
    for file in files:
        text = file.text
        if not text.startswith(_commented(code_target, file.name, header)):
            text = _commented(code_target, file.name, header) + text
        out.append(GeneratedFile(file.name, text))
    return out


def _check_folder(out_dir: Path) -> None:
    if not out_dir.is_dir():
        raise OutputError(f"output folder {out_dir} does not exist (create it first)")
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise OutputError(f"output folder {out_dir} is not writable")


def generate(
    model: Model,
    target: str,
    out_dir: Path,
    *,
    params: Mapping[str, Any] | None = None,
    force: bool = False,
) -> list[Path]:
    """Render ``target`` for ``model`` and write its files into ``out_dir``.

    Raises
    ------
    OutputError
        Missing or unwritable folder (checked before any work), or existing files without
        ``force``.
    UnknownMethodError
        Unknown target.
    """
    out_dir = Path(out_dir)
    _check_folder(out_dir)
    files = render_files(model, target, params)
    existing = [f.name for f in files if (out_dir / f.name).exists()]
    if existing and not force:
        raise OutputError(
            f"{', '.join(existing)} already exist in {out_dir}; use --force to replace them"
        )
    staged: list[tuple[str, Path]] = []
    try:
        for f in files:
            destination = out_dir / f.name
            destination.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=destination.parent, prefix=f".{destination.name}.")
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(f.text)
            staged.append((tmp, destination))
        for tmp, destination in staged:
            os.replace(tmp, destination)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return [out_dir / f.name for f in files]


def _without_tools_line(text: str) -> list[str]:
    # The header's "tools: ..." line states versions; a newer tool that writes the same code
    # does not make a file stale (a changed model, parameter or generated code does).
    lines = text.splitlines()
    return [line for line in lines[:5] if " tools: " not in line] + lines[5:]


def check(
    model: Model, target: str, out_dir: Path, *, params: Mapping[str, Any] | None = None
) -> str:
    """A unified diff of what :func:`generate` would write against ``out_dir`` ('' if fresh).

    Only the header's tool-versions line is ignored; any other difference is staleness.
    """
    out_dir = Path(out_dir)
    diff: list[str] = []
    for f in render_files(model, target, params):
        path = out_dir / f.name
        old = path.read_text(encoding="utf-8") if path.exists() else ""
        if _without_tools_line(old) != _without_tools_line(f.text):
            diff += difflib.unified_diff(
                old.splitlines(keepends=True), f.text.splitlines(keepends=True),
                fromfile=str(path) if path.exists() else "/dev/null", tofile=f"{path} (new)",
            )  # fmt: skip
    return "".join(diff)
