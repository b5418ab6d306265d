"""One trajectory at C speed: the ``sim-c`` target compiled, loaded and run from NumPy.

:meth:`CSimulator.build` renders :mod:`symdyn.codegen.targets.sim_c` for a model, compiles it
(the fast scalar build, or the strict IEEE reference) into a cache on disk keyed by the hash of
the source, the flags and the compiler (:func:`symdyn.compiled.library_cache.cached_library`:
a second process pays no compilation), and loads it with :mod:`ctypes`; a process keeps the
simulators it built (:func:`simulator_for`). :meth:`CSimulator.run` checks the arguments like
:meth:`BatchKernel.run <symdyn.compiled.batch.BatchKernel.run>` and runs the whole loop in C,
writing every ``every``-th state into a NumPy array it owns: no per-step Python.

Conventions (those of :class:`~symdyn.compiled.batch.BatchKernel`, for one trajectory): the
grid is ``t_k = k dt``; ``u_table[k]`` is held over step ``k`` (all stages); ``feedback`` is
evaluated on the state of every stage; inputs are clipped to the model's bounds unless
``bounds=False``. :mod:`symdyn.compiled.simulate_c` is ``simulate(..., backend="c")``.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import sympy as sp

from ..checks import count, time_step
from ..codegen.header import header_lines
from ..codegen.targets import sim_c
from ..errors import ModelError, TimeStepError, UnknownMethodError
from ..model.model import Model
from ..model.params import BoundParams
from ..suggest import with_hint
from .batch_args import finite_array, kernel_bounds, kernel_inputs, kernel_params
from .library_cache import default_cache, library_for

#: ``default_cache`` lives in :mod:`.library_cache` (``symdyn cache`` reads it without loading
#: this module); it stays importable from here.
__all__ = ["CSimResult", "CSimulator", "default_cache", "simulator_for"]

#: A feedback law ``u = u0 - K (x - x_ref)``: ``(u0, K, x_ref)``.
_Feedback = tuple[np.ndarray, np.ndarray, np.ndarray]

#: The loop's return values (SYMDYN_SIM_* in the generated C).
OK, DIVERGED, SINGULAR, EVENT, GROWN = 0, 1, 2, 3, 4
NEWTON_SINGULAR, NEWTON_NONFINITE, NEWTON_MAX_ITER, LAW_NONFINITE = 5, 6, 7, 8
_STATUS = {OK: "ok", DIVERGED: "diverged", SINGULAR: "singular", EVENT: "event",
           GROWN: "grown", NEWTON_SINGULAR: "newton-singular",
           NEWTON_NONFINITE: "newton-nonfinite", NEWTON_MAX_ITER: "newton-max-iter",
           LAW_NONFINITE: "law-nonfinite"}  # fmt: skip
#: Its input modes.
TABLE, FEEDBACK, LAW = 1, 2, 3

#: Arrays go by address (``ndarray.ctypes.data``, a plain int): ``data_as(POINTER(c_double))``
#: costs about 10 us per array, a tenth of a 1000-step run's C loop for a dozen arrays.
_DOUBLE_P = ctypes.c_void_p
_ARGTYPES = [
    ctypes.c_int64, ctypes.c_double, _DOUBLE_P, _DOUBLE_P,  # n_steps, dt, x0, p
    ctypes.c_int, _DOUBLE_P, ctypes.c_int64, ctypes.c_int64,  # u_mode, u_table, strides
    _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P,  # u0, K, x_ref, u_lower, u_upper
    ctypes.c_int64, _DOUBLE_P, _DOUBLE_P,  # every, samples, steps_done (int64)
    _DOUBLE_P, _DOUBLE_P,  # x_bad, u_bad
    ctypes.c_int, ctypes.c_int, _DOUBLE_P, ctypes.c_int64,  # event, direction, u_grid, stride
    ctypes.c_double, _DOUBLE_P, _DOUBLE_P,  # growth, evals (int64), residual
]  # fmt: skip


@dataclass(frozen=True, eq=False)
class CSimResult:
    """What a run of the C simulator returns.

    Attributes
    ----------
    t : ndarray, shape (S,)
        The times of the samples, ``k dt`` for ``k = 0, every, 2 every, ...`` (up to the stop).
    x : ndarray, shape (S, n)
        The states at those times.
    status : str
        How the loop ended: ``"ok"`` (at ``n_steps``), ``"diverged"`` (a non-finite new
        state), ``"singular"`` (a stage point at a declared singularity of the model),
        ``"event"`` (after the step across which the terminal event's function crossed zero;
        the last sample is that step's end), ``"grown"`` (a new state past ``growth``), or
        a backward Euler step whose Newton iteration failed: ``"newton-singular"`` (a
        singular ``I - dt J``), ``"newton-nonfinite"`` (a non-finite iterate),
        ``"newton-max-iter"`` (no convergence); or ``"law-nonfinite"``: the expression law
        or its ``du/dx`` not finite at a finite stage state (``x_bad``, its time in
        ``residual``).
    steps_done : int
        The steps completed before the stop.
    x_bad, u_bad : ndarray, shape (n,) and (m,)
        The offending state (and stage input) of a stop; NaN otherwise.
    wall_time : float
        Seconds in the C loop.
    evals : int
        The calls of ``f`` (backward Euler: the predictor's and one per Newton iteration).
    residual : float
        A failed Newton iteration's last ``max|x - x_k - dt f(t, x)|``; NaN otherwise.
    """

    t: np.ndarray
    x: np.ndarray
    status: str
    steps_done: int
    x_bad: np.ndarray
    u_bad: np.ndarray
    wall_time: float
    evals: int = 0
    residual: float = float("nan")


def _pointer(array: np.ndarray | None) -> int | None:
    return None if array is None else array.ctypes.data


class CSimulator:
    """A model's single-trajectory C simulator (euler, rk2, rk4, backward-euler), compiled and
    loaded.

    Attributes
    ----------
    model : Model
    fast : bool
    flags : tuple of str
    library : pathlib.Path
    source : str
        The generated C.
    defaults : ndarray, shape (np,)
        The parameters of a run given none.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import load_model
    >>> sim = CSimulator.build(load_model("double_integrator"))  # doctest: +SKIP
    >>> sim.run([0.0, 1.0], dt=0.1, n_steps=10, u_table=np.zeros((10, 1))).x[-1]  # doctest: +SKIP
    array([1., 1.])
    """

    def __init__(self, model: Model, library: Path, *, fast: bool, flags: tuple[str, ...],
                 source: str, defaults: np.ndarray,
                 law: Mapping[str, Any] | None = None) -> None:  # fmt: skip
        self.model, self.library, self.fast, self.flags = model, Path(library), fast, flags
        self.source, self.defaults, self.law = source, defaults, law
        self._lib = ctypes.CDLL(str(self.library))
        self._check_names()
        self._fns = {}
        for name in sim_c.ALL_METHODS:
            fn = getattr(self._lib, sim_c.symbol(model, name))
            fn.argtypes, fn.restype = _ARGTYPES, ctypes.c_int
            self._fns[name] = fn

    @classmethod
    def build(
        cls,
        model: Model,
        params: Mapping[str, Any] | BoundParams | None = None,
        fast: bool = True,
        cache: Path | str | None = None,
        *,
        law: Mapping[str, Any] | None = None,
    ) -> CSimulator:
        """Render, compile (or find in ``cache``) and load the simulator of ``model``.

        Parameters
        ----------
        model : Model
        params : mapping of str to float, or BoundParams, optional
            The parameters of a run given none, checked once (:meth:`symdyn.Model.bind`);
            the C takes every parameter at run time, so its source does not depend on them.
        fast : bool
            :func:`~symdyn.codegen.targets.sim_c.fast_flags`, or the strict reference
            (:data:`~symdyn.codegen.targets.sim_c.STRICT_FLAGS`).
        cache : path, optional
            The folder of compiled libraries; default :func:`default_cache`.
        law : mapping of input name to sympy expression, optional
            An expression law of ``t`` and the states (parameters as numbers: an
            :attr:`Expression.expressions <symdyn.simulation.inputs.Expression.expressions>`)
            printed into the source as the input mode :data:`LAW` (:meth:`call` ``law=True``):
            the source, and so the cached library, is that of this (model, law).

        Raises
        ------
        CompilerNotFoundError, CompileError, ParameterError
        """
        bound = model.bind(params)
        files = sim_c.build(model, None, header_lines(model, sim_c.TARGET.name, None), law=law)
        flags = sim_c.fast_flags() if fast else sim_c.STRICT_FLAGS
        name = sim_c.file_name(model)
        library = library_for(cache, files, name, flags, fast)
        return cls(model, library, fast=fast, flags=tuple(flags), source=files[0].text,
                   defaults=bound.array.copy(), law=law)  # fmt: skip

    def _check_names(self) -> None:
        model = self.model
        for kind, names in (("state", model.state_names), ("input", model.input_names),
                            ("param", model.param_names)):  # fmt: skip
            table = (ctypes.c_char_p * (len(names) + 1)).in_dll(
                self._lib, f"{sim_c.prefix(model)}_sim_{kind}_names"
            )
            found: list[str] = []
            for entry in table:
                if entry is None:
                    break
                found.append(entry.decode())
            if tuple(found) != names:
                raise ModelError(
                    f"{self.library.name} was generated for other {kind}s ({found}) than "
                    f"model {model.name!r} has ({list(names)})"
                )

    def run(
        self,
        x0: Any,
        dt: float,
        n_steps: int,
        u_table: Any = None,
        feedback: Any = None,
        every: int = 1,
        method: str = "rk4",
        *,
        params: Any = None,
        bounds: bool | tuple[Any, Any] = True,
    ) -> CSimResult:
        """Advance one trajectory ``n_steps`` steps of ``method`` with step ``dt``.

        Parameters
        ----------
        x0 : array_like, shape (n,)
        dt : float
            > 0.
        n_steps : int
            >= 1.
        u_table : array_like, shape (n_steps, m), optional
            Inputs held over each step (zero-order hold).
        feedback : LinearFeedback or tuple (u0, K, x0ref), optional
            ``u = u0 - K (x - x0ref)`` on every stage state; shapes (m,), (m, n), (n,).
            Without ``u_table`` and ``feedback`` the inputs are zero.
        every : int
            Record the state every ``every`` steps.
        method : {"euler", "rk2", "rk4", "backward-euler"}
        params : array (np,), mapping of name to number, or BoundParams, optional
            None: the simulator's defaults.
        bounds : True, False or (lower, upper)
            Clip the inputs to the model's bounds, not at all, or to these.

        Returns
        -------
        CSimResult

        Raises
        ------
        ShapeError, NonFiniteError, ParameterError, TimeStepError, InputSpecError
        UnknownMethodError
            A method the simulator does not have.
        """
        model = self.model
        x = finite_array(x0, "x0", [(model.n_states,)])
        n_steps = count(n_steps, "n_steps", error=TimeStepError)
        every = count(every, "every", error=TimeStepError)
        P = kernel_params(model, self.defaults, params, 1)
        mode, inputs = kernel_inputs(model, 1, n_steps, u_table, feedback)
        lower, upper = kernel_bounds(model, self.defaults, bounds, P)
        table = inputs["u_table"]
        if table is not None:  # kernel_inputs' (m, n_steps) layout back to rows of steps
            table = np.ascontiguousarray(table.T)
        elif inputs["u0"] is None:  # no inputs: zero, one row for every step
            table = np.zeros(max(model.n_inputs, 1))
        # without a table, kernel_inputs gave the feedback law: u0, K and x_ref are arrays
        gains = cast(_Feedback, (inputs["u0"], inputs["K"], inputs["x_ref"]))
        return self.call(method, x, time_step(dt), n_steps, P[:, 0].copy(), table=table,
                         strides=(model.n_inputs if mode & TABLE else 0, 0),
                         feedback=None if table is not None else gains,
                         bounds=(lower, upper), every=every)  # fmt: skip

    def call(
        self,
        method: str,
        x0: np.ndarray,
        dt: float,
        n_steps: int,
        p: np.ndarray,
        *,
        table: np.ndarray | None,
        strides: tuple[int, int],
        feedback: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        bounds: tuple[np.ndarray | None, np.ndarray | None],
        every: int,
        event: tuple[int, int, np.ndarray | None, int] | None = None,
        growth: float = float("inf"),
        law: bool = False,
    ) -> CSimResult:
        """The loop on arguments already checked, float64 and C-contiguous (see :meth:`run`).

        ``table[k * strides[0] + i * strides[1] + j]`` (flat) is input ``j`` at stage ``i``
        of step ``k``; or ``feedback = (u0, K, x_ref)``; or, with ``law`` (``table`` and
        ``feedback`` None), the simulator's expression law. ``event = (index in
        model.events, direction, u_grid, grid_stride)``: stop after the step that crosses
        it, ``u_grid[k * grid_stride + j]`` the input at grid point ``k`` (None with feedback
        or a law). ``growth``: stop at the first state with ``max|x_j| > growth``.
        """
        fn = self._fns.get(method)
        if fn is None:
            valid = tuple(self._fns)
            message = f"the C simulator has no method {method!r}; it has: {', '.join(valid)}"
            raise UnknownMethodError(with_hint(message, str(method), valid))
        if law and self.law is None:
            raise ModelError("this C simulator was built without an expression law")
        n, m = self.model.n_states, self.model.n_inputs
        samples = np.empty((n_steps // every + 2, n))  # the last row: an event off the grid
        counts = np.zeros(2, dtype=np.int64)  # steps done, evaluations of f
        # x_bad (n), u_bad (max(m, 1)), residual (1) in one allocation
        bad = np.full(n + max(m, 1) + 1, np.nan)
        address = bad.ctypes.data
        u0, K, x_ref = feedback if feedback is not None else (None, None, None)
        index, direction, u_grid, grid_stride = event if event is not None else (-1, 0, None, 0)
        mode = FEEDBACK if feedback is not None else LAW if law else TABLE
        start = time.perf_counter()
        status = fn(
            n_steps, dt, _pointer(x0), _pointer(p), mode,
            _pointer(table), strides[0], strides[1], _pointer(u0), _pointer(K), _pointer(x_ref),
            _pointer(bounds[0]), _pointer(bounds[1]), every, _pointer(samples),
            counts.ctypes.data, address, address + 8 * n, index, direction,
            _pointer(u_grid), grid_stride, growth, counts.ctypes.data + 8,
            address + 8 * (n + max(m, 1)),
        )  # fmt: skip
        wall = time.perf_counter() - start
        if status not in _STATUS:
            raise ModelError(f"the C simulator refused its arguments (status {status})")
        done = int(counts[0])
        kept = done // every + 1
        t = np.arange(kept) * every * dt
        if status == EVENT and done % every:
            kept, t = kept + 1, np.append(t, done * dt)
        return CSimResult(
            t=t, x=samples[:kept], status=_STATUS[status], steps_done=done, x_bad=bad[:n],
            u_bad=bad[n : n + m], wall_time=wall, evals=int(counts[1]), residual=float(bad[-1]),
        )  # fmt: skip


#: The simulators this process built: (id of the model, fast, law) -> (model, simulator).
_BUILT: dict[tuple[Any, ...], tuple[Model, CSimulator]] = {}
#: The most simulators with an expression law kept (a sweep over laws must not keep all).
_MAX_LAWS = 32


def simulator_for(
    model: Model, fast: bool = True, law: Mapping[str, Any] | None = None
) -> CSimulator:
    """The simulator of ``model`` (and of the expression ``law``, see :meth:`CSimulator.build`),
    built once per process (and compiled once per cache)."""
    law_key = None if law is None else tuple((name, sp.srepr(law[name])) for name in law)
    key = (id(model), fast, law_key)
    found = _BUILT.get(key)
    if found is not None and found[0] is model:
        return found[1]
    simulator = CSimulator.build(model, fast=fast, law=law)
    if law is not None:
        with_law = [k for k in _BUILT if k[2] is not None]
        for old in with_law[: max(0, len(with_law) - _MAX_LAWS + 1)]:
            del _BUILT[old]
    _BUILT[key] = (model, simulator)
    return simulator
