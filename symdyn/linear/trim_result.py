"""The result of :func:`symdyn.trim`: a trimmed operating point, its start, and how it renders.

A :class:`Trim` holds every state and input at the trim, the residual, the closed form where
sympy found one, and the starting point of each unknown, with the unknowns whose start nobody
gave (neither ``at`` nor ``x``/``u``) named in :attr:`Trim.start_defaulted` and in a note:
those started from 0. It renders itself as text and JSON (what ``symdyn trim`` prints) and as
HTML for Jupyter.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import sympy as sp

from ..html_tables import html_block, html_cell, html_table
from ..model.model import OperatingPoint
from ..tables import aligned_rows

__all__ = ["Trim", "default_start_note"]


def default_start_note(names: Sequence[str], unique: bool) -> str:
    """The note of a trim whose unknowns ``names`` had no start given: they started from 0.

    Parameters
    ----------
    names : sequence of str
        The unknowns neither ``at`` nor ``x``/``u`` gave a value.
    unique : bool
        Whether the equations had one solution in closed form, so the start changed nothing.

    Returns
    -------
    str

    Examples
    --------
    >>> default_start_note(["T1", "T2"], unique=False)
    'started T1, T2 from 0: no start given (by at, x or u)'
    """
    note = f"started {', '.join(names)} from 0: no start given (by at, x or u)"
    if unique:
        note += "; the solution is unique, so the start did not matter"
    return note


@dataclass(frozen=True, eq=False)
class Trim:
    """A trimmed operating point.

    Attributes
    ----------
    model : str
    x, u : dict of str to float
        Every state and input at the trim, at the parameter values used.
    params : dict of str to float
    method : {"symbolic", "numeric"}
    residual : float
        ``max |f|`` over the rows that were required to vanish, evaluated independently of
        the solver.
    expressions : dict of str to sympy expression, or None
        The solved unknowns in closed form (symbolic in the parameters), when sympy found them.
    at_lower_bound : tuple of str
        Unknowns the equations left free, set to their lower bound (or 0 if unbounded).
    start : dict of str to float
        The starting point of each unknown (free state or input), in the order they were
        solved for: the value ``at`` or ``x``/``u`` gave, else 0. It starts the numeric search
        (clipped into the input bounds) and picks the closest of several closed-form solutions.
    start_defaulted : tuple of str
        The unknowns whose start nobody gave, which started from 0 (also said in ``notes``).
    notes : tuple of str
        What the trim chose on its own and the user should know (the default start).
    units : dict of str to str
        The unit of each state and input (``""`` where the model gives none).
    """

    model: str
    x: Mapping[str, float]
    u: Mapping[str, float]
    params: Mapping[str, float]
    method: Literal["symbolic", "numeric"]
    residual: float
    expressions: Mapping[str, sp.Expr] | None = None
    at_lower_bound: tuple[str, ...] = ()
    start: Mapping[str, float] = field(default_factory=dict)
    start_defaulted: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    units: Mapping[str, str] = field(default_factory=dict)

    @property
    def x0(self) -> np.ndarray:
        """The trimmed states as an array, in the model's order."""
        return np.array(list(self.x.values()))

    @property
    def u0(self) -> np.ndarray:
        """The trimmed inputs as an array, in the model's order."""
        return np.array(list(self.u.values()))

    def operating_point(self, name: str = "trim", description: str = "") -> OperatingPoint:
        """The trim as an :class:`OperatingPoint`, in closed form where it was solved so."""
        exprs = dict(self.expressions or {})
        x = {n: exprs.get(n, v) for n, v in self.x.items()}
        u = {n: exprs.get(n, v) for n, v in self.u.items()}
        return OperatingPoint(name, x, u, description)

    # ------------------------------------------------------------------ rendering
    def _start_cell(self, name: str) -> str:
        if name not in self.start:
            return "fixed"
        value = f"{self.start[name]:.6g}"
        return f"{value} (default)" if name in self.start_defaulted else value

    def _rows(self, values: Mapping[str, float]) -> list[tuple[str, float, str, str]]:
        return [(n, v, self.units.get(n, ""), self._start_cell(n)) for n, v in values.items()]

    def _title(self) -> str:
        how = "in closed form" if self.method == "symbolic" else "numerically"
        return f"{self.model}: trimmed {how}, residual max|f| = {self.residual:.3g}"

    def to_text(self) -> str:
        """What ``symdyn trim`` prints: a title with the residual, the notes, the parameters,
        then one table of the states and inputs (value to 10 significant digits, unit, and
        the start of each unknown: ``fixed`` for a value that was held, ``(default)`` after a
        start nobody gave).

        Examples
        --------
        >>> from symdyn import load_model, trim
        >>> result = trim(load_model("double_integrator"), x={"x": 1.0, "v": 0.0})
        >>> print(result.to_text())  # doctest: +ELLIPSIS
        double_integrator: trimmed in closed form, residual max|f| = 0
          note: started u from 0: no start given (by at, x or u); the solution is unique, ...
        params: m=1
          name  value  unit  start
          ----  -----  ----  -----------
          x     1      m     fixed
          v     0      m/s   fixed
          u     0      N     0 (default)
        """
        lines = [self._title()]
        lines += [f"  note: {note}" for note in self.notes]
        lines.append("params: " + ", ".join(f"{k}={v:g}" for k, v in self.params.items()))
        rows = [
            (n, f"{v:.10g}", unit, start) for n, v, unit, start in self._rows({**self.x, **self.u})
        ]
        lines += ["  " + line for line in aligned_rows(("name", "value", "unit", "start"), rows)]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.to_text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, what ``symdyn trim --format json`` prints.

        Keys: ``model, method, residual, params``, ``x`` and ``u`` (name to float, the model's
        order), ``units``, ``unknowns`` (the names solved for), ``start`` (name to float),
        ``start_defaulted``, ``expressions`` (name to a sympy string, or ``None`` for a
        numeric trim), ``at_lower_bound`` and ``notes``.
        """
        exprs = (
            None if self.expressions is None else {k: str(v) for k, v in self.expressions.items()}
        )
        return {
            "model": self.model, "method": self.method, "residual": float(self.residual),
            "params": dict(self.params), "x": dict(self.x), "u": dict(self.u),
            "units": dict(self.units), "unknowns": list(self.start),
            "start": dict(self.start), "start_defaulted": list(self.start_defaulted),
            "expressions": exprs, "at_lower_bound": list(self.at_lower_bound),
            "notes": list(self.notes),
        }  # fmt: skip

    def _repr_html_(self) -> str:
        """The trim for Jupyter: a table of the states and one of the inputs (value, unit,
        start), the residual and the notes."""
        headers = ("", "value", "unit", "start")
        parts = [
            html_table(headers, self._rows(self.x), caption="states", digits=10),
            html_table(headers, self._rows(self.u), caption="inputs", digits=10),
            f"<p>residual max|f| = {html_cell(self.residual, 3)}; params: "
            + html_cell(", ".join(f"{k}={v:g}" for k, v in self.params.items()))
            + "</p>",
        ]
        parts += [f"<p>note: {html_cell(note)}</p>" for note in self.notes]
        how = "closed form" if self.method == "symbolic" else "numeric"
        return html_block(f"Trim of {self.model!r} ({how})", parts, kind="trim")
