"""The ``sim-c`` target: one trajectory of a model, the whole fixed-step loop in scalar C.

One rendered file, ``<model>_sim.c``, holds ``<model>_sim_euler``, ``<model>_sim_rk2`` and
``<model>_sim_rk4``: the explicit methods of :mod:`symdyn.simulation.integrators`, their
Butcher tableaux printed into the loop with the order of operations of
:func:`~symdyn.simulation.integrators.tableau.explicit_step` (so the strict build computes what
the NumPy path computes, operation for operation), around the ``f`` of the model's one
lowering, printed by the batch kernel's printer (:mod:`symdyn.codegen.targets.batch_c.printer`:
CSE, ``sin`` and ``cos`` of each angle once per stage, parameter terms once per call).
Inputs are a table indexed by step and stage (a held table, a constant, or a law sampled at
every stage time) or linear feedback on every stage state, clipped to bounds; states are
written every ``every`` steps into caller-owned memory (a model's declared quaternions divided
by their norm after each step, :mod:`symdyn.simulation.quaternion_norm`); a non-finite state
or a declared singularity stops the loop with a status, and so does the step across which a
terminal event's function (:func:`symdyn.codegen.targets.batch_c.printer.event_code`) crosses
zero.
:mod:`symdyn.compiled.simulator` compiles and runs it.

Build flags (after :data:`symdyn.codegen.build_flags.WARNING_FLAGS`):

- :data:`STRICT_FLAGS`: the batch kernel's strict reference (``-O2``, IEEE, no contraction);
- :func:`fast_flags`: the batch kernel's fast flags without what only serves its vectorised,
  threaded loops (``-fopenmp``, the libmvec declarations, ``-fno-builtin-sin/cos``, which in
  scalar code would only forbid GCC's merging of ``sin`` and ``cos`` into one ``sincos``):
  ``-O3 -fno-math-errno -fno-trapping-math -ffp-contract=fast`` and the CPU's x86-64 level.
  Not ``-ffast-math`` (``isfinite`` must keep working).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from symdyn.codegen.render import render
from symdyn.codegen.target import CodeTarget, GeneratedFile
from symdyn.model.model import Model
from symdyn.model.params import BoundParams
from symdyn.simulation.integrators.explicit import EULER, HEUN, RK4
from symdyn.simulation.integrators.implicit import BackwardEuler
from symdyn.simulation.integrators.tableau import ButcherTableau

from ..batch_c import STRICT_FLAGS
from ..batch_c import fast_flags as _batch_fast_flags
from ..batch_c.printer import GuardCode, RhsCode, event_code, guard_code, rhs_code, rhs_reads
from .blocks import jacobian_code, law_code

__all__ = ["ALL_METHODS", "IMPLICIT", "METHODS", "STAGE_TIMES", "STRICT_FLAGS", "TARGET",
           "build", "fast_flags", "file_name", "method_plan", "prefix", "symbol"]  # fmt: skip

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: The methods of the generated file, by name.
METHODS: Mapping[str, ButcherTableau] = {t.name: t for t in (EULER, HEUN, RK4)}
#: The implicit method of the generated file: its Newton iteration's tolerance and limit are
#: those of :class:`~symdyn.simulation.integrators.implicit.BackwardEuler`'s defaults.
IMPLICIT: Mapping[str, BackwardEuler] = {"backward-euler": BackwardEuler()}
#: Every method of the generated file, by name.
ALL_METHODS: tuple[str, ...] = (*METHODS, *IMPLICIT)
#: The ``c`` of each method's stages (backward Euler: the predictor at t, Newton at t + dt),
#: as the C indexes an input table by stage.
STAGE_TIMES: Mapping[str, tuple[float | None, ...]] = {
    **{name: tuple(c for c, _ in t.step_plan) for name, t in METHODS.items()},
    "backward-euler": (0.0, None),
}

#: Flags of the batch kernel's fast build that serve only its vectorised, threaded loops.
_BATCH_ONLY = frozenset({"-fopenmp", "-fno-builtin-sin", "-fno-builtin-cos",
                         "-DSYMDYN_BATCH_VECTOR_MATH"})  # fmt: skip


def fast_flags() -> tuple[str, ...]:
    """The fast scalar build: the batch kernel's fast flags less its vector-only ones."""
    return tuple(f for f in _batch_fast_flags() if f not in _BATCH_ONLY)


def prefix(model: Model) -> str:
    """The prefix of the generated C names and file: the model's name, lower case."""
    return "".join(c if c.isalnum() else "_" for c in model.name).lower()


def symbol(model: Model, method: str) -> str:
    """The C name of one method's loop, ``<model>_sim_<method>`` (``-`` as ``_``)."""
    return f"{prefix(model)}_sim_{method.replace('-', '_')}"


def file_name(model: Model) -> str:
    """The name of the rendered source, ``<model>_sim.c``."""
    return f"{prefix(model)}_sim.c"


def _coefficient(value: float | None, what: str) -> str:
    """``value * what`` as C (a coefficient 1, None in the tableau's plans, is ``what``)."""
    return what if value is None else f"{float(value)!r} * {what}"


def method_plan(tableau: ButcherTableau) -> dict[str, object]:
    """One explicit method as a scalar C template writes it: the tableau's step and weight
    plans, the products ``c_i dt`` and ``a_ij dt`` named once (``hc0``, ``ha1``, ...)."""
    products: dict[str, str] = {}

    def product(value: float | None, tag: str) -> str:
        if value is None:
            return "dt"
        name = f"{tag}{len(products)}"
        products[name] = _coefficient(value, "dt")
        return name

    stages = []
    for i, (c_i, terms) in enumerate(tableau.step_plan):
        t = "t" if c_i == 0.0 else f"t + {product(c_i, 'hc')}"
        stages.append({
            "first": not terms, "state": "x" if not terms else f"x{i}", "t": t,
            "c": repr(float(tableau.c[i])),
            "terms": [{"j": j, "h": product(a, "ha")} for j, a in terms],
        })  # fmt: skip
    slope = " + ".join(_coefficient(b, f"k{i}[j]") for i, b in tableau.weight_plan)
    return {
        "name": tableau.name,
        "stages": stages,
        "products": [{"name": k, "expr": v} for k, v in products.items()],
        "slope": slope,
        "c_text": ", ".join(str(c) for c in tableau.c),
        "b_text": ", ".join(str(b) for b in tableau.b),
    }


def _unused(rhs: RhsCode, guards: GuardCode, reads: list[tuple[str, str, int]]) -> dict:
    arrays = {array for _, array, _ in reads}
    return {
        "unused_args": (["t"] if not rhs.uses_time else [])
        + [a for a in ("u", "p", "q") if a not in arrays],
        "guard_unused": [a for a in ("x", "u", "p") if a not in {r[1] for r in guards.reads}],
    }


def build(
    model: Model,
    params: BoundParams | Mapping[str, float] | None,
    header: list[str],
    *,
    law: Mapping[str, Any] | None = None,
) -> list[GeneratedFile]:
    """The simulator's source for ``model``; it takes every parameter at run time.

    ``law`` (every input name -> a sympy expression of ``t`` and the states, as
    :attr:`Expression.expressions <symdyn.simulation.inputs.Expression.expressions>`) adds
    that expression law as the input mode ``SYMDYN_SIM_INPUT_LAW``: the source is then the
    simulator of this (model, law).
    """
    rhs = rhs_code(model)
    guards = guard_code(model)
    reads, term_reads = rhs_reads(rhs)
    context = {
        "header": header,
        "model_name": model.name,
        "prefix": prefix(model),
        "n": model.n_states,
        "m": model.n_inputs,
        "n_params": len(model.params),
        "rhs": rhs,
        "guards": guards,
        "reads": reads,
        "term_reads": term_reads,
        **_unused(rhs, guards, reads),
        "methods": [method_plan(t) for t in METHODS.values()],
        "events": event_code(model),
        "jacobian": jacobian_code(model),
        "newton": {
            "tol": repr(IMPLICIT["backward-euler"].tol),
            "max_iter": IMPLICIT["backward-euler"].max_iter,
        },
        "law": None if law is None else law_code(model, law),
        "law_text": []
        if law is None
        else [
            f"{name} = {law[name]}".replace("\\", "\\\\").replace('"', '\\"')
            for name in model.input_names
        ],
        "calls": ", ".join(f"{fn} {len(rhs.calls(fn))}" for fn in sorted(rhs.functions)),
        "quaternions": [
            {"names": ", ".join(g), "index": [model.state_names.index(c) for c in g]}
            for g in model.quaternions
        ],
    }
    return [GeneratedFile(file_name(model), render(TEMPLATES, "simulator.c.j2", **context))]


TARGET = CodeTarget(
    name="sim-c",
    templates=TEMPLATES,
    build=build,
    comment={".c": "//"},
    description="one trajectory, the whole fixed-step loop (euler, rk2, rk4, backward-euler) "
    "in scalar C",
)
