"""The whole chain for one model: derive, linearise, discretise, generate code, compile.

:func:`run_pipeline` is symdyn's main job in one call: it derives a model's equations
(:func:`~symdyn.model.registry.load_model`), linearises them at an operating point
(:func:`~symdyn.linear.linearize.linearize`), discretises the linearisation with a zero-order hold
(:func:`~symdyn.linear.discretize.discretize_linearization`), writes the code of every available
target (:func:`symdyn.codegen.generate`) and compiles the C target where a compiler exists.
Each stage is timed; the :class:`PipelineReport` says what came out.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .checks import time_step
from .codegen import TARGETS, generate, get_target
from .codegen.header import model_hash
from .compiled import CompilerNotFoundError, compile_shared, find_compiler
from .errors import ModelError
from .files import inside, writable_folder
from .linear.discretize import Discretization, discretize_linearization
from .linear.linearize import Linearization, linearize
from .model.model import Model
from .model.params import BoundParams
from .model.registry import load_model

__all__ = ["PipelineReport", "TargetOutput", "CompileOutput", "run_pipeline"]

_T = TypeVar("_T")

#: ``max Re(lambda)`` within this of 0 (relative to ``1 + max |lambda|``) counts as 0.
_EIGEN_TOLERANCE = 1e-9


@dataclass(frozen=True)
class TargetOutput:
    """What one code target wrote, or why it was skipped.

    Attributes
    ----------
    target : str
        The registry name (``"python"``, ``"c"``, ``"batch-c"``).
    files : tuple of Path
        The files written (empty when skipped).
    skipped : str or None
        Why nothing was written; None when the target ran.
    """

    target: str
    files: tuple[Path, ...] = ()
    skipped: str | None = None


@dataclass(frozen=True)
class CompileOutput:
    """The C stage: ``status`` is ``"compiled"`` or ``"skipped"``; ``detail`` says more."""

    status: str
    detail: str


@dataclass(frozen=True, eq=False)
class PipelineReport:
    """The result of :func:`run_pipeline`.

    Attributes
    ----------
    model : str
    state_names, input_names : tuple of str
    operating_point : str
        The operating point linearised at.
    linearization : Linearization
        Numeric ``A`` (n, n), ``B`` (n, m), ``f0`` (n,) at the operating point.
    discretization : Discretization
        ``Ad``, ``Bd`` (and ``offset`` away from an equilibrium) with a zero-order hold.
    eigenvalues : ndarray of complex, shape (n,)
        Eigenvalues of ``A``, sorted by real part, largest first.
    out_dir : Path
        Where the code was written.
    targets : tuple of TargetOutput
    c : CompileOutput
    timings : mapping of str to float
        Seconds per stage, in the order the stages ran.
    """

    model: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    operating_point: str
    linearization: Linearization
    discretization: Discretization
    eigenvalues: np.ndarray
    out_dir: Path
    targets: tuple[TargetOutput, ...]
    c: CompileOutput
    timings: Mapping[str, float] = field(default_factory=dict)

    @property
    def is_equilibrium(self) -> bool:
        """Whether ``f(x0, u0) = 0`` at the operating point (to tolerance)."""
        return self.linearization.is_equilibrium

    @property
    def max_real_eigenvalue(self) -> float:
        """``max Re(lambda)`` over the eigenvalues of ``A`` (tiny values rounded to 0)."""
        largest = float(self.eigenvalues.real.max(initial=-math.inf))
        scale = 1.0 + float(np.abs(self.eigenvalues).max(initial=0.0))
        return 0.0 if abs(largest) <= _EIGEN_TOLERANCE * scale else largest

    @property
    def spectral_radius(self) -> float:
        """``max |lambda|`` over the eigenvalues of ``Ad``."""
        return float(np.abs(np.linalg.eigvals(self.discretization.Ad)).max(initial=0.0))

    @property
    def files(self) -> tuple[Path, ...]:
        """Every file written, target by target."""
        return tuple(path for out in self.targets for path in out.files)

    def to_text(self) -> str:
        """What ``symdyn pipeline`` prints: sizes, equilibrium, spectra, files and timings."""
        lin, d = self.linearization, self.discretization
        lines = [
            f"{self.model}: {_count(self.state_names, 'state')}, "
            f"{_count(self.input_names, 'input')}",
        ]
        if self.is_equilibrium:
            lines.append(f"operating point {self.operating_point}: equilibrium (f0 = 0)")
        else:
            moving = [n for n, v in zip(self.state_names, lin.f0) if v != 0.0]
            lines.append(
                f"operating point {self.operating_point}: not an equilibrium (f0 != 0 in d/dt "
                f"of {', '.join(moving)}); the offset is kept"
            )
        growth = self.max_real_eigenvalue
        verdict = "asymptotically stable" if growth < 0 else "not asymptotically stable"
        lines.append(f"A: max Re(eigenvalue) = {growth:.6g} ({verdict})")
        lines.append(f"Ad ({d.method}, dt = {d.dt:g}): spectral radius {self.spectral_radius:.6g}")
        lines.append(f"code in {self.out_dir}:")
        width = max((len(out.target) for out in self.targets), default=0)
        for out in self.targets:
            label = out.target.ljust(width)
            if out.skipped is not None:
                lines.append(f"  {label}  skipped ({out.skipped})")
            for path in out.files:
                lines.append(f"  {label}  {path.name}")
        lines.append(f"C: {self.c.status} ({self.c.detail})")
        total = sum(self.timings.values())
        shown = ", ".join(f"{stage} {seconds:.3f} s" for stage, seconds in self.timings.items())
        lines.append(f"timings: {shown}; total {total:.3f} s")
        return "\n".join(lines)

    def summary(self) -> str:
        """:meth:`to_text` and a final newline (its older name)."""
        return self.to_text() + "\n"

    def __str__(self) -> str:
        return self.to_text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (see the keys below); numbers are floats, paths strings.

        Keys: ``model, states, inputs, operating_point, equilibrium, f0, eigenvalues
        ({real, imag}), max_real_eigenvalue, dt, method, spectral_radius_Ad, out_dir, files,
        targets ({name: {files, skipped}}), c ({status, detail}), timings ({stage: s})``.
        """
        return {
            "model": self.model,
            "states": list(self.state_names),
            "inputs": list(self.input_names),
            "operating_point": self.operating_point,
            "equilibrium": self.is_equilibrium,
            "f0": [float(v) for v in self.linearization.f0],
            "eigenvalues": {
                "real": [float(v) for v in self.eigenvalues.real],
                "imag": [float(v) for v in self.eigenvalues.imag],
            },
            "max_real_eigenvalue": self.max_real_eigenvalue,
            "dt": float(self.discretization.dt),
            "method": self.discretization.method,
            "spectral_radius_Ad": self.spectral_radius,
            "out_dir": str(self.out_dir),
            "files": [str(p) for p in self.files],
            "targets": {
                out.target: {"files": [str(p) for p in out.files], "skipped": out.skipped}
                for out in self.targets
            },
            "c": {"status": self.c.status, "detail": self.c.detail},
            "timings": dict(self.timings),
        }


def _count(names: Sequence[str], noun: str) -> str:
    plural = noun if len(names) == 1 else noun + "s"
    return f"{len(names)} {plural} [{', '.join(names)}]"


def _timed(timings: dict[str, float], stage: str, work: Callable[[], _T]) -> _T:
    start = time.perf_counter()
    try:
        return work()
    finally:
        timings[stage] = time.perf_counter() - start


def _derive(model: str | Path, options: dict[str, Any]) -> Model:
    try:
        return load_model(model, **options)
    except TypeError as exc:  # a build option of the wrong type
        raise ModelError(f"cannot build {str(model)!r}: {exc}") from exc


def _first_point(model: Model) -> str:
    if not model.operating_points:
        raise ModelError(
            f"model {model.name!r} declares no operating point; the pipeline linearises at one "
            "(add an OperatingPoint to the model)"
        )
    return model.operating_points[0].name


def _compile_c(
    model: Model,
    c_files: Sequence[Path],
    lin: Linearization,
    d: Discretization,
    first: bool,
    bound: BoundParams,
) -> CompileOutput:
    """Compile the generated C sources, load them back and compare them with the numerics.

    The one place that knows :mod:`symdyn.compiled.casadi_c` (imported here: it is optional).
    """
    try:
        from .compiled.casadi_c import CompiledModel
    except ImportError as exc:
        return CompileOutput("skipped", f"symdyn.compiled.casadi_c is not available: {exc}")
    try:
        compiler = find_compiler()
    except CompilerNotFoundError as exc:
        return CompileOutput("skipped", str(exc))
    sources = [path for path in c_files if path.suffix == ".c"]
    folder = sources[0].parent
    # The hash in the name: a rebuilt library never meets an old one in dlopen's cache.
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    library = inside(folder, f"{model.name}-{model_hash(model, 'c', dict(bound.values))}{suffix}")
    compile_shared(sources, library)
    compiled = CompiledModel.load(library, model, params=bound)
    f0 = compiled.f(float(lin.t0), lin.x0, lin.u0)
    checks = [f"|f_C(x0, u0) - f0| = {float(np.max(np.abs(f0 - lin.f0), initial=0.0)):.3g}"]
    if first and compiled.has_zoh:
        Ad = compiled.zoh(dt=float(d.dt)).Ad
        checks.append(f"|Ad_C - Ad| = {float(np.max(np.abs(Ad - d.Ad), initial=0.0)):.3g}")
    return CompileOutput(
        "compiled", f"{library.name} with {Path(compiler).name}; " + ", ".join(checks)
    )


def _unavailable(target: str, model: Model) -> str | None:
    """Why ``target`` cannot run here (its module missing or unfinished) or has nothing to
    write for ``model`` (:attr:`~symdyn.codegen.CodeTarget.unavailable`), or None."""
    try:
        code_target = get_target(target)
    except (ImportError, AttributeError) as exc:
        return f"not available: {exc}"
    return None if code_target.unavailable is None else code_target.unavailable(model)


def run_pipeline(
    model: str | Path | Model,
    *,
    at: str | None = None,
    dt: float = 0.01,
    out_dir: str | Path | None = None,
    params: Mapping[str, Any] | BoundParams | None = None,
    options: Mapping[str, Any] | None = None,
    targets: Sequence[str] | None = None,
    force: bool = False,
    compile_c: bool = True,
) -> PipelineReport:
    """Derive, linearise, discretise (ZOH), generate code and compile it, timing each stage.

    Parameters
    ----------
    model : str, Path or Model
        A built-in name or a model file (derived here, with ``options``), or a built model.
    at : str, optional
        The operating point; the model's first one by default.
    dt : float
        The time step of the zero-order-hold discretisation, > 0.
    out_dir : str or Path, optional
        An existing, writable folder for the generated files; by default a fresh temporary
        folder (which is kept: its path is in the report).
    params : mapping of str to float, or BoundParams, optional
        Parameter values for every stage, checked once (:meth:`symdyn.Model.bind`).
    options : mapping, optional
        Build options of the model (only with a name or path).
    targets : sequence of str, optional
        Code targets to run; by default every one in :data:`symdyn.codegen.TARGETS`. A target
        that cannot be imported yet is skipped, with the reason in the report.
    force : bool
        Replace existing files in ``out_dir``.
    compile_c : bool
        Compile the C target's code (when it was generated and a C compiler exists).

    Returns
    -------
    PipelineReport

    Raises
    ------
    ModelError, ParameterError
        Bad model, options, operating point or parameters.
    TimeStepError
        ``dt`` not a finite number > 0.
    OutputError
        ``out_dir`` missing or not writable, or existing files without ``force``.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     report = run_pipeline("double_integrator", out_dir=folder, targets=["python"])
    ...     [p.name for p in report.files]
    ['double_integrator.py']
    >>> report.is_equilibrium, report.max_real_eigenvalue, report.spectral_radius
    (True, 0.0, 1.0)
    """
    dt = time_step(dt, name="the time step dt")
    if out_dir is not None:
        writable_folder(out_dir, create=False)  # before any work
    timings: dict[str, float] = {}
    if isinstance(model, Model):
        if options:
            raise ModelError("build options need a model name or file, not a built Model")
        built = model
    else:
        built = _timed(timings, "derive", lambda: _derive(model, dict(options or {})))
    bound = built.bind(params)  # checked once: every stage below takes the bound values
    point = at if at is not None else _first_point(built)
    lin = _timed(timings, "linearize", lambda: linearize(built, point, params=bound, warn=False))
    d = _timed(timings, "discretize", lambda: discretize_linearization(lin, float(dt), "zoh"))
    eigenvalues = np.linalg.eigvals(lin.A)
    eigenvalues = eigenvalues[np.lexsort((-eigenvalues.imag, -eigenvalues.real))]
    folder = Path(out_dir) if out_dir is not None else Path(
        tempfile.mkdtemp(prefix=f"symdyn-{built.name}-")
    )  # fmt: skip
    outputs: list[TargetOutput] = []
    for name in targets if targets is not None else list(TARGETS):
        reason = _unavailable(name, built)
        if reason is not None:
            outputs.append(TargetOutput(name, skipped=reason))
            continue
        files = _timed(
            timings, f"generate {name}",
            lambda: generate(built, name, folder, params=bound, force=force),  # noqa: B023
        )  # fmt: skip
        outputs.append(TargetOutput(name, tuple(files)))
    c_files = next((out.files for out in outputs if out.target == "c" and out.files), ())
    if not compile_c:
        c = CompileOutput("skipped", "not asked for")
    elif not c_files:
        c = CompileOutput("skipped", "the c target was not generated")
    else:
        first = point == built.operating_points[0].name
        c = _timed(timings, "compile c", lambda: _compile_c(built, c_files, lin, d, first, bound))
    return PipelineReport(
        model=built.name,
        state_names=built.state_names,
        input_names=built.input_names,
        operating_point=point,
        linearization=lin,
        discretization=d,
        eigenvalues=eigenvalues,
        out_dir=folder,
        targets=tuple(outputs),
        c=c,
        timings=timings,
    )
