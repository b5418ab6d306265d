"""The one numeric lowering of a model: its expressions prepared once for every backend.

:func:`lower` turns a :class:`~symdyn.model.model.Model` into a :class:`Lowered`: ``f``, the
Jacobians ``df/dx`` and ``df/du``, the singularity guards, the event functions and the
constraint rows, each a :class:`Block` of sympy expressions in safe identifiers with the
parameters ``p`` in the model's order, prepared by the one set of passes of
:mod:`symdyn.model.passes` (names, constants, trigonometry, parameter terms, common
subexpressions; one rule each).

Every backend prints a block with the printer core of :mod:`symdyn.model.code_printer`, so the
NumPy backend's ``math`` path, the generated python module and the batch kernel perform the
same operations in the same order (see ``tests/model/test_lowering.py`` for what that buys).

:func:`numeric_function` is the same preparation for expressions that are not a model's (input
laws, analytic responses, trim residuals).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..errors import ShapeError
from .code_printer import Module, compile_block
from .passes import (
    RESERVED_NAMES,
    TIME,
    ParameterTerms,
    collect_coefficients,
    free_prefix,
    jacobian_entries,
    prepare,
    safe_names,
)

if TYPE_CHECKING:  # model.py imports this module: the Model is an annotation only here
    from .model import Model

__all__ = [
    "Block",
    "Lowered",
    "compile_block",
    "lower",
    "numeric_function",
    "prepare",
    "safe_names",
]


# ---------------------------------------------------------------------------- blocks
@dataclass(frozen=True, eq=False)
class Block:
    """Expressions ready to print: parameter terms, common subexpressions, outputs.

    Attributes
    ----------
    name : str
        What the block computes (``"f"``, ``"jacobian_x"``, ``"event deploy"``, ...).
    shape : tuple of int
        The shape of the outputs (flat, row-major, in :attr:`outputs`).
    args : tuple of sympy.Symbol
        Every symbol the block may read, in order: ``t``, the states, inputs, parameters.
    params : tuple of sympy.Symbol
        The parameter symbols among ``args``, in the model's order.
    terms : tuple of (sympy.Symbol, sympy.Expr)
        The parameter terms ``q_k``, in the parameters alone.
    temporaries : tuple of (sympy.Symbol, sympy.Expr)
        The common subexpressions ``w_k``, in order.
    outputs : tuple of sympy.Expr
    """

    name: str
    shape: tuple[int, ...]
    args: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    terms: tuple[tuple[sp.Symbol, sp.Expr], ...]
    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[sp.Expr, ...]

    @classmethod
    def build(
        cls,
        name: str,
        exprs: Sequence[sp.Expr],
        shape: tuple[int, ...],
        args: tuple[sp.Symbol, ...],
        params: tuple[sp.Symbol, ...],
    ) -> Block:
        """Passes 5 and 6 on prepared expressions (:func:`prepare`)."""
        names = {s.name for s in args}
        lift = ParameterTerms(params, free_prefix("q", names))
        lifted = [lift(collect_coefficients(e, frozenset(params))) for e in exprs]
        terms = tuple((q, e) for e, q in lift.table.items())
        names |= {str(q) for q, _ in terms}
        temporaries, reduced = sp.cse(lifted, symbols=sp.numbered_symbols(free_prefix("w", names)))
        return cls(name, shape, args, params, terms, tuple(temporaries), tuple(reduced))

    @cached_property
    def operations(self) -> int:
        """``sympy.count_ops`` of one evaluation, the parameter terms excluded."""
        return int(sp.count_ops([e for _, e in self.temporaries] + list(self.outputs)))

    @cached_property
    def _depends(self) -> dict[sp.Symbol, frozenset[sp.Symbol]]:
        # every term and temporary -> the arguments it reads, through earlier ones
        out: dict[sp.Symbol, frozenset[sp.Symbol]] = {}
        for s, e in (*self.terms, *self.temporaries):
            out[s] = self._reads_of(e, out)
        return out

    @staticmethod
    def _reads_of(e: sp.Expr, known: Mapping[sp.Symbol, frozenset[sp.Symbol]]) -> frozenset:
        found: set[sp.Symbol] = set()
        for s in e.free_symbols:
            found |= known.get(s, {s})
        return frozenset(found)

    def reads(self, k: int) -> frozenset[sp.Symbol]:
        """The arguments (``t``, states, inputs, parameters) output ``k`` depends on."""
        return self._reads_of(self.outputs[k], self._depends)

    def needed(
        self, outputs: Sequence[int]
    ) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[tuple[sp.Symbol, sp.Expr]]]:
        """The parameter terms and temporaries that the given outputs need, in order."""
        wanted = set().union(*(self.outputs[k].free_symbols for k in outputs))
        temporaries = []
        for s, e in reversed(self.temporaries):
            if s in wanted:
                temporaries.append((s, e))
                wanted |= e.free_symbols
        terms = [(q, e) for q, e in self.terms if q in wanted]
        return terms, temporaries[::-1]


# ---------------------------------------------------------------------------- the model's
#: Functions compiled with fixed parameter values (``numpy_rhs(model, params)``: about 8 per
#: set of values) kept per lowering, the oldest dropped first: repeated runs at the same values
#: reuse their code, a sweep over parameter values does not keep every set's.
_FIXED_PARAMETER_CODES = 64


@dataclass(frozen=True, eq=False)
class Lowered:
    """A model's expressions, prepared once (see the module docstring); made by :func:`lower`.

    Attributes
    ----------
    model_name : str
    names : mapping of sympy.Symbol to sympy.Symbol
        The model's symbols (``t``, states, inputs, parameters) -> their safe identifiers.
    t : sympy.Symbol
    x, u, p : tuple of sympy.Symbol
        The safe symbols of the states, inputs and parameters, in the model's order.
    """

    model_name: str
    names: Mapping[sp.Symbol, sp.Symbol]
    t: sp.Symbol
    x: tuple[sp.Symbol, ...]
    u: tuple[sp.Symbol, ...]
    p: tuple[sp.Symbol, ...]
    _f: sp.ImmutableMatrix = field(repr=False)
    _guards: tuple[sp.Expr, ...] = field(repr=False)
    _blocks: dict[Any, Block] = field(default_factory=dict, repr=False)
    _derivatives: dict[tuple[sp.Symbol, ...], list[sp.Expr]] = field(
        default_factory=dict, repr=False
    )

    @property
    def args(self) -> tuple[sp.Symbol, ...]:
        """``t``, the states, inputs and parameters: the arguments of every block."""
        return (self.t, *self.x, *self.u, *self.p)

    def block(
        self, key: Any, exprs: Callable[[], Sequence[sp.Expr]], shape: tuple[int, ...]
    ) -> Block:
        """The block of ``exprs()`` (in the model's symbols), built on first use under ``key``."""
        found = self._blocks.get(key)
        if found is None:
            prepared = prepare(exprs(), self.names)
            name = key if isinstance(key, str) else " ".join(map(str, key[:2]))
            found = Block.build(name, prepared, shape, self.args, self.p)
            self._blocks[key] = found
        return found

    @property
    def f(self) -> Block:
        """``f(t, x, u, p)``, shape (n,)."""
        return self.block("f", lambda: list(self._f), (len(self.x),))

    @property
    def jacobian_x(self) -> Block:
        """``df/dx``, shape (n, n)."""
        n = len(self.x)
        return self.block("jacobian_x", lambda: list(self._jacobian(self._model_x)), (n, n))

    @property
    def jacobian_u(self) -> Block:
        """``df/du``, shape (n, m)."""
        n, m = len(self.x), len(self.u)
        return self.block("jacobian_u", lambda: list(self._jacobian(self._model_u)), (n, m))

    @property
    def jacobians(self) -> Block:
        """``df/dx`` then ``df/du``, flat, shape (n*n + n*m,): one CSE over both."""
        n, m = len(self.x), len(self.u)
        return self.block(
            "jacobians",
            lambda: [*self._jacobian(self._model_x), *self._jacobian(self._model_u)],
            (n * n + n * m,),
        )

    @property
    def guards(self) -> Block:
        """The singularity guards, one per declared singularity (``|g| < tolerance`` is hit)."""
        return self.block("guards", lambda: list(self._guards), (len(self._guards),))

    def expression(self, key: str, expr: sp.Expr | sp.MatrixBase) -> Block:
        """The block of one expression of the model's symbols (an event, a constraint)."""
        entries = list(expr) if isinstance(expr, sp.MatrixBase) else [sp.sympify(expr)]
        return self.block((key, sp.sympify(expr)), lambda: entries, (len(entries),))

    @cached_property
    def _model_symbols(self) -> dict[sp.Symbol, sp.Symbol]:
        return {v: k for k, v in self.names.items()}

    @property
    def _model_x(self) -> list[sp.Symbol]:
        return [self._model_symbols[s] for s in self.x]

    @property
    def _model_u(self) -> list[sp.Symbol]:
        return [self._model_symbols[s] for s in self.u]

    def _jacobian(self, wrt: list[sp.Symbol]) -> list[sp.Expr]:
        # kept: the blocks jacobian_x and jacobians both need df/dx (sympy's diff of a
        # closed loop's filter equations takes seconds)
        key = tuple(wrt)
        if key not in self._derivatives:
            self._derivatives[key] = jacobian_entries(list(self._f), wrt)
        return self._derivatives[key]

    # ------------------------------------------------------------------ evaluation
    def function(
        self,
        block: Block,
        module: Module,
        args: str = "txup",
        *,
        params: Sequence[float] | None = None,
        outputs: Sequence[int] | None = None,
    ) -> Callable[..., list[Any]]:
        """:func:`compile_block` with the argument groups ``args`` (of ``"txup"``), in order.

        With ``params`` (values in the model's order) the parameters are numbers in the code
        instead of arguments (``"p"`` must then not be in ``args``).
        """
        key: tuple[Any, ...] = (block, module, args, None if outputs is None else tuple(outputs))
        if params is not None:
            # the values' bits (-0.0 and 0.0 print differently), for the last few sets only:
            # a sweep over parameters must not keep every one's code
            key += (np.asarray(params, dtype=float).tobytes(),)
        found = self._functions.get(key)
        if found is None:
            groups = {"t": (self.t,), "x": self.x, "u": self.u, "p": self.p}
            symbols = [s for g in args for s in groups[g]]
            values = dict(zip(self.p, map(float, params))) if params is not None else None
            found = compile_block(block, module, symbols, values=values, outputs=outputs)
            if params is not None:
                fixed = [k for k in list(self._functions) if len(k) == 5]
                for old in fixed[: max(0, len(fixed) - _FIXED_PARAMETER_CODES + 1)]:
                    del self._functions[old]
            self._functions[key] = found
        return found

    @cached_property
    def _functions(self) -> dict[Any, Callable[..., list[Any]]]:
        return {}

    @cached_property
    def _pairs(self) -> dict[Any, tuple[Callable[..., list[Any]], Callable[..., list[Any]]]]:
        return {}  # (block, args) -> the math and NumPy code of point()

    def point(
        self,
        block: Block,
        args: str,
        values: Sequence[float],
        *,
        params: Sequence[float] | None = None,
        outputs: Sequence[int] | None = None,
    ) -> list[float]:
        """The outputs of ``block`` at one point: ``values`` for the groups ``args``, in order.

        Python's ``math`` first (libm, as C), NumPy where ``math`` refuses (``1/0``,
        ``sqrt(-1)``: NumPy gives inf or nan, like the batched call). ``params`` and
        ``outputs`` as for :meth:`function`.
        """
        key = (block, args)
        pair = self._pairs.get(key) if params is None and outputs is None else None
        if pair is None:
            pair = (
                self.function(block, "math", args, params=params, outputs=outputs),
                self.function(block, "numpy", args, params=params, outputs=outputs),
            )
            if params is None and outputs is None:
                self._pairs[key] = pair
        try:
            return [float(v) for v in pair[0](*values)]
        except Exception:
            # NumPy scalars, so that 1/0 is inf (Python floats would raise ZeroDivisionError)
            with np.errstate(all="ignore"):
                numbers = [np.float64(v) for v in values]
                return [float(np.real_if_close(v)) for v in pair[1](*numbers)]

    # ------------------------------------------------------------------ events, constraints
    def event_function(self, expr: sp.Expr, defaults: Sequence[float]) -> EventFunction:
        """``g(x, u, p)`` of an event's ``expr`` row by row (see ``events.event_function``)."""
        fn = self.function(self.expression("event", expr), "numpy", "xup")
        n, m, n_p = len(self.x), len(self.u), len(self.p)
        default = np.array(defaults, dtype=float)

        def g(x: np.ndarray, u: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
            xa = np.asarray(x, dtype=float)
            if xa.ndim not in (2, 3) or xa.shape[-1] != n:
                raise ShapeError(f"x must have shape (N, {n}) or (S, N, {n}), got {xa.shape}")
            N = xa.shape[-2]
            u_cols = _columns(u, m, N, "u")
            p_cols = _columns(default if p is None else p, n_p, N, "p")
            # columns of x are (N,) or (S, N): u and p broadcast over the S grid points
            (value,) = fn(*np.moveaxis(xa, -1, 0), *u_cols, *p_cols)
            return np.array(np.broadcast_to(np.asarray(value, dtype=float), xa.shape[:-1]))

        return g

    def constraint_values(
        self, expr: sp.Expr | sp.MatrixBase, scale: sp.Expr | None, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """A constraint's entries, shape (k, N), and its scale (N,), at the columns of ``P``.

        ``P`` is (np, N), rows in the model's parameter order; ``scale`` None gives None.
        """
        N = P.shape[1]

        def columns(e: sp.Expr | sp.MatrixBase) -> np.ndarray:
            values = self.function(self.expression("constraint", e), "numpy", "p")(*P)
            return np.stack([np.broadcast_to(np.asarray(v, dtype=float), (N,)) for v in values])

        return columns(expr), None if scale is None else columns(scale)[0]


EventFunction = Callable[[np.ndarray, np.ndarray, "np.ndarray | None"], np.ndarray]


def _columns(value: Any, width: int, N: int, what: str) -> list[np.ndarray]:
    """The columns of a (N, width) array, or the entries of a shared (width,) vector."""
    if value is None and width == 0:
        return []
    arr = np.asarray(value, dtype=float)
    if arr.shape == (width,):
        return list(arr)
    if arr.shape == (N, width):
        return list(arr.T)
    raise ShapeError(f"{what} must have shape ({width},) or ({N}, {width}), got {arr.shape}")


_LOWERED: weakref.WeakKeyDictionary[Model, Lowered] = weakref.WeakKeyDictionary()


def lower(model: Model) -> Lowered:
    """The model's :class:`Lowered` (made once per model; its blocks are built on first use).

    Examples
    --------
    >>> from symdyn import load_model
    >>> lowered = lower(load_model("bicycle"))
    >>> lowered.f.outputs
    (v*cos(theta), v*sin(theta), q0*sin(delta)/cos(delta))
    >>> lowered.f.terms
    ((q0, v/L),)
    """
    found = _LOWERED.get(model)
    if found is None:
        names = safe_names(model)
        found = Lowered(
            model_name=model.name,
            names=names,
            t=TIME,
            x=tuple(names[s] for s in model.x),
            u=tuple(names[s] for s in model.u),
            p=tuple(names[s] for s in model.p),
            _f=sp.ImmutableMatrix(model.f),
            _guards=tuple(s.expr for s in model.singularities),
        )
        _LOWERED[model] = found
    return found


def numeric_function(
    args: Sequence[sp.Symbol], exprs: Sequence[sp.Expr], module: Module = "numpy"
) -> Callable[..., list[Any]]:
    """Expressions that are not a model's as one Python function, prepared like a model's.

    The symbolic helper for input laws, analytic responses and trim residuals: passes 1 to 4
    and CSE (no parameter terms: the arguments are all there is), printed by the printer core.

    Parameters
    ----------
    args : sequence of sympy.Symbol
        The positional arguments.
    exprs : sequence of sympy expressions
        In ``args`` only.
    module : {"math", "numpy"}

    Returns
    -------
    callable
        ``fn(*values) -> list`` of the outputs; constant outputs come back as numbers.

    Examples
    --------
    >>> t = sp.Symbol("t")
    >>> fn = numeric_function([t], [sp.sin(t) / 2, sp.Integer(3)])
    >>> [float(v) for v in fn(0.0)]
    [0.0, 3.0]
    """
    taken = set(RESERVED_NAMES) | {s.name for s in args}
    rename: dict[sp.Symbol, sp.Symbol] = {}
    for k, s in enumerate(args):
        name = s.name if s.name.isidentifier() else f"a{k}"
        if name in RESERVED_NAMES or not s.name.isidentifier():
            while name in taken:
                name += "_"
            taken.add(name)
        rename[s] = sp.Symbol(name)
    safe = tuple(rename[s] for s in args)
    block = Block.build("function", prepare(exprs, rename), (len(exprs),), safe, ())
    return compile_block(block, module, safe)
