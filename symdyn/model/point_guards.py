"""The guards of a model evaluated at one point: finite results and exact singularities.

Every route that evaluates a model's expressions at a requested point (``Model.evaluate``,
:func:`~symdyn.linear.linearize.linearize`, :func:`~symdyn.linear.linearize.linearize_symbolic`)
refuses the same things with the same words:

- a result holding NaN or infinity (``f = 1/x`` at ``x = 0``, ``sqrt(x)``'s derivative at 0):
  :func:`check_finite` raises :class:`~symdyn.errors.NonFiniteError` naming the point and the
  entries (``d(x)/dt``, ``A[vx, theta]``), never a printed ``inf``;
- a point at a declared singularity: numerically ``Model.check_singularities`` (the lowering's
  guards), exactly :func:`check_singularities_exact` (the same guards, substituted exactly),
  each raising the singularity's own error (:class:`~symdyn.errors.GimbalLockError`).

Numeric simulations do not come here: their integrators report a non-finite state as a
:class:`~symdyn.errors.DivergenceError`, the step at which it happened.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..checks import finite_entries, point_text

if TYPE_CHECKING:  # model.py imports this module: the Model is an annotation only here
    from .model import Model

__all__ = [
    "SINGULAR_HINT",
    "check_finite",
    "check_singularities_exact",
    "jacobian_labels",
    "model_point_text",
    "rate_labels",
]

#: What a non-finite result at a point means, and what to do about it.
SINGULAR_HINT = (
    "the equations are singular there (a division by zero, or a root or logarithm of a "
    "negative number): choose another point, or declare the singularity in the model "
    "(Singularity) so that it is named"
)


def rate_labels(model: Model, template: str = "d({})/dt") -> list[str]:
    """The rows of ``f``: ``["d(x)/dt", "d(v)/dt", ...]`` (``template`` formats each name)."""
    return [template.format(n) for n in model.state_names]


def jacobian_labels(model: Model) -> tuple[list[str], list[str]]:
    """The entries of ``A`` and ``B``, row-major: ``A[row state, column state]``, ``B[...]``."""
    a = [f"A[{r}, {c}]" for r in model.state_names for c in model.state_names]
    b = [f"B[{r}, {c}]" for r in model.state_names for c in model.input_names]
    return a, b


def model_point_text(
    model: Model, x: Sequence[Any] | np.ndarray, u: Sequence[Any] | np.ndarray, t: Any
) -> str:
    """``"x = 0, v = 1 (u = 2, t = 0)"``: a point of the model, for messages."""
    inputs = point_text(model.input_names, u) if model.inputs else "no inputs"
    return f"{point_text(model.state_names, x)} ({inputs}, {point_text(['t'], [t])})"


def check_finite(
    model: Model, what: str, at: str, parts: Sequence[tuple[Sequence[Any], Sequence[str]]]
) -> None:
    """Refuse results holding NaN or infinity at the point ``at``, naming every bad entry.

    Parameters
    ----------
    model : Model
    what : str
        What was computed, for the message (``"f"``, ``"the linearisation"``).
    at : str
        The point (:func:`model_point_text`).
    parts : sequence of (values, labels)
        Flat values (floats or sympy expressions) and the label of each entry.

    Raises
    ------
    NonFiniteError
        Naming the model, the point and the non-finite entries, with :data:`SINGULAR_HINT`.

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn import Model, State
    >>> inv = Model("inv", [State("x")], [], [], [1 / sp.Symbol("x")])
    >>> check_finite(inv, "f", "x = 0", [([float("inf")], rate_labels(inv))])
    Traceback (most recent call last):
    ...
    symdyn.errors.NonFiniteError: model 'inv': f is not finite at x = 0: d(x)/dt = inf; ...
    """
    values = [v for vs, _ in parts for v in vs]
    labels = [label for _, ls in parts for label in ls]
    finite_entries(values, labels, f"model {model.name!r}: {what}", at=at, hint=SINGULAR_HINT)


def check_singularities_exact(model: Model, subs: Mapping[sp.Symbol, Any]) -> None:
    """Raise the declared error if the exact point ``subs`` lies at a declared singularity.

    The symbolic counterpart of ``Model.check_singularities``: each guard is substituted
    exactly. A guard that becomes a number is tested against its tolerance; one that still
    holds symbols (parameters) is refused only when it is identically zero.

    Parameters
    ----------
    model : Model
    subs : mapping of sympy.Symbol to sympy expression
        Values of (some of) the states, inputs and parameters.

    Raises
    ------
    SingularityError
        The singularity's own class (e.g. :class:`~symdyn.errors.GimbalLockError`), naming the
        guard and the point.
    """
    for sing in model.singularities:
        value = sp.sympify(sing.expr).xreplace(dict(subs))
        if value.free_symbols:
            singular = value == 0 or sp.simplify(value) == 0
            shown = "0 identically"
        else:
            magnitude = abs(complex(value.evalf()))
            singular = magnitude < sing.tolerance
            shown = f"{magnitude:.3g} < {sing.tolerance:g}"
        if singular:
            point = point_text(
                [str(s) for s in sorted(sing.expr.free_symbols, key=str) if s in subs],
                [subs[s] for s in sorted(sing.expr.free_symbols, key=str) if s in subs],
            )
            raise sing.error(f"{sing.description} (|{sing.expr}| = {shown} at {point})")
