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
- inputs are clipped to the model's bounds unless ``bounds=False``, and a trajectory whose
  input was clipped at any stage is flagged in ``clipped`` (clipping is always reported);
- a trajectory whose state becomes NaN or infinite is flagged in ``diverged`` and frozen at
  NaN (final state, later samples, extremes); the others are unaffected;
- a trajectory that reaches one of the model's declared singularities (gimbal lock: the
  lowering's guards, printed into the kernel like ``f``, tested at the initial state and at
  every grid state) is flagged in ``singular`` (not in ``diverged``) and frozen at NaN from
  that grid point on, like a diverged one: a state at gimbal lock has no meaningful
  continuation, and NaN keeps it out of every average. Like every route's, the check is of
  points (here the grid states, not the stages): a trajectory that crosses the singularity
  between two grid points without landing within its tolerance is not flagged.

The arguments' checks and conversions are in :mod:`symdyn.compiled.batch_args`, the compiled
libraries and their cache in :mod:`symdyn.compiled.library_cache`.
"""

from __future__ import annotations

import ctypes
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import count, time_step
from ..codegen.generate import render_files
from ..codegen.targets import batch_c
from ..errors import BatchError, ModelError, TimeStepError
from ..model.model import Model
from ..model.params import BoundParams
from .batch_args import kernel_bounds, kernel_inputs, kernel_params, kernel_states
from .batch_step_check import check_batch_step
from .library_cache import cached_library, compile_library

__all__ = ["BatchError", "BatchKernel", "BatchResult", "EventResult"]

#: The bits of the kernel's flags (SYMDYN_BATCH_DIVERGED, _SINGULAR, _CLIPPED in its header).
DIVERGED, SINGULAR, CLIPPED = 1, 2, 4

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_ARGTYPES = [
    ctypes.c_int64, ctypes.c_int64, ctypes.c_double,  # N, n_steps, dt
    _DOUBLE_P, _DOUBLE_P,  # x, p
    ctypes.c_int, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,  # u_mode, u_table, u0, K, x_ref
    _DOUBLE_P, _DOUBLE_P,  # u_lower, u_upper
    ctypes.c_int64, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,  # out_stride, samples, x_min, x_max
    ctypes.POINTER(ctypes.c_uint8), ctypes.c_int,  # flags, n_threads
]  # fmt: skip
_UINT8_P = ctypes.POINTER(ctypes.c_uint8)
_EVENT_ARGTYPES = [
    *_ARGTYPES[:12],  # N .. u_upper, as the kernel's
    ctypes.c_int, _DOUBLE_P, _UINT8_P,  # event, t_end, status
    _UINT8_P, ctypes.c_int,  # flags, n_threads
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
    singular : ndarray of bool, shape (N,)
        Which trajectories reached a declared singularity of the model (and were frozen at
        NaN from that grid point); never also ``diverged``.
    clipped : ndarray of bool, shape (N,)
        Which trajectories had an input clipped to the bounds at some stage.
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
    singular: np.ndarray
    clipped: np.ndarray


@dataclass(frozen=True, eq=False)
class EventResult:
    """What :meth:`BatchKernel.run_to_event` returns: each trajectory's end.

    Attributes
    ----------
    t_end : ndarray, shape (N,)
        The located crossing (event), the first non-finite grid time (diverged, singular),
        ``n_steps dt`` (no event) or 0.0 (started past the event).
    x_end : ndarray, shape (N, n)
        The state there; NaN rows for diverged and singular trajectories.
    status : ndarray of int8, shape (N,)
        The codes of :data:`symdyn.simulation.driver` (``EVENT`` 0, ``DIVERGED`` 1,
        ``NO_EVENT`` 2, ``STARTED_PAST_EVENT`` 3) and 5 for a declared singularity (the codes
        of :data:`symdyn.montecarlo.propagate.STATUS`).
    clipped : ndarray of bool, shape (N,)
        Which trajectories had an input clipped to the bounds at some stage.
    wall_time : float
        Seconds in the kernel.
    """

    t_end: np.ndarray
    x_end: np.ndarray
    status: np.ndarray
    clipped: np.ndarray
    wall_time: float


def _pointer(array: np.ndarray | None) -> Any:
    return None if array is None else array.ctypes.data_as(_DOUBLE_P)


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
        self._events_fn = None
        if model.events:  # the kernel that stops each trajectory at its event
            self._events_fn = getattr(self._lib, f"{batch_c.symbol(model)}_events")
            self._events_fn.argtypes = _EVENT_ARGTYPES
            self._events_fn.restype = ctypes.c_int

    @classmethod
    def build(
        cls,
        model: Model,
        params: Mapping[str, Any] | BoundParams | None = None,
        fast: bool = True,
        workdir: Path | str | None = None,
        cache: Path | str | None = None,
    ) -> BatchKernel:
        """Render, compile and load the batch kernel of ``model``.

        Parameters
        ----------
        model : Model
        params : mapping of str to float, or BoundParams, optional
            Overrides of the default parameters, checked once (:meth:`symdyn.Model.bind`):
            the parameters of a run given none, and the defaults recorded in the generated C.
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
        bound = model.bind(params)
        files = render_files(model, "batch-c", bound)
        flags = batch_c.fast_flags() if fast else batch_c.STRICT_FLAGS
        source_name, _ = batch_c.file_names(model)
        source = next(f.text for f in files if f.name == source_name)
        defaults = bound.array.copy()
        if cache is not None:
            if workdir is not None:
                raise BatchError("give workdir or cache, not both")
            library = cached_library(Path(cache), files, source_name, flags, fast)
            return cls(model, library, fast=fast, flags=tuple(flags), source=source,
                       defaults=defaults)  # fmt: skip
        keep = None
        if workdir is None:
            keep = tempfile.TemporaryDirectory(prefix="symdyn-batch-")
            folder = Path(keep.name)
        else:
            folder = Path(workdir)
            folder.mkdir(parents=True, exist_ok=True)
        library = compile_library(folder, files, source_name, flags, fast)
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

    # ------------------------------------------------------------------ run
    def _arguments(
        self, x0: Any, params: Any, dt: float, n_steps: int, u_table: Any, feedback: Any,
        bounds: Any, allow_unstable: bool,
    ) -> tuple[np.ndarray, np.ndarray, int, dict[str, Any], Any, Any]:  # fmt: skip
        """The checked arguments in the kernel's layout: X (n, N), P, mode, inputs, bounds."""
        model = self.model
        x = kernel_states(model, x0)
        N = x.shape[0]
        P = kernel_params(model, self.defaults, params, N)
        mode, inputs = kernel_inputs(model, N, n_steps, u_table, feedback)
        lower, upper = kernel_bounds(model, self.defaults, bounds, P)
        if not allow_unstable:  # every row's start point (symdyn.compiled.batch_step_check)
            check_batch_step(model, x, P, mode, inputs, (lower, upper), dt)
        # always a copy: the kernel writes the final states into X, and x.T of a single row is
        # already contiguous (ascontiguousarray would hand the caller's x0 to the kernel)
        X = np.array(x.T, order="C")
        return X, P, mode, inputs, lower, upper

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
        allow_unstable: bool = False,
    ) -> BatchResult:
        """Advance N trajectories ``n_steps`` steps of RK4 with step ``dt``.

        Parameters
        ----------
        x0 : array_like, shape (N, n)
            The initial states, one row per trajectory.
        params : None, array (N, np) or (np,), mapping of name to number or (N,), or BoundParams
            The parameters of every trajectory (columns in the model's order); None: the
            kernel's defaults; a mapping overrides some of them; BoundParams: one set for all.
        dt : float
            The step, > 0.
        n_steps : int
            >= 1.
        u_table : array_like, shape (n_steps, m) or (N, n_steps, m), optional
            Inputs held over each step, shared or per trajectory; with ``feedback``, offsets
            (N, n_steps, m) of its ``u0`` over each step (a disturbance, noise).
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
        allow_unstable : bool
            Skip the stability check of ``dt`` at every start point
            (:mod:`symdyn.compiled.batch_step_check`), e.g. where the caller has checked
            already (a campaign, at its nominal); a trajectory that then diverges is flagged
            ``diverged`` once it is non-finite.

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
        UnstableStepError
            ``dt`` is outside RK4's stability region at some trajectory's start point (and
            not ``allow_unstable``): before the kernel runs, naming the row.
        InputSpecError
            Both ``u_table`` and ``feedback``, or an input of another kind.
        """
        n = self.model.n_states
        dt = time_step(dt)
        n_steps = count(n_steps, "n_steps", error=TimeStepError)
        stride = None if every is None else count(every, "every", error=TimeStepError)
        n_threads = count(n_threads, "n_threads", error=BatchError)
        X, P, mode, inputs, lower, upper = self._arguments(
            x0, params, dt, n_steps, u_table, feedback, bounds, allow_unstable
        )
        N = X.shape[1]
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
            diverged=(flags & DIVERGED) != 0,
            singular=(flags & SINGULAR) != 0,
            clipped=(flags & CLIPPED) != 0,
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

    def run_to_event(
        self,
        x0: Any,
        params: Any = None,
        *,
        event: str,
        dt: float,
        n_steps: int,
        u_table: Any = None,
        feedback: Any = None,
        bounds: bool | tuple[Any, Any] = True,
        n_threads: int = 2,
        allow_unstable: bool = False,
    ) -> EventResult:
        """Advance N trajectories by RK4 to their first crossing of ``event``, or ``n_steps``.

        The steps are those of :meth:`run`. After every step each trajectory's event function
        is evaluated at its new grid state; the first step across which it crosses zero in the
        event's direction (:func:`~symdyn.simulation.event_location.crossing_steps`) stops the
        trajectory, its crossing located in C on the step's cubic Hermite interpolant by the
        method of :func:`~symdyn.simulation.event_location.locate_crossings` (the same
        interpolant, root finder and tolerance). A trajectory whose initial state is past the
        event ends there (``started_past_event``). Each thread keeps a pool of the kernel's
        BLOCK lanes; a lane whose trajectory has ended takes the next one not yet taken, so an
        ended trajectory costs no further steps (for an ``f`` that depends on ``t``, whose
        lanes share the step's time, the pool is refilled once all of its lanes have ended).
        A trajectory's numbers do not depend on its lane, its neighbours, the order of the
        trajectories or the threads.

        Parameters
        ----------
        x0, params, dt, n_steps, u_table, feedback, bounds, n_threads, allow_unstable
            As for :meth:`run`.
        event : str
            The name of one of the model's events.

        Returns
        -------
        EventResult

        Raises
        ------
        EventError
            ``event`` names no event of the model.
        BatchError
            The model has no events, or the kernel refused its arguments.
        ShapeError, NonFiniteError, ParameterError, TimeStepError, UnstableStepError, InputSpecError
            As for :meth:`run`.
        """
        model = self.model
        if self._events_fn is None:
            raise BatchError(f"model {model.name!r} declares no events to run to")
        index = [e.name for e in model.events].index(model.event(event).name)
        dt = time_step(dt)
        n_steps = count(n_steps, "n_steps", error=TimeStepError)
        n_threads = count(n_threads, "n_threads", error=BatchError)
        X, P, mode, inputs, lower, upper = self._arguments(
            x0, params, dt, n_steps, u_table, feedback, bounds, allow_unstable
        )
        N = X.shape[1]
        flags = np.zeros(N, dtype=np.uint8)
        status = np.zeros(N, dtype=np.uint8)
        t_end = np.empty(N)
        start = time.perf_counter()
        code = self._events_fn(
            N, n_steps, dt, _pointer(X), _pointer(P),
            mode, _pointer(inputs["u_table"]), _pointer(inputs["u0"]), _pointer(inputs["K"]),
            _pointer(inputs["x_ref"]), _pointer(lower), _pointer(upper), index,
            _pointer(t_end), status.ctypes.data_as(_UINT8_P), flags.ctypes.data_as(_UINT8_P),
            int(n_threads),
        )  # fmt: skip
        wall = time.perf_counter() - start
        if code != 0:
            raise BatchError(f"the batch kernel refused its arguments (status {code})")
        return EventResult(
            t_end=t_end, x_end=X.T.copy(), status=status.astype(np.int8),
            clipped=(flags & CLIPPED) != 0, wall_time=wall,
        )  # fmt: skip
