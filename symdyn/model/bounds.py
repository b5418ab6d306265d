"""Input bounds: the one rule for an input outside a model's declared bounds, on every route.

A one-sided actuator (a rotor, a thruster: ``0 <= T <= max_thrust``) declares its bounds on its
:class:`~symdyn.model.variables.Input`; bounds may depend on parameters. What symdyn does with
an input outside them depends on what is asked, the same way on every route:

1. **A single evaluation** at a given input (:meth:`Model.evaluate
   <symdyn.model.model.Model.evaluate>`, ``CompiledModel.f``, ``jacobians`` and ``rk4_step``,
   :func:`~symdyn.linear.linearize.linearize` at an explicit ``u``): the math is evaluated as
   given (that is what a linearisation about an off-bounds point means) and an
   :class:`InputBoundsWarning` names the input, its value and the bound
   (:func:`warn_outside_bounds`).
2. **A named operating point** whose own inputs violate the bounds at the given parameters
   (the quadrotor's ``hover`` needs ``T = m g / 4 = 2.45`` N, more than ``max_thrust = 2``):
   refused, an infeasible trim, with :class:`~symdyn.errors.InfeasiblePointError` naming the
   point, the input, the value and the bound (:func:`check_point_bounds`, called by
   :func:`~symdyn.model.operating_point.resolve_point` when it is given the parameters). An
   explicit value that overrides the point's is case 1.
3. **A simulation** clips to the bounds and always says so: ``simulate`` (NumPy and CasADi
   methods) records ``Trajectory.saturated`` and warns with ``SaturationWarning``; the batch
   kernel flags each clipped trajectory in ``BatchResult.clipped``. ``CompiledModel.trajectory``
   runs the generated C, which does not clip: its table of inputs is case 1.

The bounds are evaluated by the model's lowering (:func:`bound_values`), so a check costs a
few microseconds, not a sympy substitution.
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..errors import InfeasiblePointError
from .lowering import lower as lowering_of

if TYPE_CHECKING:  # the model imports this module: an annotation only here
    from .model import Model

__all__ = [
    "InputBoundsWarning",
    "Violation",
    "bound_values",
    "check_point_bounds",
    "numeric_bounds",
    "outside_bounds",
    "warn_outside_bounds",
]

#: (input name, value, "lower" or "upper", the bound's value, the bound as declared).
Violation = tuple[str, float, str, float, str]


#: Parameter vectors whose bounds each model remembers (a Monte-Carlo loop has many).
_REMEMBERED = 64


class InputBoundsWarning(UserWarning):
    """An input lies outside the model's declared bounds; it was used as given (rule 1)."""


@dataclass(frozen=True, eq=False)
class _Declared:
    """A model's declared bounds: (input index, side) and the lowering's block of them."""

    where: tuple[tuple[int, str], ...]
    block: Any
    last: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


# Model -> its declared bounds, made once (the block's code is made once by the lowering).
_DECLARED: weakref.WeakKeyDictionary[Any, _Declared] = weakref.WeakKeyDictionary()


def _declared(model: Model) -> _Declared:
    found = _DECLARED.get(model)
    if found is None:
        where: list[tuple[int, str]] = []
        exprs: list[sp.Expr] = []
        for j, inp in enumerate(model.inputs):
            for side, bound in (("lower", inp.lower), ("upper", inp.upper)):
                if bound is not None:
                    where.append((j, side))
                    exprs.append(sp.sympify(bound))
        block = lowering_of(model).expression("input bounds", sp.Matrix(exprs)) if exprs else None
        found = _DECLARED[model] = _Declared(tuple(where), block)
    return found


def numeric_bounds(model: Model, values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper input bounds at the parameter ``values`` (``-inf``/``inf`` where
    unbounded), by sympy substitution (:func:`bound_values` is the fast route)."""

    def num(bound: float | sp.Expr | None, default: float) -> float:
        if bound is None or isinstance(bound, (int, float)):  # no sympy for plain numbers
            return default if bound is None else float(bound)
        return float(sp.sympify(bound).xreplace({sp.Symbol(k): v for k, v in values.items()}))

    lower = np.array([num(i.lower, -np.inf) for i in model.inputs])
    upper = np.array([num(i.upper, np.inf) for i in model.inputs])
    return lower, upper


def bound_values(model: Model, p: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The numeric lower and upper bounds, shape (m,) each, at the parameter vector ``p``.

    ``-inf`` / ``inf`` where an input is unbounded; ``p`` in the model's parameter order (e.g.
    ``model.bind(params).array``). Evaluated by the lowering (code made once per model); the
    arrays are shared between calls at the same ``p``: do not write to them.

    Examples
    --------
    >>> from symdyn import load_model
    >>> quad = load_model("quadrotor", max_thrust=2.0)
    >>> lower, upper = bound_values(quad, quad.bind().array)
    >>> lower.tolist(), upper.tolist()
    ([0.0, 0.0, 0.0, 0.0], [2.0, 2.0, 2.0, 2.0])
    """
    declared = _declared(model)
    key = tuple(map(float, p))
    found = declared.last.get(key)
    if found is not None:
        return found
    m = model.n_inputs
    lower, upper = np.full(m, -np.inf), np.full(m, np.inf)
    if declared.block is not None:
        values = lowering_of(model).point(declared.block, "p", list(key))
        for (j, side), value in zip(declared.where, values):
            (lower if side == "lower" else upper)[j] = value
    lower.setflags(write=False)
    upper.setflags(write=False)
    if len(declared.last) >= _REMEMBERED:
        declared.last.clear()
    declared.last[key] = (lower, upper)
    return lower, upper


def outside_bounds(
    model: Model, u: Sequence[float] | np.ndarray, p: Sequence[float] | np.ndarray
) -> list[Violation]:
    """The inputs of ``u`` outside their bounds at ``p``, each as a :data:`Violation`."""
    if _declared(model).block is None:
        return []
    lower, upper = bound_values(model, p)
    found: list[Violation] = []
    for j, (inp, value) in enumerate(zip(model.inputs, map(float, u))):
        if value < lower[j]:
            found.append((inp.name, value, "lower", float(lower[j]), str(inp.lower)))
        elif value > upper[j]:
            found.append((inp.name, value, "upper", float(upper[j]), str(inp.upper)))
    return found


def _describe(violations: Sequence[Violation]) -> str:
    parts = []
    for name, value, side, bound, declared in violations:
        shown = f"{bound:.6g}" if _is_number(declared) else f"{declared} = {bound:.6g}"
        relation = "below its lower" if side == "lower" else "above its upper"
        parts.append(f"{name} = {value:.6g} is {relation} bound {shown}")
    return "; ".join(parts)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def warn_outside_bounds(
    model: Model,
    u: Sequence[float] | np.ndarray,
    p: Sequence[float] | np.ndarray,
    where: str,
    stacklevel: int = 1,
) -> None:
    """Rule 1: an :class:`InputBoundsWarning` if ``u`` leaves the bounds at ``p``.

    Parameters
    ----------
    model : Model
    u : sequence of float, shape (m,)
    p : sequence of float, shape (np,)
        The parameters in the model's order.
    where : str
        What evaluates the inputs (``"Model.evaluate"``), for the message.
    stacklevel : int
        How many frames above the caller of this function the warning points to (1: the
        caller's caller, the user of ``Model.evaluate``).
    """
    found = outside_bounds(model, u, p)
    if found:
        warnings.warn(
            f"{where}: model {model.name!r}: {_describe(found)}; evaluated as given ("
            "an actuator cannot produce it: clip the input, or simulate, which clips "
            "and reports it)",
            InputBoundsWarning,
            stacklevel=stacklevel + 2,
        )


def check_point_bounds(
    model: Model,
    at: str | None,
    u: Mapping[str, Any],
    params: Any,
    explicit: Collection[str] = (),
) -> None:
    """Rules 1 and 2 for a resolved operating point: refuse or warn about its inputs.

    Parameters
    ----------
    model : Model
    at : str or None
        The named point the values came from (None: every value is explicit).
    u : mapping of str to number or sympy expression of parameters
        The value of every input (:func:`~symdyn.model.operating_point.resolve_point`).
    params : mapping, BoundParams or None
        The parameters (checked by :meth:`Model.bind <symdyn.model.model.Model.bind>`).
    explicit : collection of str
        The inputs whose values the caller gave (those differ from the point's own).

    Raises
    ------
    InfeasiblePointError
        An input of the named point ``at`` (not overridden) violates its bound.

    Warns
    -----
    InputBoundsWarning
        An explicit input violates its bound.
    """
    bound = model.bind(params)
    subs = {sp.Symbol(k): sp.Float(v) for k, v in bound.values.items()}
    values = [float(sp.sympify(u[n]).xreplace(subs)) for n in model.input_names]
    found = outside_bounds(model, values, bound.array)
    own = [v for v in found if at is not None and v[0] not in explicit]
    if own:
        changed = {k: v for k, v in bound.values.items() if model.defaults[k] != v}
        at_params = (
            "at the default parameters"
            if not changed
            else "at " + ", ".join(f"{k} = {v:.6g}" for k, v in changed.items())
        )
        raise InfeasiblePointError(
            f"operating point {at!r} of model {model.name!r} is infeasible {at_params}: "
            f"{_describe(own)}; change the parameters or the model's bounds (build options "
            "such as max_thrust), or give the inputs explicitly"
        )
    rest = [v for v in found if v not in own]
    if rest:
        warnings.warn(
            f"model {model.name!r}: the operating point's {_describe(rest)}; evaluated as given",
            InputBoundsWarning,
            stacklevel=4,
        )
