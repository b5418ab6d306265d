"""The ``c`` target: a model's f, Jacobians, RK4 step, trajectory and ZOH as C, via CasADi.

The CasADi Functions (:mod:`.functions`, the ZOH in :mod:`.zoh`) keep the parameters ``p``
as a runtime input, so one compiled library serves every parameter value; the checked values
given to ``build`` become the default parameter vector. CasADi's ``CodeGenerator`` writes
the C, which goes verbatim into two rendered files next to a third one of symdyn's own:

- ``<model>.c``: CasADi's source;
- ``<model>.h``: what every function computes, the sizes ``<MODEL>_NX``, ``_NU``, ``_NP``,
  ``_N_STEPS``, CasADi's declarations and ``<model>_info()``;
- ``<model>_meta.c``: the names of states, inputs and parameters and the default ``p``.

:mod:`symdyn.compiled.casadi_c` compiles the files and loads the functions back into Python.
"""

from __future__ import annotations

import re
import tempfile
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import sympy as sp

from symdyn.codegen.header import model_hash, source_label
from symdyn.codegen.render import render
from symdyn.codegen.target import CodeTarget, GeneratedFile
from symdyn.errors import ModelError
from symdyn.model.model import TIME, Model
from symdyn.model.params import BoundParams

from .functions import build_functions
from .zoh import CLOSED_FORM_ULPS, MAX_SQUARINGS, SymbolicZoh

__all__ = ["TARGET", "CODEGEN_OPTIONS", "build", "casadi_code"]

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: Options of ``casadi.CodeGenerator``. ``with_mem`` is left out: in CasADi 3.8 it needs
#: ``force_canonical`` and makes the header include CasADi's own ``casadi/mem.h``.
CODEGEN_OPTIONS: Mapping[str, Any] = {"with_header": True, "casadi_real": "double"}

_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def casadi_code(filename: str, functions: Sequence[Any]) -> tuple[str, str]:
    """The C source and header CasADi's ``CodeGenerator`` writes for ``functions``.

    ``filename`` (``"<model>.c"``) also sets the prefix of CasADi's internal symbols.
    """
    import casadi as ca

    generator = ca.CodeGenerator(filename, dict(CODEGEN_OPTIONS))
    for function in functions:
        generator.add(function)
    with tempfile.TemporaryDirectory(prefix="symdyn-casadi-") as folder:
        generator.generate(f"{folder}/")
        stem = Path(folder) / Path(filename).stem
        source = stem.with_suffix(".c").read_text(encoding="utf-8")
        header = stem.with_suffix(".h").read_text(encoding="utf-8")
    return source, header


def _comment(text: str) -> str:
    # inside /* ... */: one line, and no "*/" that would end the comment early
    return " ".join(str(text).split()).replace("*/", "* /")


def _variable(v: Any, default: float | None = None) -> dict[str, str]:
    unit = f" [{_comment(v.unit)}]" if v.unit else ""
    description = f"  {_comment(v.description)}" if v.description else ""
    out = {"name": v.name, "quoted": f'"{v.name}"', "info": unit + description}
    if default is not None:
        out["default"] = repr(float(default))  # shortest round-trip decimal: valid C double
    return out


def _point_lines(model: Model, exact: SymbolicZoh) -> list[str]:
    lines = []
    for label, names, values in (
        ("x0:", model.state_names, exact.lin.x0),
        ("u0:", model.input_names, exact.lin.u0),
    ):
        items = [_comment(f"{n} = {sp.sstr(v)}") for n, v in zip(names, values)] or ["(none)"]
        line = label
        for k, item in enumerate(items):  # break between items, never inside "p = 0"
            piece = item + ("," if k < len(items) - 1 else "")
            if len(line) + 1 + len(piece) > 80 and line.strip() != label:
                lines.append(line)
                line = "   "
            line += " " + piece
        lines.append(line)
    return lines


def _wrapped(text: str, subsequent_indent: str = "") -> list[str]:
    return textwrap.wrap(
        _comment(text), 80, subsequent_indent=subsequent_indent, break_on_hyphens=False,
        break_long_words=False,
    )  # fmt: skip


def build(
    model: Model, params: BoundParams | Mapping[str, float] | None, header: list[str]
) -> list[GeneratedFile]:
    """The ``c`` target's files for ``model``; ``params`` become the default ``p``.

    ``header`` is not used here: :func:`symdyn.codegen.render_files` puts it on top of each
    file, as ``//`` comments.

    Raises
    ------
    ModelError
        If the model's name is not a C identifier (it prefixes every C symbol).
    """
    name = model.name
    if not _C_IDENTIFIER.fullmatch(name):
        raise ModelError(
            f"model name {name!r} is not a C identifier (letters, digits and _, not starting "
            "with a digit); the c target names every C symbol after it"
        )
    values = model.bind(params).values  # bound by render_files: not checked again
    functions = build_functions(model)
    casadi_source, casadi_header = casadi_code(f"{name}.c", functions.functions)
    exact = functions.zoh
    zoh = None
    if exact is not None:
        about = f" ({exact.point.description})" if exact.point.description else ""
        if TIME in model.f.free_symbols:
            about += ", at t = 0"
        zoh = {
            "point": _wrapped(f'operating point "{exact.point.name}"{about}:'),
            "point_values": _point_lines(model, exact),
            "offset": exact.offset,
            "closed_form": exact.zoh is not None,
            "why_series": _wrapped(f"No closed form is used: {exact.why_series}."),
            "ulps": f"{CLOSED_FORM_ULPS:g}",
            "max_squarings": MAX_SQUARINGS,
        }
    context = {
        "model": name,
        "NAME": name.upper(),
        "description": _comment(model.description or name),
        "source": source_label(model),
        "states": [_variable(s) for s in model.states],
        "inputs": [_variable(i) for i in model.inputs],
        "params": [_variable(p, values[p.name]) for p in model.params],
        "singularities": _wrapped("; ".join(s.description for s in model.singularities)),
        "n_steps": functions.n_steps,
        "zoh": zoh,
        "zoh_missing": _comment(functions.zoh_missing),
        "model_hash": model_hash(model, "c", values),
        "casadi_source": casadi_source,
        "casadi_header": casadi_header,
    }
    return [
        GeneratedFile(f"{name}.h", render(TEMPLATES, "model.h.j2", **context)),
        GeneratedFile(f"{name}.c", render(TEMPLATES, "model.c.j2", **context)),
        GeneratedFile(f"{name}_meta.c", render(TEMPLATES, "model_meta.c.j2", **context)),
    ]


TARGET = CodeTarget(
    name="c",
    templates=TEMPLATES,
    build=build,
    comment={".c": "//", ".h": "//", ".py": "#"},
    description="C via CasADi's CodeGenerator: f, Jacobians, RK4, trajectory, ZOH; p at runtime",
)
