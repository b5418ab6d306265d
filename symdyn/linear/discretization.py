"""The result of a discretisation: ``x_{k+1} = Ad x_k + Bd u_k``, and how it is printed.

:class:`Discretization` is what :func:`~symdyn.linear.discretize.discretize`,
:func:`~symdyn.linear.discretize.discretize_symbolic` and
:func:`~symdyn.linear.discretize.discretize_linearization` return (the maths lives in
:mod:`symdyn.linear.discretize`, which re-exports this class); it renders itself as text,
LaTeX, JSON and CSV (``to_text``, ``to_latex``, ``to_dict``, ``to_csv``), and as HTML in
Jupyter with a short ``repr`` (:mod:`symdyn.linear.display`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from ..checks import finite_entries, finite_real, point_text, time_step
from ..errors import ParameterError, ShapeError
from ..tables import (
    columns,
    csv_blocks,
    matrix_csv,
    matrix_json,
    matrix_latex,
    matrix_text,
    scalar_json,
    vector_json,
)
from .display import discretization_html, discretization_repr
from .linearize import Linearization

__all__ = ["Discretization", "read_only"]


def read_only(array: np.ndarray) -> np.ndarray:
    """A read-only copy of ``array`` (a discretisation's matrices are immutable)."""
    array = np.array(array)  # own copy: views into the exponential stay writable elsewhere
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False, repr=False)
class Discretization:
    """A discretised LTI state equation ``x_{k+1} = Ad x_k + Bd u_k``.

    Attributes
    ----------
    Ad : numpy.ndarray or sympy.ImmutableMatrix, shape (n, n)
    Bd : numpy.ndarray or sympy.ImmutableMatrix, shape (n, m)
    dt : float or sympy expression
        The time step.
    method : str
        The registry name of the method (``"tustin"`` also when asked for ``"bilinear"``).
    Bd1 : numpy.ndarray or sympy.ImmutableMatrix, shape (n, m), or None
        First-order hold only: ``Gamma2 = (1/dt) int_0^dt e^{A s} (dt - s) ds B``. The state
        of the "foh" recursion is then ``xi_k = x_k - Bd1 u_k``; outputs ``y = C x + D u``
        read ``y_k = C xi_k + (D + C Bd1) u_k`` (scipy's ``Cd = C``, ``Dd = D + C Gamma2``).
        None for the other methods.
    offset : numpy.ndarray or sympy.ImmutableMatrix, shape (n,), or None
        Only from :func:`discretize_linearization` at a point that is not an equilibrium:
        the discrete image of the continuous offset ``f0`` (the offset treated as an input
        held at 1), so ``dx_{k+1} = Ad dx_k + Bd du_k + offset``. None otherwise.
    linearization : Linearization or None
        The linearisation :func:`discretize_linearization` discretised (its names, point and
        ``f0``, for :func:`symdyn.to_ss`); None from :func:`discretize` and
        :func:`discretize_symbolic`.

    Notes
    -----
    With the input held over each step, ``"tustin"`` and ``"backward-euler"`` are the
    trapezoidal and backward-Euler rules for ``x`` itself, e.g. Tustin's
    ``x_{k+1} = x_k + (dt/2) A (x_k + x_{k+1}) + dt B u_k``. scipy and python-control return
    the same ``Ad, Bd`` (``Bd = (I - alpha A dt)^-1 B dt``, alpha = 1/2 or 1) but pair them with
    ``Cd = C (I - alpha A dt)^-1`` and ``Dd = D + alpha C Bd``: that output equation belongs
    to the state ``xi_k = (I - alpha A dt) x_k - alpha dt B u_k`` of the rule with ``u`` taken
    at the ends of a step (``(u_k + u_{k+1}) / 2`` for Tustin, ``u_{k+1}`` for backward
    Euler); for Tustin it gives the bilinear transform's transfer function.
    Numeric arrays are read-only.
    """

    Ad: Any
    Bd: Any
    dt: Any
    method: str
    Bd1: Any = None
    offset: Any = None
    linearization: Linearization | None = field(default=None, repr=False)

    def evaluate(self, values: Mapping[Any, float]) -> Discretization:
        """A symbolic discretisation at numbers: the same method with float matrices.

        Parameters
        ----------
        values : mapping of symbol or name to float
            A value for every free symbol (parameters and ``dt`` if symbolic).

        Raises
        ------
        TimeStepError
            The time step at ``values`` is not a real number > 0 (``dt = 0`` would give
            ``Ad = I``, ``dt < 0`` the backwards map); the same check as every numeric route
            (:func:`symdyn.checks.time_step`).
        NonFiniteTimeStepError
            The time step is NaN or infinite.
        ParameterError
            A value is not a real number.
        NonFiniteError
            A value is NaN or infinite; or the exact expressions, valid for generic values,
            are singular at ``values`` (e.g. ``m / D`` terms of the quadrotor's ZOH at
            ``D = 0``): the message names the values and the entries; substitute such values
            before :func:`discretize_symbolic`, or use the numeric :func:`discretize`.
        ShapeError
            If a free symbol has no value.
        """
        by_name = {str(k): v for k, v in values.items()}
        step, numbers = self._time_step(by_name)
        parts = {"Ad": self.Ad, "Bd": self.Bd, "Bd1": self.Bd1, "offset": self.offset}
        symbols = set().union(*(sp.Matrix(m).free_symbols for m in parts.values() if m is not None))
        missing = sorted(str(s) for s in symbols if str(s) not in by_name)
        if missing:
            raise ShapeError(f"no value for {', '.join(missing)}")
        for s in sorted(symbols, key=str):
            if str(s) not in numbers:
                numbers[str(s)] = finite_real(
                    by_name[str(s)], f"the value of {s}", type_error=ParameterError
                )
        table = {s: sp.Rational(repr(numbers[str(s)])) for s in symbols}
        at = point_text(sorted(numbers), [numbers[k] for k in sorted(numbers)])
        out: dict[str, Any] = {}
        for key, matrix in parts.items():
            out[key] = None if matrix is None else self._at_numbers(key, matrix, table, at)
        offset = out["offset"].reshape(-1) if out["offset"] is not None else None
        return Discretization(
            out["Ad"], out["Bd"], step, self.method, out["Bd1"], offset, self.linearization
        )

    def _time_step(self, by_name: Mapping[str, Any]) -> tuple[float, dict[str, float]]:
        """The checked time step at ``by_name``, and the checked values of its symbols."""
        dt = sp.sympify(self.dt)
        if isinstance(dt, sp.Symbol) and str(dt) in by_name:  # the time step itself: its rule
            step = time_step(by_name[str(dt)], name=str(dt))
            return step, {str(dt): step}
        numbers = {str(s): finite_real(by_name[str(s)], f"the value of {s}",
                                       type_error=ParameterError)
                   for s in dt.free_symbols if str(s) in by_name}  # fmt: skip
        missing = sorted(str(s) for s in dt.free_symbols if str(s) not in by_name)
        if missing:
            raise ShapeError(f"no value for {', '.join(missing)} (in the time step {dt})")
        exact = dt.xreplace({s: sp.Rational(repr(numbers[str(s)])) for s in dt.free_symbols})
        return time_step(exact, name=f"the time step {dt}" if dt.free_symbols else "dt"), numbers

    def _at_numbers(self, key: str, matrix: Any, table: Mapping[sp.Symbol, Any], at: str) -> Any:
        """One matrix at exact numbers, as a read-only float array; non-finite entries raise."""
        exact = sp.Matrix(matrix).xreplace(dict(table))
        x, u = self._names()
        cols = {"Ad": x, "Bd": u, "Bd1": u, "offset": None}[key]
        if cols is None:
            labels = [f"{key}[{r}]" for r in x]
        else:
            labels = [f"{key}[{r}, {c}]" for r in x for c in cols]
        finite_entries(
            list(exact), labels, f"the exact {key}", at=at,
            hint="the exact expressions are singular at these values (they hold for generic "
            "values, e.g. m/D at D = 0): substitute them before discretize_symbolic, or use "
            "discretize() with numbers",
        )  # fmt: skip
        return read_only(np.array(exact.evalf(30), dtype=float))

    # ------------------------------------------------------------------ rendering
    @property
    def state_names(self) -> tuple[str, ...]:
        """The state names: those of :attr:`linearization`, else ``x1, ..., xn``."""
        return self._names()[0]

    @property
    def input_names(self) -> tuple[str, ...]:
        """The input names: those of :attr:`linearization`, else ``u1, ..., um``."""
        return self._names()[1]

    def _names(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        if self.linearization is not None:
            return self.linearization.state_names, self.linearization.input_names
        n, m = np.shape(self.Bd)  # no names known: x1..xn, u1..um
        return tuple(f"x{i + 1}" for i in range(n)), tuple(f"u{j + 1}" for j in range(m))

    def _parts(self) -> list[tuple[str, str, Any, tuple[str, ...], tuple[str, ...]]]:
        # (short name, LaTeX name, matrix, row names, column names) of Ad, Bd, Bd1, offset
        x, u = self._names()
        out = [("Ad", "A_d", self.Ad, x, x), ("Bd", "B_d", self.Bd, x, u)]
        if self.Bd1 is not None:
            out.append(("Bd1", "B_{d1}", self.Bd1, x, u))
        if self.offset is not None:
            out.append(("offset", "c_d", self.offset, x, ("offset",)))
        return out

    def _tables(self) -> list[tuple[str, Any, tuple[str, ...], tuple[str, ...]]]:
        # the parts as tables: the offset vector as a column
        return [(name, columns(m) if name == "offset" else m, rows, cols)
                for name, _, m, rows, cols in self._parts()]  # fmt: skip

    def to_text(self) -> str:
        """What ``symdyn discretize`` prints: a title, the recursion, then ``Ad``, ``Bd``
        (``Bd1`` for "foh", the ``offset`` away from an equilibrium) as labelled tables
        (:func:`symdyn.tables.matrix_text`, numbers to 6 significant digits).

        States and inputs are named after :attr:`linearization`, else ``x1..``, ``u1..``.
        """
        title = f"{self.method} discretisation, dt = {self.dt}\n"
        if self.linearization is not None:
            title = f"{self.linearization.model}: {title}"
        title += "x_{k+1} = Ad x_k + Bd u_k" + (" + offset" if self.offset is not None else "")
        lines = [title + " (deviations from x0, u0)\n"]
        labels = {"Bd1": "Bd1 (foh: xi = x - Bd1 u)"}
        lines += [matrix_text(labels.get(name, name), m, rows, cols)
                  for name, m, rows, cols in self._tables()]  # fmt: skip
        return "".join(lines).removesuffix("\n")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: the linearisation's keys (:meth:`Linearization.to_dict`, when
        known), then ``dt`` (a float, or a string when symbolic), ``method``, ``Ad``, ``Bd``
        and, where present, ``Bd1`` and ``offset``.

        Numbers are floats (``None`` where not finite), symbolic entries sympy strings.
        """
        data = self.linearization.to_dict() if self.linearization is not None else {}
        data.update(dt=scalar_json(self.dt), method=self.method, Ad=matrix_json(self.Ad),
                    Bd=matrix_json(self.Bd))  # fmt: skip
        if self.Bd1 is not None:
            data["Bd1"] = matrix_json(self.Bd1)
        if self.offset is not None:
            data["offset"] = vector_json(self.offset)
        return data

    def to_latex(self, symbol_names: Mapping[Any, str] | None = None) -> str:
        """``A_d, B_d`` (and ``B_{d1}``, ``c_d``) as LaTeX ``bmatrix`` equations joined by
        ``,\\quad``; ``symbol_names`` are the LaTeX names of symbols (``Model.latex_names``).
        """
        names = dict(symbol_names or {})
        return ",\\quad\n".join(matrix_latex(k, m, names) for _, k, m, _, _ in self._parts())

    def to_csv(self) -> str:
        """CSV blocks ``Ad``, ``Bd`` (and ``Bd1``, ``offset``) with row and column names.

        As :meth:`Linearization.to_csv`: numbers written with ``repr`` read back as the same
        floats; symbolic entries are sympy strings.
        """
        return csv_blocks(matrix_csv(*table) for table in self._tables())

    def __str__(self) -> str:
        return self.to_text()

    def __repr__(self) -> str:
        return discretization_repr(self)  # method, dt, shapes and names (symdyn.linear.display)

    def _repr_html_(self) -> str:
        return discretization_html(self)  # Jupyter's rich display
