"""A code target: a config object, a printer and a templates folder.

A target is one folder under ``symdyn/codegen/targets/<name>/`` holding ``templates/`` and a
module that builds a :class:`CodeTarget`: its name, the templates folder, and ``build``, which
turns a model (with parameter values) into the files to write, each rendered from a template
with :func:`symdyn.codegen.render.render`. Adding a target (a pure NumPy module, CUDA, ...)
is adding a folder and one line in :data:`symdyn.codegen.TARGETS`; nothing else changes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from ..model.model import Model
from ..model.params import BoundParams

__all__ = ["CodeTarget", "GeneratedFile"]


@dataclass(frozen=True)
class GeneratedFile:
    """One file of a target's output: its name (relative to the output folder) and text."""

    name: str
    text: str


@dataclass(frozen=True)
class CodeTarget:
    """A code-generation target.

    Attributes
    ----------
    name : str
        Registry name, e.g. ``"c"``, ``"batch-c"``, ``"python"``.
    templates : Path
        The target's Jinja templates folder.
    build : callable
        ``build(model, params, header) -> list[GeneratedFile]``: ``params`` are the checked
        numeric parameter values, the model's :class:`~symdyn.model.params.BoundParams` (or
        None for the defaults), ``header`` the lines every file starts with (see
        :func:`symdyn.codegen.header.header_lines`), without comment markers.
    comment : mapping of file suffix to comment prefix
        How each kind of file comments its header (``{".c": "//", ".py": "#"}``).
    description : str
        One line.
    unavailable : callable, optional
        ``unavailable(model) -> str | None``: why the target has nothing to write for a model
        (the ``ekf-c`` target for a model without measurements), None when it has; ``symdyn
        pipeline`` skips the target with that reason.
    """

    name: str
    templates: Path
    build: Callable[[Model, BoundParams | None, list[str]], list[GeneratedFile]]
    comment: Mapping[str, str]
    description: str = ""
    unavailable: Callable[[Model], str | None] | None = None
