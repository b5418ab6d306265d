"""The batch kernel's printer: a model's f(t, x, u, p) as C99 for one trajectory lane.

:func:`rhs_code` prints the ``f`` of the model's one lowering
(:func:`symdyn.model.lowering.lower`), the expressions the NumPy backend and the python target
print too, for a kernel that evaluates it for a block of trajectories at once, with every
parameter a per-trajectory runtime value:

1. exact numbers (``sqrt(2)/2``, ``sin(tilt)``, ``pi``) are doubles, so nothing constant is
   recomputed at run time;
2. ``tan(a)`` is ``sin(a)/cos(a)`` (``sec``, ``csc``, ``cot`` likewise): the quadrotor's
   Euler-rate kinematics then need one ``sin`` and one ``cos`` per angle, shared with the
   rotation matrix;
3. subexpressions of the parameters alone (``1/m``, ``g m``, ``1/Ix``) are the lowering's
   parameter terms: the kernel computes them once per trajectory, not at every Runge-Kutta
   stage;
4. common subexpressions are temporaries, so every transcendental call (``sin``, ``cos``,
   ``exp``, ``sqrt``, ...) of a distinct argument appears once.

Each expression is printed by :class:`BatchCPrinter`, the printer core of
:mod:`symdyn.model.code_printer` (round-tripping doubles, small integer powers as products:
``x*x``, not ``pow(x, 2)``) over sympy's C99 printer, with the C identifiers of
:func:`c_names` (``x_phi``, ``u_T1``, ``p_m``), which no C keyword, macro or argument of the
kernel can shadow.

:func:`guard_code` prints the lowering's singularity guards (``cos(theta)`` for gimbal lock)
the same way, for the kernel's per-step test of each trajectory, and :func:`event_code` the
event functions ``g(x, u, p)`` of the model's events, for the kernel that stops each
trajectory at its terminal event.
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from typing import Any

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from symdyn.errors import UnsupportedExpressionError
from symdyn.model.code_printer import MAX_PRODUCT_POWER, CorePrinter
from symdyn.model.lowering import lower
from symdyn.model.model import TIME, Model

__all__ = [
    "BatchCPrinter", "EventCode", "GuardCode", "MAX_PRODUCT_POWER", "RhsCode",
    "UnsupportedExpressionError", "c_names", "event_code", "guard_code", "rhs_code", "rhs_reads",
]  # fmt: skip

#: The C math functions a printed expression may call (sympy name -> C name is the identity).
MATH_FUNCTIONS = frozenset({
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh",
    "acosh", "atanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "sqrt", "cbrt",
    "pow", "fabs", "fmin", "fmax", "floor", "ceil", "erf", "erfc", "hypot", "fmod",
})  # fmt: skip


class BatchCPrinter(CorePrinter, C99CodePrinter):
    """The printer core over sympy's C99 printer: the target's ``1.0`` and ``pow``.

    ``pow(x, 2)`` is exact but opaque to a reader and, without ``-ffast-math``, ``pow(x, 3)``
    stays a library call; ``x*x*x`` is one or two multiplications the compiler vectorises.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y = sp.symbols("x y")
    >>> BatchCPrinter().doprint(x**3 / y**2 + sp.sqrt(x))
    'sqrt(x) + (x*x*x)/(y*y)'
    """

    one = "1.0"

    def _power(self, base: sp.Expr, exponent: sp.Expr, exponent_text: str | None) -> str:
        return f"pow({self._print(base)}, {exponent_text or self._print(exponent)})"


def _c_identifier(name: str) -> str:
    # Model names are Python identifiers; anything else is replaced, never passed through.
    ident = re.sub(r"\W", "_", name)
    return ident if not keyword.iskeyword(ident) else ident + "_"


def c_names(model: Model) -> dict[sp.Symbol, sp.Symbol]:
    """The C name of every symbol of ``f``: ``x_<state>``, ``u_<input>``, ``p_<param>``, ``t``.

    Examples
    --------
    >>> from symdyn import load_model
    >>> names = c_names(load_model("bicycle"))
    >>> [str(names[s]) for s in load_model("bicycle").x]
    ['x_x', 'x_y', 'x_theta']
    """
    out = {TIME: sp.Symbol("t")}
    for prefix, symbols in (("x_", model.x), ("u_", model.u), ("p_", model.p)):
        for s in symbols:
            out[s] = sp.Symbol(prefix + _c_identifier(s.name))
    return out


@dataclass(frozen=True)
class RhsCode:
    """A model's ``f`` as C99 for one lane of a block, parameters at run time.

    Attributes
    ----------
    states, inputs, params : tuple of (C name, model name)
        In the model's order.
    per_trajectory : tuple of (C name, C expression)
        Subexpressions of the parameters alone, computed once per trajectory, in order.
    temporaries : tuple of (C name, C expression)
        Common subexpressions of one evaluation, in order.
    outputs : tuple of str
        The C expression of each ``f_i``, in the order of the states.
    uses_time : bool
        Whether ``f`` depends on ``t``.
    used : frozenset of str
        The C names of the states, inputs, parameters and parameter terms one evaluation reads.
    used_by_terms : frozenset of str
        The C names of the parameters the per-trajectory terms read.
    functions : frozenset of str
        The math functions it calls (``sin``, ``cos``, ...).
    operations : int
        ``sympy.count_ops`` of one evaluation (per-trajectory terms excluded).
    """

    states: tuple[tuple[str, str], ...]
    inputs: tuple[tuple[str, str], ...]
    params: tuple[tuple[str, str], ...]
    per_trajectory: tuple[tuple[str, str], ...]
    temporaries: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]
    uses_time: bool
    used: frozenset[str]
    used_by_terms: frozenset[str]
    functions: frozenset[str]
    operations: int

    def calls(self, function: str) -> list[str]:
        """The argument of every call of ``function`` in the code, as C text (to count them)."""
        code = "\n".join(e for _, e in (*self.per_trajectory, *self.temporaries))
        code += "\n" + "\n".join(self.outputs)
        out = []
        for match in re.finditer(rf"\b{function}\(", code):
            depth, start = 1, match.end()
            end = start
            while depth:
                depth += {"(": 1, ")": -1}.get(code[end], 0)
                end += 1
            out.append(code[start : end - 1])
        return out


@dataclass(frozen=True)
class GuardCode:
    """A model's singularity guards as C99 for one lane: ``fabs(g_k) < tolerance_k`` is hit.

    The guards of the one lowering (:attr:`symdyn.model.lowering.Lowered.guards`), the
    expressions ``Model.check_singularities`` evaluates; a lane computes its own parameter
    terms (a guard is a cosine or two: nothing is worth keeping per trajectory).

    Attributes
    ----------
    reads : tuple of (C name, array, row)
        The states (``"x"``), inputs (``"u"``) and parameters (``"p"``) the guards read.
    locals : tuple of (C name, C expression)
        Parameter terms, then common subexpressions, in order.
    outputs : tuple of str
        The C expression of each guard, in the order of ``model.singularities``.
    tolerances : tuple of str
        Each guard's tolerance, as a round-tripping double.
    descriptions : tuple of str
        What each guard is (the singularity's description), for a comment.
    """

    reads: tuple[tuple[str, str, int], ...]
    locals: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]
    tolerances: tuple[str, ...]
    descriptions: tuple[str, ...]


def _printer(model: Model, target: str = "batch-c") -> tuple[Any, dict[sp.Symbol, sp.Symbol]]:
    """The expression printer of the kernel for ``model`` and the safe -> C names (``target``
    names the generated code in the error)."""
    lowered = lower(model)
    names = {lowered.names[s]: c for s, c in c_names(model).items()}
    printer = BatchCPrinter({s: str(c) for s, c in names.items()})

    def c(expr: sp.Expr) -> str:
        try:
            return printer.expression(expr)
        except PrintMethodNotImplementedError as exc:
            reason = str(exc).splitlines()[0].rpartition(": ")[2]
            raise UnsupportedExpressionError(
                f"model {model.name!r}: the {target} target cannot print {reason}: C99 has no "
                "such function"
            ) from None

    return c, names


@dataclass(frozen=True)
class EventCode:
    """One event function ``g(x, u, p)`` of the model as C99 for one lane.

    Attributes
    ----------
    name : str
        The event's name.
    direction : int
        -1 (falling), 0 (either) or +1 (rising).
    reads : tuple of (C name, array, row)
        The states, inputs and parameters ``g`` reads, as in :class:`GuardCode`.
    locals : tuple of (C name, C expression)
        Parameter terms, then common subexpressions, in order.
    output : str
        The C expression of ``g``.
    """

    name: str
    direction: int
    reads: tuple[tuple[str, str, int], ...]
    locals: tuple[tuple[str, str], ...]
    output: str


def _lane_code(
    model: Model, block: Any
) -> tuple[tuple[tuple[str, str, int], ...], tuple[tuple[str, str], ...], tuple[str, ...]]:
    """A block of the lowering as one lane's C: (reads, locals, outputs)."""
    lowered = lower(model)
    c, names = _printer(model)
    local = tuple((str(s), c(e)) for s, e in (*block.terms, *block.temporaries))
    outputs = tuple(c(e) for e in block.outputs)
    read = set().union(*(e.free_symbols for _, e in (*block.terms, *block.temporaries)),
                       *(e.free_symbols for e in block.outputs))  # fmt: skip
    used = {str(names[s]) for s in read if s in names}
    reads = tuple(
        (str(names[lowered.names[s]]), array, row)
        for array, symbols in (("x", model.x), ("u", model.u), ("p", model.p))
        for row, s in enumerate(symbols)
        if str(names[lowered.names[s]]) in used
    )
    return reads, local, outputs


def event_code(model: Model) -> tuple[EventCode, ...]:
    """The C99 code of each event function of the model, in the order of ``model.events``.

    Examples
    --------
    >>> from symdyn import load_model
    >>> (deploy,) = event_code(load_model("mars_entry"))
    >>> deploy.name, deploy.direction, deploy.output, deploy.locals
    ('deploy', -1, 'x_h + q0', (('q0', '-p_h_deploy'),))
    """
    lowered = lower(model)
    out = []
    for event in model.events:
        reads, local, (output,) = _lane_code(model, lowered.expression("event", event.expr))
        out.append(EventCode(event.name, event.direction, reads, local, output))
    return tuple(out)


def guard_code(model: Model) -> GuardCode:
    """The C99 code of the model's singularity guards for the batch kernel (may be empty).

    Examples
    --------
    >>> from symdyn import load_model
    >>> code = guard_code(load_model("quadrotor"))
    >>> code.outputs, code.tolerances, code.reads
    (('cos(x_theta)',), ('1e-06',), (('x_theta', 'x', 7),))
    """
    lowered = lower(model)
    if not model.singularities:
        return GuardCode((), (), (), (), ())
    reads, local, outputs = _lane_code(model, lowered.guards)
    return GuardCode(
        reads=reads,
        locals=local,
        outputs=outputs,
        tolerances=tuple(repr(float(s.tolerance)) for s in model.singularities),
        descriptions=tuple(s.description for s in model.singularities),
    )


def rhs_code(model: Model) -> RhsCode:
    """The C99 code of ``f(t, x, u, p)`` for the batch kernel (see the module docstring).

    Examples
    --------
    >>> from symdyn import load_model
    >>> code = rhs_code(load_model("bicycle"))
    >>> code.outputs
    ('p_v*cos(x_theta)', 'p_v*sin(x_theta)', 'q0*sin(u_delta)/cos(u_delta)')
    >>> code.per_trajectory
    (('q0', 'p_v/p_L'),)
    """
    lowered = lower(model)
    block = lowered.f
    c, names = _printer(model)
    per_trajectory = tuple((str(q), c(e)) for q, e in block.terms)
    temporaries = tuple((str(w), c(e)) for w, e in block.temporaries)
    outputs = tuple(c(e) for e in block.outputs)
    code = "\n".join([e for _, e in (*per_trajectory, *temporaries)] + list(outputs))
    functions = frozenset(re.findall(r"\b([A-Za-z_]\w*)\(", code))
    unknown = functions - MATH_FUNCTIONS
    if unknown:
        raise UnsupportedExpressionError(
            f"model {model.name!r}: the batch-c target cannot print "
            f"{', '.join(sorted(unknown))}: not a C99 math function"
        )
    read = set().union(*(e.free_symbols for _, e in block.temporaries),
                       *(e.free_symbols for e in block.outputs))  # fmt: skip
    used = {str(names.get(s, s)) for s in read}

    def pairs(symbols: tuple[sp.Symbol, ...]) -> tuple[tuple[str, str], ...]:
        return tuple((str(names[lowered.names[s]]), s.name) for s in symbols)

    return RhsCode(
        states=pairs(model.x),
        inputs=pairs(model.u),
        params=pairs(model.p),
        per_trajectory=per_trajectory,
        temporaries=temporaries,
        outputs=outputs,
        uses_time="t" in used,
        used=frozenset(used),
        used_by_terms=frozenset(str(names[s]) for _, e in block.terms for s in e.free_symbols),
        functions=functions,
        operations=block.operations,
    )


def rhs_reads(rhs: RhsCode) -> tuple[list[tuple[str, str, int]], list[tuple[str, int]]]:
    """The values ``rhs`` reads (C name, array, row), and those of its parameter terms."""
    reads = [
        (c, array, row)
        for array, names in (("x", rhs.states), ("u", rhs.inputs), ("p", rhs.params))
        for row, (c, _) in enumerate(names)
        if c in rhs.used
    ]
    reads += [(q, "q", row) for row, (q, _) in enumerate(rhs.per_trajectory) if q in rhs.used]
    term_reads = [(c, row) for row, (c, _) in enumerate(rhs.params) if c in rhs.used_by_terms]
    return reads, term_reads
