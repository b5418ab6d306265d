"""The closed-loop model of a campaign: its controller and its navigation filter as equations.

A spec whose controller is an expression law (``[control] law``) or that flies a filter
(``[navigation]``, :mod:`symdyn.montecarlo.navigation`) runs on a model of its own, built
here from the vehicle's by substitution, so that both engines, the step check, the events,
the singularity guards and LinCov run it unchanged:

- its states are the vehicle's (the truth), then, under navigation, the estimation errors
  ``<state>_err`` (the estimate is ``<state>_hat = <state> + <state>_err``) and, for the EKF,
  the filter's covariance ``P_<i>_<j>`` (``i <= j``). The errors start at zero, or at the
  sample's draw where ``[x0]`` disperses them (the filter's initial covariance is then their
  variance): the initial navigation error, independent of the vehicle's own dispersion;
- an input the controller commands becomes ``sat(command + offset)``: the closed model's input
  of that name is the offset (zero, or the noise ``[noise]`` puts on the actuator), the
  command is the law of the estimate (or of the truth without navigation), saturated at the
  input's bounds (``Min``/``Max`` in the equations), and the state ``<input>_saturated``
  integrates the time the command spent beyond them (seconds, to a step: the table's
  saturation count per sample, in place of the ``clipped`` flag of a linear law);
- an input it does not command (a wind) stays an input; each reading ``r`` of
  ``[navigation]`` adds the input ``v_<r>``, its noise, driven by a white ``[noise]`` source
  ``<r>_noise`` of the reading's density;
- its one operating point, named as the spec's start, holds the start values, zero errors
  and the filter's initial covariance.

:func:`closed_loop` returns that model and the spec to run on it (``[control]`` and
``[navigation]`` compiled in, the readings' noise added to ``[noise]``). The campaign's
table then holds every state of the closed loop at the end, the navigation errors included.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import sympy as sp

from ..errors import DispersionError, ModelError
from ..model.clipping import Max, Min, quick_clipping
from ..model.model import Model
from ..model.operating_point import OperatingPoint
from ..model.params import BoundParams
from ..model.variables import Input, State

if TYPE_CHECKING:
    from .spec import Spec

__all__ = ["closed_loop", "error_names", "needs_closed_loop"]


def needs_closed_loop(spec: Spec) -> bool:
    """Whether the spec runs on a closed-loop model: an expression law or a filter."""
    law = spec.control is not None and spec.control.law_text is not None
    return law or spec.navigation is not None


def error_names(model: Model) -> tuple[str, ...]:
    """The names of a model's estimation-error states, ``<state>_err``."""
    return tuple(f"{s}_err" for s in model.state_names)


def _saturate(expr: sp.Expr, inp: Input) -> sp.Expr:
    """``expr`` clipped at the input's bounds, by Min/Max that stay cheap to rebuild."""
    if inp.upper is not None:
        expr = Min(expr, sp.sympify(inp.upper))
    if inp.lower is not None:
        expr = Max(expr, sp.sympify(inp.lower))
    return expr


def _saturation_states(model: Model, commands: dict[int, sp.Expr]) -> list[tuple[int, State]]:
    """A state ``<input>_saturated`` per bounded command: the seconds it spent clipped."""
    return [(j, State(f"{model.input_names[j]}_saturated", "s",
                      f"time the command of {model.input_names[j]} spent beyond its bounds"))
            for j in sorted(commands)
            if model.inputs[j].lower is not None or model.inputs[j].upper is not None]  # fmt: skip


def _start(model: Model, spec: Spec) -> str:
    if spec.start is not None:
        return spec.start
    if not model.operating_points:
        raise DispersionError(f"a closed-loop campaign starts at an operating point; model "
                              f"{model.name!r} has none")  # fmt: skip
    return model.operating_points[0].name


def closed_loop(model: Model, spec: Spec, params: BoundParams | None = None) -> tuple[Model, Spec]:
    """The closed-loop model of ``spec`` on ``model`` and the spec to run on it.

    ``params`` (bound; the defaults when None) are the nominal values the LQR, the steady
    filter and the start point are computed at.

    Raises
    ------
    DispersionError
        A law or reading the model cannot give, a filter that cannot be designed.
    """
    from .spec import load_spec

    bound = model.bind(params)
    start = _start(model, spec)
    spec.validate(model, bound)
    x_ref, u_ref = model.operating_point_values(start, bound)
    nav = spec.navigation
    errors = [sp.Symbol(name) for name in error_names(model)] if nav else []
    estimate = [x + e for x, e in zip(model.x, errors)] if nav else list(model.x)
    commands: dict[int, sp.Expr] = {}
    if spec.control is not None:
        disturbances = spec.noise.inputs if spec.noise is not None else ()
        laws = spec.control.command_laws(model, bound, estimate, disturbances)
        commands = {j: quick_clipping(law) for j, law in laws.items()}
    offsets = {model.u[j]: _saturate(c + model.u[j], model.inputs[j]) for j, c in commands.items()}
    known = {model.u[j]: (_saturate(commands[j], model.inputs[j]) if j in commands
                          else sp.Float(u_ref[j])) for j in range(model.n_inputs)}  # fmt: skip
    f = model.f.xreplace(offsets)
    states, inputs = (
        list(model.states),
        [
            replace(i, lower=None, upper=None) if j in commands else i
            for j, i in enumerate(model.inputs)
        ],
    )
    x_point = dict(zip(model.state_names, (float(v) for v in x_ref)))
    u_point = {
        i.name: 0.0 if j in commands else float(u_ref[j]) for j, i in enumerate(model.inputs)
    }
    noise: dict[str, dict[str, object]] = {}
    if nav is not None:
        from .filter_equations import filter_equations

        eqs = filter_equations(model, spec, bound, errors, offsets, known, x_ref, u_ref)
        f = sp.Matrix([*f, *eqs.rhs])
        states += eqs.states
        inputs += eqs.inputs
        x_point |= eqs.start
        u_point |= {i.name: 0.0 for i in eqs.inputs}
        noise = eqs.noise
    for j, state in _saturation_states(model, commands):  # after the filter's states
        raw = commands[j] + model.u[j]
        lower, upper = model.inputs[j].lower, model.inputs[j].upper
        beyond = [raw > sp.sympify(upper)] if upper is not None else []
        beyond += [raw < sp.sympify(lower)] if lower is not None else []
        f = sp.Matrix([*f, sp.Piecewise((1, sp.Or(*beyond)), (0, True))])
        states.append(state)
        x_point[state.name] = 0.0
    closed = Model(
        f"{model.name}_closed_loop", tuple(states), tuple(inputs), model.params, f,
        description=f"{model.name} under the campaign's controller"
                    + (" and navigation filter" if nav else ""),
        conventions=model.conventions,
        operating_points=(OperatingPoint(start, x=x_point, u=u_point,
                                         description="the campaign's start"),),
        constraints=model.constraints,
        singularities=tuple(replace(s, expr=sp.sympify(s.expr).xreplace(offsets))
                            for s in model.singularities),
        events=tuple(replace(e, expr=sp.sympify(e.expr).xreplace(offsets))
                     for e in model.events),
        options=model.options, source=model.source,
    )  # fmt: skip
    d = spec.to_dict()
    d.pop("control", None)
    d.pop("navigation", None)
    d["simulation"]["start"] = start
    if noise:
        d["noise"] = {**d.get("noise", {}), **noise}
    try:
        return closed, load_spec(d)
    except ModelError as exc:  # pragma: no cover - the closed model is checked above
        raise DispersionError(f"the closed-loop spec does not fit: {exc}") from None
