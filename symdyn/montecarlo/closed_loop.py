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
  and the filter's initial covariance;
- under ``[navigation] updates = "discrete"`` the filter's equations only predict, and the
  closed spec's ``[simulation] updates`` schedules the readings' updates (the jump map of
  :mod:`symdyn.montecarlo.filter_updates`); the closed model keeps the vehicle's
  measurements, which that map reads.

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
from .noise import NoiseSource

if TYPE_CHECKING:
    from .spec import Spec

__all__ = ["closed_loop", "error_names", "needs_closed_loop"]


def needs_closed_loop(spec: Spec) -> bool:
    """Whether the spec runs on a closed-loop model: an expression law, a filter or a
    process correlated over a distance."""
    law = spec.control is not None and spec.control.law_text is not None
    paths = spec.noise is not None and any(s.in_distance for s in spec.noise.sources)
    return law or paths or spec.navigation is not None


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


def _saturation_equations(
    model: Model, commands: dict[int, sp.Expr]
) -> tuple[list[sp.Expr], list[State]]:
    """A state ``<input>_saturated`` per bounded command, the seconds it spent clipped: its
    rate is 1 while the command (plus its noise) is beyond a bound, else 0."""
    rows, states = [], []
    for j in sorted(commands):
        inp = model.inputs[j]
        if inp.lower is None and inp.upper is None:
            continue
        raw = commands[j] + model.u[j]
        beyond = [raw > sp.sympify(inp.upper)] if inp.upper is not None else []
        beyond += [raw < sp.sympify(inp.lower)] if inp.lower is not None else []
        rows.append(sp.Piecewise((1, sp.Or(*beyond)), (0, True)))
        states.append(State(f"{inp.name}_saturated", "s",
                            f"time the command of {inp.name} spent beyond its bounds"))  # fmt: skip
    return rows, states


def _paths(
    model: Model, spec: Spec, commands: dict[int, sp.Expr]
) -> list[tuple[NoiseSource, sp.Symbol, sp.Symbol]]:
    """The ``[noise]`` processes correlated over a distance, each with its state
    ``<name>_gm`` and its white input ``<name>_w``."""
    out = []
    for source in spec.noise.sources if spec.noise is not None else ():
        if not source.in_distance:
            continue
        if model.input_names.index(source.input) in commands:
            raise DispersionError(f"[noise] {source.name}: a process along a path drives "
                                  f"a disturbance, not a command ({source.input})")  # fmt: skip
        out.append((source, sp.Symbol(f"{source.name}_gm"), sp.Symbol(f"{source.name}_w")))
    return out


def _path_equations(
    model: Model, f: sp.Matrix, paths: list[tuple[NoiseSource, sp.Symbol, sp.Symbol]]
) -> tuple[list[sp.Expr], list[State], list[Input], dict[str, dict[str, object]]]:
    """Each path process's equation ``g' = -(r/L) g + sigma sqrt(2 r/L) w`` (``r`` the rate
    of its state along ``f``, the truth's), its state, its white input and that input's
    unit-density source (see :mod:`symdyn.montecarlo.noise`)."""
    rows, states, inputs, noise = [], [], [], {}
    for source, g, w in paths:
        # |along'| as sqrt(along'^2): the states are not declared real, and sympy's
        # derivative of Abs of a complex symbol is not a number
        rate = sp.sqrt(f[model.state_names.index(str(source.along))] ** 2)
        per_length = rate / sp.Float(source.length)
        rows.append(-per_length * g + sp.Float(source.sigma) * sp.sqrt(2 * per_length) * w)
        unit = model.inputs[model.input_names.index(source.input)].unit
        states.append(State(g.name, unit, f"the process {source.name} on {source.input}, "
                            f"correlated over {source.length:g} along {source.along}"))  # fmt: skip
        inputs.append(Input(w.name, "1", f"the unit white noise driving {source.name}"))
        noise[w.name] = {"input": w.name, "process": "white", "psd": 1.0}
    return rows, states, inputs, noise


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
    paths = _paths(model, spec, commands)
    for source, g, _ in paths:  # the disturbance is its state's value
        u = model.u[model.input_names.index(source.input)]
        offsets[u] = offsets.get(u, u) + g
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
    updates = None
    if nav is not None:
        from .filter_equations import filter_equations

        eqs = filter_equations(model, spec, bound, errors, offsets, known, x_ref, u_ref)
        f = sp.Matrix([*f, *eqs.rhs])
        states += eqs.states
        inputs += eqs.inputs
        x_point |= eqs.start
        u_point |= {i.name: 0.0 for i in eqs.inputs}
        noise, updates = eqs.noise, eqs.updates
    rows, more_states, more_inputs, path_noise = _path_equations(model, f, paths)
    rows_sat, sat_states = _saturation_equations(model, commands)
    f = sp.Matrix([*f, *rows, *rows_sat])  # after the filter's states
    states += more_states + sat_states
    inputs += more_inputs
    x_point |= {state.name: 0.0 for state in more_states + sat_states}
    u_point |= {i.name: 0.0 for i in more_inputs}
    noise |= path_noise
    closed = Model(
        f"{model.name}_closed_loop", tuple(states), tuple(inputs), model.params, f,
        description=f"{model.name} under the campaign's controller"
                    + (" and navigation filter" if nav else ""),
        conventions=model.conventions,
        operating_points=(OperatingPoint(start, x=x_point, u=u_point,
                                         description="the campaign's start"),),
        constraints=model.constraints, measurements=model.measurements,
        singularities=tuple(replace(s, expr=sp.sympify(s.expr).xreplace(offsets))
                            for s in model.singularities),
        events=tuple(replace(e, expr=sp.sympify(e.expr).xreplace(offsets))
                     for e in model.events),
        options=model.options, source=model.source,
    )  # fmt: skip
    return closed, _closed_spec(spec, start, noise, updates, paths)


def _closed_spec(
    spec: Spec, start: str, noise: dict[str, dict[str, object]], updates: dict[str, int] | None,
    paths: list[tuple[NoiseSource, sp.Symbol, sp.Symbol]],
) -> Spec:  # fmt: skip
    """The spec that runs on the closed-loop model: ``[control]`` and ``[navigation]``
    compiled in, the readings' and paths' noise in ``[noise]``, the filter's updates in
    ``[simulation]``, each path process started at its stationary spread."""
    from .spec import load_spec

    d = spec.to_dict()
    d.pop("control", None)
    d.pop("navigation", None)
    d["simulation"]["start"] = start
    if updates:
        d["simulation"]["updates"] = updates
    if noise:
        kept = {k: v for k, v in d.get("noise", {}).items() if "length" not in v}
        d["noise"] = {**kept, **noise}
    for source, g, _ in paths:
        if source.sigma:
            d.setdefault("x0", {})[g.name] = {"dist": "normal", "mean": 0.0, "std": source.sigma}
    try:
        return load_spec(d)
    except ModelError as exc:  # pragma: no cover - the closed model is checked above
        raise DispersionError(f"the closed-loop spec does not fit: {exc}") from None
