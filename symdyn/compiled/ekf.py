"""An extended Kalman filter at C speed: the ``ekf-c`` target compiled, loaded and run.

:meth:`CompiledEKF.build` takes a configured :class:`symdyn.ExtendedKalmanFilter`, renders
:mod:`symdyn.codegen.targets.ekf_c` for its model, compiles it into the cache of compiled
libraries (:func:`symdyn.compiled.library_cache.cached_library`, keyed by the source, the
flags and the compiler) and loads it with :mod:`ctypes`. Its :meth:`~CompiledEKF.predict`,
:meth:`~CompiledEKF.update` and :meth:`~CompiledEKF.run` take and return what the Python
filter's do (:class:`~symdyn.estimation.kalman.Estimate`,
:class:`~symdyn.estimation.kalman.Innovation`, :class:`~symdyn.estimation.kalman.FilterRun`),
check the arguments the same way, and raise the same errors; :meth:`~CompiledEKF.run` is the
whole loop in C.

The filter's configuration (the parameters, ``dt``, the method and substeps, ``Qc``, the noise
inputs or ``G``, the measurements read and ``R``) travels as runtime arguments, so one
compiled library serves every filter of a model.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..codegen.header import header_lines
from ..codegen.targets import ekf_c, sim_c
from ..errors import ModelError, NonFiniteError, ShapeError, UnknownMethodError
from ..estimation.ekf import ExtendedKalmanFilter
from ..estimation.kalman import Estimate, FilterRun, Innovation
from ..model.vectors import VectorLike
from ..suggest import with_hint
from .library_cache import library_for

__all__ = ["CompiledEKF"]

_P = ctypes.c_void_p  # arrays go by address (ndarray.ctypes.data)
_D, _I, _I64 = ctypes.c_double, ctypes.c_int, ctypes.c_int64
_PREDICT = [_D, _D, _I, _I, _P, _P, _P, _P, _I, _P, _P, _P, _P, _P, _P]
_UPDATE = [_D, _P, _P, _P, _P, _P, _I, _P, _P, _P, _P, _P, _P, _P, _P]
_RUN = [_I64, _D, _D, _I, _I, _P, _P, _P, _P, _P, _I, _P, _P, _P, _I, _P, _P,
        *[_P] * 10]  # fmt: skip
OK, SINGULAR, OVERFLOW, NOT_PD = 0, 2, 3, 4


def _address(array: np.ndarray | None) -> int | None:
    return None if array is None else array.ctypes.data


def _doubles(value: Any) -> np.ndarray:
    return np.ascontiguousarray(value, dtype=np.float64)


@dataclass(frozen=True)
class _Config:
    """The filter's configuration as the C takes it."""

    method: int
    p: np.ndarray
    G: np.ndarray | None
    noise_inputs: np.ndarray
    nw: int
    Qc: np.ndarray
    sensors: np.ndarray
    R: np.ndarray


class CompiledEKF:
    """A :class:`symdyn.ExtendedKalmanFilter`, compiled (see the module docstring).

    Attributes
    ----------
    ekf : ExtendedKalmanFilter
        The filter it computes.
    fast : bool
    flags : tuple of str
    library : pathlib.Path
    source : str
        The generated C (``<model>_ekf.c``).

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import Estimate, ExtendedKalmanFilter, load_model
    >>> ekf = ExtendedKalmanFilter(load_model("double_integrator"), 0.1, [[0.5]],
    ...                            noise_inputs=["u"])
    >>> compiled = CompiledEKF.build(ekf)  # doctest: +SKIP
    >>> prior = compiled.predict(Estimate(np.zeros(2), np.eye(2)), [0.0])  # doctest: +SKIP
    >>> round(float(prior.P[0, 0]), 7)  # 1 + dt^2 + q dt^3 / 3  # doctest: +SKIP
    1.0101667
    """

    def __init__(self, ekf: ExtendedKalmanFilter, library: Path, *, fast: bool,
                 flags: tuple[str, ...], source: str) -> None:  # fmt: skip
        self.ekf, self.library, self.fast, self.flags = ekf, Path(library), fast, flags
        self.source = source
        self._lib = ctypes.CDLL(str(self.library))
        self._check_names()
        name = sim_c.prefix(ekf.model)
        self._fns = {}
        for kind, argtypes in (("predict", _PREDICT), ("update", _UPDATE), ("run", _RUN)):
            fn = getattr(self._lib, f"{name}_ekf_{kind}")
            fn.argtypes, fn.restype = argtypes, ctypes.c_int
            self._fns[kind] = fn
        self._config = self._configure()

    @classmethod
    def build(
        cls, ekf: ExtendedKalmanFilter, fast: bool = True, cache: Path | str | None = None
    ) -> CompiledEKF:
        """Render, compile (or find in ``cache``) and load the C of ``ekf``'s model.

        Parameters
        ----------
        ekf : ExtendedKalmanFilter
            Its method must be one of the explicit ones (``euler``, ``rk2``, ``rk4``).
        fast : bool
            :func:`~symdyn.codegen.targets.sim_c.fast_flags` (contracted multiply-adds), or
            the strict IEEE build (:data:`~symdyn.codegen.targets.sim_c.STRICT_FLAGS`).
        cache : path, optional
            The folder of compiled libraries; default
            :func:`~symdyn.compiled.library_cache.default_cache`.

        Raises
        ------
        ModelError
            ``ekf`` is not an ExtendedKalmanFilter, or its model declares no measurements.
        UnknownMethodError
            A method the C does not have.
        CompilerNotFoundError, CompileError
        """
        if not isinstance(ekf, ExtendedKalmanFilter):
            raise ModelError(f"CompiledEKF takes an ExtendedKalmanFilter, not {type(ekf).__name__}")
        if ekf.method not in ekf_c.METHOD_CODES:
            message = (f"the compiled EKF integrates the mean with {', '.join(ekf_c.METHOD_CODES)}"
                       f", not {ekf.method!r}")  # fmt: skip
            raise UnknownMethodError(with_hint(message, ekf.method, ekf_c.METHOD_CODES))
        model = ekf.model
        files = ekf_c.build(model, None, header_lines(model, ekf_c.TARGET.name, None))
        flags = sim_c.fast_flags() if fast else sim_c.STRICT_FLAGS
        _, source_name = ekf_c.file_names(model)
        library = library_for(cache, files, source_name, flags, fast)
        return cls(ekf, library, fast=fast, flags=tuple(flags), source=files[1].text)

    def _names(self, kind: str, count: int) -> list[str]:
        table = (ctypes.c_char_p * (count + 1)).in_dll(
            self._lib, f"{sim_c.prefix(self.ekf.model)}_ekf_{kind}_names"
        )
        return [entry.decode() for entry in table if entry is not None]

    def _check_names(self) -> None:
        model = self.ekf.model
        declared = tuple(m.name for m in model.measurements)
        for kind, names in (("state", model.state_names), ("input", model.input_names),
                            ("param", model.param_names), ("measurement", declared)):  # fmt: skip
            found = self._names(kind, len(names))
            if tuple(found) != names:
                raise ModelError(
                    f"{self.library.name} was generated for other {kind}s ({found}) than "
                    f"model {model.name!r} has ({list(names)})"
                )

    def _configure(self) -> _Config:
        ekf, model = self.ekf, self.ekf.model
        declared = [m.name for m in model.measurements]
        G = None if ekf.G is None else _doubles(ekf.G)
        inputs = [model.input_names.index(n) for n in ekf.noise_inputs or ()]
        nw = int(np.shape(ekf.Qc)[0])
        if nw > model.n_states + model.n_inputs:
            raise ShapeError(f"the compiled EKF takes at most n + m = "
                             f"{model.n_states + model.n_inputs} noise columns, got {nw}: "
                             "G Qc G^T has rank <= n, so n columns always suffice")  # fmt: skip
        return _Config(
            method=ekf_c.METHOD_CODES[ekf.method], p=_doubles(ekf.model.bind(ekf.params).array),
            G=G, noise_inputs=np.array(inputs or [0], dtype=np.intc),
            nw=nw, Qc=_doubles(ekf.Qc),
            sensors=np.array([declared.index(n) for n in ekf.sensors.names], dtype=np.intc),
            R=_doubles(ekf.R),
        )  # fmt: skip

    def _raise(self, status: int, at: str, x_bad: np.ndarray, u: np.ndarray,
               S: np.ndarray | None = None) -> None:  # fmt: skip
        """The error of a status other than OK, as the Python filter raises it; ``at`` says
        where (``" at step 3"``, ``" from t = 0.2"``)."""
        model, c = self.ekf.model, self._config
        if status == SINGULAR:
            model.check_singularities(x_bad, u, c.p)  # the model's own error
            raise ModelError(f"the mean{at} reaches a singularity at x = {x_bad.tolist()}")
        if status == NOT_PD and S is not None:
            smallest = float(np.linalg.eigvalsh((S + S.T) / 2).min())
            raise ModelError(f"the innovation covariance S{at} is not positive definite "
                             f"(smallest eigenvalue {smallest:.3g}): R must be positive "
                             "definite and P finite")  # fmt: skip
        if status == OVERFLOW:
            raise NonFiniteError(f"the covariance's e^(A dt){at} overflows the floats: use a "
                                 "smaller dt")  # fmt: skip
        raise NonFiniteError(f"the filter{at} is not finite ({ekf_c.STATUS[status]})")

    def predict(self, est: Estimate, u: VectorLike | None = None, t: float = 0.0) -> Estimate:
        """As :meth:`symdyn.ExtendedKalmanFilter.predict`, in C."""
        c, n = self._config, self.ekf.model.n_states
        uv = _doubles(self.ekf._input(u))
        x, P = _doubles(est.x), _doubles(est.P)
        x_out, P_out, x_bad = np.empty(n), np.empty((n, n)), np.full(n, np.nan)
        status = self._fns["predict"](
            float(t), self.ekf.dt, c.method, self.ekf.substeps, _address(x), _address(P),
            _address(uv), _address(c.p), c.nw, _address(c.G), _address(c.noise_inputs),
            _address(c.Qc), _address(x_out), _address(P_out), _address(x_bad),
        )  # fmt: skip
        if status != OK:
            self._raise(status, f" from t = {t}", x_bad, uv)
        return Estimate(x_out, P_out)

    def update(
        self, est: Estimate, z: ArrayLike, u: VectorLike | None = None, t: float = 0.0,
        *, step: int | None = None,
    ) -> tuple[Estimate, Innovation]:  # fmt: skip
        """As :meth:`symdyn.ExtendedKalmanFilter.update`, in C."""
        c, n, m = self._config, self.ekf.model.n_states, len(self.ekf.sensors.names)
        uv = _doubles(self.ekf._input(u))
        zv = _doubles(self.ekf._readings(z, step))
        x, P = _doubles(est.x), _doubles(est.P)
        x_out, P_out = np.empty(n), np.empty((n, n))
        residual, S, K, nis = np.empty(m), np.empty((m, m)), np.empty((n, m)), np.empty(1)
        status = self._fns["update"](
            float(t), _address(x), _address(P), _address(zv), _address(uv), _address(c.p), m,
            _address(c.sensors), _address(c.R), _address(x_out), _address(P_out),
            _address(residual), _address(S), _address(K), _address(nis),
        )  # fmt: skip
        if status != OK:
            at = "" if step is None else f" at step {step}"
            self._raise(status, at, np.full(n, np.nan), uv, S)
        return Estimate(x_out, P_out), Innovation(residual, S, K, float(nis[0]))

    def run(
        self, x0: VectorLike, P0: ArrayLike, z: ArrayLike, u: ArrayLike | None = None,
        t0: float = 0.0,
    ) -> FilterRun:  # fmt: skip
        """As :meth:`symdyn.ExtendedKalmanFilter.run`, the whole loop in C."""
        ekf, c = self.ekf, self._config
        est, zs, us = ekf.run_arguments(x0, P0, z, u)
        for k, row in enumerate(zs):
            ekf._readings(row, k)
        N, n, m = len(zs), ekf.model.n_states, len(ekf.sensors.names)
        zs, us = _doubles(zs), _doubles(us)
        out = FilterRun(x_prior=np.empty((N, n)), P_prior=np.empty((N, n, n)),
                        x_post=np.empty((N, n)), P_post=np.empty((N, n, n)),
                        residual=np.empty((N, m)), S=np.empty((N, m, m)),
                        K=np.empty((N, n, m)), nis=np.empty(N))  # fmt: skip
        x_bad, done = np.full(n, np.nan), np.zeros(1, dtype=np.int64)
        x, P = _doubles(est.x), _doubles(est.P)
        status = self._fns["run"](
            N, float(t0), ekf.dt, c.method, ekf.substeps, _address(x), _address(P),
            _address(zs), _address(us), _address(c.p), c.nw, _address(c.G),
            _address(c.noise_inputs), _address(c.Qc), m, _address(c.sensors), _address(c.R),
            *(_address(a) for a in (out.x_prior, out.P_prior, out.x_post, out.P_post,
                                    out.residual, out.S, out.K, out.nis, x_bad, done)),
        )  # fmt: skip
        if status != OK:
            k = int(done[0])
            u_k = us[k] if ekf.model.n_inputs else np.zeros(0)
            self._raise(status, f" at step {k}", x_bad, u_k, out.S[k])
        return out
