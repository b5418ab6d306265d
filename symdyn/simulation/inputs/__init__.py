"""Input laws for simulation: what the inputs ``u`` are at time ``t`` and state ``x``.

Every law is an :class:`AbstractInput`: called with ``(t, x)`` it returns ``u``, for one state
``x`` of shape (n,) (giving (m,)) or a batch of shape (N, n) (giving (N, m)), and
:meth:`~AbstractInput.jacobian` gives ``du/dx`` for implicit integrators and linearisation of
the closed loop.

- :class:`OpenLoop`: ``u = fn(t)``, a user function of time, or constants;
- :class:`Sampled`: samples at given times, zero-order hold or linear;
- :class:`Expression`: text or sympy expressions of ``t``, the states and the parameters;
- :class:`LinearFeedback`: ``u = u0 - K (x - x0)``;
- :class:`ClosedLoop`: ``u = fn(t, x)``, a user function;
- :class:`Saturated`: any law clipped to input bounds (one-sided thrusters stay >= 0).

:func:`as_input` turns the usual shorthands (a mapping of expressions, an array of constants,
a function of time, ``None``) into one of these; :func:`symbolic_law` gives the closed form of
a law as sympy expressions, for symbolic integrators.

One module per family: :mod:`.base` (the interface and the shared checks of ``t``, ``x`` and
``u``), :mod:`.open_loop`, :mod:`.expression`, :mod:`.feedback`, :mod:`.saturation`,
:mod:`.spec` (:func:`as_input`) and :mod:`.closed_form` (:func:`symbolic_law`).

Writing a new law: subclass :class:`AbstractInput`, set ``m`` and ``closed_loop`` and implement
``__call__`` and ``jacobian`` for both shapes of ``x``.
"""

from __future__ import annotations

from ...errors import InputSpecError as InputSpecError
from .base import AbstractInput as AbstractInput
from .closed_form import symbolic_law as symbolic_law
from .expression import Expression as Expression
from .feedback import ClosedLoop as ClosedLoop
from .feedback import LinearFeedback as LinearFeedback
from .open_loop import OpenLoop as OpenLoop
from .open_loop import Sampled as Sampled
from .saturation import Saturated as Saturated
from .saturation import saturate as saturate
from .spec import as_input as as_input

__all__ = [
    "AbstractInput",
    "OpenLoop",
    "Sampled",
    "Expression",
    "LinearFeedback",
    "ClosedLoop",
    "Saturated",
    "saturate",
    "as_input",
    "symbolic_law",
    "InputSpecError",
]
