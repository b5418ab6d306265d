"""Simulation backends other than NumPy, found by name: a registry later stages fill.

:func:`symdyn.simulation.simulate.simulate` steps the NumPy path itself; ``backend="c"`` (and
any other name registered here) hands the checked request, a :class:`BackendRun`, to the
function registered under that name. The registry imports nothing: the stage that implements a
backend registers it when it is imported (:mod:`symdyn.compiled.simulator` registers ``"c"``),
and the app layer (``symdyn/__init__.py``) registers a loader that imports it on first use, so
the simulation stage never imports a later stage. The module imports nothing heavy (the
types are for static tools only), so that registering a loader costs ``import symdyn`` nothing.

To add a backend: a function ``fn(run: BackendRun) -> Trajectory`` and
``register_backend(name, fn, accepts=...)`` at the import of its module; ``accepts(run)``
returns why the backend would not run ``run`` (a sentence), or None if it would.

``backend="auto"`` (:func:`choose_backend`) tries the backends of :data:`AUTO_ORDER` in turn
and takes the first whose ``accepts`` returns None, else ``"numpy"``; the trajectory's notes
say which ran and why.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # nothing heavy at import: symdyn/__init__.py imports this module
    import numpy as np

    from ..model.model import Model
    from ..model.params import BoundParams
    from .inputs import AbstractInput

__all__ = ["AUTO", "AUTO_ORDER", "BACKENDS", "BackendRun", "backend_names", "choose_backend",
           "register_backend", "register_loader", "run_backend", "with_notes"]  # fmt: skip


@dataclass(frozen=True, eq=False)
class BackendRun:
    """What :func:`~symdyn.simulation.simulate.simulate` hands a backend, checked.

    Attributes
    ----------
    model : Model
    x0 : ndarray, shape (n,) or (N, n)
    law : AbstractInput
        The input law, wrapped in :class:`~symdyn.simulation.inputs.Saturated` when the run
        saturates.
    dt : float
    n_steps : int
    method : str
    params : BoundParams
    event : str or None
    post_step : callable or None
    allow_unstable : bool
        The backend checks the stability of ``dt`` at the start point itself
        (:func:`symdyn.simulation.step_check.check_step`), unless this is true.
    """

    model: Model
    x0: np.ndarray
    law: AbstractInput
    dt: float
    n_steps: int
    method: str
    params: BoundParams
    event: str | None = None
    post_step: Callable[[float, np.ndarray], np.ndarray] | None = None
    allow_unstable: bool = False


#: Backend name -> ``fn(run) -> Trajectory``; ``"numpy"`` is simulate's own path.
BACKENDS: dict[str, Callable[[BackendRun], Any]] = {}
#: Backend name -> a function that imports (and so registers) it, called on first use.
_LOADERS: dict[str, Callable[[], object]] = {}
#: Backend name -> ``accepts(run) -> reason or None``: whether it runs ``run``.
_ACCEPTS: dict[str, Callable[[BackendRun], str | None]] = {}
#: The name that picks a backend per request (:func:`choose_backend`).
AUTO = "auto"
#: The backends ``"auto"`` tries, in order, before falling back to ``"numpy"``.
AUTO_ORDER: tuple[str, ...] = ("c",)


def register_backend(
    name: str,
    fn: Callable[[BackendRun], Any],
    accepts: Callable[[BackendRun], str | None] | None = None,
) -> None:
    """Register ``fn`` as the backend ``name`` (done by the backend's module on import);
    ``accepts(run)`` says why it would not run ``run`` (None: it would), for ``"auto"``."""
    BACKENDS[name] = fn
    if accepts is not None:
        _ACCEPTS[name] = accepts


def register_loader(name: str, load: Callable[[], object]) -> None:
    """Register ``load``, which imports the module that registers backend ``name``."""
    _LOADERS[name] = load


def backend_names() -> tuple[str, ...]:
    """The backends :func:`run_backend` knows: ``"numpy"`` and every registered one."""
    return ("numpy", *sorted({*BACKENDS, *_LOADERS} - {"numpy", AUTO}), AUTO)


def _accepted(name: str, run: BackendRun) -> str | None:
    """Why backend ``name`` would not run ``run``, or None if it would."""
    if name not in BACKENDS and name in _LOADERS:
        try:
            _LOADERS[name]()
        except ImportError as exc:  # a backend whose dependencies are missing
            return f"it cannot be imported ({exc})"
    accepts = _ACCEPTS.get(name)
    if name not in BACKENDS or accepts is None:
        return "it is not registered with an accepts function"
    return accepts(run)


def choose_backend(name: str, run: BackendRun) -> tuple[str, tuple[str, ...]]:
    """The backend to run ``run`` on, and the notes that say so.

    ``name`` itself and no notes, unless ``name`` is ``"auto"``: then the first backend of
    :data:`AUTO_ORDER` that accepts ``run`` (``"c"`` when a C compiler is found and the
    request is one the C simulator runs), else ``"numpy"``, with a note naming the choice
    (and, for ``"numpy"``, why each other backend declined).

    Examples
    --------
    >>> choose_backend("numpy", None)
    ('numpy', ())
    """
    if name != AUTO:
        return name, ()
    reasons = []
    for candidate in AUTO_ORDER:
        why = _accepted(candidate, run)
        if why is None:
            return candidate, (f"backend 'auto' ran '{candidate}'",)
        reasons.append(f"not '{candidate}': {why}")
    return "numpy", (f"backend 'auto' ran 'numpy' ({'; '.join(reasons)})",)


def run_backend(name: str, run: BackendRun, notes: tuple[str, ...] = ()) -> Any:
    """Run ``run`` on the backend ``name``; ``notes`` are added to the trajectory's.

    Raises
    ------
    UnknownMethodError
        An unknown backend, naming the known ones and a close match.
    """
    from ..errors import UnknownMethodError
    from ..suggest import with_hint

    if name not in BACKENDS and name in _LOADERS:
        _LOADERS[name]()
    if not isinstance(name, str) or name not in BACKENDS:
        valid = backend_names()
        message = f"unknown simulation backend {name!r}; backends are: {', '.join(valid)}"
        raise UnknownMethodError(with_hint(message, str(name), valid))
    return with_notes(BACKENDS[name](run), notes)


def with_notes(traj: Any, notes: tuple[str, ...]) -> Any:
    """``traj`` (a Trajectory) with ``notes`` added to its own (itself without notes)."""
    if not notes:
        return traj
    import dataclasses

    return dataclasses.replace(traj, notes=(*traj.notes, *notes))
