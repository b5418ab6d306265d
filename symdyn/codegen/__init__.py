"""Code generation: a model's numerics as committed, readable, compiled code.

Each target (``c``: CasADi's C with a Python wrapper; ``batch-c``: symdyn's batched
Monte-Carlo kernel; ``python``: a pure NumPy module) is a folder under ``targets/`` with a
config, a printer and Jinja templates (:mod:`symdyn.codegen.target`). :func:`generate`
writes a target's files, :func:`check` diffs them against a folder (staleness).
"""

from __future__ import annotations

from .batch import BatchKernel as BatchKernel
from .batch import BatchResult as BatchResult
from .casadi_c import CompiledModel as CompiledModel
from .compile import CompileError as CompileError
from .compile import CompilerNotFoundError as CompilerNotFoundError
from .compile import compile_shared as compile_shared
from .compile import find_compiler as find_compiler
from .generate import TARGETS as TARGETS
from .generate import OutputError as OutputError
from .generate import check as check
from .generate import generate as generate
from .generate import get_target as get_target
from .generate import render_files as render_files
from .target import CodeTarget as CodeTarget
from .target import GeneratedFile as GeneratedFile

__all__ = [
    "TARGETS", "BatchKernel", "BatchResult", "CodeTarget", "CompiledModel", "CompileError",
    "CompilerNotFoundError", "GeneratedFile", "OutputError", "check", "compile_shared",
    "find_compiler", "generate", "get_target", "render_files",
]  # fmt: skip
