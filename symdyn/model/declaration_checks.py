"""What a :class:`~symdyn.model.model.Model` checks about itself when it is built.

Functions of the model under construction, called by ``Model.__post_init__`` in this order:

- :func:`check_declarations`: the model's name is an identifier; states, inputs and
  parameters are :class:`State`, :class:`Input` and :class:`Parameter` objects with names
  unique across the three, and there is at least one state (the names themselves are checked
  by the declarations);
- :func:`adopted_declarations`: a symbol is a declared quantity by its name, whatever its
  sympy assumptions: ``sympy.Symbol("m", positive=True)`` in an equation is the parameter
  ``m`` (every expression is rewritten with the declarations' own symbols), and two symbols of
  one name with contradictory assumptions (``positive=True``, ``negative=True``) are refused;
- :func:`check_expressions`: ``f`` holds no undefined functions, infinities, NaN or complex
  values (the imaginary unit ``I``, or a row non-real for every real value) and every
  free symbol is a state, an input, a parameter or ``t``; input bounds, operating points,
  constraints, singularities and events mention only the names allowed there (parameters in a
  bound, no time in a singularity); event, measurement and operating-point names are unique
  (measurements: :mod:`symdyn.model.measurements`); and no declared
  name is also a sympy constant or function the model uses.

:func:`check_expression` is the check of one expression, which :meth:`Model.parse
<symdyn.model.model.Model.parse>` applies to what it reads.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import sympy as sp
from sympy.core.function import AppliedUndef

from ..errors import EventError, ModelError, UndeclaredSymbolError
from .events import Event
from .measurements import Measurement
from .operating_point import OperatingPoint
from .variables import Input, Parameter, State, check_identifier

if TYPE_CHECKING:  # the model runs these checks on itself: here it is an annotation only
    from .model import Model

__all__ = [
    "adopted_declarations",
    "check_declarations",
    "check_expression",
    "check_expressions",
]


def check_declarations(model: Model) -> None:
    """Refuse a model name that is not an identifier, declarations of the wrong type, a name
    declared twice, or a model without states.

    Raises
    ------
    ModelError
        Saying which declaration is wrong (for a bad name, an identifier close to it).
    """
    # the name becomes a folder and file names (``generate``), so "a/b" or "../x" would escape
    check_identifier(model.name, "model")
    seen: dict[str, str] = {}
    for kind, decls, cls in (
        ("state", model.states, State),
        ("input", model.inputs, Input),
        ("parameter", model.params, Parameter),
    ):
        for d in decls:
            if not isinstance(d, cls):
                raise ModelError(
                    f"model {model.name!r}: {kind}s must be {cls.__name__} objects, got {d!r}"
                )
            if d.name in seen:
                raise ModelError(
                    f"model {model.name!r}: name {d.name!r} is declared twice "
                    f"(as {seen[d.name]} and as {kind})"
                )
            seen[d.name] = kind
    if not model.states:
        raise ModelError(f"model {model.name!r} has no states")
    for group in model.quaternions:
        unknown = [n for n in group if seen.get(n) != "state"]
        if len(group) != 4 or len(set(group)) != 4 or unknown:
            raise ModelError(
                f"model {model.name!r}: a quaternion is four different state names (scalar "
                f"first), not {group!r}" + (f"; {', '.join(map(repr, unknown))} not a state"
                                            if unknown else "")
            )  # fmt: skip


def adopted_declarations(model: Model) -> dict[str, Any]:
    """The model's expressions rewritten with the declared symbols, matched by name.

    sympy tells ``Symbol("m", positive=True)`` from the declaration's plain ``Symbol("m")``;
    left alone, an equation written with assumptions would hold a second ``m`` that no
    parameter value, Jacobian or printer reaches.

    Returns
    -------
    dict of str to object
        The new values of the attributes ``f``, ``inputs``, ``constraints``,
        ``singularities``, ``events``, ``measurements`` and ``operating_points``; empty when
        every expression
        already uses the declared symbols.

    Raises
    ------
    ModelError
        Two symbols of one name with contradictory assumptions; the message says what differs.
    """
    namespace = model.namespace
    exprs: list[sp.Basic] = [model.f]
    exprs += [b for i in model.inputs for b in (i.lower, i.upper, i.psd)
              if isinstance(b, sp.Basic)]  # fmt: skip
    exprs += [e for c in model.constraints
              for e in (getattr(c, "expr", None), getattr(c, "scale", None))
              if isinstance(e, (sp.Basic, sp.MatrixBase))]  # fmt: skip
    # whatever is not what it should be is left to the checks that follow, which say so
    exprs += [s.expr for s in model.singularities
              if isinstance(getattr(s, "expr", None), sp.Basic)]  # fmt: skip
    exprs += [e.expr for e in model.events if isinstance(getattr(e, "expr", None), sp.Basic)]
    exprs += [v for m in model.measurements if isinstance(m, Measurement)
              for v in (m.expr, m.sigma) if isinstance(v, sp.Basic)]  # fmt: skip
    exprs += [v for op in model.operating_points if isinstance(op, OperatingPoint)
              for v in (*op.x.values(), *op.u.values())]  # fmt: skip
    found: dict[str, set[sp.Symbol]] = {}
    for expr in exprs:
        for symbol in expr.free_symbols:
            # Dummy and Wild symbols are never a declared name, whatever they are called
            if type(symbol) is sp.Symbol and symbol.name in namespace:
                found.setdefault(symbol.name, set()).add(symbol)
    table: dict[sp.Basic, sp.Basic] = {}
    for name, symbols in found.items():
        _check_assumptions(model, name, symbols)
        table.update({s: namespace[name] for s in symbols if s != namespace[name]})
    if not table:
        return {}

    def adopt(value: Any) -> Any:
        if isinstance(value, (sp.Basic, sp.MatrixBase)):
            return value.xreplace(table)
        return value

    return {
        "f": sp.ImmutableMatrix(model.f.xreplace(table)),
        "inputs": tuple(replace(i, lower=adopt(i.lower), upper=adopt(i.upper), psd=adopt(i.psd))
                        for i in model.inputs),
        "constraints": tuple(replace(c, expr=adopt(c.expr), scale=adopt(c.scale))
                             for c in model.constraints),
        "singularities": tuple(replace(s, expr=adopt(s.expr)) for s in model.singularities),
        "events": tuple(replace(e, expr=adopt(e.expr)) for e in model.events),
        "measurements": tuple(replace(m, expr=adopt(m.expr), sigma=adopt(m.sigma))
                              if isinstance(m, Measurement) else m
                              for m in model.measurements),
        "operating_points": tuple(
            OperatingPoint(op.name, {k: adopt(v) for k, v in op.x.items()},
                           {k: adopt(v) for k, v in op.u.items()}, op.description)
            for op in model.operating_points
        ),
    }  # fmt: skip


def _check_assumptions(model: Model, name: str, symbols: set[sp.Symbol]) -> None:
    ordered = sorted(symbols, key=sp.srepr)
    for i, first in enumerate(ordered):
        for second in ordered[i + 1 :]:
            a, b = first.assumptions0, second.assumptions0
            differ = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
            if differ:
                raise ModelError(
                    f"model {model.name!r}: the name {name!r} is written as two symbols with "
                    f"contradictory assumptions, {sp.srepr(first)} and {sp.srepr(second)} "
                    f"(they disagree on {', '.join(differ)}); a declared quantity is one "
                    "symbol: give every use of it the same assumptions, or none"
                )


def check_expression(
    model: Model, expr: sp.Basic, what: str, allowed: frozenset[sp.Symbol]
) -> None:
    """Refuse infinities, NaN, undefined functions and symbols outside ``allowed`` in ``expr``.

    Parameters
    ----------
    model : Model
        The model the expression belongs to (for its names and the messages).
    expr : sympy expression
    what : str
        What the expression is, for the message (``"f"``, ``"bound of delta"``).
    allowed : frozenset of sympy.Symbol
        The symbols the expression may hold.

    Raises
    ------
    ModelError
        An infinity, NaN or the imaginary unit ``I`` (a complex value).
    UndeclaredSymbolError
        An undefined function, a symbol the model does not declare, or a declared one not
        allowed there (a state in an input bound); the message says which is which.
    """
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ModelError(f"model {model.name!r}: {what} contains an infinity or NaN")
    if expr.has(sp.I):
        raise ModelError(
            f"model {model.name!r}: {what} is complex-valued (it holds the imaginary unit I, "
            f"in {expr}); symdyn's quantities are real: write a complex quantity as two real "
            "ones (real and imaginary parts)"
        )
    undefined = expr.atoms(AppliedUndef)
    if undefined:
        shown = ", ".join(sorted(map(str, undefined)))
        hint = "replace them by states, inputs or parameters"
        if all(len(g.args) == 1 and isinstance(g.args[0], sp.Symbol) for g in undefined):
            # functions of one variable, as sympy.physics.mechanics' dynamicsymbols q(t)
            hint = (
                "functions of time such as sympy.physics.mechanics' dynamicsymbols are not "
                "states: substitute each derivative q'(t) by what it equals, then each q(t) "
                "by its state's plain symbol, e.g. expr.subs({q.diff(t): u}).subs({q: "
                "sp.Symbol('q'), u: sp.Symbol('u')}) (from KanesMethod: its mass matrix "
                "solved first, kane.mass_matrix_full.LUsolve(kane.forcing_full))"
            )
        raise UndeclaredSymbolError(
            f"model {model.name!r}: {what} contains undefined functions {shown}; {hint}"
        )
    extra = expr.free_symbols - allowed
    if extra:
        kinds = {model.t.name: "the time"}
        for kind, decls in (("a state", model.states), ("an input", model.inputs),
                            ("a parameter", model.params)):  # fmt: skip
            kinds.update((d.name, kind) for d in decls)
        # declared, but not allowed in this expression (a state in an input bound)
        misplaced = sorted({s.name for s in extra if type(s) is sp.Symbol and s.name in kinds})
        undeclared = sorted({str(s) for s in extra} - set(misplaced))
        parts, hints = [], []
        if undeclared:
            parts.append(f"symbols that are not declared: {', '.join(undeclared)}")
            hints.append("Declare them (e.g. as parameters with default values) or "
                         "substitute them.")  # fmt: skip
        if misplaced:
            shown = ", ".join(f"{n} ({kinds[n]})" for n in misplaced)
            parts.append(f"declared quantities that are not allowed there: {shown}")
        allowed_names = ", ".join(sorted({str(s) for s in allowed})) or "none"
        raise UndeclaredSymbolError(
            f"model {model.name!r}: {what} contains {' and '.join(parts)}. "
            f"Allowed here: {allowed_names}." + "".join(f" {h}" for h in hints)
        )


def check_expressions(model: Model) -> None:
    """Check every expression the model holds, each against the symbols allowed in it.

    ``f`` may hold every declared symbol and ``t``; input bounds, constraints and operating
    points the parameters; singularities and events the states, inputs and parameters.

    Raises
    ------
    ModelError, UndeclaredSymbolError, EventError
        As :func:`check_expression`; for an event that is not an :class:`Event` or whose name
        is taken, an operating point given twice or not giving exactly every state and input,
        or a declared name that is also a sympy constant or function used in the model.
    """
    _check_real_rates(model)
    check_expression(model, model.f, "f", allowed=frozenset(model.namespace.values()))
    allowed_p = frozenset(model.p)
    for inp in model.inputs:
        for bound in (inp.lower, inp.upper):
            if bound is not None:
                check_expression(model, sp.sympify(bound), f"bound of {inp.name}", allowed_p)
    _check_noise(model)
    for c in model.constraints:
        check_expression(model, sp.sympify(c.expr), f"constraint {c.description!r}", allowed_p)
    xup = frozenset(model.x) | frozenset(model.u) | allowed_p
    for s in model.singularities:
        check_expression(model, s.expr, f"singularity {s.description!r}", xup)
    _check_events(model, xup)
    _check_measurements(model)
    _check_operating_points(model)
    _check_name_clashes(model)


def _check_real_rates(model: Model) -> None:
    """Refuse a row of ``f`` that is complex: it holds ``I``, or is non-real for every real
    value of its symbols (``sqrt(-1 - x**2)``); the message names the row."""
    real = tuple(model.x) + tuple(model.u) + (model.t,)
    positive = tuple(p.symbol for p in model.params if p.positive)
    others = tuple(p.symbol for p in model.params if not p.positive)
    for name, row in zip(model.state_names, model.f):
        what = f"f row {name!r} (d({name})/dt = {row})"
        if row.has(sp.I):
            check_expression(model, row, what, frozenset(model.namespace.values()))
        if row.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            continue  # not complex: check_expression says what it is
        if _never_real(row, real + others, positive):
            raise ModelError(
                f"model {model.name!r}: {what} is complex-valued for every real value of its "
                "symbols (e.g. the square root or logarithm of a negative quantity); "
                "symdyn's quantities are real: correct the sign, or write a complex quantity "
                "as two real ones"
            )


@lru_cache(maxsize=1024)
def _never_real(row: sp.Expr, real: tuple[sp.Symbol, ...], positive: tuple[sp.Symbol, ...]) -> bool:
    """Whether ``row`` is non-real for every real value of ``real`` and positive value of
    ``positive``. Cached: sympy's assumption queries are the slowest part of building a model,
    and a ``dataclasses.replace`` of a model (a new ``source``, say) asks them again for the
    same rows."""
    if _real_by_structure(row):
        return False
    values = {s: sp.Dummy(s.name, real=True) for s in real}
    values.update({s: sp.Dummy(s.name, positive=True) for s in positive})
    return row.xreplace(values).is_extended_real is False


#: Functions that are real (where finite) for real arguments.
_REAL_FUNCTIONS = frozenset({
    sp.sin, sp.cos, sp.tan, sp.cot, sp.sec, sp.csc, sp.exp, sp.sinh, sp.cosh, sp.tanh, sp.atan,
    sp.atan2, sp.asinh, sp.Abs, sp.sign, sp.Min, sp.Max, sp.Heaviside, sp.floor, sp.ceiling,
    sp.erf, sp.Piecewise,
})  # fmt: skip


def _real_by_structure(row: sp.Expr) -> bool:
    """Whether ``row`` is real wherever it is finite, read off its tree: sums, products,
    integer powers and :data:`_REAL_FUNCTIONS` of real symbols (no ``I``: the caller checked).
    Most models' rows are; only the rest needs sympy's (slow) assumption queries."""
    for node in sp.preorder_traversal(row):
        if isinstance(node, sp.Pow):
            if not (node.exp.is_Integer or (node.base.is_Number and node.base > 0)):
                return False
        elif isinstance(node, sp.Function) and node.func not in _REAL_FUNCTIONS:
            return False
        elif isinstance(node, sp.Number) and not node.is_extended_real:
            return False
    return True


def _check_events(model: Model, allowed: frozenset[sp.Symbol]) -> None:
    names: set[str] = set()
    for event in model.events:
        if not isinstance(event, Event):
            raise EventError(f"model {model.name!r}: events must be Event objects, got {event!r}")
        if event.name in names:
            raise EventError(f"model {model.name!r}: event {event.name!r} is declared twice")
        names.add(event.name)
        check_expression(model, event.expr, f"event {event.name!r}", allowed)


def _check_measurements(model: Model) -> None:
    """Refuse measurements that are not :class:`Measurement`, names given twice or taken by a
    state, input or parameter, readings of undeclared symbols, and a ``sigma`` that is not an
    expression of parameters positive at their defaults.

    Raises
    ------
    ModelError, UndeclaredSymbolError
        Naming the measurement and what is wrong.
    """
    taken = set(model.state_names) | set(model.input_names) | set(model.param_names)
    seen: set[str] = set()
    everything = frozenset(model.namespace.values())
    defaults = {sp.Symbol(k): sp.Float(v) for k, v in model.defaults.items()}
    for meas in model.measurements:
        if not isinstance(meas, Measurement):
            raise ModelError(f"model {model.name!r}: measurements must be Measurement objects, "
                             f"got {meas!r}")  # fmt: skip
        where = f"model {model.name!r}, measurement {meas.name!r}"
        if meas.name in seen or meas.name in taken:
            what = "is declared twice" if meas.name in seen else "is also a declared quantity"
            raise ModelError(f"{where} {what}: give each reading its own name (e.g. "
                             f"{meas.name + '_meas'!r})")  # fmt: skip
        seen.add(meas.name)
        check_expression(model, sp.sympify(meas.expr), f"measurement {meas.name!r}", everything)
        sigma = sp.sympify(meas.sigma)
        check_expression(model, sigma, f"sigma of measurement {meas.name!r}", frozenset(model.p))
        value = sigma.xreplace(defaults)
        if not (value.is_number and float(value) > 0):
            raise ModelError(f"{where}: sigma = {sigma} must be positive, it is {value} at the "
                             "default parameters")  # fmt: skip


def _check_noise(model: Model) -> None:
    """Refuse an input's ``psd`` that is not an expression of parameters positive at their
    defaults (a number is checked by :class:`~symdyn.model.variables.Input` itself)."""
    defaults = {sp.Symbol(k): sp.Float(v) for k, v in model.defaults.items()}
    for inp in model.inputs:
        if isinstance(inp.psd, sp.Basic):
            check_expression(model, inp.psd, f"psd of input {inp.name!r}", frozenset(model.p))
            value = inp.psd.xreplace(defaults)
            if not (value.is_number and value.is_real and float(value) > 0):
                raise ModelError(
                    f"model {model.name!r}, input {inp.name!r}: psd = {inp.psd} must be "
                    f"positive, it is {value} at the default parameters"
                )


def _check_name_clashes(model: Model) -> None:
    # A declared name that sympy also uses for a constant or function appearing in the
    # model's expressions (a parameter "pi" next to a bound -pi/2) would print ambiguously.
    exprs: list[sp.Basic] = [model.f, *(sp.sympify(c.expr) for c in model.constraints)]
    exprs += [s.expr for s in model.singularities]
    exprs += [e.expr for e in model.events]
    exprs += [sp.sympify(b) for i in model.inputs for b in (i.lower, i.upper, i.psd)
              if b is not None]  # fmt: skip
    exprs += [v for op in model.operating_points if isinstance(op, OperatingPoint)
              for v in (*op.x.values(), *op.u.values())]  # fmt: skip
    used: set[str] = set()
    for expr in exprs:
        used |= {str(a) for a in expr.atoms(sp.NumberSymbol, type(sp.I))}
        used |= {type(fn).__name__ for fn in expr.atoms(sp.Function)}
    clashes = sorted(used & set(model.namespace))
    if clashes:
        raise ModelError(
            f"model {model.name!r}: {', '.join(clashes)} names both a declared quantity and "
            "a sympy constant or function used in the model; rename the quantity"
        )


def _check_operating_points(model: Model) -> None:
    names: set[str] = set()
    allowed_p = frozenset(model.p)
    for op in model.operating_points:
        if op.name in names:
            raise ModelError(f"model {model.name!r}: operating point {op.name!r} twice")
        names.add(op.name)
        for part, decl in (("x", model.state_names), ("u", model.input_names)):
            given = getattr(op, part)
            unknown = set(given) - set(decl)
            missing = [n for n in decl if n not in given]
            if unknown or missing:
                raise ModelError(
                    f"model {model.name!r}, operating point {op.name!r}: {part} must give "
                    f"exactly {list(decl)}; unknown {sorted(unknown)}, missing {missing}"
                )
            for key, value in given.items():
                check_expression(model, value, f"operating point {op.name}.{key}", allowed_p)
