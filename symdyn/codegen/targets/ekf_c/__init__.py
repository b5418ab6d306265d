"""The ``ekf-c`` target: a model's extended Kalman filter, predict and update, in scalar C.

Two rendered files, ``<model>_ekf.h`` and ``<model>_ekf.c``, hold ``<model>_ekf_predict``,
``<model>_ekf_update`` and ``<model>_ekf_run`` (both over a whole sequence of readings): the
continuous-discrete filter of :class:`symdyn.ExtendedKalmanFilter`, computed the same way.

- The mean is propagated with the explicit methods of the ``sim-c`` target (symdyn's Butcher
  tableaux, :func:`~symdyn.codegen.targets.sim_c.method_plan`), the covariance with the exact
  ``A = df/dx`` and Van Loan's exponential for ``Ad`` and ``Qd``. The exponential is the
  ``c`` target's ZOH series (:mod:`symdyn.codegen.targets.c.zoh`: Taylor degree
  ``TAYLOR_DEGREE``, scaled 1-norm at most ``THETA``, at most ``MAX_SQUARINGS`` squarings).
- The update is the Joseph form with a Cholesky factor of ``S``.
- ``f``, its Jacobians, every declared measurement ``h`` and ``H = dh/dx``, and the
  singularity guards are blocks of the model's one lowering, printed by the ``sim-c``
  target's printer (:func:`~symdyn.codegen.targets.sim_c.blocks.block_code`).

Everything a filter configures is a runtime argument: the parameters, ``dt``, the method and
its substeps, ``Qc`` and how the noise enters (a constant ``G``, or the columns of ``df/du``
of named inputs), the measurements read (indexes into the model's declared ones) and ``R``.
So one committed file serves every filter of the model. :mod:`symdyn.compiled.ekf` compiles
and runs it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from symdyn.codegen.render import render
from symdyn.codegen.target import CodeTarget, GeneratedFile
from symdyn.errors import ModelError
from symdyn.model.lowering import lower
from symdyn.model.measurements import measurement_set
from symdyn.model.model import Model
from symdyn.model.params import BoundParams

from ..batch_c.printer import guard_code
from ..c.zoh import MAX_SQUARINGS, TAYLOR_DEGREE, THETA
from ..sim_c import METHODS, method_plan, prefix
from ..sim_c.blocks import block_code, jacobian_code

__all__ = ["METHOD_CODES", "STATUS", "TARGET", "build", "file_names", "unavailable"]

TEMPLATES = Path(__file__).resolve().parent / "templates"

#: The ``method`` argument of the C: the index of each method's name.
METHOD_CODES: Mapping[str, int] = {name: i for i, name in enumerate(METHODS)}
#: The C's return values (``SYMDYN_EKF_*``) by number.
STATUS: Mapping[int, str] = {0: "ok", -1: "einval", 1: "nonfinite", 2: "singular",
                             3: "overflow", 4: "not-pd", 5: "reading"}  # fmt: skip


def file_names(model: Model) -> tuple[str, str]:
    """The header and source the target writes: ``<model>_ekf.h``, ``<model>_ekf.c``."""
    return f"{prefix(model)}_ekf.h", f"{prefix(model)}_ekf.c"


def unavailable(model: Model) -> str | None:
    """Why the target has nothing to write for ``model`` (no measurements), or None."""
    if not model.measurements:
        return f"model {model.name!r} declares no measurements, so it has no filter to generate"
    return None


def build(
    model: Model, params: BoundParams | Mapping[str, float] | None, header: list[str]
) -> list[GeneratedFile]:
    """The filter's header and source for ``model``; it takes every parameter at run time.

    Raises
    ------
    ModelError
        The model declares no measurements.
    UnsupportedExpressionError
        ``f`` or ``h`` calls a function C99's math library does not have.
    """
    why = unavailable(model)
    if why is not None:
        raise ModelError(why + ": declare them (symdyn.Measurement) to generate its filter")
    sensors = measurement_set(model)
    lowered = lower(model)
    H, _ = sensors.jacobians()
    guards = guard_code(model)
    name = prefix(model)
    context = {
        "header": header,
        "model_name": model.name,
        "prefix": name,
        "macro": name.upper(),
        "guard": f"SYMDYN_{name.upper()}_EKF_H",
        "n": model.n_states,
        "m": model.n_inputs,
        "n_params": len(model.params),
        "nz": len(sensors.names),
        "state_names": model.state_names,
        "input_names": model.input_names,
        "param_names": model.param_names,
        "measurement_names": sensors.names,
        "measurement_text": ", ".join(sensors.names),
        "f": block_code(model, lowered.f),
        "jacobian": jacobian_code(model),
        "h": block_code(model, lowered.expression("measurements", sensors.h)),
        "H": block_code(model, lowered.expression("measurement_jacobian", H)),
        "guards": guards,
        "guard_unused": [a for a in ("x", "u", "p") if a not in {r[1] for r in guards.reads}],
        "methods": [
            {**method_plan(t), "macro": t.name.upper().replace("-", "_")} for t in METHODS.values()
        ],
        "theta": repr(THETA),
        "taylor_degree": TAYLOR_DEGREE,
        "max_squarings": MAX_SQUARINGS,
    }
    header_name, source_name = file_names(model)
    return [
        GeneratedFile(header_name, render(TEMPLATES, "ekf.h.j2", **context)),
        GeneratedFile(source_name, render(TEMPLATES, "ekf.c.j2", **context)),
    ]


TARGET = CodeTarget(
    name="ekf-c",
    templates=TEMPLATES,
    build=build,
    comment={".c": "//", ".h": "//"},
    description="the extended Kalman filter (predict, update, a whole run) in scalar C",
    unavailable=unavailable,
)
