"""The Model: named states, inputs and parameters and the right-hand side f(t, x, u, p).

A :class:`Model` is the one canonical intermediate of symdyn: every later stage
(linearisation, discretisation, simulation, code generation) reads it and nothing else. It is
immutable and checks itself when built (:mod:`symdyn.model.declaration_checks` says how):
declared names are identifiers, unique and not ``t``; ``f`` has one entry per state and
mentions declared quantities and ``t`` only; a symbol is a declared quantity by its name,
whatever its sympy assumptions; input bounds, operating points, constraints, singularities and
events mention only declared names; and the default parameter values satisfy the declared
constraints (``m > 0``, a physical inertia tensor, ...).

Symbols are created from names with ``sympy.Symbol``, never by parsing, and :meth:`Model.parse`
reads strings with the model's own namespace, so parameter names that collide with sympy's
built-ins (``I``, ``E``, ``S``, ``N``, ``O``, ``Q``, ``gamma``, ...) stay ordinary symbols.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..errors import EventError, ModelError, ShapeError
from ..suggest import with_hint
from .bounds import numeric_bounds
from .constraints import Constraint, Singularity
from .declaration_checks import (
    adopted_declarations,
    check_declarations,
    check_expression,
    check_expressions,
)
from .display import model_html, model_latex
from .evaluation import evaluate_model
from .events import Event
from .expressions import parse_expression
from .measurements import Measurement
from .operating_point import OperatingPoint
from .params import BoundParams, bind
from .path_guards import PointLike, check_point_singularities
from .variables import Input, Parameter, State
from .vectors import VectorLike, as_vector

if TYPE_CHECKING:  # the physics stage builds on this one; from_eom only reads its fields
    from ..physics.eom import EquationsOfMotion

__all__ = ["Model", "OperatingPoint", "TIME"]

#: The time symbol ``t`` of every model.
TIME: sp.Symbol = sp.Symbol("t")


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
    measurements : sequence of Measurement
        The readings its sensors may give, with their noise (:mod:`symdyn.model.measurements`).
    quaternions : sequence of four state names
        Groups of states that form a unit attitude quaternion, scalar first: normalised after
        each step (:mod:`symdyn.simulation.quaternion_norm`), linearised in their error
        (:func:`symdyn.linearize_error_state`).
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
    measurements: tuple[Measurement, ...] = ()
    quaternions: tuple[tuple[str, str, str, str], ...] = ()
    options: Mapping[str, Any] = field(default_factory=dict)
    source: str | None = None

    # ------------------------------------------------------------------ construction
    def __post_init__(self) -> None:
        for attr in ("states", "inputs", "params", "operating_points", "constraints",
                     "singularities", "events", "measurements"):  # fmt: skip
            object.__setattr__(self, attr, tuple(getattr(self, attr)))
        object.__setattr__(self, "quaternions", tuple(tuple(g) for g in self.quaternions))
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))
        check_declarations(self)
        f = self.f if isinstance(self.f, sp.MatrixBase) else sp.Matrix(list(self.f))
        if f.shape == (1, len(self.states)) and len(self.states) != 1:
            f = f.T
        if f.shape != (len(self.states), 1):
            raise ShapeError(
                f"model {self.name!r}: f must have one entry per state "
                f"({len(self.states)}x1), got shape {f.shape}"
            )
        object.__setattr__(self, "f", sp.ImmutableMatrix(f))
        # a symbol is a declared quantity by its name, whatever its sympy assumptions
        for attr, value in adopted_declarations(self).items():
            object.__setattr__(self, attr, value)
        check_expressions(self)
        defaults = self.bind()  # the defaults must satisfy the constraints
        lower, upper = self.input_bounds(defaults)
        for inp, lo, hi in zip(self.inputs, lower, upper):
            if not lo < hi:
                raise ModelError(
                    f"model {self.name!r}: input {inp.name!r} has lower bound {lo} >= upper "
                    f"bound {hi} at the default parameters"
                )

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
        measurements: Sequence[Measurement] = (),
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
            measurements=tuple(measurements),
            quaternions=eom.quaternions,
            options=dict(options or {}),
        )

    # ------------------------------------------------------------------ names and symbols
    t: sp.Symbol = field(default=TIME, init=False)

    @cached_property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states, in order."""
        return tuple(s.name for s in self.states)

    @cached_property
    def input_names(self) -> tuple[str, ...]:
        """Names of the inputs, in order."""
        return tuple(i.name for i in self.inputs)

    @cached_property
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

    @cached_property
    def namespace(self) -> Mapping[str, sp.Symbol]:
        """Name -> symbol for every state, input and parameter, and ``t``."""
        symbols = (*self.x, *self.u, *self.p, TIME)
        return MappingProxyType({s.name: s for s in symbols})

    def symbol(self, name: str) -> sp.Symbol:
        """The symbol of a state, input or parameter (or ``t``) by name."""
        try:
            return self.namespace[name]
        except KeyError:
            names = self.state_names + self.input_names + self.param_names
            message = (
                f"model {self.name!r} has no state, input or parameter {name!r}; names are "
                f"{', '.join(names)}"
            )
            raise ModelError(with_hint(message, name, self.namespace)) from None

    @property
    def defaults(self) -> dict[str, float]:
        """Default parameter values by name."""
        return {p.name: float(p.default) for p in self.params}

    @property
    def latex_names(self) -> dict[sp.Symbol, str]:
        """Symbol -> LaTeX name, for ``sympy.latex(..., symbol_names=...)``."""
        decls: tuple[State | Input | Parameter, ...] = (*self.states, *self.inputs, *self.params)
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
        check_expression(self, expr, f"expression {text!r}", frozenset(self.namespace.values()))
        return expr

    # ------------------------------------------------------------------ parameters
    def bind(self, params: Mapping[str, Any] | BoundParams | None = None) -> BoundParams:
        """The parameter values, checked once: the defaults with ``params`` applied.

        Parameters
        ----------
        params : mapping of str to float, BoundParams, or None
            New values for some parameters, by name; or values this model bound already,
            returned as they are (not checked again).

        Returns
        -------
        BoundParams
            ``values`` by name and ``array`` in ``p`` order, read-only; every stage that takes
            ``params`` accepts it without checking it again.

        Raises
        ------
        ParameterError
            For an unknown name, a non-numeric or non-finite value, a non-positive value of a
            positive parameter, a violated model constraint (e.g. an inertia tensor that is not
            positive definite), or a :class:`BoundParams` of another model.

        Examples
        --------
        >>> from symdyn import load_model
        >>> model = load_model("double_integrator")
        >>> bound = model.bind({"m": 2.0})
        >>> bound.array.tolist(), model.bind(bound) is bound
        ([2.0], True)
        """
        return bind(self, params)

    def param_values(
        self, overrides: Mapping[str, Any] | BoundParams | None = None
    ) -> dict[str, float]:
        """Numeric parameter values: the defaults, with ``overrides`` applied and checked.

        ``dict(self.bind(overrides).values)``: see :meth:`bind`.

        Parameters
        ----------
        overrides : mapping of str to float, or BoundParams, optional
            New values for some parameters, by name.

        Returns
        -------
        dict of str to float
            A value for every parameter, in declaration order.

        Raises
        ------
        ParameterError
            For bad values, as :meth:`bind`.
        """
        return dict(self.bind(overrides).values)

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

    def f_with_params(self, params: Mapping[str, Any] | BoundParams | None = None) -> sp.Matrix:
        """``f`` with every parameter replaced by its (checked) numeric value.

        Parameters
        ----------
        params : mapping of str to float, or BoundParams, optional
            Overrides of the default values (see :meth:`bind`).

        Returns
        -------
        sympy.Matrix, shape (n, 1)
            In the states, inputs and ``t`` only.
        """
        values = self.bind(params).values
        return sp.Matrix(self.f.xreplace({sp.Symbol(k): sp.Float(v) for k, v in values.items()}))

    # ------------------------------------------------------------------ operating points
    def operating_point(self, name: str) -> OperatingPoint:
        """The operating point called ``name``."""
        for op in self.operating_points:
            if op.name == name:
                return op
        known = ", ".join(op.name for op in self.operating_points) or "none"
        message = f"model {self.name!r} has no operating point {name!r}; it has: {known}"
        raise ModelError(with_hint(message, name, (op.name for op in self.operating_points)))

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
        message = f"model {self.name!r} has no event {name!r}; {has}"
        raise EventError(with_hint(message, name, (e.name for e in self.events)))

    def operating_point_values(
        self, name: str, params: Mapping[str, Any] | BoundParams | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric ``(x0, u0)`` of an operating point at the given parameter values."""
        op = self.operating_point(name)
        subs = {sp.Symbol(k): v for k, v in self.bind(params).values.items()}
        x0 = np.array([float(op.x[n].xreplace(subs)) for n in self.state_names])
        u0 = np.array([float(op.u[n].xreplace(subs)) for n in self.input_names])
        return x0, u0

    def input_bounds(
        self, params: Mapping[str, Any] | BoundParams | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Numeric lower and upper input bounds (``-inf``/``inf`` where unbounded)."""
        return numeric_bounds(self, self.bind(params).values)

    # ------------------------------------------------------------------ numeric evaluation
    def vector(self, value: VectorLike, kind: str) -> np.ndarray:
        """A state (``kind="x"``) or input (``kind="u"``) vector as a float array, checked.

        Accepts a sequence in declaration order or a mapping with every name
        (:func:`symdyn.model.vectors.as_vector`).
        """
        return as_vector(self, value, kind)

    def check_singularities(self, x: PointLike, u: PointLike, p: PointLike) -> None:
        """Raise the declared error if ``(x, u, p)`` lies at a declared singularity
        (:func:`symdyn.model.path_guards.check_point_singularities`)."""
        check_point_singularities(self, x, u, p)

    def evaluate(
        self,
        x: VectorLike,
        u: VectorLike | None = None,
        params: Mapping[str, Any] | BoundParams | None = None,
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
            NaN or infinity in ``x``, ``u`` or ``t``; or ``f`` itself is not finite at the
            point (``1/x`` at ``x = 0``): the message names the point and the rows.
        SingularityError
            At a declared singularity (e.g. :class:`~symdyn.errors.GimbalLockError`).
        ParameterError
            Bad parameter values.

        Warns
        -----
        InputBoundsWarning
            ``u`` outside the input bounds: evaluated as given (:mod:`symdyn.model.bounds`).
        """
        return evaluate_model(self, x, u, params, t)

    # ------------------------------------------------------------------ printing
    _repr_html_, _repr_latex_ = model_html, model_latex  # Jupyter's (symdyn.model.display)

    def __repr__(self) -> str:
        return (
            f"Model({self.name!r}: {self.n_states} states {list(self.state_names)}, "
            f"{self.n_inputs} inputs {list(self.input_names)}, "
            f"{len(self.params)} parameters {list(self.param_names)})"
        )
