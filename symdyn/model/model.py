"""The Model: named states, inputs and parameters and the right-hand side f(t, x, u, p).

A :class:`Model` is the one canonical intermediate of symdyn: every later stage
(linearisation, discretisation, simulation, code generation) reads it and nothing else. It is
immutable and checks itself when built:

- names are identifiers, unique across states, inputs and parameters, and not ``t``;
- ``f`` has one entry per state, holds no undefined functions, infinities or NaN, and every
  free symbol is a state, an input, a parameter or ``t``;
- a symbol is a declared quantity by its name, whatever its sympy assumptions:
  ``sympy.Symbol("m", positive=True)`` in an equation is the parameter ``m`` (every
  expression is rewritten with the declarations' own symbols), and two symbols of one name
  with contradictory assumptions (``positive=True``, ``negative=True``) are refused;
- input bounds, operating points, constraints, singularities and events mention only declared
  names, and event names are unique;
- the default parameter values satisfy the declared constraints (``m > 0``, a physical
  inertia tensor, ...).

Symbols are created from names with ``sympy.Symbol``, never by parsing, and :meth:`Model.parse`
reads strings with the model's own namespace, so parameter names that collide with sympy's
built-ins (``I``, ``E``, ``S``, ``N``, ``O``, ``Q``, ``gamma``, ...) stay ordinary symbols.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ..errors import (
    EventError,
    ModelError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    UndeclaredSymbolError,
)
from .constraints import Constraint, Singularity
from .events import Event
from .expressions import parse_expression
from .variables import Input, Parameter, State

if TYPE_CHECKING:  # the physics stage builds on this one; from_eom only reads its fields
    from ..physics.eom import EquationsOfMotion

__all__ = ["Model", "OperatingPoint", "TIME"]

#: The time symbol ``t`` of every model.
TIME: sp.Symbol = sp.Symbol("t")

_PARAM_CACHE_SIZE = 1024

VectorLike = Sequence[float] | np.ndarray | Mapping[str, float]


@dataclass(frozen=True)
class OperatingPoint:
    """A named point (x0, u0), e.g. ``"hover"``; values may depend on parameters.

    Parameters
    ----------
    name : str
        Identifier of the point.
    x, u : mapping of str to float or sympy expression
        A value for every state and every input, as numbers or expressions of parameters
        (``{"T1": m * g / 4, ...}``).
    description : str
        One line.
    """

    name: str
    x: Mapping[str, sp.Expr | float]
    u: Mapping[str, sp.Expr | float]
    description: str = ""

    def __post_init__(self) -> None:
        for part in ("x", "u"):
            values = dict(getattr(self, part))
            for key, value in values.items():
                # strings are refused rather than sympified: sympify would run them as code
                if (
                    isinstance(value, str | bytes)
                    or not isinstance(value, numbers.Number | sp.Basic)
                    or isinstance(value, bool)
                ):
                    raise ModelError(
                        f"operating point {self.name!r}: {part}[{key!r}] must be a number or a "
                        f"sympy expression of parameters, not {value!r}"
                    )
            frozen = MappingProxyType({k: sp.sympify(v) for k, v in values.items()})
            object.__setattr__(self, part, frozen)


def _real_number(value: Any, what: str, error: type[Exception]) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise error(f"{what} must be a real number, not {value!r}")
    if isinstance(value, sp.Basic):
        if not value.is_number or not value.is_real:
            raise error(f"{what} must be a real number, not the expression {value}")
        value = float(value)
    if not isinstance(value, numbers.Real):
        raise error(f"{what} must be a real number, not {value!r} ({type(value).__name__})")
    out = float(value)
    if not math.isfinite(out):
        raise (NonFiniteError if error is not ParameterError else error)(
            f"{what} must be finite, got {out!r}"
        )
    return out


@dataclass(frozen=True, eq=False, repr=False)
class Model:
    """A vehicle model ``x' = f(t, x, u, p)`` with named, documented quantities.

    Parameters
    ----------
    name : str
        Short identifier, e.g. ``"quadrotor"``.
    states, inputs, params : sequences of State, Input, Parameter
        In order; ``x``, ``u`` and ``p`` vectors follow this order.
    f : sympy.Matrix, shape (n, 1), or sequence of n expressions
        Right-hand side; may depend on the states, inputs, parameters and ``t``.
    description : str
        One line.
    conventions : str
        Frames, angle sequences, layouts: what a user must know to read the states.
    operating_points : sequence of OperatingPoint
        Named points such as ``"hover"``.
    constraints : sequence of Constraint
        Conditions on parameter values, checked by :meth:`param_values`.
    singularities : sequence of Singularity
        Where ``f`` is singular, checked by :meth:`evaluate`.
    events : sequence of Event
        Zero crossings of functions of states, inputs and parameters that a simulation
        watches for (:mod:`symdyn.model.events`), with unique names.
    options : mapping
        The build options the model was made with (for the record).
    source : str, optional
        Where the model was defined (a file path).

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn import Model, State, Input, Parameter
    >>> x, v, u, m = sp.symbols("x v u m")
    >>> model = Model("di", [State("x"), State("v")], [Input("u")],
    ...               [Parameter("m", 2.0, positive=True)], [v, u / m])
    >>> model.evaluate([0.0, 1.0], [4.0]).tolist()
    [1.0, 2.0]
    """

    name: str
    states: tuple[State, ...]
    inputs: tuple[Input, ...]
    params: tuple[Parameter, ...]
    f: sp.ImmutableMatrix
    description: str = ""
    conventions: str = ""
    operating_points: tuple[OperatingPoint, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    singularities: tuple[Singularity, ...] = ()
    events: tuple[Event, ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)
    source: str | None = None

    # ------------------------------------------------------------------ construction
    def __post_init__(self) -> None:
        for attr in ("states", "inputs", "params", "operating_points", "constraints",
                     "singularities", "events"):  # fmt: skip
            object.__setattr__(self, attr, tuple(getattr(self, attr)))
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))
        self._check_declarations()
        f = self.f if isinstance(self.f, sp.MatrixBase) else sp.Matrix(list(self.f))
        if f.shape == (1, len(self.states)) and len(self.states) != 1:
            f = f.T
        if f.shape != (len(self.states), 1):
            raise ShapeError(
                f"model {self.name!r}: f must have one entry per state "
                f"({len(self.states)}x1), got shape {f.shape}"
            )
        object.__setattr__(self, "f", sp.ImmutableMatrix(f))
        self._adopt_declared_symbols()
        self._check_expression(self.f, "f", allowed=self._all_symbols)
        allowed_p = frozenset(self.p)
        for inp in self.inputs:
            for bound in (inp.lower, inp.upper):
                if bound is not None:
                    self._check_expression(sp.sympify(bound), f"bound of {inp.name}", allowed_p)
        for c in self.constraints:
            self._check_expression(sp.sympify(c.expr), f"constraint {c.description!r}", allowed_p)
        xup = frozenset(self.x) | frozenset(self.u) | allowed_p
        for s in self.singularities:
            self._check_expression(s.expr, f"singularity {s.description!r}", xup)
        self._check_events(xup)
        self._check_operating_points()
        self._check_name_clashes()
        self.param_values()  # the defaults must satisfy the constraints
        lower, upper = self.input_bounds()
        for inp, lo, hi in zip(self.inputs, lower, upper):
            if not lo < hi:
                raise ModelError(
                    f"model {self.name!r}: input {inp.name!r} has lower bound {lo} >= upper "
                    f"bound {hi} at the default parameters"
                )

    def _check_declarations(self) -> None:
        seen: dict[str, str] = {}
        for kind, decls, cls in (
            ("state", self.states, State),
            ("input", self.inputs, Input),
            ("parameter", self.params, Parameter),
        ):
            for d in decls:
                if not isinstance(d, cls):
                    raise ModelError(
                        f"model {self.name!r}: {kind}s must be {cls.__name__} objects, got {d!r}"
                    )
                if d.name in seen:
                    raise ModelError(
                        f"model {self.name!r}: name {d.name!r} is declared twice "
                        f"(as {seen[d.name]} and as {kind})"
                    )
                seen[d.name] = kind
        if not self.states:
            raise ModelError(f"model {self.name!r} has no states")

    def _adopt_declared_symbols(self) -> None:
        """Rewrite every expression with the declared symbols, matched by name.

        sympy tells ``Symbol("m", positive=True)`` from the declaration's plain ``Symbol("m")``;
        left alone, an equation written with assumptions would hold a second ``m`` that no
        parameter value, Jacobian or printer reaches. Contradictory assumptions on one name
        are an error that says what differs.
        """
        namespace = self.namespace
        exprs: list[sp.Basic] = [self.f]
        exprs += [b for i in self.inputs for b in (i.lower, i.upper) if isinstance(b, sp.Basic)]
        exprs += [e for c in self.constraints
                  for e in (getattr(c, "expr", None), getattr(c, "scale", None))
                  if isinstance(e, (sp.Basic, sp.MatrixBase))]  # fmt: skip
        # whatever is not what it should be is left to the checks that follow, which say so
        exprs += [s.expr for s in self.singularities
                  if isinstance(getattr(s, "expr", None), sp.Basic)]  # fmt: skip
        exprs += [e.expr for e in self.events if isinstance(getattr(e, "expr", None), sp.Basic)]
        exprs += [v for op in self.operating_points if isinstance(op, OperatingPoint)
                  for v in (*op.x.values(), *op.u.values())]  # fmt: skip
        found: dict[str, set[sp.Symbol]] = {}
        for expr in exprs:
            for symbol in expr.free_symbols:
                # Dummy and Wild symbols are never a declared name, whatever they are called
                if type(symbol) is sp.Symbol and symbol.name in namespace:
                    found.setdefault(symbol.name, set()).add(symbol)
        table: dict[sp.Basic, sp.Basic] = {}
        for name, symbols in found.items():
            self._check_assumptions(name, symbols)
            table.update({s: namespace[name] for s in symbols if s != namespace[name]})
        if not table:
            return

        def adopt(value: Any) -> Any:
            if isinstance(value, (sp.Basic, sp.MatrixBase)):
                return value.xreplace(table)
            return value

        object.__setattr__(self, "f", sp.ImmutableMatrix(self.f.xreplace(table)))
        replaced = {
            "inputs": [replace(i, lower=adopt(i.lower), upper=adopt(i.upper))
                       for i in self.inputs],
            "constraints": [replace(c, expr=adopt(c.expr), scale=adopt(c.scale))
                            for c in self.constraints],
            "singularities": [replace(s, expr=adopt(s.expr)) for s in self.singularities],
            "events": [replace(e, expr=adopt(e.expr)) for e in self.events],
            "operating_points": [
                OperatingPoint(op.name, {k: adopt(v) for k, v in op.x.items()},
                               {k: adopt(v) for k, v in op.u.items()}, op.description)
                for op in self.operating_points
            ],
        }  # fmt: skip
        for attr, values in replaced.items():
            object.__setattr__(self, attr, tuple(values))

    def _check_assumptions(self, name: str, symbols: set[sp.Symbol]) -> None:
        ordered = sorted(symbols, key=sp.srepr)
        for i, first in enumerate(ordered):
            for second in ordered[i + 1 :]:
                a, b = first.assumptions0, second.assumptions0
                differ = sorted(k for k in a.keys() & b.keys() if a[k] != b[k])
                if differ:
                    raise ModelError(
                        f"model {self.name!r}: the name {name!r} is written as two symbols with "
                        f"contradictory assumptions, {sp.srepr(first)} and {sp.srepr(second)} "
                        f"(they disagree on {', '.join(differ)}); a declared quantity is one "
                        "symbol: give every use of it the same assumptions, or none"
                    )

    def _check_expression(self, expr: sp.Basic, what: str, allowed: frozenset[sp.Symbol]) -> None:
        if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise ModelError(f"model {self.name!r}: {what} contains an infinity or NaN")
        undefined = expr.atoms(AppliedUndef)
        if undefined:
            shown = ", ".join(sorted(map(str, undefined)))
            raise UndeclaredSymbolError(
                f"model {self.name!r}: {what} contains undefined functions {shown}; "
                "replace them by states, inputs or parameters"
            )
        extra = expr.free_symbols - allowed
        if extra:
            kinds = {TIME.name: "the time"}
            for kind, decls in (("a state", self.states), ("an input", self.inputs),
                                ("a parameter", self.params)):  # fmt: skip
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
                f"model {self.name!r}: {what} contains {' and '.join(parts)}. "
                f"Allowed here: {allowed_names}." + "".join(f" {h}" for h in hints)
            )

    def _check_events(self, allowed: frozenset[sp.Symbol]) -> None:
        names: set[str] = set()
        for event in self.events:
            if not isinstance(event, Event):
                raise EventError(
                    f"model {self.name!r}: events must be Event objects, got {event!r}"
                )
            if event.name in names:
                raise EventError(f"model {self.name!r}: event {event.name!r} is declared twice")
            names.add(event.name)
            self._check_expression(event.expr, f"event {event.name!r}", allowed)

    def _check_name_clashes(self) -> None:
        # A declared name that sympy also uses for a constant or function appearing in the
        # model's expressions (a parameter "pi" next to a bound -pi/2) would print ambiguously.
        exprs: list[sp.Basic] = [self.f, *(sp.sympify(c.expr) for c in self.constraints)]
        exprs += [s.expr for s in self.singularities]
        exprs += [e.expr for e in self.events]
        exprs += [sp.sympify(b) for i in self.inputs for b in (i.lower, i.upper) if b is not None]
        exprs += [v for op in self.operating_points if isinstance(op, OperatingPoint)
                  for v in (*op.x.values(), *op.u.values())]  # fmt: skip
        used: set[str] = set()
        for expr in exprs:
            used |= {str(a) for a in expr.atoms(sp.NumberSymbol, type(sp.I))}
            used |= {type(fn).__name__ for fn in expr.atoms(sp.Function)}
        clashes = sorted(used & set(self.namespace))
        if clashes:
            raise ModelError(
                f"model {self.name!r}: {', '.join(clashes)} names both a declared quantity and "
                "a sympy constant or function used in the model; rename the quantity"
            )

    def _check_operating_points(self) -> None:
        names: set[str] = set()
        allowed_p = frozenset(self.p)
        for op in self.operating_points:
            if op.name in names:
                raise ModelError(f"model {self.name!r}: operating point {op.name!r} twice")
            names.add(op.name)
            for part, decl in (("x", self.state_names), ("u", self.input_names)):
                given = getattr(op, part)
                unknown = set(given) - set(decl)
                missing = [n for n in decl if n not in given]
                if unknown or missing:
                    raise ModelError(
                        f"model {self.name!r}, operating point {op.name!r}: {part} must give "
                        f"exactly {list(decl)}; unknown {sorted(unknown)}, missing {missing}"
                    )
                for key, value in given.items():
                    self._check_expression(value, f"operating point {op.name}.{key}", allowed_p)

    @classmethod
    def from_eom(
        cls,
        name: str,
        eom: EquationsOfMotion,
        params: Sequence[Parameter],
        *,
        description: str = "",
        conventions: str = "",
        operating_points: Sequence[OperatingPoint] = (),
        constraints: Sequence[Constraint] = (),
        singularities: Sequence[Singularity] = (),
        events: Sequence[Event] = (),
        options: Mapping[str, Any] | None = None,
    ) -> Model:
        """A model from assembled equations of motion, keeping their constraints and
        singularities and adding the given ones.

        Examples
        --------
        >>> import sympy as sp
        >>> from symdyn import ForceInput, Parameter, point_mass
        >>> eom = point_mass(sp.Symbol("m"), [ForceInput("u")], axes="x", velocity_names=["v"])
        >>> Model.from_eom("di", eom, [Parameter("m", 1.0, positive=True)]).state_names
        ('x', 'v')
        """
        return cls(
            name=name,
            states=eom.states,
            inputs=eom.inputs,
            params=tuple(params),
            f=eom.f,
            description=description,
            conventions=conventions,
            operating_points=tuple(operating_points),
            constraints=(*eom.constraints, *constraints),
            singularities=(*eom.singularities, *singularities),
            events=tuple(events),
            options=dict(options or {}),
        )

    # ------------------------------------------------------------------ names and symbols
    t: sp.Symbol = field(default=TIME, init=False)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states, in order."""
        return tuple(s.name for s in self.states)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs, in order."""
        return tuple(i.name for i in self.inputs)

    @property
    def param_names(self) -> tuple[str, ...]:
        """Names of the parameters, in order."""
        return tuple(p.name for p in self.params)

    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return len(self.inputs)

    @property
    def x(self) -> tuple[sp.Symbol, ...]:
        """State symbols, in order."""
        return tuple(s.symbol for s in self.states)

    @property
    def u(self) -> tuple[sp.Symbol, ...]:
        """Input symbols, in order."""
        return tuple(i.symbol for i in self.inputs)

    @property
    def p(self) -> tuple[sp.Symbol, ...]:
        """Parameter symbols, in order."""
        return tuple(p.symbol for p in self.params)

    @property
    def _all_symbols(self) -> frozenset[sp.Symbol]:
        return frozenset(self.x) | frozenset(self.u) | frozenset(self.p) | {TIME}

    @cached_property
    def namespace(self) -> Mapping[str, sp.Symbol]:
        """Name -> symbol for every state, input and parameter, and ``t``."""
        table = {s.name: s for s in self._all_symbols}
        return MappingProxyType(table)

    def symbol(self, name: str) -> sp.Symbol:
        """The symbol of a state, input or parameter (or ``t``) by name."""
        try:
            return self.namespace[name]
        except KeyError:
            raise ModelError(
                f"model {self.name!r} has no state, input or parameter {name!r}; names are "
                f"{', '.join(self.state_names + self.input_names + self.param_names)}"
            ) from None

    @property
    def defaults(self) -> dict[str, float]:
        """Default parameter values by name."""
        return {p.name: float(p.default) for p in self.params}

    @property
    def latex_names(self) -> dict[sp.Symbol, str]:
        """Symbol -> LaTeX name, for ``sympy.latex(..., symbol_names=...)``."""
        decls = (*self.states, *self.inputs, *self.params)
        return {d.symbol: d.latex for d in decls if d.latex}

    def parse(self, text: str) -> sp.Expr:
        """Read an expression written with this model's names (safe for ``I``, ``E``, ...).

        Parameters
        ----------
        text : str
            Python syntax with ``**`` for powers, e.g. ``"m*g/4"``; read without ``eval``
            (:func:`symdyn.model.expressions.parse_expression`).

        Raises
        ------
        UndeclaredSymbolError
            If the text uses a name the model does not declare.
        ExpressionError
            For syntax or functions that are not allowed.
        """
        expr = parse_expression(text, self.namespace)
        self._check_expression(expr, f"expression {text!r}", self._all_symbols)
        return expr

    # ------------------------------------------------------------------ parameters
    def param_values(self, overrides: Mapping[str, Any] | None = None) -> dict[str, float]:
        """Numeric parameter values: the defaults, with ``overrides`` applied and checked.

        Parameters
        ----------
        overrides : mapping of str to float, optional
            New values for some parameters, by name.

        Returns
        -------
        dict of str to float
            A value for every parameter, in declaration order.

        Raises
        ------
        ParameterError
            For an unknown name, a non-numeric or non-finite value, a non-positive value of a
            positive parameter, or a violated model constraint (e.g. an inertia tensor that
            is not positive definite).
        """
        values = self.defaults
        overrides = dict(overrides or {})
        unknown = [k for k in overrides if k not in values]
        if unknown:
            raise ParameterError(
                f"model {self.name!r} has no parameter {', '.join(map(repr, unknown))}; "
                f"parameters are {', '.join(self.param_names) or 'none'}"
            )
        for key, value in overrides.items():
            values[key] = _real_number(value, f"parameter {key!r}", ParameterError)
        for p in self.params:
            if p.positive and values[p.name] <= 0.0:
                raise ParameterError(
                    f"parameter {p.name!r} ({p.description or p.unit}) must be positive, "
                    f"got {values[p.name]!r}"
                )
        key = tuple(values.values())
        if key not in self._checked_params:
            by_symbol = {sp.Symbol(k): v for k, v in values.items()}
            for c in self.constraints:
                c.check(by_symbol)
            if len(self._checked_params) >= _PARAM_CACHE_SIZE:
                self._checked_params.clear()
            self._checked_params.add(key)
        return values

    @cached_property
    def _checked_params(self) -> set[tuple[float, ...]]:
        # Parameter vectors that already passed the constraints: a simulation loop calls
        # evaluate() with the same values thousands of times.
        return set()

    def with_defaults(self, **values: float) -> Model:
        """A copy of the model with new default parameter values (checked).

        Examples
        --------
        >>> from symdyn import load_model
        >>> load_model("double_integrator").with_defaults(m=2.0).defaults
        {'m': 2.0}
        """
        new = self.param_values(values)
        params = tuple(
            Parameter(p.name, new[p.name], p.unit, p.description, p.latex, p.positive)
            for p in self.params
        )
        return replace(self, params=params)

    def f_with_params(self, params: Mapping[str, Any] | None = None) -> sp.Matrix:
        """``f`` with every parameter replaced by its (checked) numeric value.

        Parameters
        ----------
        params : mapping of str to float, optional
            Overrides of the default values.

        Returns
        -------
        sympy.Matrix, shape (n, 1)
            In the states, inputs and ``t`` only.
        """
        values = self.param_values(params)
        return sp.Matrix(self.f.xreplace({sp.Symbol(k): sp.Float(v) for k, v in values.items()}))

    # ------------------------------------------------------------------ operating points
    def operating_point(self, name: str) -> OperatingPoint:
        """The operating point called ``name``."""
        for op in self.operating_points:
            if op.name == name:
                return op
        known = ", ".join(op.name for op in self.operating_points) or "none"
        raise ModelError(f"model {self.name!r} has no operating point {name!r}; it has: {known}")

    # ------------------------------------------------------------------ events
    def event(self, name: str) -> Event:
        """The event called ``name``.

        Raises
        ------
        EventError
            The model has no such event; the message lists the ones it has.

        Examples
        --------
        >>> from symdyn import load_model
        >>> load_model("mars_entry").event("deploy").direction
        -1
        """
        for event in self.events:
            if event.name == name:
                return event
        known = ", ".join(e.name for e in self.events)
        has = f"its events are: {known}" if known else "it declares no events"
        raise EventError(f"model {self.name!r} has no event {name!r}; {has}")

    def operating_point_values(
        self, name: str, params: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric ``(x0, u0)`` of an operating point at the given parameter values."""
        op = self.operating_point(name)
        subs = {sp.Symbol(k): v for k, v in self.param_values(params).items()}
        x0 = np.array([float(op.x[n].xreplace(subs)) for n in self.state_names])
        u0 = np.array([float(op.u[n].xreplace(subs)) for n in self.input_names])
        return x0, u0

    def input_bounds(
        self, params: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric lower and upper input bounds (``-inf``/``inf`` where unbounded)."""
        subs = {sp.Symbol(k): v for k, v in self.param_values(params).items()}

        def num(bound: float | sp.Expr | None, default: float) -> float:
            return default if bound is None else float(sp.sympify(bound).xreplace(subs))

        lower = np.array([num(i.lower, -np.inf) for i in self.inputs])
        upper = np.array([num(i.upper, np.inf) for i in self.inputs])
        return lower, upper

    # ------------------------------------------------------------------ numeric evaluation
    def vector(self, value: VectorLike, kind: str) -> np.ndarray:
        """A state (``kind="x"``) or input (``kind="u"``) vector as a float array, checked.

        Accepts a sequence in declaration order or a mapping with every name.
        """
        names = {"x": self.state_names, "u": self.input_names}[kind]
        what = {"x": "state", "u": "input"}[kind]
        if isinstance(value, Mapping):
            unknown = [k for k in value if k not in names]
            missing = [n for n in names if n not in value]
            if unknown or missing:
                raise ShapeError(
                    f"model {self.name!r}: {what} mapping must name exactly {list(names)}; "
                    f"unknown {unknown}, missing {missing}"
                )
            value = [value[n] for n in names]
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"model {self.name!r}: {what} vector is not numeric: {exc}") from None
        if arr.ndim == 0 and len(names) == 1:
            arr = arr.reshape(1)
        if arr.shape != (len(names),):
            raise ShapeError(
                f"model {self.name!r} has {len(names)} {what}s {list(names)}, "
                f"got an array of shape {arr.shape}"
            )
        bad = ~np.isfinite(arr)
        if bad.any():
            shown = ", ".join(f"{n}={v}" for n, v, b in zip(names, arr, bad) if b)
            raise NonFiniteError(f"model {self.name!r}: non-finite {what} values: {shown}")
        return arr

    @cached_property
    def _f_numeric(self) -> Callable[..., list[float]]:
        return sp.lambdify(
            [TIME, list(self.x), list(self.u), list(self.p)],
            list(self.f),
            modules="numpy",
            cse=True,
            dummify=True,
        )

    @cached_property
    def _singularity_numeric(self) -> Callable[..., list[float]]:
        return sp.lambdify(
            [list(self.x), list(self.u), list(self.p)],
            [s.expr for s in self.singularities],
            modules="numpy",
            dummify=True,
        )

    def check_singularities(self, x: np.ndarray, u: np.ndarray, p: Sequence[float]) -> None:
        """Raise the declared error if ``(x, u, p)`` lies at a declared singularity."""
        if not self.singularities:
            return
        values = self._singularity_numeric(list(x), list(u), list(p))
        for sing, value in zip(self.singularities, values):
            if abs(value) < sing.tolerance:
                sing.check(
                    {
                        **dict(zip(self.x, map(float, x))),
                        **dict(zip(self.u, map(float, u))),
                        **dict(zip(self.p, map(float, p))),
                    }
                )

    def evaluate(
        self,
        x: VectorLike,
        u: VectorLike | None = None,
        params: Mapping[str, Any] | None = None,
        t: float = 0.0,
    ) -> np.ndarray:
        """Numeric ``f(t, x, u, p)``.

        Parameters
        ----------
        x : array_like, shape (n,), or mapping of state names to values
        u : array_like, shape (m,), or mapping of input names to values
            May be omitted for a model without inputs.
        params : mapping of str to float, optional
            Overrides of the default parameter values.
        t : float
            Time.

        Returns
        -------
        ndarray, shape (n,)

        Raises
        ------
        ShapeError
            Wrong number of states or inputs.
        NonFiniteError
            NaN or infinity in ``x``, ``u`` or ``t``.
        SingularityError
            At a declared singularity (e.g. :class:`~symdyn.errors.GimbalLockError`).
        ParameterError
            Bad parameter values.
        """
        xv = self.vector(x, "x")
        if u is None and self.inputs:
            raise ShapeError(f"model {self.name!r} has inputs {list(self.input_names)}: give u")
        uv = self.vector([] if u is None else u, "u")
        tv = _real_number(t, "t", ShapeError)
        pv = list(self.param_values(params).values())
        self.check_singularities(xv, uv, pv)
        out = np.array(self._f_numeric(tv, list(xv), list(uv), pv), dtype=float)
        return out

    # ------------------------------------------------------------------ printing
    def __repr__(self) -> str:
        return (
            f"Model({self.name!r}: {self.n_states} states {list(self.state_names)}, "
            f"{self.n_inputs} inputs {list(self.input_names)}, "
            f"{len(self.params)} parameters {list(self.param_names)})"
        )
