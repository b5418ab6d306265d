"""Trim: inputs (and optionally some states) that make the state derivatives vanish.

``trim(model, x={...}, free_states=[...])`` solves ``f(x, u) = 0`` for the inputs and the
named free states, the other states held at given values (0 by default, and said so in the
result's notes, as a start of 0 for an unknown nobody gave a value). Where the equations
are linear in the unknowns, sympy solves them exactly and symbolically in the parameters (the
quadrotor's hover gives ``T_i = m g / 4``); otherwise scipy's bounded least squares does. The
choice is made by that structure alone, never by how long sympy takes, so a trim is the same
on every machine; sympy's ``solve`` on nonlinear equations is used only when asked for
(``method="symbolic"``), under a time guard that raises rather than changes the answer.
Unknowns that the equations leave free (the point-mass spacecraft's opposing thrusters) are
set to their lower bound, the least actuation.

There is no silent failure: inconsistent equations (no trim exists), a trim that needs an
input outside its bounds (a one-sided thruster pushing back), or a numeric search that does
not converge each raise :class:`~symdyn.errors.TrimError` with the reason.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
import sympy as sp
from scipy.optimize import least_squares

from .. import _budget
from .._budget import check_budget
from ..checks import point_text
from ..errors import ModelError, TrimError, UnknownMethodError
from ..model.lowering import numeric_function
from ..model.model import TIME, Model
from ..model.operating_point import PointValues, resolve_point
from ..model.params import BoundParams
from ..model.point_guards import check_finite, check_singularities_exact
from ..suggest import with_hint
from .trim_result import Trim, default_start_note

#: Lower or upper limits of the unknowns (inputs' bounds; -inf, inf for the rest).
_Limits = Mapping[sp.Symbol, float]

__all__ = ["Trim", "trim"]

#: A trim is accepted when ``max |f| <= RESIDUAL_TOLERANCE * (1 + max |x|, |u|)``.
RESIDUAL_TOLERANCE = 1e-9


def _unknowns(
    model: Model, free_states: Sequence[str], free_inputs: Sequence[str] | None
) -> list[sp.Symbol]:
    inputs = list(model.input_names if free_inputs is None else free_inputs)
    for name, pool, what in ((free_states, model.state_names, "state"),
                             (inputs, model.input_names, "input")):  # fmt: skip
        bad = [n for n in name if n not in pool]
        if bad:
            message = (
                f"model {model.name!r} has no {what} {', '.join(map(repr, bad))}; "
                f"its {what}s are {', '.join(pool) or 'none'}"
            )
            raise ModelError(with_hint(message, bad, pool))
    unknowns = [model.symbol(n) for n in (*free_states, *inputs)]
    if not unknowns:
        raise ModelError("nothing to trim: give free inputs or free states")
    return unknowns


def _bounds(
    model: Model, unknowns: list[sp.Symbol], params: BoundParams
) -> tuple[dict[sp.Symbol, float], dict[sp.Symbol, float]]:
    lower, upper = model.input_bounds(params)
    lo: dict[sp.Symbol, float] = {s: -np.inf for s in unknowns}
    hi: dict[sp.Symbol, float] = {s: np.inf for s in unknowns}
    for sym, a, b in zip(model.u, lower, upper):
        if sym in lo:
            lo[sym], hi[sym] = float(a), float(b)
    return lo, hi


def _is_linear(eqs: list[sp.Expr], unknowns: list[sp.Symbol]) -> bool:
    try:
        sp.linear_eq_to_matrix(eqs, unknowns)
    except (ValueError, sp.polys.polyerrors.PolynomialError):  # sympy's NonlinearError
        return False
    return True


def _solve_symbolic(
    eqs: list[sp.Expr], unknowns: list[sp.Symbol], linear: bool
) -> list[dict[sp.Symbol, sp.Expr]]:
    """All solutions as dicts (for a linear system, an empty answer is proof there is none)."""
    if linear:
        return [dict(zip(unknowns, sol)) for sol in sp.linsolve(eqs, unknowns)]
    return sp.solve(eqs, unknowns, dict=True)


def _fill_free(
    solution: dict[sp.Symbol, sp.Expr],
    unknowns: list[sp.Symbol],
    lo: Mapping[sp.Symbol, float],
) -> tuple[dict[sp.Symbol, sp.Expr], list[sp.Symbol]]:
    # Unknowns sympy leaves free (parametric families) take their lower bound: least effort.
    free = [s for s in unknowns if s not in solution or solution[s] == s]
    free += [s for s in unknowns if any(s in v.free_symbols for v in solution.values())]
    free = list(dict.fromkeys(free))
    fill = {s: sp.Rational(repr(lo[s])) if np.isfinite(lo[s]) else sp.Integer(0) for s in free}
    filled = {s: sp.simplify(solution.get(s, s).xreplace(fill)) for s in unknowns}
    return filled, free


def trim(
    model: Model,
    at: str | None = None,
    *,
    x: PointValues | None = None,
    u: PointValues | None = None,
    free_states: Sequence[str] = (),
    free_inputs: Sequence[str] | None = None,
    rows: Sequence[str] | None = None,
    params: Mapping[str, Any] | BoundParams | None = None,
    method: Literal["auto", "symbolic", "numeric"] = "auto",
    budget: float | None = 10.0,
) -> Trim:
    """Inputs (and free states) with ``f = 0``: symbolically where sympy can, else numerically.

    Parameters
    ----------
    model : Model
    at : str, optional
        Operating point whose values fix the states (and start the numeric search).
    x, u : mapping of name to value, optional
        Values of the fixed states, and the start of the unknowns (the numeric search's
        initial guess; among several closed-form solutions, the one closest to it is taken).
        States and inputs that neither ``at`` nor ``x``/``u`` give are 0: a fixed state is held
        there, an unknown starts there, and the result says so (``Trim.start_defaulted`` and a
        note in ``Trim.notes``). ``Trim.start`` records the start of every unknown.
    free_states : sequence of str
        States solved for as well (e.g. the pitch angle of a quadrotor in forward flight).
    free_inputs : sequence of str, optional
        The inputs solved for; all by default, the others held at their given values.
    rows : sequence of str, optional
        States whose derivative must vanish; all by default. The bicycle can only trim its
        heading: ``rows=["theta"]``.
    params : mapping of str to float, or BoundParams, optional
        Parameter values for the bounds check and the numeric search, checked once
        (:meth:`symdyn.Model.bind`).
    method : {"auto", "symbolic", "numeric"}
        ``"auto"``: sympy where the equations are linear in the unknowns, scipy otherwise.
        ``"symbolic"``: sympy in every case (``solve`` for nonlinear equations).
    budget : float or None
        Seconds allowed for a symbolic solve (``None``: no limit). Running past it raises
        :class:`~symdyn.errors.SymbolicBudgetExceeded`; it never switches methods.

    Returns
    -------
    Trim

    Raises
    ------
    TrimError
        No trim exists, a trim needs inputs outside their bounds, or none was found.
    SingularityError
        The fixed states lie at a declared singularity (gimbal lock).
    NonFiniteError
        ``f`` is not finite at the fixed values (``1/x`` at ``x = 0``).
    SymbolicBudgetExceeded
        A symbolic solve ran past ``budget``.
    UnknownMethodError
        ``method`` is not one of the three.

    Examples
    --------
    >>> from symdyn import load_model
    >>> trim(load_model("quadrotor")).expressions["T1"]
    g*m/4
    """
    if method not in ("auto", "symbolic", "numeric"):  # refused before any work
        message = f"unknown trim method {method!r}; valid methods are: auto, symbolic, numeric"
        raise UnknownMethodError(with_hint(message, str(method), ("auto", "symbolic", "numeric")))
    seconds = check_budget(budget)
    bound = model.bind(params)  # checked once: the stages below take the bound values
    values = dict(bound.values)
    psubs = {sp.Symbol(k): sp.Float(v) for k, v in values.items()}
    x_fixed, u_fixed = resolve_point(model, at, x, u, default=0, exact=True)
    unknowns = _unknowns(model, free_states, free_inputs)
    given = _given_names(model, at, x, u)
    row_names = list(model.state_names if rows is None else rows)
    bad_rows = [r for r in row_names if r not in model.state_names]
    if bad_rows:
        raise ModelError(f"rows {bad_rows} are not states of {model.name!r}")
    eqs = _equations(model, row_names, {**x_fixed, **u_fixed}, unknowns, psubs)
    lo, hi = _bounds(model, unknowns, bound)
    guess = {s: float(sp.sympify({**x_fixed, **u_fixed}[str(s)]).xreplace(psubs)) for s in unknowns}

    solved: dict[sp.Symbol, sp.Expr] | None = None
    free: list[sp.Symbol] = []
    solutions: list[dict[sp.Symbol, sp.Expr]] = []
    linear = _is_linear(eqs, unknowns)
    if method == "symbolic" or (method == "auto" and linear):
        solutions = _budget.run_within_budget(
            lambda: _solve_symbolic(eqs, unknowns, linear),
            seconds,
            f"symbolic trim of {model.name!r}",
            "trim(..., method='numeric')",
        )
        if linear and not solutions:
            raise TrimError(
                f"no trim of {model.name!r} exists: f = 0 has no solution for "
                f"{', '.join(map(str, unknowns))} (the equations are inconsistent, e.g. a net "
                "force no combination of the inputs can cancel)"
            )
        closest = _closest_feasible(model, solutions, unknowns, psubs, guess, (lo, hi))
        if closest is not None:
            solved, free = closest
        elif method == "symbolic":
            raise TrimError(
                f"sympy found no closed-form trim of {model.name!r}; use method='numeric'"
            )
    used: Literal["symbolic", "numeric"] = "numeric" if solved is None else "symbolic"
    if solved is None:
        numbers = _solve_numeric(model, eqs, unknowns, psubs, guess, lo, hi)
    else:
        numbers = {s: float(v.xreplace(psubs)) for s, v in solved.items()}

    point = {n: float(v.xreplace(psubs)) for n, v in {**x_fixed, **u_fixed}.items()}
    point.update({str(s): float(numbers[s]) for s in unknowns})
    xt = {n: point[n] for n in model.state_names}
    ut = {n: point[n] for n in model.input_names}
    f = model.evaluate(xt, ut, params=bound)
    residual = float(max((abs(f[model.state_names.index(r)]) for r in row_names), default=0.0))
    scale = 1.0 + max(map(abs, point.values()), default=0.0)
    if residual > RESIDUAL_TOLERANCE * scale:
        raise TrimError(f"trim of {model.name!r} left a residual max|f| = {residual:.3g}")
    defaulted = tuple(str(s) for s in unknowns if str(s) not in given)
    unique = used == "symbolic" and len(solutions) == 1
    return Trim(
        model.name, xt, ut, values, used, residual,
        {str(s): v for s, v in solved.items()} if solved is not None else None,
        tuple(str(s) for s in free),
        start={str(s): guess[s] for s in unknowns},
        start_defaulted=defaulted,
        notes=(default_start_note(defaulted, unique),) if defaulted else (),
        units={**{v.name: v.unit for v in model.states}, **{v.name: v.unit for v in model.inputs}},
    )  # fmt: skip


def _given_names(
    model: Model, at: str | None, x: PointValues | None, u: PointValues | None
) -> set[str]:
    """The states and inputs whose value ``at`` or ``x``/``u`` gives (a sequence gives all)."""
    names: set[str] = set()
    if at is not None:
        op = model.operating_point(at)
        names |= {*op.x, *op.u}
    for values, pool in ((x, model.state_names), (u, model.input_names)):
        if values is not None:
            names |= set(values) if isinstance(values, Mapping) else set(pool)
    return names


def _equations(
    model: Model,
    row_names: Sequence[str],
    point: Mapping[str, Any],
    unknowns: list[sp.Symbol],
    psubs: Mapping[sp.Symbol, sp.Expr],
) -> list[sp.Expr]:
    """The rows of ``f`` that hold an unknown, the other values of ``point`` substituted.

    A row without an unknown cannot be trimmed: it is refused unless it is zero already.
    """
    fixed = {model.symbol(n): v for n, v in point.items()}
    for s in unknowns:
        fixed.pop(s)
    # the numeric routes' guards, at the fixed values: a declared singularity, then 1/0
    check_singularities_exact(model, {**fixed, **psubs})
    eqs = [model.f[model.state_names.index(r)].xreplace({**fixed, TIME: 0}) for r in row_names]
    at = point_text([str(s) for s in fixed], list(fixed.values()))
    check_finite(model, "f", f"the fixed values {at}", [(eqs, [f"d({r})/dt" for r in row_names])])
    stuck = [
        f"d({r})/dt = {e}"
        for r, e in zip(row_names, eqs)
        if not (e.free_symbols & set(unknowns)) and sp.simplify(e.xreplace(psubs)) != 0
    ]
    if stuck:
        raise TrimError(
            f"no trim of {model.name!r}: {', '.join(stuck)} does not depend on the unknowns "
            f"({', '.join(map(str, unknowns))}) and is not zero; leave such states out with "
            "rows=[...] (symdyn trim: --row NAME for each row to keep; e.g. leave out positions in "
            "steady flight) or free more states"
        )
    return [e for e in eqs if e.free_symbols & set(unknowns)]


def _closest_feasible(
    model: Model,
    solutions: list[dict[sp.Symbol, sp.Expr]],
    unknowns: list[sp.Symbol],
    psubs: Mapping[sp.Symbol, sp.Expr],
    guess: Mapping[sp.Symbol, float],
    bounds: tuple[Mapping[sp.Symbol, float], Mapping[sp.Symbol, float]],
) -> tuple[dict[sp.Symbol, sp.Expr], list[sp.Symbol]] | None:
    """The real solution within the bounds closest to ``guess``, and its free unknowns.

    None when sympy's solutions hold no real one; a :class:`~symdyn.errors.TrimError` when
    every real one leaves the input bounds.
    """
    lo, hi = bounds
    candidates = []
    for sol in solutions:
        filled, free_here = _fill_free(sol, unknowns, lo)
        num = {s: complex(v.xreplace(psubs).evalf()) for s, v in filled.items()}
        if any(abs(c.imag) > 1e-12 for c in num.values()):
            continue
        candidates.append((filled, free_here, {s: c.real for s, c in num.items()}))
    feasible = [c for c in candidates if _within(c[2], lo, hi)]
    if candidates and not feasible:
        raise TrimError(_bounds_message(model, candidates[0][2], lo, hi))
    if not feasible:
        return None
    filled, free, _ = min(feasible, key=lambda c: sum((c[2][s] - guess[s]) ** 2 for s in unknowns))
    return filled, free


def _within(numbers: Mapping[sp.Symbol, float], lo: _Limits, hi: _Limits) -> bool:
    tol = 1e-12
    return all(lo[s] - tol * (1 + abs(v)) <= v <= hi[s] + tol * (1 + abs(v))
               for s, v in numbers.items())  # fmt: skip


def _bounds_message(
    model: Model, numbers: Mapping[sp.Symbol, float], lo: _Limits, hi: _Limits
) -> str:
    bad = [
        f"{s} = {v:.6g} {'<' if v < lo[s] else '>'} {lo[s] if v < lo[s] else hi[s]:g}"
        for s, v in numbers.items()
        if not _within({s: v}, lo, hi)
    ]
    return (
        f"the trim of {model.name!r} would violate the input bounds: {', '.join(bad)} "
        "(a one-sided actuator cannot provide it)"
    )


def _solve_numeric(
    model: Model,
    eqs: list[sp.Expr],
    unknowns: list[sp.Symbol],
    psubs: Mapping[Any, Any],
    guess: Mapping[sp.Symbol, float],
    lo: _Limits,
    hi: _Limits,
) -> dict[sp.Symbol, float]:
    residual = numeric_function(unknowns, [e.xreplace(psubs) for e in eqs])
    x0 = np.array([guess[s] for s in unknowns])
    lower = np.array([lo[s] for s in unknowns])
    upper = np.array([hi[s] for s in unknowns])
    x0 = np.clip(x0, lower, upper)
    if not eqs:
        return dict(zip(unknowns, x0))

    def fun(z: np.ndarray) -> np.ndarray:
        return np.asarray(residual(*z), dtype=float)

    def solve(lb: np.ndarray, ub: np.ndarray, start: np.ndarray) -> Any:  # scipy's OptimizeResult
        return least_squares(fun, start, bounds=(lb, ub), xtol=1e-15, ftol=1e-15, gtol=1e-15)

    result = solve(lower, upper, x0)
    scale = 1.0 + float(np.max(np.abs(result.x), initial=0.0))
    if np.max(np.abs(result.fun), initial=0.0) <= RESIDUAL_TOLERANCE * scale:
        return dict(zip(unknowns, result.x))
    free = solve(np.full_like(lower, -np.inf), np.full_like(upper, np.inf), x0)
    scale = 1.0 + float(np.max(np.abs(free.x), initial=0.0))
    if np.max(np.abs(free.fun), initial=0.0) <= RESIDUAL_TOLERANCE * scale:
        raise TrimError(_bounds_message(model, dict(zip(unknowns, free.x)), lo, hi))
    raise TrimError(
        f"no trim of {model.name!r} found: the best point leaves max|f| = "
        f"{np.max(np.abs(result.fun)):.3g}; no trim may exist here, or try another starting "
        "point (x=..., u=...)"
    )
