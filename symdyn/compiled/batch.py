"""The batch kernel from NumPy: N trajectories of a model at once, compiled C, RK4.

:meth:`BatchKernel.build` renders the ``batch-c`` target (:mod:`symdyn.codegen.targets.batch_c`)
for a model, compiles it (the fast, vectorised and threaded build, or the strict scalar
reference) and loads it with :mod:`ctypes`; :meth:`BatchKernel.run` checks the arguments,
converts them once from the user's layout (one row per trajectory, ``(N, n)``) to the kernel's
structure of arrays and back, and returns a :class:`BatchResult` holding only what was asked
for: the final states always, every k-th state and the running extremes on request.

Conventions (those of :func:`symdyn.simulate` with ``method="rk4"``):

- the grid is ``t_k = k dt``, ``k = 0 .. n_steps``; RK4 evaluates ``f`` at ``t_k``,
  ``t_k + dt/2`` and ``t_k + dt``;
- ``u_table[k]`` is held over step ``k``, at all four stages (a sampled-data zero-order hold:
  exactly RK4 of the system whose input is constant over each step). ``simulate`` with a
  :class:`~symdyn.simulation.inputs.Sampled` law on the grid differs at the last stage, which it
  gives
  the next sample (``t_k + dt`` is the next sample time);
- ``feedback`` is evaluated on the state of every stage (the continuous closed loop, as
  ``simulate`` with :class:`~symdyn.simulation.inputs.LinearFeedback`);
- inputs are clipped to the model's bounds unless ``bounds=False``;
- a trajectory whose state becomes NaN or infinite is flagged in ``diverged`` and frozen at
  NaN (final state, later samples, extremes); the others are unaffected. The model's declared
  singularities (gimbal lock) are not checked: only non-finite states.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from ..checks import count, time_step
from ..codegen.generate import render_files
from ..codegen.targets import batch_c
from ..errors import (
    BatchError,
    InputSpecError,
    ModelError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    TimeStepError,
)
from ..model.constraints import check_param_rows
from ..model.model import Model
from ..simulation.inputs import LinearFeedback
from .compile import compile_shared, find_compiler

__all__ = ["BatchError", "BatchKernel", "BatchResult"]

# The kernel's input modes (SYMDYN_BATCH_INPUT_* in the generated header).
_ZERO, _TABLE, _FEEDBACK, _SHARED = 0, 1, 2, 4

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_ARGTYPES = [
    ctypes.c_int64, ctypes.c_int64, ctypes.c_double,  # N, n_steps, dt
    _DOUBLE_P, _DOUBLE_P,  # x, p
    ctypes.c_int, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,  # u_mode, u_table, u0, K, x_ref
    _DOUBLE_P, _DOUBLE_P,  # u_lower, u_upper
    ctypes.c_int64, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,  # out_stride, samples, x_min, x_max
    ctypes.POINTER(ctypes.c_uint8), ctypes.c_int,  # flags, n_threads
]  # fmt: skip


@dataclass(frozen=True, eq=False)
class BatchResult:
    """What a run of the batch kernel returns; only what was asked for is not None.

    Attributes
    ----------
    final : ndarray, shape (N, n)
        The states at ``t = n_steps dt``; NaN rows for diverged trajectories.
    diverged : ndarray of bool, shape (N,)
        Which trajectories became non-finite (and were frozen at NaN).
    samples : ndarray, shape (S, N, n), or None
        The states at steps ``0, every, 2 every, ...`` (``S = n_steps // every + 1``).
    sample_times : ndarray, shape (S,), or None
        Their times, ``k dt``.
    x_min, x_max : ndarray, shape (N, n), or None
        Each state's extremes over steps ``0 .. n_steps``; NaN rows for diverged trajectories.
    wall_time : float
        Seconds in the kernel (conversions excluded).
    """

    final: np.ndarray
    diverged: np.ndarray
    samples: np.ndarray | None
    sample_times: np.ndarray | None
    x_min: np.ndarray | None
    x_max: np.ndarray | None
    wall_time: float


def _pointer(array: np.ndarray | None) -> Any:
    return None if array is None else array.ctypes.data_as(_DOUBLE_P)


def _finite_array(value: Any, what: str, shapes: Sequence[tuple[int, ...]]) -> np.ndarray:
    """``value`` as a float array of one of ``shapes``, finite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{what} must be numeric: {exc}") from None
    if arr.shape not in shapes:
        shown = " or ".join(str(s) for s in shapes)
        raise ShapeError(f"{what} must have shape {shown}, got {arr.shape}")
    if not np.isfinite(arr).all():
        where = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise NonFiniteError(f"{what} holds NaN or infinity (first at index {where})")
    return arr


class BatchKernel:
    """A model's batch kernel, compiled and loaded: N trajectories at once, RK4.

    Made by :meth:`build`; :meth:`run` integrates. The fast build (``fast=True``) vectorises
    across trajectories and runs on ``n_threads`` OpenMP threads; the strict build is the
    scalar IEEE reference, on one thread (``n_threads`` is ignored).

    Attributes
    ----------
    model : Model
    fast : bool
    flags : tuple of str
        The compiler flags of the build (after the warning flags).
    library : pathlib.Path
        The shared library.
    source : str
        The generated C.
    defaults : ndarray, shape (np,)
        The parameters of a run given none (the checked values it was built with).

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import load_model
    >>> kernel = BatchKernel.build(load_model("double_integrator"))  # doctest: +SKIP
    >>> result = kernel.run(np.array([[0.0, 1.0], [0.0, 2.0]]), dt=0.1, n_steps=10,
    ...                     u_table=np.zeros((10, 1)))  # doctest: +SKIP
    >>> result.final.round(12).tolist()  # doctest: +SKIP
    [[1.0, 1.0], [2.0, 2.0]]
    """

    def __init__(
        self,
        model: Model,
        library: Path,
        *,
        fast: bool,
        flags: tuple[str, ...],
        source: str,
        defaults: np.ndarray,
        keep: Any = None,
    ) -> None:
        self.model = model
        self.library = Path(library)
        self.fast = fast
        self.flags = flags
        self.source = source
        self.defaults = defaults
        self._keep = keep  # the temporary folder, removed with the kernel
        self._lib = ctypes.CDLL(str(self.library))
        self._check_names()
        self._fn = getattr(self._lib, batch_c.symbol(model))
        self._fn.argtypes = _ARGTYPES
        self._fn.restype = ctypes.c_int

    @classmethod
    def build(
        cls,
        model: Model,
        params: Mapping[str, Any] | None = None,
        fast: bool = True,
        workdir: Path | str | None = None,
        cache: Path | str | None = None,
    ) -> BatchKernel:
        """Render, compile and load the batch kernel of ``model``.

        Parameters
        ----------
        model : Model
        params : mapping of str to float, optional
            Overrides of the default parameters (checked): the parameters of a run given
            none, and the defaults recorded in the generated C.
        fast : bool
            The vectorised, threaded build (:func:`~symdyn.codegen.targets.batch_c.fast_flags`)
            or the strict scalar reference
            (:data:`~symdyn.codegen.targets.batch_c.STRICT_FLAGS`).
        workdir : path, optional
            Where the C and the library are written (kept); default a temporary folder,
            removed with the kernel.
        cache : path, optional
            A folder of compiled kernels shared between processes (e.g. the workers of a
            Monte-Carlo campaign): the library goes to ``cache/<key>/``, ``key`` a hash of the
            generated C, the flags and the compiler, and is loaded from there when it
            exists instead of being compiled again. Excludes ``workdir``.

        Raises
        ------
        CompilerNotFoundError, CompileError
        ParameterError
        """
        values = model.param_values(params)
        files = render_files(model, "batch-c", values)
        flags = batch_c.fast_flags() if fast else batch_c.STRICT_FLAGS
        source_name, _ = batch_c.file_names(model)
        source = next(f.text for f in files if f.name == source_name)
        defaults = np.array(list(values.values()), dtype=float)
        if cache is not None:
            if workdir is not None:
                raise BatchError("give workdir or cache, not both")
            library = _cached_library(Path(cache), files, source_name, flags, fast)
            return cls(model, library, fast=fast, flags=tuple(flags), source=source,
                       defaults=defaults)  # fmt: skip
        keep = None
        if workdir is None:
            keep = tempfile.TemporaryDirectory(prefix="symdyn-batch-")
            folder = Path(keep.name)
        else:
            folder = Path(workdir)
            folder.mkdir(parents=True, exist_ok=True)
        library = _compile(folder, files, source_name, flags, fast)
        return cls(model, library, fast=fast, flags=tuple(flags), source=source,
                   defaults=defaults, keep=keep)  # fmt: skip

    def _check_names(self) -> None:
        model = self.model
        for kind, names in (("state", model.state_names), ("input", model.input_names),
                            ("param", model.param_names)):  # fmt: skip
            table = (ctypes.c_char_p * (len(names) + 1)).in_dll(
                self._lib, f"{batch_c.prefix(model)}_batch_{kind}_names"
            )
            found: list[str] = []
            for entry in table:  # read up to the library's NULL, never past it
                if entry is None:
                    break
                found.append(entry.decode())
            if tuple(found) != names:
                raise ModelError(
                    f"{self.library.name} was generated for other {kind}s ({found}) than "
                    f"model {model.name!r} has ({list(names)}); regenerate it"
                )

    # ------------------------------------------------------------------ arguments
    def _params(self, params: Any, N: int) -> np.ndarray:
        """The parameters as the kernel's (np, N) array, checked like the model's."""
        model, n_p = self.model, len(self.model.params)
        P = np.empty((n_p, N))
        P[...] = self.defaults[:, None]
        if isinstance(params, Mapping):
            unknown = [k for k in params if k not in model.param_names]
            if unknown:
                raise ParameterError(
                    f"model {model.name!r} has no parameter {', '.join(map(repr, unknown))}; "
                    f"parameters are {', '.join(model.param_names) or 'none'}"
                )
            for name, value in params.items():
                column = np.asarray(value, dtype=float)
                if column.shape not in ((), (N,)):
                    raise ShapeError(
                        f"parameter {name!r} must be a number or have shape ({N},), "
                        f"got {column.shape}"
                    )
                P[model.param_names.index(name)] = column
        elif params is not None:
            try:
                arr = np.asarray(params, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ShapeError(f"params must be numeric: {exc}") from None
            if arr.shape not in ((N, n_p), (n_p,)):
                raise ShapeError(
                    f"params must have shape ({N}, {n_p}) (one row per trajectory, columns "
                    f"{list(model.param_names)}) or ({n_p},), got {arr.shape}"
                )
            P = np.array(arr.T) if arr.ndim == 2 else np.repeat(arr[:, None], N, axis=1)
        bad = ~np.isfinite(P)
        if bad.any():
            j, i = np.argwhere(bad)[0]
            raise ParameterError(
                f"parameter {model.param_names[j]!r} of trajectory {i} must be finite, "
                f"got {P[j, i]!r}"
            )
        check_param_rows(model, P)
        return np.ascontiguousarray(P)

    def _inputs(
        self, N: int, n_steps: int, u_table: Any, feedback: Any
    ) -> tuple[int, dict[str, np.ndarray | None]]:
        n, m = self.model.n_states, self.model.n_inputs
        arrays: dict[str, np.ndarray | None] = dict.fromkeys(("u_table", "u0", "K", "x_ref"))
        if u_table is not None and feedback is not None:
            raise InputSpecError("give u_table or feedback, not both")
        if u_table is not None:
            table = _finite_array(u_table, "u_table", [(n_steps, m), (N, n_steps, m)])
            if table.ndim == 2:
                arrays["u_table"] = np.ascontiguousarray(table.T)
                return _TABLE | _SHARED, arrays
            arrays["u_table"] = np.ascontiguousarray(table.transpose(2, 1, 0))
            return _TABLE, arrays
        if feedback is None:
            return _ZERO, arrays
        if isinstance(feedback, LinearFeedback):
            feedback = (feedback.u0, feedback.K, feedback.x0)
        if not isinstance(feedback, Sequence) or len(feedback) != 3:
            raise InputSpecError(
                f"feedback must be a LinearFeedback or a tuple (u0, K, x0ref), not {feedback!r}"
            )
        u0 = _finite_array(feedback[0], "feedback u0", [(m,), (N, m)])
        K = _finite_array(feedback[1], "feedback K", [(m, n), (N, m, n)])
        x_ref = _finite_array(feedback[2], "feedback x0ref", [(n,), (N, n)])
        if u0.ndim == 1 and K.ndim == 2 and x_ref.ndim == 1:
            arrays.update(u0=u0, K=np.ascontiguousarray(K), x_ref=x_ref)
            return _FEEDBACK | _SHARED, arrays
        u0 = np.broadcast_to(u0, (N, m))
        K = np.broadcast_to(K, (N, m, n)).reshape(N, m * n)
        x_ref = np.broadcast_to(x_ref, (N, n))
        arrays.update(u0=np.ascontiguousarray(u0.T), K=np.ascontiguousarray(K.T),
                      x_ref=np.ascontiguousarray(x_ref.T))  # fmt: skip
        return _FEEDBACK, arrays

    def _bounds(self, bounds: Any, P: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        model, m = self.model, self.model.n_inputs
        if bounds is False or bounds is None or m == 0:
            return None, None
        if bounds is True:
            depends = sorted({str(s) for i in model.inputs for b in (i.lower, i.upper)
                              if b is not None for s in sp.sympify(b).free_symbols})  # fmt: skip
            rows = [model.param_names.index(name) for name in depends]
            varying = [model.param_names[j] for j in rows if np.ptp(P[j]) != 0.0]
            if varying:
                raise ModelError(
                    f"the input bounds of model {model.name!r} depend on {', '.join(varying)}, "
                    "which vary across the batch; give bounds=(lower, upper) or bounds=False"
                )
            first = {model.param_names[j]: float(P[j, 0]) for j in rows}
            lower, upper = model.input_bounds({**dict(zip(model.param_names, self.defaults)),
                                               **first})  # fmt: skip
            return np.ascontiguousarray(lower), np.ascontiguousarray(upper)
        if not isinstance(bounds, Sequence) or len(bounds) != 2:
            raise InputSpecError(f"bounds must be True, False or (lower, upper), not {bounds!r}")
        lower, upper = (np.asarray(b, dtype=float).reshape(-1) for b in bounds)
        if lower.shape != (m,) or upper.shape != (m,):
            raise ShapeError(
                f"bounds must have shape ({m},) each, got {lower.shape}, {upper.shape}"
            )
        if np.isnan(lower).any() or np.isnan(upper).any() or (lower > upper).any():
            raise ModelError(f"bounds must satisfy lower <= upper, got {lower} and {upper}")
        return np.ascontiguousarray(lower), np.ascontiguousarray(upper)

    # ------------------------------------------------------------------ run
    def run(
        self,
        x0: Any,
        params: Any = None,
        *,
        dt: float,
        n_steps: int,
        u_table: Any = None,
        feedback: Any = None,
        bounds: bool | tuple[Any, Any] = True,
        every: int | None = None,
        reduce: bool = False,
        n_threads: int = 2,
        views: bool = False,
    ) -> BatchResult:
        """Advance N trajectories ``n_steps`` steps of RK4 with step ``dt``.

        Parameters
        ----------
        x0 : array_like, shape (N, n)
            The initial states, one row per trajectory.
        params : None, array_like (N, np) or (np,), or mapping of name to number or (N,)
            The parameters of every trajectory (columns in the model's order); None: the
            kernel's defaults; a mapping overrides some of them.
        dt : float
            The step, > 0.
        n_steps : int
            >= 1.
        u_table : array_like, shape (n_steps, m) or (N, n_steps, m), optional
            Inputs held over each step, shared or per trajectory.
        feedback : LinearFeedback or tuple (u0, K, x0ref), optional
            ``u = u0 - K (x - x0ref)`` at every stage; shapes (m,), (m, n), (n,) shared, or
            (N, m), (N, m, n), (N, n) per trajectory. Without ``u_table`` and ``feedback``
            the inputs are zero.
        bounds : True, False or (lower, upper)
            Clip the inputs to the model's bounds, not at all, or to these (shape (m,) each,
            +-inf where unbounded).
        every : int, optional
            Also return the states every ``every`` steps.
        reduce : bool
            Also return each state's running minimum and maximum.
        n_threads : int
            OpenMP threads of the fast build.
        views : bool
            Return ``final`` and ``samples`` as transposed views of the kernel's
            structure-of-arrays output (same shapes and values, not C-contiguous) instead of
            row-major copies: saves a copy of every sample where the caller reads columns.

        Returns
        -------
        BatchResult

        Raises
        ------
        ShapeError, NonFiniteError
            Arrays of the wrong shape, or holding NaN or infinity.
        ParameterError
            Unknown, non-finite or unphysical parameters (the model's constraints, per row).
        TimeStepError
            ``dt``, ``n_steps`` or ``every`` not valid.
        InputSpecError
            Both ``u_table`` and ``feedback``, or an input of another kind.
        """
        model = self.model
        n = model.n_states
        dt = time_step(dt)
        n_steps = count(n_steps, "n_steps", error=TimeStepError)
        stride = None if every is None else count(every, "every", error=TimeStepError)
        n_threads = count(n_threads, "n_threads", error=BatchError)
        try:
            x = np.asarray(x0, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"x0 must be numeric: {exc}") from None
        if x.ndim != 2 or x.shape[1] != n or x.shape[0] < 1:
            raise ShapeError(
                f"x0 must have shape (N, {n}) (one row per trajectory, columns "
                f"{list(model.state_names)}), got {x.shape}"
            )
        N = x.shape[0]
        x = _finite_array(x, "x0", [(N, n)])
        P = self._params(params, N)
        mode, inputs = self._inputs(N, n_steps, u_table, feedback)
        lower, upper = self._bounds(bounds, P)

        # always a copy: the kernel writes the final states into X, and x.T of a single row is
        # already contiguous (ascontiguousarray would hand the caller's x0 to the kernel)
        X = np.array(x.T, order="C")
        flags = np.zeros(N, dtype=np.uint8)
        samples = None if stride is None else np.empty((n, n_steps // stride + 1, N))
        x_min = np.empty((n, N)) if reduce else None
        x_max = np.empty((n, N)) if reduce else None
        start = time.perf_counter()
        status = self._fn(
            N, n_steps, dt, _pointer(X), _pointer(P),
            mode, _pointer(inputs["u_table"]), _pointer(inputs["u0"]), _pointer(inputs["K"]),
            _pointer(inputs["x_ref"]), _pointer(lower), _pointer(upper),
            stride or 0, _pointer(samples), _pointer(x_min), _pointer(x_max),
            flags.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)), int(n_threads),
        )  # fmt: skip
        wall = time.perf_counter() - start
        if status != 0:
            raise BatchError(f"the batch kernel refused its arguments (status {status})")
        return BatchResult(
            final=X.T if views else X.T.copy(),
            diverged=flags.astype(bool),
            samples=None
            if samples is None
            else samples.transpose(1, 2, 0)
            if views
            else samples.transpose(1, 2, 0).copy(),
            sample_times=None if stride is None else np.arange(n_steps // stride + 1) * stride * dt,
            x_min=None if x_min is None else x_min.T.copy(),
            x_max=None if x_max is None else x_max.T.copy(),
            wall_time=wall,
        )


def _compile(
    folder: Path, files: Sequence[Any], source_name: str, flags: Sequence[str], fast: bool
) -> Path:
    """Write the rendered files into ``folder`` and compile the library there."""
    for f in files:
        (folder / f.name).write_text(f.text, encoding="utf-8")
    library = folder / f"{Path(source_name).stem}_{'fast' if fast else 'strict'}.so"
    compile_shared([folder / source_name], library, flags=list(flags), libraries=("m",),
                   include=(folder,))  # fmt: skip
    return library


def _cached_library(
    cache: Path, files: Sequence[Any], source_name: str, flags: Sequence[str], fast: bool
) -> Path:
    """The library of these files and flags in ``cache``, compiled first if it is not there.

    Compiled in a private folder and renamed into place, so that processes building the same
    kernel at once never load a half-written library (the first rename wins).
    """
    compiler = find_compiler()
    stamp = os.stat(compiler).st_mtime_ns if os.path.exists(compiler) else 0
    digest = hashlib.sha256()
    for part in (*(f.name + "\0" + f.text for f in files), *flags, compiler, str(stamp)):
        digest.update(part.encode() + b"\0")
    folder = cache / digest.hexdigest()[:24]
    library = folder / f"{Path(source_name).stem}_{'fast' if fast else 'strict'}.so"
    if library.is_file():
        return library
    cache.mkdir(parents=True, exist_ok=True)
    private = Path(tempfile.mkdtemp(prefix=".build-", dir=cache))
    try:
        _compile(private, files, source_name, flags, fast)
        try:
            os.replace(private, folder)
        except OSError:  # another process got there first: use its library
            if not library.is_file():
                raise
    finally:
        if private.exists():
            shutil.rmtree(private, ignore_errors=True)
    return library
