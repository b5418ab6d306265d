"""The zero-order hold of a model at its first operating point as a CasADi Function of (p, dt).

The exact ZOH (:func:`~symdyn.linear.linearize.linearize_symbolic`, then
:func:`~symdyn.linear.discretize.discretize_linearization` with a positive symbol ``dt``) is exact
in sympy but not in doubles: the quadrotor's ``Bd`` holds
``g l m^3 (e^{-x} - 1 + x - x^2/2) / (D^3 Iy)`` with ``x = D dt / m``, whose terms cancel to
about ``x^3 / 6`` of their size. Evaluated as written it loses 7 digits at ``dt = 1e-4`` and is
``inf - inf`` at ``D = 0``. So each entry of the closed form is evaluated together with a
first-order running bound of its rounding error (Higham, *Accuracy and Stability of Numerical
Algorithms*, 3.3), and kept where the bound certifies it to :data:`CLOSED_FORM_ULPS` units in
the last place of its own value. Every other entry is taken from a Taylor series of Van
Loan's augmented exponential ``e^{M dt}``, ``M = [[A(p), B(p)], [0, 0]]``, with scaling and
squaring (the same ``A(p)``, ``B(p)``, at runtime). Both parts are computed in every call.

Whether a closed form is attempted at all is decided by the structure of ``M`` alone, never by
how long sympy takes (a wall-clock limit would make the generated file depend on the machine
that generated it): only when every independent block of ``M`` is nilpotent, triangular
under a permutation, or rational with a characteristic polynomial that factors over the
rationals into linear and quadratic factors (:func:`~symdyn.linear.expm.expm_plan`'s
``"spectral"``), whose exponentials are formed in polynomial time. A block with a cycle whose
entries depend on the parameters (``mars_entry``'s coupled ``h, V, gamma``: a cubic
characteristic polynomial with coefficients in ``p``) would need the roots of that polynomial
as functions of ``p``; there every entry comes from the series, and the header says which rule
excluded the closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import sympy as sp

from symdyn.errors import NoClosedFormError, UntranslatableError
from symdyn.linear.discretize import Discretization, discretize_linearization
from symdyn.linear.expm import ExpmBlock, expm_plan
from symdyn.linear.linearize import Linearization, linearize_symbolic
from symdyn.model.model import Model, OperatingPoint
from symdyn.numeric.casadi import CasadiSymbols, to_casadi

__all__ = ["CLOSED_FORM_ULPS", "CLOSED_FORM_METHODS", "SymbolicZoh", "symbolic_zoh", "zoh_function"]

#: A closed-form entry is used where its error bound is at most this many ulps of its value.
CLOSED_FORM_ULPS = 64.0
#: The series is summed for ``M dt / 2^s`` with 1-norm at most THETA ...
THETA = 0.5
#: ... to this degree: THETA^17 / 17! e^THETA < 1e-19, far below the unit roundoff.
TAYLOR_DEGREE = 16
#: Squarings available; beyond ``|M dt|_1 > THETA 2^MAX_SQUARINGS`` the series entries are NaN.
MAX_SQUARINGS = 40

#: The exact methods of :func:`~symdyn.linear.expm.expm_plan` with which a closed form is attempted.
CLOSED_FORM_METHODS = frozenset({"nilpotent", "triangular", "spectral"})

#: The time step of the symbolic ZOH.
DT = sp.Symbol("dt", positive=True)


@dataclass(frozen=True)
class SymbolicZoh:
    """The ZOH of a model at an operating point: its linearisation and, where one is used, the
    exact closed form.

    ``zoh`` is None when no closed form is used; ``why_series`` then says why (a sentence), and
    every entry of the generated function comes from the series.
    """

    point: OperatingPoint
    lin: Linearization
    zoh: Discretization | None
    offset: bool
    why_series: str = ""


def _augmented(lin: Linearization, offset: bool) -> sp.Matrix:
    """Van Loan's ``M = [[A, B (, f0)], [0, 0]]`` of the symbolic linearisation."""
    B = sp.Matrix(lin.B)
    if offset:
        B = B.row_join(sp.Matrix(lin.f0))
    n, width = lin.A.shape[0], B.cols
    M = sp.zeros(n + width, n + width)
    M[:n, :n], M[:n, n:] = sp.Matrix(lin.A), B
    return M


def symbolic_zoh(model: Model) -> SymbolicZoh | str:
    """The ZOH at the model's first operating point, or why there is none (a sentence).

    A pure function of the model: the closed form is attempted only where the structure of
    Van Loan's matrix guarantees one (:data:`CLOSED_FORM_METHODS` for every block).
    """
    if not model.operating_points:
        return f"model {model.name!r} declares no operating point"
    point = model.operating_points[0]
    # a point that is not an equilibrium keeps its offset here: nothing to warn about
    lin = linearize_symbolic(model, point.name, warn=False)
    offset = any(sp.simplify(e) != 0 for e in sp.Matrix(lin.f0))
    M = _augmented(lin, offset)
    blocks = expm_plan(M)
    coupled = [b for b in blocks if b.method not in CLOSED_FORM_METHODS]
    if coupled:
        return SymbolicZoh(point, lin, None, offset, _why_no_closed_form(model, M, coupled))
    try:
        zoh = discretize_linearization(lin, DT)
    except NoClosedFormError as exc:
        return SymbolicZoh(point, lin, None, offset, f"sympy found no closed form ({exc})")
    return SymbolicZoh(point, lin, zoh, offset)


def _why_no_closed_form(model: Model, M: sp.Matrix, coupled: list[ExpmBlock]) -> str:
    """The structural rule that excludes the closed form of ``coupled``'s blocks (a sentence)."""
    indices = [i for b in coupled for i in b.indices]
    names = ", ".join(model.state_names[i] for i in indices if i < model.n_states)
    block = M.extract(indices, indices)
    parameters = sorted(str(s) for s in block.free_symbols)
    if parameters:
        entries = f"entries that depend on the parameters {', '.join(parameters)}"
    else:
        entries = "entries that are not all rational numbers"
    if not parameters and all(isinstance(e, sp.Rational) for e in block):
        return (
            f"the block of states {names} has a cycle of couplings (it is neither nilpotent "
            "nor triangular under any permutation) and a characteristic polynomial with an "
            "irreducible factor of degree 3 or more over the rationals, whose roots have no "
            "useful closed form"
        )
    return (
        f"the block of states {names} has a cycle of couplings (it is neither nilpotent nor "
        f"triangular under any permutation) and {entries}, so a closed form would need the "
        "roots of its characteristic polynomial as functions of them (the spectral closed "
        "form needs rational entries)"
    )


def _unit_roundoff_bounds(expr: sp.Basic, table: dict[sp.Symbol, Any], memo: dict) -> Any:
    """``(value, r)`` of ``expr`` as CasADi SX: ``|rounding error| <= r * 2^-53`` to first order.

    Inputs (the table's symbols) are exact. Each operation adds its own rounding, ``|value|``
    (libm's functions: twice that), to the errors of its operands, propagated through its
    derivatives. Anything else gets an infinite bound, so it is never trusted.
    """
    import casadi as ca

    if expr in memo:
        return memo[expr]
    if isinstance(expr, sp.Symbol):
        out = (to_casadi(expr, table), ca.SX(0))
    elif expr.is_Number or isinstance(expr, sp.NumberSymbol):
        value = to_casadi(expr, {})
        exact = expr.is_Integer and abs(int(expr)) < 2**53
        out = (value, ca.SX(0) if exact else ca.fabs(value))
    elif isinstance(expr, sp.Add):
        parts = [_unit_roundoff_bounds(a, table, memo) for a in expr.args]
        value = sum((v for v, _ in parts[1:]), parts[0][0])
        magnitude = sum((ca.fabs(v) for v, _ in parts), ca.SX(0))
        out = (value, sum((r for _, r in parts), ca.SX(0)) + (len(parts) - 1) * magnitude)
    elif isinstance(expr, sp.Mul):
        parts = [_unit_roundoff_bounds(a, table, memo) for a in expr.args]
        value, r = parts[0]
        for v, r_v in parts[1:]:  # (a + da)(b + db) = ab + a db + b da + O(d^2)
            value, r = value * v, r * ca.fabs(v) + ca.fabs(value) * r_v + ca.fabs(value * v)
        out = (value, r)
    elif isinstance(expr, sp.Pow) and expr.exp.is_Number:
        # pow rounds once, constpow's repeated products at most |exponent| times
        out = _applied(lambda b: b**expr.exp, [expr.base], float(abs(expr.exp)) + 1, table, memo)
    elif isinstance(expr, sp.Function) and not isinstance(expr, sp.Piecewise):
        out = _applied(expr.func, list(expr.args), 2.0, table, memo)
    else:
        out = (to_casadi(expr, table), ca.SX(math.inf))
    memo[expr] = out
    return out


def _applied(
    fn: Any, args: list[sp.Basic], roundings: float, table: dict[sp.Symbol, Any], memo: dict
) -> Any:
    """``(value, r)`` of ``fn(*args)``: its own rounding plus ``sum |dfn/da_i| r_i``."""
    import casadi as ca

    parts = [_unit_roundoff_bounds(a, table, memo) for a in args]
    dummies = [sp.Dummy(real=True) for _ in parts]  # real: d|a|/da = sign(a), not re/im
    applied = fn(*dummies)
    values = {d: v for d, (v, _) in zip(dummies, parts)}
    value = to_casadi(applied, values)
    r = roundings * ca.fabs(value)
    for d, (_, r_arg) in zip(dummies, parts):
        try:
            slope = to_casadi(sp.diff(applied, d), values)
        except UntranslatableError:  # no derivative in CasADi's terms: never trust it
            return value, ca.SX(math.inf)
        r = r + ca.fabs(slope) * r_arg
    return value, r


def _closed_form(matrix: sp.Matrix, table: dict[sp.Symbol, Any]) -> tuple[Any, Any]:
    """The entries of ``matrix`` as SX, and a 0/1 mask of those the bound certifies."""
    import casadi as ca

    memo: dict = {}
    values, trusted = ca.SX(*matrix.shape), ca.SX(*matrix.shape)
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            value, r = _unit_roundoff_bounds(matrix[i, j], table, memo)
            values[i, j] = value
            finite = ca.fabs(value) < math.inf
            trusted[i, j] = ca.logic_and(finite, r <= CLOSED_FORM_ULPS * ca.fabs(value))
    return values, trusted


def _series_exponential(M: Any) -> Any:
    """``e^M`` (MX, dense) by Taylor series with scaling and squaring; NaN past the squarings."""
    import casadi as ca

    size = M.shape[0]
    norm = ca.mmax(ca.sum1(ca.fabs(M)))  # the 1-norm (largest column sum)
    squarings = ca.fmax(0, ca.ceil(ca.log(norm / THETA) / math.log(2.0)))
    scaled = M * ca.power(2.0, -squarings)
    identity = ca.MX.eye(size)
    E = identity
    for k in range(TAYLOR_DEGREE, 0, -1):  # Horner: I + M (I + M/2 (I + M/3 (...)))
        E = identity + ca.mtimes(scaled, E) / k
    for k in range(MAX_SQUARINGS):
        E = ca.if_else(k < squarings, ca.mtimes(E, E), E)
    return ca.if_else(squarings <= MAX_SQUARINGS, E, ca.MX.nan(size, size))


def zoh_function(name: str, model: Model, exact: SymbolicZoh, syms: CasadiSymbols) -> Any:
    """``name(p, dt) -> (Ad, Bd[, offset])`` (``offset`` only away from an equilibrium)."""
    import casadi as ca

    lin, zoh = exact.lin, exact.zoh
    n, m = model.n_states, model.n_inputs
    B = sp.Matrix(lin.B)
    if exact.offset:
        B = B.row_join(sp.Matrix(lin.f0))
    width = n + B.cols

    dt = ca.SX.sym("dt")
    table = {**{s: syms.table[s] for s in model.p}, DT: dt}
    closed = None
    if zoh is not None:
        columns = [sp.Matrix(zoh.Ad), sp.Matrix(zoh.Bd)]
        if exact.offset:
            columns.append(sp.Matrix(zoh.offset))
        values, trusted = _closed_form(sp.Matrix.hstack(*columns), table)
    augmented = ca.vertcat(
        ca.horzcat(to_casadi(sp.Matrix(lin.A), table), to_casadi(B, table)),
        ca.SX(width - n, width),
    )
    if zoh is not None:
        closed = ca.Function("closed_form", [syms.p, dt], [values, trusted])
    system = ca.Function("augmented", [syms.p], [augmented])

    p = ca.MX.sym("p", syms.p.shape[0])
    step = ca.MX.sym("dt")
    if closed is None:
        E = ca.densify(_series_exponential(system(p) * step)[:n, :])
    else:
        value, ok = closed(p, step)
        series = _series_exponential(system(p) * step)[:n, :]
        E = ca.densify(ca.if_else(ok, value, series))
    outputs, names = [E[:, :n], E[:, n : n + m]], ["Ad", "Bd"]
    if exact.offset:
        outputs.append(E[:, n + m])
        names.append("offset")
    return ca.Function(name, [p, step], outputs, ["p", "dt"], names)
