"""How generated C must be built: part of what the code generator promises about its code.

:mod:`symdyn.compiled.compile` passes these to the compiler; the targets quote them in their
headers and templates.
"""

from __future__ import annotations

__all__ = ["STRICT_FLAGS", "WARNING_FLAGS"]

#: Warnings are errors: generated code must compile cleanly.
WARNING_FLAGS: tuple[str, ...] = ("-Wall", "-Wextra", "-Werror")
#: The reference ("strict scalar") build: IEEE semantics, no reassociation, no contraction.
STRICT_FLAGS: tuple[str, ...] = ("-O2", "-fno-fast-math", "-ffp-contract=off")
