"""The interface every fixed-step method implements.

A method advances a plain right-hand side ``rhs(t, x) -> dx/dt``; it knows nothing of models,
inputs or parameters (the caller folds the input into ``rhs`` and evaluates it at the stage
time it is given). To add a method:

1. subclass :class:`AbstractStepper` (or, for an explicit Runge-Kutta method, just write a
   :class:`~symdyn.simulation.integrators.tableau.ButcherTableau` and wrap it in
   :class:`~symdyn.simulation.integrators.explicit.ExplicitRungeKutta`);
2. set ``name`` (its registry name), ``order``, ``implicit`` and ``stability_limit``;
3. implement :meth:`AbstractStepper.step`, for ``x`` of shape ``(n,)`` and for a batch of shape
   ``(N, n)`` without Python loops over the batch, and
   :meth:`AbstractStepper.stability_polynomial`;
4. register an instance in :data:`symdyn.simulation.integrators.METHODS`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["RHS", "JAC", "AbstractStepper"]

#: ``rhs(t, x) -> dx/dt``, ``x`` of shape ``(n,)`` or ``(N, n)`` (a batch), same shape out.
RHS = Callable[[float, np.ndarray], np.ndarray]
#: ``jac(t, x) -> d rhs/dx``, shape ``(n, n)``, or ``(N, n, n)`` for a batch ``x``.
JAC = Callable[[float, np.ndarray], np.ndarray]


class AbstractStepper(ABC):
    """A fixed-step integration method: one step ``x_k -> x_{k+1}`` of ``x' = rhs(t, x)``.

    Attributes
    ----------
    name : str
        The name it is registered under (``"rk4"``).
    order : int
        The global order of accuracy.
    implicit : bool
        Whether a step solves an equation (and so needs the Jacobian ``jac``).
    stability_limit : float or None
        Explicit methods: the largest ``h = |lambda| dt`` with ``[-h, 0]`` inside the stability
        region ``|R(z)| <= 1``; None for A-stable methods.
    """

    name: str
    order: int
    implicit: bool
    stability_limit: float | None

    @abstractmethod
    def step(
        self, rhs: RHS, t: float, x: np.ndarray, dt: float, jac: JAC | None = None
    ) -> tuple[np.ndarray, int]:
        """One step from ``(t, x)`` to ``t + dt``.

        Parameters
        ----------
        rhs : callable
            ``rhs(t, x) -> dx/dt``.
        t : float
        x : numpy.ndarray, shape (n,) or (N, n)
        dt : float
        jac : callable, optional
            ``jac(t, x) -> d rhs/dx``; required by implicit methods.

        Returns
        -------
        x_next : numpy.ndarray, same shape as x
        n_rhs : int
            How many times ``rhs`` was called.
        """

    @abstractmethod
    def stability_polynomial(self, z: Any) -> Any:
        """The stability function ``R(z)``: one step of ``x' = lambda x`` is ``x R(lambda dt)``.

        ``z`` may be a number (real or complex), a NumPy array (elementwise) or a sympy
        expression (exact result).
        """

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}, order {self.order}>"
