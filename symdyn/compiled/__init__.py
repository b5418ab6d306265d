"""The compiled stage: load and run generated C.

:mod:`.compile` finds the C compiler and builds shared libraries; :class:`CompiledModel` runs
the ``c`` target's code, :class:`BatchKernel` the ``batch-c`` Monte-Carlo kernel,
:class:`CompiledEKF` the ``ekf-c`` extended Kalman filter. The code
itself is written by :mod:`symdyn.codegen`, which never runs it.
"""

from __future__ import annotations

from .batch import BatchKernel as BatchKernel
from .batch import BatchResult as BatchResult
from .casadi_c import CompiledModel as CompiledModel
from .compile import CompileError as CompileError
from .compile import CompilerNotFoundError as CompilerNotFoundError
from .compile import compile_shared as compile_shared
from .compile import find_compiler as find_compiler
from .compile import has_compiler as has_compiler
from .ekf import CompiledEKF as CompiledEKF

__all__ = [
    "BatchKernel", "BatchResult", "CompileError", "CompiledEKF", "CompiledModel",
    "CompilerNotFoundError",
    "compile_shared", "find_compiler", "has_compiler",
]  # fmt: skip
