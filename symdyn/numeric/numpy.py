"""The NumPy backend: a model's f and its Jacobians as batched NumPy functions.

:func:`numpy_rhs` turns a :class:`~symdyn.model.model.Model` into a :class:`NumpyRHS`, the hot path
of simulation. The parameters are checked once and printed into the code as numbers, so calls
take only ``(t, x, u)``. The code is printed from the model's one lowering
(:func:`symdyn.model.lowering.lower`: constants folded, ``tan`` as ``sin/cos``, the terms of
the parameters alone computed once, common subexpressions eliminated), the same expressions the
generated python module and the batch kernel print: every ``sin(phi)``, ``cos(theta)``, ... is
computed once per call, and ``tan(theta)`` of the quadrotor's Euler rates reuses them.

Every function accepts one point (``x`` of shape (n,)) or a batch (shape (N, n)) and computes
a batch with NumPy's array arithmetic, never a Python loop over its rows. A single point takes
a second, ``math``-module variant of the same code, about three times faster on Python floats
than NumPy's scalar ufuncs; it calls libm as the generated C does, operation for operation.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import ShapeError
from ..model.code_printer import Module
from ..model.constraints import Singularity
from ..model.lowering import Block, Lowered, lower
from ..model.model import Model
from ..model.params import BoundParams

__all__ = ["NumpyRHS", "ParametricRHS", "numpy_rhs", "parametric_rhs"]

# At most this many offending batch rows are listed in a singularity error.
_ROWS_SHOWN = 10


@dataclass(frozen=True, eq=False)
class _Entries:
    """The entries of a matrix of expressions as generated code, constants kept aside.

    Entries that do not depend on ``(t, x, u)`` (``0``, ``g``) are computed once, here, and
    would not broadcast to a batch by themselves; they live in ``constant`` and are copied into
    every output.
    """

    shape: tuple[int, ...]
    constant: np.ndarray  # flat, the constant entries filled in
    varying: tuple[int, ...]  # flat indices of the entries that depend on (t, x, u)
    batched: Callable[..., Sequence[Any]]  # NumPy code, for arrays
    scalar: Callable[..., Sequence[Any]]  # math-module code, for Python floats

    @classmethod
    def build(cls, lowered: Lowered, block: Block, params: Sequence[float] | None) -> _Entries:
        """The block's code; with ``params`` (model order) the parameters are numbers in it."""
        size = len(block.outputs)
        moving = {lowered.t, *lowered.x, *lowered.u}
        if params is None:
            moving |= set(lowered.p)
        varying = [k for k in range(size) if block.reads(k) & moving]
        fixed = [k for k in range(size) if k not in set(varying)]
        args = "txu" if params is not None else "txup"
        constant = np.zeros(size)
        if fixed:
            values = lowered.point(block, "", (), params=params, outputs=fixed)
            constant[fixed] = values

        def generate(module: Module) -> Callable[..., Sequence[Any]]:
            return lowered.function(block, module, args, params=params, outputs=varying)

        return cls(
            shape=block.shape,
            constant=constant,
            varying=tuple(varying),
            batched=generate("numpy"),
            scalar=generate("math"),
        )

    def point(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        out = self.constant.copy()
        try:
            for k, value in zip(self.varying, self.scalar(t, *x.tolist(), *u.tolist())):
                out[k] = value
        except Exception:
            # math raises where NumPy returns inf or nan (1/0, sqrt(-1), log(0)), and Python
            # gives a complex number for (-1)**0.5, which a float array refuses: take the
            # NumPy code, which behaves like the batched call (and raises again whatever is
            # a genuine error).
            for k, value in zip(self.varying, self.batched(t, *x, *u)):
                out[k] = value
        return out.reshape(self.shape)

    def point_values(self, t: float, x: np.ndarray, u: np.ndarray) -> Sequence[Any]:
        """The varying entries at one point, as Python numbers where math can give them."""
        try:
            return self.scalar(t, *x.tolist(), *u.tolist())
        except Exception:  # as in point()
            return self.batched(t, *x, *u)

    def batch(self, t: float, x: np.ndarray, u: np.ndarray, size: int) -> np.ndarray:
        out = np.empty((size, self.constant.size))
        out[...] = self.constant
        # Columns of x and u are strided views, no copies; a point given for one of them
        # unpacks to scalars, which broadcast like the constants.
        values = self.batched(t, *x.T, *u.T)
        for k, value in zip(self.varying, values):
            out[:, k] = value
        return out.reshape((size, *self.shape))

    @property
    def source(self) -> str:
        return self.batched.source  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class NumpyRHS:
    """A model's ``f(t, x, u)`` and Jacobians as batched NumPy functions, parameters fixed.

    Made by :func:`numpy_rhs`. Calls accept one point or a batch of N points:

    - ``x``: shape (n,) or (N, n); ``u``: shape (m,) or (N, m) (one ``u`` is used for every
      row of a batch of ``x``, and one ``x`` for every row of a batch of ``u``); ``t``: a
      scalar.
    - ``rhs(t, x, u)`` returns ``dx``, shape (n,) or (N, n); ``jacobian_x`` returns
      ``df/dx``, shape (n, n) or (N, n, n); ``jacobian_u`` returns ``df/du``, (n, m) or
      (N, n, m).

    Shapes are checked on every call (cheaply); parameters were checked once, when it was
    made. Values are not checked for NaN: they propagate. With ``check_singularities`` (the
    default) every call first runs :meth:`check`, so gimbal lock raises instead of returning
    rates of 1e16 rad/s.

    Attributes
    ----------
    model_name : str
    state_names, input_names : tuple of str
    params : mapping of str to float
        The checked parameter values that were substituted.
    check_singularities : bool
        Whether each call checks the model's declared singularities.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import load_model
    >>> rhs = numpy_rhs(load_model("double_integrator"), {"m": 2.0})
    >>> rhs(0.0, [0.0, 1.0], [4.0]).tolist()
    [1.0, 2.0]
    >>> rhs(0.0, np.zeros((3, 2)), [4.0]).shape            # a batch of 3 states, one u
    (3, 2)
    >>> rhs.jacobian_u(0.0, [0.0, 1.0], [4.0]).tolist()
    [[0.0], [0.5]]
    """

    model_name: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    params: Mapping[str, float]
    check_singularities: bool
    _lowered: Lowered = field(repr=False)
    _values: tuple[float, ...] = field(repr=False)  # the parameters, in the model's order
    _singularities: tuple[Singularity, ...] = field(repr=False)

    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return len(self.input_names)

    @cached_property
    def _rhs(self) -> _Entries:
        return _Entries.build(self._lowered, self._lowered.f, self._values)

    @cached_property
    def _jac_x(self) -> _Entries:
        # Generated on first use: differentiating and CSE cost more than f itself.
        return _Entries.build(self._lowered, self._lowered.jacobian_x, self._values)

    @cached_property
    def _jac_u(self) -> _Entries:
        return _Entries.build(self._lowered, self._lowered.jacobian_u, self._values)

    @cached_property
    def _guard(self) -> _Entries:
        return _Entries.build(self._lowered, self._lowered.guards, self._values)

    @cached_property
    def _tolerances(self) -> np.ndarray:
        return np.array([s.tolerance for s in self._singularities])

    @property
    def source(self) -> str:
        """The generated NumPy source of ``f`` (to read, or to count its operations)."""
        return self._rhs.source

    # ------------------------------------------------------------------ calls
    def __call__(self, t: float, x: Any, u: Any = None) -> np.ndarray:
        """``f(t, x, u)``, shape (n,) or (N, n)."""
        return self._evaluate(self._rhs, t, x, u)

    def jacobian_x(self, t: float, x: Any, u: Any = None) -> np.ndarray:
        """``df/dx``, shape (n, n) or (N, n, n)."""
        return self._evaluate(self._jac_x, t, x, u)

    def jacobian_u(self, t: float, x: Any, u: Any = None) -> np.ndarray:
        """``df/du``, shape (n, m) or (N, n, m)."""
        return self._evaluate(self._jac_u, t, x, u)

    def check(self, x: Any, u: Any = None) -> None:
        """Raise the model's declared error if any point lies at a declared singularity.

        Vectorised over the batch: a singularity is hit where ``|expr| < tolerance``. The
        error names the offending batch rows and carries them as its ``rows`` attribute
        (empty for a single point).

        Raises
        ------
        SingularityError
            The declared subclass, e.g. :class:`~symdyn.errors.GimbalLockError`.
        ShapeError
            Wrong shapes of ``x`` or ``u``.
        """
        x, u, size = self._prepare(x, u)
        self._check(x, u, size)

    def _evaluate(self, entries: _Entries, t: Any, x: Any, u: Any) -> np.ndarray:
        if type(t) is not float:
            if np.ndim(t) != 0:
                raise ShapeError(f"model {self.model_name!r}: t must be a scalar, got {t!r}")
            t = float(t)
        x, u, size = self._prepare(x, u)
        if self.check_singularities and self._singularities:
            self._check(x, u, size)
        if size is None:
            return entries.point(t, x, u)
        return entries.batch(t, x, u, size)

    def _prepare(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray, int | None]:
        """``x``, ``u`` as float arrays and the batch size (None for a single point)."""
        n, m = len(self.state_names), len(self.input_names)
        try:
            x = np.asarray(x, dtype=float)
            u = np.asarray(() if u is None and m == 0 else u, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"model {self.model_name!r}: x and u must be numeric: {exc}") from None
        if x.ndim not in (1, 2) or x.shape[-1] != n:
            raise ShapeError(
                f"model {self.model_name!r}: x must have shape ({n},) or (N, {n}) for the states "
                f"{list(self.state_names)}, got {x.shape}"
            )
        if u.ndim not in (1, 2) or u.shape[-1] != m:
            raise ShapeError(
                f"model {self.model_name!r}: u must have shape ({m},) or (N, {m}) for the inputs "
                f"{list(self.input_names)}, got {u.shape}"
            )
        if x.ndim == 1:
            return x, u, None if u.ndim == 1 else u.shape[0]
        if u.ndim == 2 and u.shape[0] != x.shape[0]:
            raise ShapeError(
                f"model {self.model_name!r}: a batch of {x.shape[0]} states needs one input "
                f"(shape ({m},)) or {x.shape[0]} inputs (shape ({x.shape[0]}, {m})), "
                f"got {u.shape}"
            )
        return x, u, x.shape[0]

    def _check(self, x: np.ndarray, u: np.ndarray, size: int | None) -> None:
        if not self._singularities:
            return
        if size is None:
            # Plain floats: NumPy's abs and comparisons on a handful of scalars cost more
            # than the whole evaluation of f.
            values = self._guard.point_values(0.0, x, u)
            for j, (value, tolerance) in enumerate(zip(values, self._tolerances.tolist())):
                if abs(value) < tolerance:
                    self._raise(j, x, u, np.zeros(0, dtype=int), None)
            return
        batch = self._guard.batch(0.0, x, u, size)
        hit = np.abs(batch) < self._tolerances
        if hit.any():
            j = int(np.argmax(hit.any(axis=0)))
            self._raise(j, x, u, np.flatnonzero(hit[:, j]), size)

    def _raise(
        self, j: int, x: np.ndarray, u: np.ndarray, rows: np.ndarray, size: int | None
    ) -> None:
        sing = self._singularities[j]
        first = int(rows[0]) if rows.size else 0
        point = np.concatenate([x if x.ndim == 1 else x[first], u if u.ndim == 1 else u[first]])
        involved = {str(s) for s in sing.expr.free_symbols}
        shown = ", ".join(
            f"{name} = {value:.17g}"
            for name, value in zip(self.state_names + self.input_names, point.tolist())
            if name in involved
        )
        where = f"at {shown}"
        if size is not None:
            listed = ", ".join(map(str, rows[:_ROWS_SHOWN].tolist()))
            more = f" and {rows.size - _ROWS_SHOWN} more" if rows.size > _ROWS_SHOWN else ""
            where = f"in batch rows {listed}{more} of {size}; row {first}: {shown}"
        error = sing.error(f"{sing.description} (|{sing.expr}| < {sing.tolerance:g} {where})")
        error.rows = tuple(rows.tolist())  # type: ignore[attr-defined]
        raise error


def numpy_rhs(
    model: Model,
    params: Mapping[str, Any] | BoundParams | None = None,
    *,
    check_singularities: bool = True,
) -> NumpyRHS:
    """A model's ``f(t, x, u)`` and Jacobians as fast, batched NumPy functions.

    Parameters
    ----------
    model : Model
    params : mapping of str to float, or BoundParams, optional
        Overrides of the default parameter values, checked here (:meth:`symdyn.Model.bind`),
        or values the model bound already.
    check_singularities : bool
        Check the model's declared singularities on every call (a few microseconds for one
        point); with False, call :meth:`NumpyRHS.check` yourself where it matters.

    Returns
    -------
    NumpyRHS

    Raises
    ------
    ParameterError
        Bad parameter values.

    Examples
    --------
    >>> from symdyn import load_model
    >>> quad = load_model("quadrotor")
    >>> rhs = numpy_rhs(quad)
    >>> x0, u0 = quad.operating_point_values("hover")
    >>> float(abs(rhs(0.0, x0, u0)).max())
    0.0
    >>> rhs.jacobian_x(0.0, x0, u0).shape
    (12, 12)
    """
    values = model.param_values(params)
    return NumpyRHS(
        model_name=model.name,
        state_names=model.state_names,
        input_names=model.input_names,
        params=MappingProxyType(values),
        check_singularities=check_singularities,
        _lowered=lower(model),
        _values=tuple(values[name] for name in model.param_names),
        _singularities=model.singularities,
    )


@dataclass(frozen=True, eq=False)
class ParametricRHS:
    """A model's ``f(t, x, u, p)`` for batches whose rows have parameters of their own.

    Made by :func:`parametric_rhs`; the NumPy path of Monte-Carlo campaigns, where every
    trajectory has its own dispersed parameters. :meth:`soa` works on the structure-of-arrays
    layout (one contiguous row per component, ``(n, N)``), which keeps every NumPy operation
    contiguous whatever ``N`` is, so a trajectory's bits do not depend on the batch it is in;
    calling the object takes the usual one-row-per-trajectory layout ``(N, n)``.

    Parameters are not checked here (see :func:`symdyn.model.constraints.check_param_rows`), nor
    singularities: non-finite values propagate.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import load_model
    >>> f = parametric_rhs(load_model("double_integrator"))
    >>> f(0.0, np.zeros((2, 2)), [[4.0], [4.0]], [[1.0], [2.0]]).tolist()   # m = 1, then 2
    [[0.0, 4.0], [0.0, 2.0]]
    """

    model_name: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    param_names: tuple[str, ...]
    _entries: _Entries = field(repr=False)

    def soa(self, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``f`` on structure-of-arrays operands: ``x`` (n, N), ``u`` (m, N), ``p`` (np, N).

        Returns a new (n, N) array; no shapes are checked (the hot path).
        """
        size = x.shape[1]
        out = np.empty((self._entries.constant.size, size))
        out[...] = self._entries.constant[:, None]
        for k, value in zip(self._entries.varying, self._entries.batched(t, *x, *u, *p)):
            out[k] = value
        return out

    def __call__(self, t: float, x: Any, u: Any, p: Any) -> np.ndarray:
        """``f(t, x, u, p)`` for ``x`` (N, n), ``u`` (N, m) or (m,), ``p`` (N, np) or (np,).

        Raises
        ------
        ShapeError
        """
        x = np.asarray(x, dtype=float)
        n, m, n_p = len(self.state_names), len(self.input_names), len(self.param_names)
        if x.ndim != 2 or x.shape[1] != n:
            raise ShapeError(
                f"model {self.model_name!r}: x must have shape (N, {n}), got {x.shape}"
            )
        N = x.shape[0]
        columns = []
        for name, value, width in (("u", u, m), ("p", p, n_p)):
            arr = np.asarray(() if value is None else value, dtype=float)
            if arr.shape == (width,):
                arr = np.broadcast_to(arr, (N, width))
            if arr.shape != (N, width):
                raise ShapeError(
                    f"model {self.model_name!r}: {name} must have shape ({width},) or "
                    f"({N}, {width}), got {arr.shape}"
                )
            columns.append(np.ascontiguousarray(arr.T))
        return self.soa(t, np.ascontiguousarray(x.T), *columns).T


def parametric_rhs(model: Model) -> ParametricRHS:
    """A model's ``f(t, x, u, p)`` as batched NumPy code with the parameters as arguments.

    Parameters
    ----------
    model : Model

    Returns
    -------
    ParametricRHS
    """
    return ParametricRHS(
        model_name=model.name,
        state_names=model.state_names,
        input_names=model.input_names,
        param_names=model.param_names,
        _entries=_Entries.build(lower(model), lower(model).f, None),
    )
