"""Code generation: a model's numerics as committed, readable code.

Each target (``c``: CasADi's C with a Python wrapper; ``batch-c``: symdyn's batched
Monte-Carlo kernel; ``sim-c``: one trajectory's whole loop in scalar C; ``python``: a pure
NumPy module) is a folder under ``targets/`` with a
config, a printer and Jinja templates (:mod:`symdyn.codegen.target`). :func:`generate`
writes a target's files, :func:`check` diffs them against a folder (staleness). This stage
only writes code; :mod:`symdyn.compiled` builds and runs it.
"""

from __future__ import annotations

from .generate import TARGETS as TARGETS
from .generate import OutputError as OutputError
from .generate import check as check
from .generate import generate as generate
from .generate import get_target as get_target
from .generate import render_files as render_files
from .target import CodeTarget as CodeTarget
from .target import GeneratedFile as GeneratedFile

__all__ = [
    "TARGETS", "CodeTarget", "GeneratedFile", "OutputError", "check", "generate", "get_target",
    "render_files",
]  # fmt: skip
