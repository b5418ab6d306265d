"""The hand-off to python-control: ``StateSpace`` from a linearisation or a discretisation,
``NonlinearIOSystem`` from a model, and LQR (continuous and discrete) with the checks
python-control leaves out.

python-control is imported inside the functions, never at module level: symdyn's core (and
``import symdyn.interop``) must work, and stay fast, without it.

The hand-off is three modules: :mod:`.systems` (``StateSpace`` and ``NonlinearIOSystem``),
:mod:`.regulator` (LQR and discrete LQR) and :mod:`.estimator` (``dlqe``, observability);
every public name is re-exported here.
"""

from __future__ import annotations

from .estimator import Observability as Observability
from .estimator import dlqe as dlqe
from .estimator import observability as observability
from .regulator import dlqr as dlqr
from .regulator import lqr as lqr
from .systems import OFFSET_INPUT as OFFSET_INPUT
from .systems import to_nlsys as to_nlsys
from .systems import to_ss as to_ss

__all__ = [
    "OFFSET_INPUT", "Observability", "dlqe", "dlqr", "lqr", "observability", "to_nlsys", "to_ss",
]  # fmt: skip
