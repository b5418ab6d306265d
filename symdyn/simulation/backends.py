"""Simulation backends other than NumPy, found by name: a registry later stages fill.

:func:`symdyn.simulation.simulate.simulate` steps the NumPy path itself; ``backend="c"`` (and
any other name registered here) hands the checked request, a :class:`BackendRun`, to the
function registered under that name. The registry imports nothing: the stage that implements a
backend registers it when it is imported (:mod:`symdyn.compiled.simulator` registers ``"c"``),
and the app layer (``symdyn/__init__.py``) registers a loader that imports it on first use, so
the simulation stage never imports a later stage. The module imports nothing heavy (the
types are for static tools only), so that registering a loader costs ``import symdyn`` nothing.

To add a backend: a function ``fn(run: BackendRun) -> Trajectory`` and
``register_backend(name, fn)`` at the import of its module.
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

__all__ = ["BACKENDS", "BackendRun", "backend_names", "register_backend", "register_loader",
           "run_backend"]  # fmt: skip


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


def register_backend(name: str, fn: Callable[[BackendRun], Any]) -> None:
    """Register ``fn`` as the backend ``name`` (done by the backend's module on import)."""
    BACKENDS[name] = fn


def register_loader(name: str, load: Callable[[], object]) -> None:
    """Register ``load``, which imports the module that registers backend ``name``."""
    _LOADERS[name] = load


def backend_names() -> tuple[str, ...]:
    """The backends :func:`run_backend` knows: ``"numpy"`` and every registered one."""
    return ("numpy", *sorted({*BACKENDS, *_LOADERS} - {"numpy"}))


def run_backend(name: str, run: BackendRun) -> Any:
    """Run ``run`` on the backend ``name``.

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
    return BACKENDS[name](run)
