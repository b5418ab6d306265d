"""Numeric backends of a model's ``f``: generated from the same symbolic model, one module each.

- :mod:`symdyn.numeric.numpy`: ``f`` and its Jacobians as batched NumPy functions with common
  subexpressions computed once (the hot path of simulation).
- :mod:`symdyn.numeric.casadi`: the exact sympy -> CasADi translation, and ``f`` and its
  Jacobians as named ``casadi.Function`` objects (for optimisation and CasADi's integrators).

CasADi is imported only when a function of :mod:`symdyn.numeric.casadi` is called.
"""

from __future__ import annotations

from .casadi import CasadiSymbols as CasadiSymbols
from .casadi import UntranslatableError as UntranslatableError
from .casadi import casadi_jacobians as casadi_jacobians
from .casadi import casadi_rhs as casadi_rhs
from .casadi import casadi_symbols as casadi_symbols
from .casadi import to_casadi as to_casadi
from .numpy import NumpyRHS as NumpyRHS
from .numpy import ParametricRHS as ParametricRHS
from .numpy import numpy_rhs as numpy_rhs
from .numpy import parametric_rhs as parametric_rhs

__all__ = [
    "CasadiSymbols",
    "NumpyRHS",
    "ParametricRHS",
    "UntranslatableError",
    "casadi_jacobians",
    "casadi_rhs",
    "casadi_symbols",
    "numpy_rhs",
    "parametric_rhs",
    "to_casadi",
]
