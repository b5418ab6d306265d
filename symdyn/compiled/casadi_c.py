"""The ``c`` target compiled and loaded back into Python: :class:`CompiledModel`.

:meth:`CompiledModel.build` renders the target (:func:`symdyn.codegen.render_files`), writes
the files to a folder, compiles them with :func:`symdyn.compiled.compile_shared` (the strict
flags, warnings as errors) and loads every function with ``casadi.external``: no ctypes.
:meth:`CompiledModel.load` loads a library built before.

``f``, ``jacobians`` and ``rk4_step`` are the hot path of a simulation loop: they use CasADi's
low-overhead buffer API (``Function.buffer()``): the input and output arrays are allocated
once and bound to the function, and a call copies the arguments in, runs the compiled code
and copies the result out, without building CasADi ``DM`` objects. The other functions take
CasADi's ordinary call. A CompiledModel is therefore not safe to share between threads.

The compiled code itself does not detect the model's singularities (gimbal lock gives huge
rates), so every method guards the call in Python with the model's one set of checks, in the
words of :meth:`symdyn.Model.evaluate`: ``t``, ``x`` and ``u`` must be finite
(:class:`~symdyn.errors.NonFiniteError`; a parameter vector too, :class:`ParameterError`), the
point must not lie at a declared singularity (``Model.check_singularities``:
:class:`~symdyn.errors.GimbalLockError`), an input outside the model's bounds is used as given
with an :class:`~symdyn.model.bounds.InputBoundsWarning` (the rule of
:mod:`symdyn.model.bounds`), and a non-finite result is a :class:`NonFiniteError` naming the
point. :meth:`CompiledModel.trajectory` checks the guards at ``x0`` and at every step it
returns (:mod:`symdyn.model.path_guards`) and refuses a non-finite state with a
:class:`~symdyn.errors.DivergenceError` naming the step, as ``simulate`` does.
"""

from __future__ import annotations

import math
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import time_step
from ..codegen.generate import render_files
from ..codegen.header import model_hash
from ..errors import DivergenceError, MissingFunctionError, ModelError, ParameterError, ShapeError
from ..files import inside
from ..linear.discretize import Discretization
from ..model.bounds import bound_values, warn_outside_bounds
from ..model.lowering import lower
from ..model.model import Model
from ..model.params import BoundParams, _real_number
from ..model.path_guards import check_path_singularities
from ..model.point_guards import check_finite, jacobian_labels, model_point_text, rate_labels
from ..model.vectors import as_vector
from ..simulation.integrators import get_stepper
from ..simulation.step_check import GROWTH_LIMIT, check_step, first_growth
from .batch_args import finite_array
from .compile import STRICT_FLAGS, compile_shared, find_compiler

__all__ = ["CompiledModel", "MissingFunctionError"]

#: The generated ``trajectory``'s method (for its stability limit).
_RK4 = get_stepper("rk4")

#: The functions of the ``c`` target, as ``<model>_<name>``; ``zoh`` may be absent.
FUNCTIONS: tuple[str, ...] = ("f", "jac", "rk4_step", "trajectory", "zoh")

ParamsLike = Mapping[str, float] | BoundParams | Sequence[float] | np.ndarray | None


class _Buffered:
    """A CasADi Function bound to preallocated NumPy arrays through ``Function.buffer()``."""

    def __init__(self, function: Any) -> None:
        self.name = function.name()
        self.inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self.outputs = [np.zeros(function.nnz_out(j)) for j in range(function.n_out())]
        self.buffer, self.trigger = function.buffer()
        # The buffer keeps raw pointers into these arrays: they live as long as self does
        # and are only ever written in place.
        for i, array in enumerate(self.inputs):
            self.buffer.set_arg(i, array.data)  # a memoryview of the array
        for j, array in enumerate(self.outputs):
            self.buffer.set_res(j, array.data)

    def __call__(self, t: float, *args: np.ndarray | float) -> list[np.ndarray]:
        """Evaluate at ``(t, *args)`` (checked by the caller); returns :attr:`outputs`.

        The outputs are overwritten by the next call: copy what is kept. The return code
        is not read (``buffer.ret()`` costs more than the whole evaluation): the functions
        called here are SX functions, whose generated code always returns 0.
        """
        self.inputs[0][0] = t
        for array, value in zip(self.inputs[1:], args):
            array[:] = value
        self.trigger()
        return self.outputs


class CompiledModel:
    """A model's ``c`` target, compiled and loaded with ``casadi.external``.

    Made by :meth:`build` (render, compile, load) or :meth:`load` (a library built before).
    Every method takes and returns NumPy arrays; ``p`` is ``None`` (the default parameter
    values), a mapping of overrides (checked like :meth:`symdyn.Model.bind`), a
    :class:`~symdyn.model.params.BoundParams` of the model (checked already) or a
    vector in declaration order (not checked: the fast path of a Monte-Carlo loop).

    Attributes
    ----------
    model : Model
    library : Path
        The shared library.
    default_p : ndarray, shape (n_p,)
        The parameter vector used when ``p`` is None.
    n_steps : int
        The steps of :meth:`trajectory`, fixed when the code was generated.
    has_zoh : bool
        Whether the library has ``<model>_zoh`` (see :meth:`zoh`).
    functions : dict of str to casadi.Function
        The loaded functions by short name (``"f"``, ``"jac"``, ...).

    Examples
    --------
    >>> from symdyn import load_model
    >>> compiled = CompiledModel.build(load_model("double_integrator"))  # doctest: +SKIP
    >>> compiled.f(0.0, [0.0, 1.0], [4.0], {"m": 2.0}).tolist()          # doctest: +SKIP
    [1.0, 2.0]
    """

    def __init__(
        self, model: Model, library: Path, functions: Mapping[str, Any], default_p: np.ndarray
    ) -> None:
        self.model = model
        self.library = library
        self.functions = dict(functions)
        self.default_p = default_p
        self.default_p.setflags(write=False)
        self.n_steps = int(self.functions["trajectory"].size_in(1)[1])
        self.has_zoh = "zoh" in self.functions
        self._f = _Buffered(self.functions["f"])
        self._jac = _Buffered(self.functions["jac"])
        self._rk4_step = _Buffered(self.functions["rk4_step"])
        self._folder: tempfile.TemporaryDirectory[str] | None = None  # removed with self
        # the model's singularity guards, the lowering's, as Python math (a quick screen)
        lowered = lower(model)
        self._guards = (
            lowered.function(lowered.guards, "math", "xup") if model.singularities else None
        )
        self._tolerances = [s.tolerance for s in model.singularities]
        self._bounds = tuple(a.tolist() for a in bound_values(model, default_p))

    # ------------------------------------------------------------------ making one
    @classmethod
    def build(
        cls,
        model: Model,
        workdir: str | Path | None = None,
        params: Mapping[str, Any] | BoundParams | None = None,
    ) -> CompiledModel:
        """Render the ``c`` target for ``model``, compile it and load it.

        Parameters
        ----------
        model : Model
        workdir : path, optional
            Where the sources and the library are written (created if missing); by default
            a temporary folder, removed when the CompiledModel is garbage-collected.
        params : mapping of str to float, or BoundParams, optional
            Overrides of the default parameter values; they become the generated default
            ``p`` (checked once, :meth:`symdyn.Model.bind`).

        Raises
        ------
        CompilerNotFoundError
            No C compiler (checked first, before any work).
        CompileError
            The compiler rejected the code (warnings are errors).
        """
        find_compiler()
        bound = model.bind(params)
        values = dict(bound.values)
        files = render_files(model, "c", bound)
        folder = None
        if workdir is None:
            folder = tempfile.TemporaryDirectory(prefix=f"symdyn-c-{model.name}-")
            out = Path(folder.name)
        else:
            out = Path(workdir)
            out.mkdir(parents=True, exist_ok=True)
        for file in files:
            inside(out, file.name).write_text(file.text, encoding="utf-8")
        # The hash in the name: a rebuilt library never meets an old one in dlopen's cache.
        suffix = ".dylib" if sys.platform == "darwin" else ".so"
        library = inside(out, f"{model.name}-{model_hash(model, 'c', values)}{suffix}")
        sources = [out / file.name for file in files if file.name.endswith(".c")]
        compile_shared(sources, library, flags=STRICT_FLAGS)
        compiled = cls.load(library, model, params=bound)
        compiled._folder = folder
        return compiled

    @classmethod
    def load(
        cls,
        so_path: str | Path,
        model: Model,
        *,
        params: Mapping[str, Any] | BoundParams | None = None,
    ) -> CompiledModel:
        """Load a library built from ``model`` (by :meth:`build` or by hand from the files).

        ``params`` (overrides, checked) set :attr:`default_p`; the defaults of ``model``
        otherwise.

        Raises
        ------
        ModelError
            If the library's functions do not have the model's sizes.
        RuntimeError
            CasADi's, if the library cannot be opened or lacks a function other than ``zoh``.
        """
        import casadi as ca

        library = Path(so_path).resolve()
        functions: dict[str, Any] = {}
        for short in FUNCTIONS:
            try:
                functions[short] = ca.external(f"{model.name}_{short}", str(library))
            except RuntimeError as exc:
                if short != "zoh" or "Could not find any function" not in str(exc):
                    raise
        default_p = model.bind(params).array.copy()
        cls._check_sizes(model, library, functions)
        return cls(model, library, functions, default_p)

    @staticmethod
    def _check_sizes(model: Model, library: Path, functions: Mapping[str, Any]) -> None:
        n, m, n_p = model.n_states, model.n_inputs, len(model.params)
        f = functions["f"]
        expected = [(1, 1), (n, 1), (m, 1), (n_p, 1)]
        found = [tuple(f.size_in(i)) for i in range(f.n_in())]
        if found != expected or tuple(f.size_out(0)) != (n, 1):
            raise ModelError(
                f"{library.name} does not match model {model.name!r}: {f.name()} takes inputs "
                f"of sizes {found}, the model's (t, x, u, p) have {expected}"
            )

    # ------------------------------------------------------------------ arguments
    def _vector(self, value: Any, size: int, what: str) -> np.ndarray:
        array = np.asarray(() if value is None else value, dtype=float)
        if array.shape != (size,):
            if array.size == size and array.ndim <= 1:  # a bare number for a 1-vector
                return array.reshape(size)
            raise ShapeError(
                f"model {self.model.name!r}: {what} must have shape ({size},), got {array.shape}"
            )
        return array

    def _p(self, p: ParamsLike) -> np.ndarray:
        if p is None:
            return self.default_p
        if isinstance(p, Mapping | BoundParams):
            return self.model.bind(p).array
        array = self._vector(p, len(self.model.params), "p")
        if not np.isfinite(array).all():  # the words of Model.bind
            j = int(np.flatnonzero(~np.isfinite(array))[0])
            raise ParameterError(
                f"parameter {self.model.param_names[j]!r} must be finite, got {array[j]!r}"
            )
        return array

    def _txu(self, t: float, x: Any, u: Any) -> tuple[float, np.ndarray, np.ndarray]:
        if type(t) is not float and np.ndim(t) != 0:  # np.ndim alone costs more than f
            raise ShapeError(f"model {self.model.name!r}: t must be a scalar, got {t!r}")
        if not math.isfinite(t):
            _real_number(t, "t", ShapeError)  # NaN or infinity: NonFiniteError, its words
        x = self._vector(x, self.model.n_states, "x")
        return float(t), x, self._vector(u, self.model.n_inputs, "u")

    def _point(self, where: str, t: float, x: Any, u: Any, p: ParamsLike) -> tuple[Any, ...]:
        """The checked ``(t, x, u, p)`` of a single evaluation (see the module docstring).

        Plain floats throughout: NumPy calls on a dozen numbers cost more than ``f`` itself.
        """
        t, x, u = self._txu(t, x, u)
        pv = self._p(p)
        xl, ul = x.tolist(), u.tolist()
        if not math.isfinite(sum(xl) + sum(ul)):  # an overflowing sum is refused by nobody
            as_vector(self.model, x, "x")  # NonFiniteError in the words of Model.evaluate
            as_vector(self.model, u, "u")
        if self._guards is not None:
            try:
                values = self._guards(*xl, *ul, *pv.tolist())
                hit = any(abs(g) < tol for g, tol in zip(values, self._tolerances))
            except (ValueError, ZeroDivisionError, OverflowError):
                hit = True  # math refused: the model's own check decides
            if hit:
                self.model.check_singularities(x, u, pv)
        if ul:
            lower, upper = (
                self._bounds
                if pv is self.default_p
                else (a.tolist() for a in bound_values(self.model, pv))
            )
            if any(v < lo or v > hi for v, lo, hi in zip(ul, lower, upper)):
                warn_outside_bounds(self.model, u, pv, f"CompiledModel.{where}", stacklevel=2)
        return t, x, u, pv

    def _finite(self, what: str, t: float, x: np.ndarray, u: np.ndarray, *values: Any) -> None:
        """Refuse a non-finite result at the point, naming the entries (Model.evaluate's words)."""
        if all(math.isfinite(sum(v.ravel().tolist())) for v in values):
            return  # an overflowing sum of finite entries goes on to the exact check below
        labels = {
            "f": [rate_labels(self.model)],
            "A, B": list(jacobian_labels(self.model)),
            "the RK4 step": [rate_labels(self.model, "{}(t + dt)")],
        }[what]
        at = model_point_text(self.model, x, u, t)
        check_finite(
            self.model, what, at, [(v.ravel().tolist(), ls) for v, ls in zip(values, labels)]
        )

    # ------------------------------------------------------------------ the functions
    def f(self, t: float, x: Any, u: Any = None, p: ParamsLike = None) -> np.ndarray:
        """``xdot = f(t, x, u, p)``, shape (n,).

        Examples
        --------
        >>> compiled.f(0.0, [0.0, 1.0], [4.0]).tolist()  # doctest: +SKIP
        [1.0, 4.0]
        """
        t, x, u, pv = self._point("f", t, x, u, p)
        out = self._f(t, x, u, pv)[0].copy()
        self._finite("f", t, x, u, out)
        return out

    def jacobians(
        self, t: float, x: Any, u: Any = None, p: ParamsLike = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``A = df/dx``, shape (n, n), and ``B = df/du``, shape (n, m)."""
        t, x, u, pv = self._point("jacobians", t, x, u, p)
        n, m = self.model.n_states, self.model.n_inputs
        A, B = self._jac(t, x, u, pv)
        A, B = A.reshape(n, n, order="F").copy(), B.reshape(n, m, order="F").copy()
        self._finite("A, B", t, x, u, A, B)
        return A, B

    def rk4_step(
        self, t: float, x: Any, u: Any = None, p: ParamsLike = None, *, dt: float
    ) -> np.ndarray:
        """One classical RK4 step from ``(t, x)`` to ``t + dt``, ``u`` held; shape (n,)."""
        t, x, u, pv = self._point("rk4_step", t, x, u, p)
        out = self._rk4_step(t, x, u, pv, time_step(dt))[0].copy()
        self._finite("the RK4 step", t, x, u, out)
        return out

    def trajectory(
        self, x0: Any, U: Any, p: ParamsLike = None, *, dt: float, allow_unstable: bool = False
    ) -> np.ndarray:
        """:attr:`n_steps` RK4 steps from ``x0`` at ``t = 0``.

        Parameters
        ----------
        x0 : array_like, shape (n,)
        U : array_like, shape (m, n_steps)
            Column ``k`` is held over step ``k``, from ``t = k dt``.
        p : None, mapping or array_like, shape (n_p,)
        dt : float
        allow_unstable : bool
            Run even if ``dt`` is outside RK4's stability region at ``x0`` (``df/dx`` at
            ``(0, x0, U[:, 0])``, :func:`symdyn.simulation.step_check.check_step`); the run is
            then a :class:`~symdyn.errors.DivergenceError` once the states grow past
            :data:`~symdyn.simulation.step_check.GROWTH_LIMIT` times their initial scale.

        Returns
        -------
        ndarray, shape (n, n_steps)
            Column ``k`` is the state at ``t = (k + 1) dt``.

        Raises
        ------
        UnstableStepError
            ``dt`` is unstable at ``x0`` (and not ``allow_unstable``): before any step.
        """
        x0 = as_vector(self.model, x0, "x")
        dt = time_step(dt)
        U = np.asarray(U, dtype=float)
        if U.shape != (self.model.n_inputs, self.n_steps):
            raise ShapeError(
                f"model {self.model.name!r}: U must have shape (m, n_steps) = "
                f"({self.model.n_inputs}, {self.n_steps}), got {U.shape}"
            )
        U = finite_array(U, "U", [U.shape])
        pv = self._p(p)
        where = "CompiledModel.trajectory"
        check_path_singularities(self.model, np.zeros(1), x0[None], U[:, :1].T, pv, where)
        self._warn_table(U, pv, dt)
        n = self.model.n_states
        A = self._jac(0.0, x0, U[:, 0], pv)[0].reshape(n, n, order="F")
        unstable = check_step(_RK4, A, dt, method=f"{where} (RK4)", allow_unstable=allow_unstable,
                              where=lambda _: "at x0")  # fmt: skip
        X = self.functions["trajectory"](x0, U, pv, dt).full()
        # the state at (k + 1) dt with the input held from then (the last one for the end)
        times = np.arange(1, self.n_steps + 1) * dt
        bad = np.flatnonzero(~np.isfinite(X).all(axis=0))
        end = int(bad[0]) if bad.size else self.n_steps
        U_at = np.concatenate([U[:, 1:], U[:, -1:]], axis=1).T
        check_path_singularities(self.model, times[:end], X[:, :end].T, U_at[:end], pv, where)
        if bad.size:
            raise DivergenceError(
                f"{where}: model {self.model.name!r}: the state became non-finite at step "
                f"{end + 1} (t = {times[end]:.9g} s) of RK4 with dt = {dt:g}; reduce dt (RK4 "
                f"is stable for |lambda| dt <= {_RK4.stability_limit:.4g} on the negative real "
                "axis) or check the model there",
                stability_limit=_RK4.stability_limit, step=end + 1, t=float(times[end]),
            )  # fmt: skip
        grown = None if unstable is None else first_growth(times, X.T, x0)
        if grown is not None:  # allowed to be unstable, and it was
            raise DivergenceError(f"{where}: RK4 diverged by t = {grown:.6g} s (the states grew "
                                  f"past {GROWTH_LIMIT:.0e} times their initial scale): {unstable}",
                                  stability_limit=_RK4.stability_limit, t=grown)  # fmt: skip
        return X

    def _warn_table(self, U: np.ndarray, p: np.ndarray, dt: float) -> None:
        """Rule 1 of :mod:`symdyn.model.bounds` for a table of inputs: the first column outside."""
        if not self.model.inputs:
            return
        lower, upper = bound_values(self.model, p)
        outside = ((U < lower[:, None]) | (U > upper[:, None])).any(axis=0)
        if outside.any():
            k = int(np.argmax(outside))
            more = int(outside.sum()) - 1
            others = f" and {more} later steps" if more else ""
            warn_outside_bounds(self.model, U[:, k], p, f"CompiledModel.trajectory: U column {k} "
                                f"(t = {k * dt:.6g} s){others}", stacklevel=2)  # fmt: skip

    def zoh(self, p: ParamsLike = None, *, dt: float) -> Discretization:
        """The zero-order hold at the model's first operating point, as the library has it.

        Returns
        -------
        Discretization
            ``Ad`` (n, n), ``Bd`` (n, m) and, away from an equilibrium, ``offset`` (n,),
            as :func:`symdyn.discretize_linearization` gives them.

        Raises
        ------
        MissingFunctionError
            If the library has no ``<model>_zoh`` (the header says why).
        """
        if not self.has_zoh:
            raise MissingFunctionError(
                f"{self.library.name} has no {self.model.name}_zoh: there was no exact ZOH "
                f"when it was generated (the comment in {self.model.name}.h says why); use "
                "symdyn.discretize_linearization(symdyn.linearize(...), dt)"
            )
        n, m = self.model.n_states, self.model.n_inputs
        Ad, Bd, *offset = (v.full() for v in self.functions["zoh"](self._p(p), float(dt)))
        parts = [Ad, Bd.reshape(n, m), *(o.reshape(n) for o in offset)]
        for array in parts:
            array.setflags(write=False)
        return Discretization(parts[0], parts[1], float(dt), "zoh", None, *parts[2:])

    def __repr__(self) -> str:
        return f"<CompiledModel {self.model.name!r} from {self.library}>"
