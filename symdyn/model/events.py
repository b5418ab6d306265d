"""Events: a function g(x, u, p) of a trajectory whose zero crossing a simulation watches for.

An :class:`Event` names a scalar expression ``g`` of the states, inputs and parameters (the
parachute deploys when ``h - h_deploy`` falls through zero). A model declares its events in
``Model.events``; :func:`event_function` turns an event of a model into the batched function
``g(x, u, p)`` that a simulation evaluates on its grid. Locating a crossing on a fixed grid is
numerics, and lives with the simulation: :mod:`symdyn.simulation.event_location` (the crossing
step, then the crossing inside it on the step's cubic Hermite interpolant) and
:mod:`symdyn.simulation.driver` (the fixed-grid driver that stops trajectories at a terminal
event).
"""

from __future__ import annotations

import keyword
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from ..errors import EventError
from .lowering import lower

if TYPE_CHECKING:  # the model imports this module; only the annotations need Model
    from .model import Model

__all__ = ["Event", "event_function"]

EventFunction = Callable[[np.ndarray, np.ndarray, np.ndarray | None], np.ndarray]


@dataclass(frozen=True)
class Event:
    """A zero crossing of ``g(x, u, p)`` that a simulation watches for.

    Parameters
    ----------
    name : str
        Identifier of the event (``"deploy"``).
    expr : sympy expression
        ``g``, a scalar expression of states, inputs and parameters that is not constant.
    direction : {-1, 0, 1}
        -1: ``g`` falls through zero (``g_k > 0``, ``g_{k+1} <= 0``); +1: rises
        (``g_k < 0``, ``g_{k+1} >= 0``); 0: either.
    terminal : bool
        Whether the trajectory stops at the event.
    description : str
        One line: what happens there.

    Raises
    ------
    EventError
        A name that is not an identifier, a direction outside {-1, 0, 1}, a non-bool
        ``terminal``, or an ``expr`` that is not a sympy expression or is constant.

    Examples
    --------
    >>> import sympy as sp
    >>> h, h_deploy = sp.symbols("h h_deploy")
    >>> Event("deploy", h - h_deploy, direction=-1).terminal
    True
    """

    name: str
    expr: sp.Expr
    direction: int = 0
    terminal: bool = True
    description: str = ""

    def __post_init__(self) -> None:
        if (
            not isinstance(self.name, str)
            or not self.name.isidentifier()
            or keyword.iskeyword(self.name)
        ):
            raise EventError(f"event name must be a Python identifier, not {self.name!r}")
        where = f"event {self.name!r}"
        direction = self.direction
        if (
            isinstance(direction, bool | np.bool_)
            or not isinstance(direction, numbers.Integral)
            or direction not in (-1, 0, 1)
        ):
            raise EventError(
                f"{where}: direction must be -1 (falling), 0 (either) or +1 (rising), "
                f"not {direction!r}"
            )
        object.__setattr__(self, "direction", int(direction))
        if not isinstance(self.terminal, bool | np.bool_):
            raise EventError(f"{where}: terminal must be True or False, not {self.terminal!r}")
        object.__setattr__(self, "terminal", bool(self.terminal))
        # strings are refused rather than sympified: sympify would run them as code
        if not isinstance(self.expr, sp.Expr):
            raise EventError(
                f"{where}: expr must be a scalar sympy expression of states, inputs and "
                f"parameters, not {self.expr!r} ({type(self.expr).__name__})"
            )
        if not self.expr.free_symbols:
            raise EventError(f"{where}: expr {self.expr} is constant, so it never crosses zero")
        if not isinstance(self.description, str):
            raise EventError(f"{where}: description must be a string")

    def __str__(self) -> str:
        how = {-1: "falls through", 0: "crosses", 1: "rises through"}[self.direction]
        return f"{self.name}: {self.expr} {how} 0" + (" (terminal)" if self.terminal else "")


def event_function(model: Model, event: Event | str) -> EventFunction:
    """The event function ``g`` of a model's event, evaluated row by row on a batch.

    Parameters
    ----------
    model : Model
    event : Event or str
        An event of the model, or its name.

    Returns
    -------
    callable
        ``g(x, u, p) -> ndarray, shape (N,)`` for ``x`` of shape (N, n), ``u`` of shape
        (N, m) or (m,) (``None`` for a model without inputs) and ``p`` of shape (N, np) or
        (np,) in ``model.param_names`` order (``None``: the model's default parameters).
        Always an (N,) float array, also where ``g`` does not depend on the states. An ``x``
        of shape (S, N, n), S grid points of N trajectories, gives (S, N), each trajectory's
        ``u`` and ``p`` serving all its points.
        Parameter values are not checked against the model's constraints.

    Raises
    ------
    EventError
        ``event`` names no event of the model, or its expression holds symbols that are not
        the model's states, inputs or parameters.

    Examples
    --------
    >>> import numpy as np
    >>> import sympy as sp
    >>> from symdyn import Model, State, Input, Parameter
    >>> x, v, u, x_wall = sp.symbols("x v u x_wall")
    >>> model = Model("di", [State("x"), State("v")], [Input("u")],
    ...               [Parameter("x_wall", 1.0)], [v, u], events=[Event("wall", x - x_wall)])
    >>> g = event_function(model, "wall")
    >>> g(np.array([[0.0, 1.0], [2.0, 0.0]]), np.zeros(1), None).tolist()
    [-1.0, 1.0]
    """
    if isinstance(event, str):
        event = model.event(event)
    if not isinstance(event, Event):
        raise EventError(f"event must be an Event or an event name, not {event!r}")
    extra = event.expr.free_symbols - (set(model.x) | set(model.u) | set(model.p))
    if extra:
        raise EventError(
            f"event {event.name!r} uses {', '.join(sorted(map(str, extra)))}, which model "
            f"{model.name!r} does not declare as states, inputs or parameters"
        )
    # the evaluation is the model's lowering's: one argument per column, NumPy on whole columns
    g = lower(model).event_function(event.expr, [p.default for p in model.params])
    g.__doc__ = f"g = {event.expr} of event {event.name!r} of model {model.name!r}, row-wise."
    return g
