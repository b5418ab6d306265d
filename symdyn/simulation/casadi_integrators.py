"""CasADi's integrators from the same model: ``casadi-rk``, ``cvodes``, ``idas``, ``collocation``.

The model's ``f`` and the input law are translated exactly to CasADi SX
(:mod:`symdyn.numeric.casadi`) and integrated on the simulation grid, returning the same
:class:`~symdyn.simulation.trajectory.Trajectory` as the hand-written methods. Time is carried as an
extra state ``t' = 1`` so that time-varying inputs are evaluated where each method evaluates
``f``: ``casadi-rk`` (one classical RK4 step per grid interval) then computes exactly what
the hand-written ``rk4`` does.

The input law must have a closed form (an :class:`~symdyn.simulation.inputs.Expression` of t and the
states, :class:`~symdyn.simulation.inputs.LinearFeedback`, or constants), optionally saturated;
Python
callables and sampled tables run with the hand-written methods only.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
import sympy as sp

from ..errors import DivergenceError, IntegratorError, ModelError
from ..model.model import TIME, Model
from ..model.params import BoundParams
from ..model.path_guards import check_path_singularities
from ..numeric.casadi import to_casadi
from ..suggest import with_hint
from .inputs import AbstractInput, Saturated, symbolic_law
from .step_check import CASADI_RK_STEPS
from .trajectory import Trajectory

__all__ = ["PLUGINS", "simulate_casadi"]

#: symdyn's method name -> CasADi plugin and options builder.
PLUGINS: dict[str, str] = {
    "casadi-rk": "rk",
    "cvodes": "cvodes",
    "idas": "idas",
    "collocation": "collocation",
}


def _options(method: str, tolerance: float) -> dict[str, Any]:
    if method == "casadi-rk":
        # one RK4 step per grid interval: the step that step_check judges
        return {"number_of_finite_elements": CASADI_RK_STEPS}
    if method == "collocation":
        return {"number_of_finite_elements": 1, "interpolation_order": 3,
                "collocation_scheme": "radau"}  # fmt: skip
    return {"abstol": tolerance, "reltol": tolerance}


def _closed_loop_f(model: Model, law: AbstractInput, params: BoundParams) -> sp.Matrix:
    u_exprs = symbolic_law(model, law, params)
    f = model.f_with_params(params)
    return f.xreplace(dict(zip(model.u, u_exprs)))


def _integrate(integrator: Any, row: np.ndarray, grid: np.ndarray, method: str) -> np.ndarray:
    """CasADi's integrator from ``row`` on the grid; its failure as an :class:`IntegratorError`."""
    try:
        return integrator(x0=np.append(row, grid[0]))["xf"].full()
    except RuntimeError as exc:  # e.g. cvodes' "too much work" near a singularity
        raise IntegratorError(
            f"{method}: CasADi's integrator failed on [{grid[0]:g}, {grid[-1]:g}] s from x0 = "
            f"{row.tolist()}: {exc}; a singularity of the model between grid points or a "
            "stiff system may be the cause: try a smaller dt, or a hand-written method "
            "(which stops at declared singularities)"
        ) from exc


def _check_grid(
    model: Model, grid: np.ndarray, X: np.ndarray, U: np.ndarray, p: np.ndarray, method: str
) -> None:
    """Refuse a path that reaches a declared singularity or a non-finite state on the grid."""
    paths = [(X, U)] if X.ndim == 2 else [(X[:, i], U[:, i]) for i in range(X.shape[1])]
    for Xi, Ui in paths:
        bad = np.flatnonzero(~np.isfinite(Xi).all(axis=1))
        end = int(bad[0]) if bad.size else len(grid)
        check_path_singularities(model, grid[:end], Xi[:end], Ui[:end], p, method)
        if bad.size:
            raise DivergenceError(
                f"{method}: the state became non-finite by t = {grid[end]:.9g} s (grid point "
                f"{end}); reduce dt or check the model there",
                step=end,
                t=float(grid[end]),
            )


def simulate_casadi(
    model: Model,
    x_start: np.ndarray,
    law: AbstractInput,
    grid: np.ndarray,
    method: str,
    params: Mapping[str, Any] | BoundParams | None = None,
    tolerance: float = 1e-10,
) -> Trajectory:
    """Integrate with a CasADi plugin on ``grid``; see the module docstring.

    Parameters
    ----------
    model : Model
    x_start : ndarray, shape (n,) or (N, n)
    law : AbstractInput
        With a closed form (see :func:`symdyn.simulation.inputs.symbolic_law`).
    grid : ndarray, shape (K + 1,)
        Output times, starting at 0.
    method : {"casadi-rk", "cvodes", "idas", "collocation"}
    params : mapping of str to float, or BoundParams, optional
        Checked once (:meth:`symdyn.Model.bind`).
    tolerance : float
        ``abstol`` and ``reltol`` of cvodes and idas.

    Returns
    -------
    Trajectory
    """
    if method not in PLUGINS:
        message = f"unknown CasADi method {method!r}; choose from {sorted(PLUGINS)}"
        raise ModelError(with_hint(message, str(method), PLUGINS))
    n = model.n_states
    f = _closed_loop_f(model, law, model.bind(params))
    xs = ca.SX.sym("x", n)
    tau = ca.SX.sym("t")
    symbols = {TIME: tau, **{s: xs[i] for i, s in enumerate(model.x)}}
    ode = ca.vertcat(to_casadi(sp.Matrix(f), symbols), 1)
    dae = {"x": ca.vertcat(xs, tau), "ode": ode}
    integrator = ca.integrator(
        "F", PLUGINS[method], dae, float(grid[0]), [float(t) for t in grid[1:]],
        _options(method, tolerance),
    )  # fmt: skip
    batch = x_start if x_start.ndim == 2 else x_start[None, :]
    start = time.perf_counter()
    runs = []
    n_evals = 0
    p = model.bind(params).array
    for row in batch:  # the start point of every row, before CasADi runs (symdyn.model.path_guards)
        check_path_singularities(model, grid[:1], row[None], law(grid[0], row)[None], p, method)
    for row in batch:
        out = _integrate(integrator, row, grid, method)
        runs.append(np.vstack([row, out[:n, :].T]))
        stats = integrator.stats()
        if method == "casadi-rk":
            n_evals += 4 * int(stats["n_call_step"])  # classical RK4: four stages per step
        else:
            n_evals += int(stats.get("nfevals", 0))
    wall = time.perf_counter() - start
    X = np.stack(runs, axis=1) if x_start.ndim == 2 else runs[0]
    U = np.stack([law(t, x) for t, x in zip(grid, X)])
    _check_grid(model, grid, X, U, p, method)
    if isinstance(law, Saturated):
        mask = np.stack([law.mask(t, x) for t, x in zip(grid, X)])
    else:
        mask = np.zeros(U.shape, dtype=bool)
    return Trajectory(
        t=grid, x=X, u=U,
        state_names=model.state_names, input_names=model.input_names,
        state_units=tuple(s.unit for s in model.states),
        input_units=tuple(i.unit for i in model.inputs),
        model=model.name, method=method, dt=float(grid[1] - grid[0]), saturated=mask,
        n_evals=n_evals, wall_time=wall,
        notes=("CasADi does not report f evaluations of collocation",)
        if method == "collocation" else (),
    )  # fmt: skip
