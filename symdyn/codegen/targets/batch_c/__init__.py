"""The ``batch-c`` target: a Monte-Carlo kernel advancing N trajectories at once with RK4.

Two rendered files, ``<model>_batch.c`` and ``<model>_batch.h``, hold the function
``<model>_batch_rk4`` (documented in the header) that advances N trajectories of
``x' = f(t, x, u, p)`` by the classical fixed-step RK4 of :mod:`symdyn.simulation.integrators`
(the same tableau, the same order of operations), every parameter a per-trajectory runtime
value, and ``<model>_batch_f``, the right-hand side its stages evaluate (the same code), for N
trajectories at one time (a model's declared quaternions divided by their norm after each
step, as :mod:`symdyn.simulation.quaternion_norm` does), and, for a model with events,
``<model>_batch_rk4_events``, the same steps with each trajectory stopped at its first
crossing of a terminal event, located in C on the step's cubic Hermite interpolant by the
method of
:func:`symdyn.simulation.event_location.locate_crossings`. The layout is structure of arrays
(component ``j`` of trajectory ``i`` at ``[j*N + i]``); blocks of :data:`BLOCK` trajectories
are the unit of vectorisation and of work per thread.
:mod:`symdyn.compiled.batch` compiles and runs it from NumPy.

Build flags (both sets are passed after :data:`symdyn.codegen.build_flags.WARNING_FLAGS`):

- :data:`STRICT_FLAGS`, the reference: :data:`symdyn.codegen.build_flags.STRICT_FLAGS` (``-O2``,
  IEEE semantics, no FMA contraction), no OpenMP: scalar libm, one thread.
- :func:`fast_flags`: ``-O3 -fopenmp`` (``omp simd`` loops, threads), ``-fno-math-errno``
  (``sin``/``cos`` must not write ``errno`` to be vectorised, and ``sqrt`` becomes one
  instruction), ``-fno-trapping-math`` (if-conversion of the clipping and freezing selects),
  ``-ffp-contract=fast`` (FMA), ``-march=x86-64-v4`` where the CPU has AVX-512 (8 doubles
  per vector, about 1.35 times faster than v3 on a Xeon of 2023), else ``x86-64-v3`` (AVX2
  and FMA), ``x86-64-v2`` or nothing, read from ``/proc/cpuinfo``: the library is compiled
  on the machine that runs it, and a fixed level, unlike ``-march=native``, gives the same
  code on every machine of that type (do not copy it to an older CPU),
  ``-fno-builtin-sin -fno-builtin-cos`` (GCC 12 merges ``sin(a)`` and ``cos(a)`` into one
  ``sincos`` call, which has no vector variant and keeps the whole loop scalar) and
  ``-DSYMDYN_BATCH_VECTOR_MATH``. Not ``-ffast-math``: its ``-ffinite-math-only`` makes
  ``isfinite()`` always true, which would break the detection of diverged trajectories, and
  its reassociation changes results beyond rounding.

glibc declares the vector variants of ``sin``, ``cos``, ``exp``, ... (libmvec, e.g.
``_ZGVdN4v_sin`` for AVX2) only under ``__FAST_MATH__``; with ``-DSYMDYN_BATCH_VECTOR_MATH`` the
generated C makes the same ``#pragma omp declare simd`` declarations itself, for x86-64 glibc
only, so the vectorised loops call them without ``-ffast-math``. libmvec is accurate to 4 ulp;
the fast build agrees with the strict build to about 1e-15 relative after 1000 quadrotor
steps (the tests demand 1e-12).
"""

from __future__ import annotations

import platform
from collections.abc import Mapping
from functools import cache
from pathlib import Path

from symdyn.codegen.build_flags import STRICT_FLAGS as _COMPILE_STRICT_FLAGS
from symdyn.codegen.render import render
from symdyn.codegen.target import CodeTarget, GeneratedFile
from symdyn.errors import TableauError
from symdyn.model.model import Model
from symdyn.model.params import BoundParams
from symdyn.numeric.streams import c_constants
from symdyn.simulation.integrators.explicit import RK4
from symdyn.simulation.integrators.tableau import ButcherTableau

from .printer import event_code, guard_code, rhs_code, rhs_reads

__all__ = [
    "TARGET", "BLOCK", "STRICT_FLAGS", "fast_flags", "build", "file_names", "prefix", "symbol",
]  # fmt: skip

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: Trajectories per block. 32 keeps a block's arrays (about 40 KB for the quadrotor with
#: feedback) in the L1 cache, 4 to 8 vectors per loop; 64 and 16 measured slower.
BLOCK = 32

#: The reference build: IEEE semantics, scalar libm, no OpenMP (one thread).
STRICT_FLAGS: tuple[str, ...] = tuple(_COMPILE_STRICT_FLAGS)

#: The fast build without the instruction-set level (see :func:`fast_flags`).
FAST_FLAGS: tuple[str, ...] = (
    "-O3", "-fopenmp", "-fno-math-errno", "-fno-trapping-math", "-ffp-contract=fast",
    "-fno-builtin-sin", "-fno-builtin-cos", "-DSYMDYN_BATCH_VECTOR_MATH",
)  # fmt: skip

_V2 = frozenset({"cx16", "popcnt", "sse4_1", "sse4_2", "ssse3"})
_V3 = _V2 | {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave"}
_V4 = _V3 | {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}
#: x86-64 micro-architecture levels, best first, and the CPU flags (``/proc/cpuinfo``) each needs.
_X86_LEVELS: tuple[tuple[str, frozenset[str]], ...] = (
    ("x86-64-v4", _V4), ("x86-64-v3", _V3), ("x86-64-v2", _V2),
)  # fmt: skip

#: libmvec's double-precision functions: name -> (number of arguments, first glibc version).
LIBMVEC: Mapping[str, tuple[int, str]] = {
    **{name: (1, "2.22") for name in ("sin", "cos", "exp", "log")},
    "pow": (2, "2.22"),
    **{name: (1, "2.35") for name in (
        "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh",
        "exp2", "exp10", "expm1", "log2", "log10", "log1p", "cbrt", "erf", "erfc",
    )},
    **{name: (2, "2.35") for name in ("atan2", "hypot")},
}  # fmt: skip


@cache
def _cpu_flags() -> frozenset[str]:
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return frozenset()


def fast_flags() -> tuple[str, ...]:
    """The fast build's flags: :data:`FAST_FLAGS` and the x86-64 level this CPU supports."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return FAST_FLAGS
    cpu = _cpu_flags()
    for level, needs in _X86_LEVELS:
        if needs <= cpu:
            return (*FAST_FLAGS, f"-march={level}")
    return FAST_FLAGS


def prefix(model: Model) -> str:
    """The prefix of the generated C names and files: the model's name, lower case."""
    return "".join(c if c.isalnum() else "_" for c in model.name).lower()


def symbol(model: Model) -> str:
    """The C name of the kernel function, ``<model>_batch_rk4``."""
    return f"{prefix(model)}_batch_{RK4.name}"


def file_names(model: Model) -> tuple[str, str]:
    """The names of the rendered source and header, ``<model>_batch.c`` and ``.h``."""
    return f"{prefix(model)}_batch.c", f"{prefix(model)}_batch.h"


def _stages(tableau: ButcherTableau) -> list[dict[str, object]]:
    """The stages as the template writes them: one slope buffer, stages chained.

    The non-zero coefficients of the tableau's ``explicit_stages`` and ``weights``, in the
    order of operations of :func:`symdyn.simulation.integrators.explicit_step`.
    """
    stages = tableau.explicit_stages
    for i, stage in enumerate(stages):
        earlier = [j for j, _ in stage.terms]
        if earlier not in ([], [i - 1]):
            raise TableauError(
                f"the batch kernel keeps one stage slope: stage {i + 1} of {tableau.name!r} "
                f"may use only stage {i}, not {[j + 1 for j in earlier]}"
            )
    weights = dict(tableau.weights)
    first_b = tableau.weights[0][0]
    out: list[dict[str, object]] = []
    for i, stage in enumerate(stages):
        next_a = dict(stages[i + 1].terms).get(i) if i + 1 < len(stages) else None
        out.append({
            "c": repr(float(stage.c)),
            "b": repr(float(weights[i])) if i in weights else None,
            "b_text": str(tableau.b[i]),
            "first_b": i == first_b,
            "next_a": repr(float(next_a)) if next_a is not None else None,
            "state": "x" if i == 0 else "xs",
        })  # fmt: skip
    return out


def build(
    model: Model, params: BoundParams | Mapping[str, float] | None, header: list[str]
) -> list[GeneratedFile]:
    """The kernel's source and header for ``model``; ``params`` are recorded as defaults.

    ``params`` are the checked values (:meth:`~symdyn.model.model.Model.bind`), or None for
    the model's defaults; the kernel takes every parameter at run time either way.
    """
    values = model.bind(params).values  # bound by render_files: not checked again
    rhs = rhs_code(model)
    guards = guard_code(model)
    events = event_code(model)
    reads, term_reads = rhs_reads(rhs)
    arrays_read = {array for _, array, _ in reads}
    unused = [name for name in ("u", "p", "q") if name not in arrays_read]
    calls = ", ".join(f"{fn} {len(rhs.calls(fn))}" for fn in sorted(rhs.functions))
    context = {
        "header": header,
        "model_name": model.name,
        "prefix": prefix(model),
        "method": RK4.name,
        "n": model.n_states,
        "m": model.n_inputs,
        "n_params": len(model.params),
        "block": BLOCK,
        "rhs": rhs,
        "guards": guards,
        "events": events,
        "events_read_u": any(array == "u" for ev in events for _, array, _ in ev.reads),
        "guard_unused": [a for a in ("x", "u", "p") if a not in {r[1] for r in guards.reads}],
        "reads": reads,
        "term_reads": term_reads,
        "unused_args": (["t"] if not rhs.uses_time else []) + unused,
        "stages": _stages(RK4),
        "quaternions": [
            {"names": ", ".join(g), "index": [model.state_names.index(c) for c in g]}
            for g in model.quaternions
        ],
        "streams": c_constants(),
        "calls": calls,
        "defaults": {name: repr(float(v)) for name, v in values.items()},
        "vector_functions": [
            {"name": fn, "args": ", ".join(["double"] * LIBMVEC[fn][0]), "since": LIBMVEC[fn][1]}
            for fn in sorted(rhs.functions)
            if fn in LIBMVEC
        ],
    }
    source, header_name = file_names(model)
    return [
        GeneratedFile(source, render(TEMPLATES, "batch_kernel.c.j2", **context)),
        GeneratedFile(header_name, render(TEMPLATES, "batch_kernel.h.j2", **context)),
    ]


TARGET = CodeTarget(
    name="batch-c",
    templates=TEMPLATES,
    build=build,
    comment={".c": "//", ".h": "//"},
    description="a Monte-Carlo kernel: N trajectories at once, RK4, vectorised C with OpenMP",
)
