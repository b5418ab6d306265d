"""Butcher tableaus: an explicit Runge-Kutta method as exact data, checked when it is built."""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
import sympy as sp

from ...checks import count
from ...errors import TableauError

__all__ = ["ButcherTableau", "Stage", "explicit_step"]

#: The highest order whose conditions :class:`ButcherTableau` writes out.
MAX_CHECKED_ORDER = 4


@dataclass(frozen=True)
class Stage:
    """Stage ``i`` of an explicit method, its zero coefficients left out.

    ``k_i = rhs(t + c dt, x + sum (a_ij dt) k_j)`` over the pairs ``(j, a_ij)`` of ``terms``
    (``j < i``, every ``a_ij`` non-zero, exact).
    """

    c: sp.Rational
    terms: tuple[tuple[int, sp.Rational], ...]


@dataclass(frozen=True)
class ButcherTableau:
    """The coefficients ``(a, b, c)`` of an explicit Runge-Kutta method, exact.

    Stage ``i`` evaluates ``k_i = rhs(t + c_i dt, x + dt sum_j a_ij k_j)`` and the step is
    ``x + dt sum_i b_i k_i``. Entries are exact (``int``, :class:`fractions.Fraction` or
    ``sympy.Rational``); they are stored as sympy Rationals, with float copies for stepping.

    On construction the tableau checks that ``a`` is strictly lower triangular (explicit),
    that each row of ``a`` sums to its ``c_i``, and the order conditions up to the claimed
    ``order`` (order 1: ``sum(b) = 1``; 2: ``b.c = 1/2``; 3: ``b.c^2 = 1/3``, ``b.A c = 1/6``;
    4: ``b.c^3 = 1/4``, ``b.(c*Ac) = 1/8``, ``b.A c^2 = 1/12``, ``b.A A c = 1/24``). It does
    not check that the order is not higher than claimed.

    Parameters
    ----------
    name : str
    a : sequence of sequences, shape (s, s)
    b : sequence, length s
    c : sequence, length s
    order : int
        The claimed order, 1 to 4.

    Raises
    ------
    TableauError
        An entry is not exact, the shapes disagree, or a condition fails (the message names it).

    Examples
    --------
    >>> from fractions import Fraction as F
    >>> midpoint = ButcherTableau("midpoint", [[0, 0], [F(1, 2), 0]], [0, 1], [0, F(1, 2)], 2)
    >>> midpoint.stability_coefficients
    (1, 1, 1/2)
    """

    name: str
    # Given as any sequences of exact numbers; stored as tuples of sympy Rationals.
    a: Sequence[Sequence[sp.Rational]]
    b: Sequence[sp.Rational]
    c: Sequence[sp.Rational]
    order: int
    #: ``gamma_k`` of ``R(z) = sum_k gamma_k z^k = 1 + z b^T (I - z A)^-1 1``, exact.
    stability_coefficients: tuple[sp.Rational, ...] = field(init=False, repr=False, compare=False)
    a_float: np.ndarray = field(init=False, repr=False, compare=False)
    b_float: np.ndarray = field(init=False, repr=False, compare=False)
    c_float: np.ndarray = field(init=False, repr=False, compare=False)
    #: The stages with their non-zero ``a_ij`` only (see :func:`explicit_step`).
    explicit_stages: tuple[Stage, ...] = field(init=False, repr=False, compare=False)
    #: The pairs ``(i, b_i)`` of the non-zero weights, in stage order.
    weights: tuple[tuple[int, sp.Rational], ...] = field(init=False, repr=False, compare=False)
    #: :attr:`explicit_stages` and :attr:`weights` as floats for :func:`explicit_step`, ``None``
    #: for a coefficient 1 (and ``c_i = 0`` as ``0.0``): no sympy number in the stepping loop.
    step_plan: tuple[tuple[float | None, tuple[tuple[int, float | None], ...]], ...] = field(
        init=False, repr=False, compare=False
    )
    weight_plan: tuple[tuple[int, float | None], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name:
            raise TableauError(f"a tableau needs a non-empty name, got {name!r}")
        order = self.order
        count(order, f"tableau {name!r}: order", error=TableauError)
        if order > MAX_CHECKED_ORDER:
            raise TableauError(
                f"tableau {name!r} claims order {order}; order conditions are written out only "
                f"up to order {MAX_CHECKED_ORDER}"
            )
        b = tuple(_exact(v, f"b[{i}]", name) for i, v in enumerate(_sequence(self.b, "b", name)))
        s = len(b)
        if s == 0:
            raise TableauError(f"tableau {name!r} has no stages")
        c = tuple(_exact(v, f"c[{i}]", name) for i, v in enumerate(_sequence(self.c, "c", name)))
        rows = _sequence(self.a, "a", name)
        if len(c) != s or len(rows) != s:
            raise TableauError(
                f"tableau {name!r}: b has {s} entries, c {len(c)} and a {len(rows)} rows; "
                "they must agree (a is s x s)"
            )
        a_rows = []
        for i, row in enumerate(rows):
            row = _sequence(row, f"a[{i}]", name)
            if len(row) != s:
                raise TableauError(f"tableau {name!r}: row a[{i}] has {len(row)} entries, not {s}")
            a_rows.append(tuple(_exact(v, f"a[{i}][{j}]", name) for j, v in enumerate(row)))
        a = tuple(a_rows)
        _check(name, a, b, c, int(order))

        A = sp.Matrix(a)
        ones = sp.ones(s, 1)
        bT = sp.Matrix([b])
        gammas = [sp.Integer(1)]
        power = ones
        for _ in range(s):  # A is nilpotent: (I - zA)^-1 = sum_{k<s} z^k A^k
            gammas.append((bT * power)[0, 0])
            power = A * power
        while len(gammas) > 1 and gammas[-1] == 0:
            gammas.pop()

        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "order", int(order))
        object.__setattr__(self, "stability_coefficients", tuple(gammas))
        stages = tuple(
            Stage(c[i], tuple((j, a_ij) for j, a_ij in enumerate(a[i][:i]) if a_ij != 0))
            for i in range(s)
        )
        object.__setattr__(self, "explicit_stages", stages)
        object.__setattr__(self, "weights", tuple((i, b_i) for i, b_i in enumerate(b) if b_i != 0))

        def coefficient(value: sp.Rational) -> float | None:
            return None if value == 1 else float(value)

        plan = tuple(
            (coefficient(st.c), tuple((j, coefficient(a_ij)) for j, a_ij in st.terms))
            for st in stages
        )
        object.__setattr__(self, "step_plan", plan)
        object.__setattr__(self, "weight_plan", tuple((i, coefficient(w)) for i, w in self.weights))
        for attr, value in (("a_float", a), ("b_float", b), ("c_float", c)):
            array = np.array(value, dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, attr, array)

    @property
    def stages(self) -> int:
        """The number of stages ``s`` (rhs evaluations per step)."""
        return len(self.b)


def explicit_step(
    tableau: ButcherTableau, rhs: Callable[[Any, Any], Any], t: Any, x: Any, dt: Any
) -> Any:
    """``x_next`` of one step of ``tableau``: the one stage loop of symdyn's explicit methods.

    ``k_i = rhs(t + c_i dt, x + (a_i0 dt) k_0 + ...)`` over the non-zero ``a_ij`` in order of
    ``j``, and ``x + dt (b_0 k_0 + b_1 k_1 + ...)`` over the non-zero ``b_i``; a coefficient 1
    is not multiplied and ``c_i = 0`` gives ``t`` itself, as one writes the method by hand
    (the values are the same as with the products). Only ``+`` and ``*`` with float
    coefficients are used, so the arguments may be floats, NumPy arrays or symbolic
    expressions (CasADi, sympy): :class:`~symdyn.simulation.integrators.ExplicitRungeKutta` steps
    with it
    and the ``c`` target builds its RK4 step from it. The python and batch-c targets write the
    same arithmetic out as text.

    Examples
    --------
    >>> import sympy as sp
    >>> from symdyn.simulation.integrators import HEUN
    >>> t, x, h = sp.symbols("t x h")
    >>> explicit_step(HEUN, lambda t, x: t * x, t, x, h)
    h*(0.5*t*x + 0.5*(h + t)*(h*t*x + x)) + x
    """
    k: list[Any] = []
    for c_i, terms in tableau.step_plan:  # the exact coefficients as floats, 1 as None
        x_i = x
        for j, a_ij in terms:
            x_i = x_i + (dt if a_ij is None else a_ij * dt) * k[j]
        t_i = t if c_i == 0.0 else t + (dt if c_i is None else c_i * dt)
        k.append(rhs(t_i, x_i))
    slope: Any = None
    for i, b_i in tableau.weight_plan:
        term = k[i] if b_i is None else b_i * k[i]
        slope = term if slope is None else slope + term
    return x + dt * slope


def _sequence(value: object, what: str, name: str) -> tuple:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise TableauError(f"tableau {name!r}: {what} must be a sequence, got {value!r}")
    return tuple(value)


def _exact(value: object, where: str, name: str) -> sp.Rational:
    if isinstance(value, sp.Rational):
        return value
    if isinstance(value, Fraction):
        return sp.Rational(value.numerator, value.denominator)
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return sp.Integer(int(value))
    raise TableauError(
        f"tableau {name!r}: {where} = {value!r} is not exact; use int, fractions.Fraction or "
        "sympy.Rational so that the order conditions can be checked exactly"
    )


def _check(name: str, a: tuple, b: tuple, c: tuple, order: int) -> None:
    s = len(b)
    for i in range(s):
        for j in range(i, s):
            if a[i][j] != 0:
                raise TableauError(
                    f"tableau {name!r} is not explicit: a[{i}][{j}] = {a[i][j]} on or above the "
                    "diagonal (a must be strictly lower triangular)"
                )
    for i in range(s):
        if sum(a[i], sp.Integer(0)) != c[i]:
            raise TableauError(
                f"tableau {name!r}: row {i} of a sums to {sum(a[i], sp.Integer(0))} but "
                f"c[{i}] = {c[i]} (each row sum of a must equal c)"
            )

    def dot(u: Sequence, v: Sequence) -> sp.Rational:
        return sum((ui * vi for ui, vi in zip(u, v, strict=True)), sp.Integer(0))

    def A(v: Sequence) -> list:
        return [dot(row, v) for row in a]

    c2 = [ci**2 for ci in c]
    Ac = A(c)
    conditions = [  # (order, condition, value, required)
        (1, "sum(b) = 1", sum(b, sp.Integer(0)), sp.Integer(1)),
        (2, "b.c = 1/2", dot(b, c), sp.Rational(1, 2)),
        (3, "b.c^2 = 1/3", dot(b, c2), sp.Rational(1, 3)),
        (3, "b.A c = 1/6", dot(b, Ac), sp.Rational(1, 6)),
        (4, "b.c^3 = 1/4", dot(b, [ci**3 for ci in c]), sp.Rational(1, 4)),
        (4, "b.(c*Ac) = 1/8", dot(b, [ci * v for ci, v in zip(c, Ac)]), sp.Rational(1, 8)),
        (4, "b.A c^2 = 1/12", dot(b, A(c2)), sp.Rational(1, 12)),
        (4, "b.A A c = 1/24", dot(b, A(Ac)), sp.Rational(1, 24)),
    ]
    for needed, condition, value, required in conditions:
        if needed <= order and value != required:
            raise TableauError(
                f"tableau {name!r} claims order {order} but the order-{needed} condition "
                f"{condition} fails: it is {value}"
            )
