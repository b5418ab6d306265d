"""Linearisation: the exact Jacobians A = df/dx, B = df/du and the offset f(x0, u0).

Near an operating point ``(x0, u0)``

    x' = f(x, u) ~ f0 + A (x - x0) + B (u - u0),   f0 = f(x0, u0).

The offset ``f0`` is part of the result and is never dropped: at a point that is not an
equilibrium (``f0 != 0``, e.g. the bicycle driving straight at speed v) :func:`linearize` and
:func:`linearize_symbolic` warn with :class:`NonEquilibriumWarning` and the affine model is
what is returned.

The Jacobians are differentiated symbolically from the model's ``f`` (no finite differences),
so ``linearize_symbolic`` gives ``A(x0, u0, p)`` in closed form and :func:`linearize` evaluates
it at numbers.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from ..checks import finite_expression, finite_real
from ..errors import ModelError, ShapeError
from ..model.lowering import lower
from ..model.model import TIME, Model
from ..model.operating_point import PointValues, resolve_point
from ..model.params import BoundParams
from ..model.point_guards import (
    check_finite,
    check_singularities_exact,
    jacobian_labels,
    model_point_text,
    rate_labels,
)
from ..suggest import with_hint
from ..tables import (
    columns,
    csv_blocks,
    matrix_csv,
    matrix_json,
    matrix_latex,
    matrix_text,
    vector_json,
)
from .display import linearization_html

__all__ = ["Linearization", "NonEquilibriumWarning", "linearize", "linearize_symbolic"]

#: ``max |f0|`` at or below this (relative to ``1 + max |x0|``) counts as an equilibrium.
EQUILIBRIUM_TOLERANCE = 1e-10


class NonEquilibriumWarning(UserWarning):
    """Linearised where f(x0, u0) != 0: the model is affine, keep the offset f0."""


@dataclass(frozen=True, eq=False)
class Linearization:
    """A linear(ised) model ``x' = f0 + A (x - x0) + B (u - u0)``.

    Attributes
    ----------
    model : str
        Name of the model.
    state_names, input_names : tuple of str
    A : ndarray, shape (n, n), or sympy.Matrix
    B : ndarray, shape (n, m), or sympy.Matrix
    f0 : ndarray, shape (n,), or sympy.Matrix
        ``f(x0, u0)``; zero at an equilibrium.
    x0 : ndarray, shape (n,), or sympy.Matrix
    u0 : ndarray, shape (m,), or sympy.Matrix
    params : dict of str to float, or None
        The parameter values used (numeric results); ``None`` when symbolic in them.
    t0 : float or sympy expression
        Time of the point (for models with explicit time dependence).
    """

    model: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    A: Any
    B: Any
    f0: Any
    x0: Any
    u0: Any
    params: Mapping[str, float] | None = None
    t0: Any = 0.0
    symbolic: bool = field(default=False)

    @property
    def is_equilibrium(self) -> bool:
        """Whether ``f(x0, u0) = 0`` (exactly when symbolic, to tolerance when numeric)."""
        if self.symbolic:
            return all(_is_zero(e, True) for e in self.f0)
        scale = 1.0 + float(np.max(np.abs(self.x0), initial=0.0))
        return float(np.max(np.abs(self.f0), initial=0.0)) <= EQUILIBRIUM_TOLERANCE * scale

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: ``model, states, inputs, params, x0, u0, f0, A, B``.

        Vectors are lists in state/input order and matrices lists of rows; numbers are floats
        and symbolic entries sympy strings.
        """
        return {
            "model": self.model,
            "states": list(self.state_names),
            "inputs": list(self.input_names),
            "params": dict(self.params) if self.params is not None else None,
            "x0": vector_json(self.x0),
            "u0": vector_json(self.u0),
            "f0": vector_json(self.f0),
            "A": matrix_json(self.A),
            "B": matrix_json(self.B),
        }

    def _tables(self) -> dict[str, tuple[Any, tuple[str, ...], tuple[str, ...]]]:
        # what the text and CSV forms show: the point and f0, then A and B, with their names
        x, u = self.state_names, self.input_names
        return {
            "states": (columns(self.x0, self.f0), x, ("x0", "f0")),
            "inputs": (columns(self.u0), u, ("u0",)),
            "A": (self.A, x, x),
            "B": (self.B, x, u),
        }

    def to_text(self) -> str:
        """What ``symdyn linearize`` prints: a title, the parameters (when numeric), then
        ``states`` (x0, f0), ``inputs`` (u0), ``A`` and ``B`` as labelled tables
        (:func:`symdyn.tables.matrix_text`, numbers to 6 significant digits).

        Examples
        --------
        >>> from symdyn import linearize, load_model
        >>> print(linearize(load_model("double_integrator"), "rest").to_text())
        double_integrator: linearised at x0, u0 (x' = f0 + A dx + B du)
        params: m=1
        states:
             x0  f0
          x   0   0
          v   0   0
        inputs:
             u0
          u   0
        A:
             x  v
          x  0  1
          v  0  0
        B:
             u
          x  0
          v  1
        """
        lines = [f"{self.model}: linearised at x0, u0 (x' = f0 + A dx + B du)\n"]
        if self.params is not None:
            lines.append("params: " + ", ".join(f"{k}={v:g}" for k, v in self.params.items()))
            lines[-1] += "\n"
        lines += [matrix_text(name, *table) for name, table in self._tables().items()]
        return "".join(lines).removesuffix("\n")

    def to_latex(self, symbol_names: Mapping[Any, str] | None = None) -> str:
        """``x_0, u_0, f_0, A, B`` as LaTeX ``bmatrix`` equations joined by ``,\\quad``.

        Parameters
        ----------
        symbol_names : mapping of sympy.Symbol to str, optional
            LaTeX names of the symbols in symbolic entries (``Model.latex_names``).
        """
        what = {"x_0": self.x0, "u_0": self.u0, "f_0": self.f0, "A": self.A, "B": self.B}
        names = dict(symbol_names or {})
        return ",\\quad\n".join(matrix_latex(k, m, names) for k, m in what.items())

    def to_csv(self) -> str:
        """CSV blocks ``states`` (columns x0, f0), ``inputs`` (u0), ``A`` and ``B``.

        Each block's header row is its name and column names, each further row a row name
        and its entries; an empty line separates blocks (:func:`symdyn.tables.csv_blocks`).
        Numbers are written with ``repr``, so they read back as the same floats; symbolic
        entries as sympy strings.
        """
        return csv_blocks(matrix_csv(name, *table) for name, table in self._tables().items())

    def __str__(self) -> str:
        return self.to_text()

    def _repr_html_(self) -> str:
        return linearization_html(self)  # Jupyter's rich display (symdyn.linear.display)

    def reduce(self, states: Sequence[str]) -> Linearization:
        """The sub-model of some states, valid when they do not depend on the others.

        The lecture's bicycle: about straight driving, ``(y, theta)`` evolve independently of
        ``x``, giving ``A = [[0, v], [0, 0]]``, ``B = [0, v/L]``.

        Raises
        ------
        ModelError
            For an unknown state name, or if a kept state's derivative depends on a dropped
            state (the reduction would be wrong).
        """
        unknown = [s for s in states if s not in self.state_names]
        if unknown:
            message = f"unknown states {unknown}; states are {list(self.state_names)}"
            raise ModelError(with_hint(message, unknown, self.state_names))
        keep = [self.state_names.index(s) for s in states]
        drop = [i for i in range(len(self.state_names)) if i not in keep]
        coupling = [
            (self.state_names[i], self.state_names[j])
            for i in keep
            for j in drop
            if not _is_zero(self.A[i, j], self.symbolic)
        ]
        if coupling:
            shown = ", ".join(f"d({a})/dt on {b}" for a, b in coupling)
            raise ModelError(f"cannot reduce to {list(states)}: {shown}")
        if self.symbolic:
            A = self.A.extract(keep, keep)
            B = self.B.extract(keep, list(range(self.B.shape[1])))
            f0, x0 = self.f0.extract(keep, [0]), self.x0.extract(keep, [0])
        else:
            A, B = self.A[np.ix_(keep, keep)], self.B[keep, :]
            f0, x0 = self.f0[keep], self.x0[keep]
        return Linearization(
            self.model, tuple(states), self.input_names, A, B, f0, x0, self.u0, self.params,
            self.t0, self.symbolic,
        )  # fmt: skip


def _is_zero(value: Any, symbolic: bool) -> bool:
    if symbolic:
        return value == 0 or sp.simplify(value) == 0  # most entries are a plain 0: no simplify
    return value == 0


def _warn_non_equilibrium(lin: Linearization) -> None:
    """Warn that ``lin`` is affine (``f0 != 0``), from the caller of the public function."""
    moving = [n for n, v in zip(lin.state_names, lin.f0) if not _is_zero(v, lin.symbolic)]
    warnings.warn(
        f"model {lin.model!r}: the point is not an equilibrium (f0 != 0 in "
        f"d/dt of {', '.join(moving)}); the linear model is affine, "
        "x' = f0 + A (x - x0) + B (u - u0): keep Linearization.f0",
        NonEquilibriumWarning,
        stacklevel=3,
    )


def _jacobians(model: Model) -> tuple[sp.Matrix, sp.Matrix]:
    f = sp.Matrix(model.f)
    A = f.jacobian(list(model.x))
    B = f.jacobian(list(model.u)) if model.inputs else sp.zeros(model.n_states, 0)
    return A, B


def _check_finite_result(
    model: Model, point: tuple[Any, Any, Any], f0: Any, A: Any, B: Any
) -> None:
    """Refuse a non-finite ``f0``, ``A`` or ``B`` (flat, row-major), naming the point
    ``(x0, u0, t)`` and the entries."""
    values = [*f0, *A, *B]
    if all(isinstance(v, float) and math.isfinite(v) for v in values):
        return  # the usual case, numeric: no labels, no message
    a_labels, b_labels = jacobian_labels(model)
    parts = [(list(f0), rate_labels(model, "f0[{}]")), (list(A), a_labels), (list(B), b_labels)]
    check_finite(model, "the linearisation", model_point_text(model, *point), parts)


def _numeric_jacobians(model: Model) -> Callable[..., Any]:
    """``fn(t, x, u, p) -> (A, B, f)`` at one point, from the model's one lowering.

    The lowering differentiates and prepares once per model (models are immutable).
    """
    lowered = lower(model)
    n, m = model.n_states, model.n_inputs

    def fn(t: float, x: Sequence[float], u: Sequence[float], p: Sequence[float]) -> Any:
        # Python floats: where math refuses (1/0), point() falls back to NumPy quietly;
        # NumPy scalars would divide by zero with a RuntimeWarning the caller did not ask for
        values = [float(v) for v in (t, *x, *u, *p)]
        AB = lowered.point(lowered.jacobians, "txup", values)
        return AB[: n * n], AB[n * n : n * n + n * m], lowered.point(lowered.f, "txup", values)

    return fn


def linearize_symbolic(
    model: Model,
    at: str | None = None,
    *,
    x: PointValues | None = None,
    u: PointValues | None = None,
    t: Any = 0,
    simplify: bool = True,
    warn: bool = True,
) -> Linearization:
    """Exact ``A(x0, u0, p)``, ``B(x0, u0, p)`` and ``f0`` as sympy matrices.

    Parameters
    ----------
    model : Model
    at : str, optional
        Name of an operating point (e.g. ``"hover"``). With neither ``at`` nor ``x``/``u``,
        the Jacobians are returned at the general point (in the state and input symbols).
    x, u : mapping of name to value, or sequence, optional
        Values (numbers or expressions of parameters) setting or overriding the point.
    t : number or sympy expression
        Time of the point.
    simplify : bool
        Simplify each entry (exact zeros show as zeros).
    warn : bool
        Warn with :class:`NonEquilibriumWarning`, as :func:`linearize` does, when the point
        (``at`` or ``x``/``u``) is not an equilibrium: ``f(x0, u0)`` is not identically zero
        in the parameters. The general point (no ``at``, ``x`` or ``u``) never warns.

    Returns
    -------
    Linearization
        With sympy matrices, symbolic in the parameters.

    Raises
    ------
    ModelError, ShapeError
        Unknown operating point or names, wrong lengths.
    SingularityError
        The point (``at`` or ``x``/``u``) lies at a declared singularity, found by the same
        guards as :func:`linearize` (gimbal lock: :class:`~symdyn.errors.GimbalLockError`).
    NonFiniteError
        ``f0``, ``A`` or ``B`` holds ``zoo``, ``nan`` or ``oo`` at the point; the message
        names the point and the entries.

    Examples
    --------
    >>> from symdyn import load_model
    >>> lin = linearize_symbolic(load_model("double_integrator"), "rest")
    >>> lin.A, lin.B.T
    (Matrix([
    [0, 1],
    [0, 0]]), Matrix([[0, 1/m]]))
    """
    if t != TIME:
        t = finite_expression(t, "t", type_error=ShapeError)
    A, B = _jacobians(model)
    f = sp.Matrix(model.f)
    if at is None and x is None and u is None:
        x0 = sp.Matrix(model.x)
        u0 = sp.Matrix(model.u) if model.inputs else sp.zeros(0, 1)
        subs: dict[sp.Symbol, Any] = {TIME: sp.sympify(t)} if t != TIME else {}
    else:
        xs, us = resolve_point(model, at, x, u, exact=True)
        x0 = sp.Matrix([xs[n] for n in model.state_names])
        u0 = sp.Matrix([us[n] for n in model.input_names]) if model.inputs else sp.zeros(0, 1)
        subs = {**dict(zip(model.x, x0)), **dict(zip(model.u, u0)), TIME: sp.sympify(t)}

    at_a_point = at is not None or x is not None or u is not None
    if at_a_point:  # the numeric route's guards, exactly
        check_singularities_exact(model, subs)

    def at_point(m: sp.Matrix) -> sp.Matrix:
        out = m.xreplace(subs)
        return out.applyfunc(sp.simplify) if simplify else out

    lin = Linearization(
        model.name, model.state_names, model.input_names, at_point(A), at_point(B),
        at_point(f), x0, u0, None, sp.sympify(t), True,
    )  # fmt: skip
    _check_finite_result(model, (x0, u0, t), lin.f0, lin.A, lin.B)
    if warn and at_a_point and not lin.is_equilibrium:
        _warn_non_equilibrium(lin)
    return lin


def linearize(
    model: Model,
    at: str | None = None,
    *,
    x: PointValues | None = None,
    u: PointValues | None = None,
    params: Mapping[str, Any] | BoundParams | None = None,
    t: float = 0.0,
    warn: bool = True,
) -> Linearization:
    """Numeric ``A``, ``B`` and ``f0`` at an operating point, from the exact Jacobians.

    Parameters
    ----------
    model : Model
    at : str, optional
        Name of an operating point (e.g. ``"hover"``).
    x, u : mapping of name to value, or sequence in declaration order, optional
        Values setting or overriding the point; without ``at`` they must give every state and
        input.
    params : mapping of str to float, or BoundParams, optional
        Overrides of the default parameter values, checked once (:meth:`symdyn.Model.bind`).
    t : float
        Time of the point.
    warn : bool
        Warn with :class:`NonEquilibriumWarning` when ``f(x0, u0) != 0``.

    Returns
    -------
    Linearization
        NumPy arrays ``A`` (n, n), ``B`` (n, m), ``f0`` (n,), ``x0`` (n,), ``u0`` (m,).

    Raises
    ------
    ModelError, ShapeError
        Unknown operating point or names, missing values, wrong lengths.
    SingularityError
        At a declared singularity (gimbal lock).
    NonFiniteError
        ``f0``, ``A`` or ``B`` holds NaN or infinity at the point (``f = 1/x`` at ``x = 0``);
        the message names the point and the entries.

    Examples
    --------
    >>> from symdyn import load_model
    >>> lin = linearize(load_model("quadrotor"), "hover")
    >>> float(lin.A[3, 7]), float(lin.A[4, 6])   # vx' = -g theta, vy' = g phi
    (-9.81, 9.81)
    """
    t = finite_real(t, "t", type_error=ShapeError)
    bound = model.bind(params)
    values = dict(bound.values)
    xs, us = resolve_point(model, at, x, u, params=bound)  # checks the input bounds
    subs = {sp.Symbol(k): sp.Float(v) for k, v in values.items()}
    x0 = model.vector([float(xs[n].xreplace(subs)) for n in model.state_names], "x")
    u0 = model.vector([float(us[n].xreplace(subs)) for n in model.input_names], "u")
    p = list(values.values())
    model.check_singularities(x0, u0, p)
    A, B, f0 = _numeric_jacobians(model)(float(t), list(x0), list(u0), p)
    _check_finite_result(model, (x0, u0, t), f0, A, B)
    A = np.array(A, dtype=float).reshape(model.n_states, model.n_states)
    B = np.array(B, dtype=float).reshape(model.n_states, model.n_inputs)
    f0 = np.array(f0, dtype=float).reshape(model.n_states)
    A, B, f0 = A + 0.0, B + 0.0, f0 + 0.0  # -0.0 -> 0.0 (prints and serialises cleanly)
    lin = Linearization(
        model.name, model.state_names, model.input_names, A, B, f0, x0, u0, values, float(t)
    )
    if warn and not lin.is_equilibrium:
        _warn_non_equilibrium(lin)
    return lin
