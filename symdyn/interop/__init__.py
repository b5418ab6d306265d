"""Hand-offs from symdyn to other tools, one module per tool.

Each module imports its tool only when one of its functions is called, so importing symdyn (or
this package) never requires, or pays for, the tool itself.

- :mod:`symdyn.interop.control`: python-control ``StateSpace`` (continuous, or discrete from a
  ``Discretization``) and ``NonlinearIOSystem`` objects, and LQR and discrete LQR with
  symdyn's checks.
"""

from __future__ import annotations

from .control import OFFSET_INPUT as OFFSET_INPUT
from .control import dlqr as dlqr
from .control import lqr as lqr
from .control import to_nlsys as to_nlsys
from .control import to_ss as to_ss

__all__ = ["OFFSET_INPUT", "dlqr", "lqr", "to_nlsys", "to_ss"]
