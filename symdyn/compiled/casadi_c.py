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

Like CasADi, the compiled code does not detect the model's singularities (gimbal lock gives
huge rates): guard with :meth:`symdyn.Model.check_singularities` where it matters.
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..codegen.generate import render_files
from ..codegen.header import model_hash
from ..errors import MissingFunctionError, ModelError, ShapeError
from ..files import inside
from ..linear.discretize import Discretization
from ..model.model import Model
from ..model.params import BoundParams
from .compile import STRICT_FLAGS, compile_shared, find_compiler

__all__ = ["CompiledModel", "MissingFunctionError"]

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
            self.buffer.set_arg(i, memoryview(array))
        for j, array in enumerate(self.outputs):
            self.buffer.set_res(j, memoryview(array))

    def __call__(self, t: float, *args: np.ndarray) -> list[np.ndarray]:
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
        return self._vector(p, len(self.model.params), "p")

    def _txu(self, t: float, x: Any, u: Any) -> tuple[float, np.ndarray, np.ndarray]:
        if type(t) is not float and np.ndim(t) != 0:  # np.ndim alone costs more than f
            raise ShapeError(f"model {self.model.name!r}: t must be a scalar, got {t!r}")
        x = self._vector(x, self.model.n_states, "x")
        return t, x, self._vector(u, self.model.n_inputs, "u")

    # ------------------------------------------------------------------ the functions
    def f(self, t: float, x: Any, u: Any = None, p: ParamsLike = None) -> np.ndarray:
        """``xdot = f(t, x, u, p)``, shape (n,).

        Examples
        --------
        >>> compiled.f(0.0, [0.0, 1.0], [4.0]).tolist()  # doctest: +SKIP
        [1.0, 4.0]
        """
        t, x, u = self._txu(t, x, u)
        return self._f(t, x, u, self._p(p))[0].copy()

    def jacobians(
        self, t: float, x: Any, u: Any = None, p: ParamsLike = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``A = df/dx``, shape (n, n), and ``B = df/du``, shape (n, m)."""
        t, x, u = self._txu(t, x, u)
        n, m = self.model.n_states, self.model.n_inputs
        A, B = self._jac(t, x, u, self._p(p))
        return A.reshape(n, n, order="F").copy(), B.reshape(n, m, order="F").copy()

    def rk4_step(
        self, t: float, x: Any, u: Any = None, p: ParamsLike = None, *, dt: float
    ) -> np.ndarray:
        """One classical RK4 step from ``(t, x)`` to ``t + dt``, ``u`` held; shape (n,)."""
        t, x, u = self._txu(t, x, u)
        return self._rk4_step(t, x, u, self._p(p), dt)[0].copy()

    def trajectory(self, x0: Any, U: Any, p: ParamsLike = None, *, dt: float) -> np.ndarray:
        """:attr:`n_steps` RK4 steps from ``x0`` at ``t = 0``.

        Parameters
        ----------
        x0 : array_like, shape (n,)
        U : array_like, shape (m, n_steps)
            Column ``k`` is held over step ``k``, from ``t = k dt``.
        p : None, mapping or array_like, shape (n_p,)
        dt : float

        Returns
        -------
        ndarray, shape (n, n_steps)
            Column ``k`` is the state at ``t = (k + 1) dt``.
        """
        x0 = self._vector(x0, self.model.n_states, "x0")
        U = np.asarray(U, dtype=float)
        if U.shape != (self.model.n_inputs, self.n_steps):
            raise ShapeError(
                f"model {self.model.name!r}: U must have shape (m, n_steps) = "
                f"({self.model.n_inputs}, {self.n_steps}), got {U.shape}"
            )
        X = self.functions["trajectory"](x0, U, self._p(p), float(dt))
        return X.full()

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
