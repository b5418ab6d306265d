"""Compiling generated C with the system compiler (found, not assumed)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from ..codegen.build_flags import STRICT_FLAGS, WARNING_FLAGS
from ..errors import SymdynError

__all__ = ["CompilerNotFoundError", "CompileError", "find_compiler", "has_compiler",
           "compile_shared", "STRICT_FLAGS", "WARNING_FLAGS"]  # fmt: skip

#: Compilers looked for, in order, when $CC is not set.
CANDIDATES: tuple[str, ...] = ("cc", "gcc", "clang")


class CompilerNotFoundError(SymdynError, FileNotFoundError):
    """No C compiler was found."""


class CompileError(SymdynError, RuntimeError):
    """The C compiler rejected generated code."""


def find_compiler() -> str:
    """The C compiler: ``$CC`` if set, else the first of ``cc``, ``gcc``, ``clang`` on PATH.

    Raises
    ------
    CompilerNotFoundError
        Naming what was looked for.
    """
    env = os.environ.get("CC")
    names = [env] if env else list(CANDIDATES)
    for name in names:
        path = shutil.which(name)
        if path:
            return path
    looked = f"$CC={env!r}" if env else ", ".join(CANDIDATES)
    raise CompilerNotFoundError(
        f"no C compiler found (looked for {looked} on PATH); install one (e.g. gcc) or set CC"
    )


def has_compiler() -> bool:
    """Whether :func:`find_compiler` finds a C compiler (to choose or skip the C paths)."""
    try:
        find_compiler()
    except CompilerNotFoundError:
        return False
    return True


def compile_shared(
    sources: Sequence[Path],
    output: Path,
    *,
    flags: Sequence[str] = STRICT_FLAGS,
    libraries: Sequence[str] = ("m",),
    include: Sequence[Path] = (),
) -> Path:
    """Compile C sources into a shared library ``output`` (arguments as a list, no shell).

    Raises
    ------
    CompilerNotFoundError, CompileError
    """
    compiler = find_compiler()
    shared = ["-dynamiclib"] if sys.platform == "darwin" else ["-shared"]
    command = [compiler, *shared, "-fPIC", *WARNING_FLAGS, *flags,
               *(f"-I{p}" for p in include), *map(str, sources), "-o", str(output),
               *(f"-l{lib}" for lib in libraries)]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise CompileError(
            f"{Path(compiler).name} failed ({' '.join(command)}):\n{result.stderr.strip()}"
        )
    return output
