"""python-control systems of a linearisation, a discretisation or a model.

Two coordinate systems meet here, and the two systems differ on purpose:

- :func:`to_ss` is the *linearisation*: its states, inputs and outputs are the deviations
  ``dx = x - x0`` and ``du = u - u0`` from the linearisation point, named like the model's.
- :func:`to_nlsys` is the *model itself*: absolute ``x`` and ``u``, the same names.

python-control's ``StateSpace`` is ``dx' = A dx + B du``; it has no affine term, so the offset
``f0 = f(x0, u0)`` of a point that is not an equilibrium cannot be carried silently. :func:`to_ss`
refuses such a point unless asked (``allow_offset=True``) to carry ``f0`` as an extra input
column, :data:`OFFSET_INPUT`, to be held at 1. A :class:`~symdyn.linear.discretize.Discretization`
follows the same policy with its discrete offset, ``dx_{k+1} = Ad dx_k + Bd du_k + offset``.

python-control is imported inside the functions (see :mod:`symdyn.interop.control`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import sympy as sp

from ...errors import ModelError, SymbolicMatrixError
from ...linear.discretize import Discretization
from ...linear.linearize import EQUILIBRIUM_TOLERANCE, Linearization
from ...model.model import Model
from ...model.params import BoundParams

if TYPE_CHECKING:  # annotations only: the import itself is deferred to the functions
    import control

__all__ = ["OFFSET_INPUT", "to_nlsys", "to_ss"]

#: Name of the extra input that carries ``f0`` in ``to_ss(..., allow_offset=True)``.
OFFSET_INPUT = "f0_offset"


def _numeric(lin: Linearization, what: str) -> None:
    if lin.symbolic:
        raise ModelError(
            f"{what} needs a numeric Linearization, but the one of model {lin.model!r} is "
            "symbolic (from linearize_symbolic); use symdyn.linearize(model, ...) with "
            "numeric parameter values instead"
        )


def _numeric_discretization(d: Discretization, what: str) -> Discretization:
    """``d`` with float matrices; a symbolic one is refused while it holds free symbols."""
    parts = (d.Ad, d.Bd, d.Bd1, d.offset, d.dt)
    exact = [part for part in parts if isinstance(part, (sp.Basic, sp.MatrixBase))]
    free = sorted({str(s) for part in exact for s in part.free_symbols})
    if free:
        example = ", ".join(f"{name!r}: ..." for name in free)
        raise SymbolicMatrixError(
            f"{what} needs numbers, but this Discretization is symbolic in {', '.join(free)}: "
            f"evaluate it first, d.evaluate({{{example}}}), or discretise a numeric "
            "symdyn.linearize(model, ...)"
        )
    return d.evaluate({}) if exact else d


def _discrete_offset_rows(d: Discretization) -> list[int]:
    """Rows of a non-zero offset, judged as the continuous :func:`to_ss` judges ``f0``.

    From a numeric linearisation the rows are those of ``f0`` beyond the tolerance of
    ``Linearization.is_equilibrium`` (round-off at a trimmed point is no offset); otherwise
    (a symbolic linearisation, whose offset exists only where ``f0`` is not identically zero,
    or none) the rows where the offset is not exactly zero.
    """
    if d.offset is None:
        return []
    lin = d.linearization
    if lin is not None and not lin.symbolic:
        return _offset_rows(lin)
    return [i for i, v in enumerate(np.asarray(d.offset, dtype=float)) if v != 0.0]


def _discrete_names(d: Discretization) -> tuple[list[str], list[str]]:
    """The state and input names of a discretisation
    (:attr:`~symdyn.linear.discretization.Discretization.state_names`, ``input_names``: its
    linearisation's, else ``x1..``, ``u1..`` as its printout names them)."""
    return list(d.state_names), list(d.input_names)


def _offset_rows(lin: Linearization) -> list[int]:
    """Rows where ``f0`` is not zero, to the tolerance ``Linearization.is_equilibrium`` uses."""
    scale = 1.0 + float(np.max(np.abs(lin.x0), initial=0.0))
    return [i for i, v in enumerate(lin.f0) if abs(v) > EQUILIBRIUM_TOLERANCE * scale]


def _unaffected_states(lin: Linearization, moving: list[int]) -> list[str]:
    """The largest set of states that neither move at the point nor depend on one that does.

    Exactly the states ``Linearization.reduce`` accepts and whose reduced ``f0`` is zero, so the
    error message can suggest a reduction that works (the bicycle's ``["y", "theta"]``).
    """
    keep = set(range(len(lin.state_names))) - set(moving)
    changed = True
    while changed:
        changed = False
        for i in sorted(keep):
            if any(lin.A[i, j] != 0 for j in range(len(lin.state_names)) if j not in keep):
                keep.discard(i)
                changed = True
    return [lin.state_names[i] for i in sorted(keep)]


def _not_equilibrium_message(lin: Linearization, moving: list[int]) -> str:
    shown = ", ".join(f"d({lin.state_names[i]})/dt = {lin.f0[i]:.6g}" for i in moving)
    keep = _unaffected_states(lin, moving)
    reduce_hint = (
        f"keep the states the offset does not reach with lin.reduce({keep!r}), " if keep else ""
    )
    return (
        f"model {lin.model!r}: the point is not an equilibrium, f0 = f(x0, u0) = "
        f"{np.array2string(np.asarray(lin.f0), precision=6)} ({shown}); a python-control "
        "StateSpace has no affine term, so x' = f0 + A (x - x0) + B (u - u0) cannot be handed "
        f"over without losing f0. Linearise at a trimmed point (symdyn.trim), {reduce_hint}"
        f"or pass allow_offset=True to carry f0 as the extra input {OFFSET_INPUT!r} held at 1"
    )


def _discrete_offset_message(d: Discretization, model: str | None, moving: list[int]) -> str:
    lin = d.linearization
    reduce_hint = ""
    if lin is not None and not lin.symbolic:
        keep = _unaffected_states(lin, moving)
        if keep:
            reduce_hint = f"discretise lin.reduce({keep!r}) (the states the offset misses), "
    return (
        f"model {model!r}: the discretised point is not an equilibrium, dx_(k+1) = Ad dx_k + "
        f"Bd du_k + offset with offset = {np.array2string(np.asarray(d.offset), precision=6)}; "
        "a python-control StateSpace has no affine term, so the offset cannot be handed over "
        f"without losing it. Discretise a linearisation at a trimmed point (symdyn.trim), "
        f"{reduce_hint}or pass allow_offset=True to carry the offset as the extra input "
        f"{OFFSET_INPUT!r} held at 1"
    )


def to_ss(
    lin: Linearization | Discretization,
    *,
    outputs: Literal["states"] = "states",
    allow_offset: bool = False,
) -> control.StateSpace:
    """A python-control ``StateSpace`` of a numeric linearisation, in deviation coordinates.

    The system is ``dx' = A dx + B du``, ``y = dx`` with ``dx = x - x0`` and ``du = u - u0``
    (``C = I``, ``D = 0``); its states, inputs and outputs carry the model's state and input
    names (the outputs are named like the states), and its name is the model's.

    A :class:`~symdyn.linear.discretize.Discretization` gives the discrete-time system
    ``dx_{k+1} = Ad dx_k + Bd du_k``, ``y_k = dx_k`` with ``dt`` set: ``C = I`` and ``D = 0``,
    except first-order hold, whose state is ``xi_k = x_k - Bd1 u_k`` so that ``D = Bd1``
    (as ``control.c2d(sys, dt, "foh")``). For ``"tustin"`` and ``"backward-euler"`` the
    output is the state itself with the input held over each step (symdyn's convention, see
    ``Discretization``), where ``control.c2d`` pairs the same ``Ad``, ``Bd`` with another
    ``C``, ``D``. Names are the discretisation's own where it carries them, else those of the
    linearisation it was made from (:func:`symdyn.discretize_linearization`); bare matrices
    (:func:`symdyn.discretize`) get python-control's default names ``x[i]`` and ``u[i]``.

    Parameters
    ----------
    lin : Linearization or Discretization
        From :func:`symdyn.linearize` (numbers, not symbols), or from
        :func:`symdyn.discretize_linearization` or :func:`symdyn.discretize`; a symbolic
        discretisation must be evaluated at numbers first (``Discretization.evaluate``).
    outputs : {"states"}
        What the outputs are; only the full state ``dx`` for now.
    allow_offset : bool
        Hand over a point that is not an equilibrium (``f0 = f(x0, u0) != 0``). The system then
        has one input more, :data:`OFFSET_INPUT` (``"f0_offset"``), last, whose ``B`` column is
        ``f0`` and whose ``D`` column is zero: holding that input at 1 gives exactly
        ``dx' = f0 + A dx + B du``. The column is added whenever ``allow_offset=True``, at an
        equilibrium too (then it is ``f0``, zero to tolerance), so the shape of the result
        does not depend on the point. Do not design feedback on that input: it is a known
        constant, not a control (:func:`lqr` refuses such points). For a discretisation the
        column is its ``offset`` (the discretised ``f0``), and it is refused where ``f0`` is
        (first-order hold with an offset is refused outright: its ``D`` column is not kept).

    Returns
    -------
    control.StateSpace
        ``n`` states, ``m`` inputs (``m + 1`` with ``allow_offset=True``) and ``n`` outputs;
        continuous time, or discrete with ``dt`` the time step of a discretisation.

    Raises
    ------
    ModelError
        For a symbolic linearisation; at a point that is not an equilibrium (``f0 != 0`` beyond
        the tolerance of ``Linearization.is_equilibrium``) unless ``allow_offset=True``; for an
        ``outputs`` other than ``"states"``; if the model has an input called ``"f0_offset"``.
    SymbolicMatrixError
        For a discretisation that still holds free symbols (evaluate it first).

    Notes
    -----
    At an equilibrium ``f0`` is zero only to tolerance, and what is left of it (round-off) is
    dropped unless ``allow_offset=True``.

    Examples
    --------
    >>> from symdyn import linearize, load_model
    >>> sys = to_ss(linearize(load_model("quadrotor"), "hover"))
    >>> sys.nstates, sys.input_labels
    (12, ['T1', 'T2', 'T3', 'T4'])
    >>> import warnings
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")  # NonEquilibriumWarning: driving straight
    ...     lin = linearize(load_model("bicycle"), "straight")
    >>> to_ss(lin, allow_offset=True).input_labels
    ['delta', 'f0_offset']
    >>> to_ss(lin.reduce(["y", "theta"])).A.tolist()
    [[0.0, 1.0], [0.0, 0.0]]
    >>> from symdyn import discretize_linearization
    >>> sysd = to_ss(discretize_linearization(lin.reduce(["y", "theta"]), 0.1))
    >>> sysd.dt, sysd.B.ravel().round(6).tolist()   # [v dt^2 / (2 L), v dt / L], v = L = 1
    (0.1, [0.005, 0.1])
    """
    import control

    if outputs != "states":
        raise ModelError(f"outputs must be 'states' (y = x - x0), not {outputs!r}")
    if isinstance(lin, Discretization):
        d = _numeric_discretization(lin, "to_ss")
        A, B = np.array(d.Ad, dtype=float), np.array(d.Bd, dtype=float)
        n, m = B.shape
        D = np.zeros((n, m)) if d.Bd1 is None else np.array(d.Bd1, dtype=float)
        model = d.linearization.model if d.linearization is not None else None
        states, inputs = _discrete_names(d)
        offset = np.zeros(n) if d.offset is None else np.asarray(d.offset, dtype=float)
        moving = _discrete_offset_rows(d)
        if moving and not allow_offset:
            raise ModelError(_discrete_offset_message(d, model, moving))
        if moving and d.Bd1 is not None:
            raise ModelError(
                f"model {model!r}: a first-order hold with an offset cannot be handed over (the "
                "offset's D column, its Gamma2, is not kept); discretise with method='zoh'"
            )
        dt: float = float(d.dt)
    else:
        _numeric(lin, "to_ss")
        A = np.array(lin.A, dtype=float)
        B = np.array(lin.B, dtype=float).reshape(A.shape[0], len(lin.input_names))
        n = A.shape[0]
        D = np.zeros(B.shape)
        model, states, inputs = lin.model, list(lin.state_names), list(lin.input_names)
        offset = np.asarray(lin.f0, dtype=float)
        moving = _offset_rows(lin)
        if moving and not allow_offset:
            raise ModelError(_not_equilibrium_message(lin, moving))
        dt = 0.0  # python-control's continuous time
    if allow_offset:
        if OFFSET_INPUT in inputs:
            raise ModelError(
                f"model {model!r} has an input called {OFFSET_INPUT!r}, the name to_ss "
                "gives the offset input; rename that input to use allow_offset=True"
            )
        B = np.column_stack([B, offset])
        D = np.column_stack([D, np.zeros(n)])
        inputs.append(OFFSET_INPUT)
    return control.ss(
        A, B, np.eye(n), D, dt, states=states, inputs=inputs, outputs=list(states), name=model
    )


def to_nlsys(
    model: Model, *, params: Mapping[str, float] | BoundParams | None = None
) -> control.NonlinearIOSystem:
    """A python-control ``NonlinearIOSystem`` that integrates the model's own ``f``.

    The update function is ``updfcn(t, x, u, params) -> model.evaluate(x, u, params, t)``
    (python-control's signature), in absolute states and inputs (not deviations); the outputs
    are the states. States, inputs and outputs carry the model's names.

    Parameters
    ----------
    model : Model
    params : mapping of str to float, or BoundParams, optional
        Overrides of the default parameter values; checked here, once, and stored as the
        system's ``params``. python-control's ``params=`` of a simulation (e.g.
        ``input_output_response(sys, ..., params={"m": 1.2})``) updates them, and
        ``model.evaluate`` checks those as well.

    Returns
    -------
    control.NonlinearIOSystem
        Continuous time, ``n`` states, ``m`` inputs, ``n`` outputs, named ``model.name``.

    Raises
    ------
    ParameterError
        For unknown or invalid parameter values (here, or during a simulation).

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import load_model
    >>> quad = load_model("quadrotor")
    >>> sys = to_nlsys(quad, params={"m": 1.2})
    >>> x0, u0 = quad.operating_point_values("hover", {"m": 1.2})
    >>> float(np.abs(sys.dynamics(0.0, x0, u0)).max())   # hover is an equilibrium
    0.0
    """
    import control

    values = model.param_values(params)

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: Mapping[str, Any]) -> np.ndarray:
        # evaluate() keeps the model's checks (shapes, NaN, gimbal lock); the parameter
        # constraints are cached per parameter vector, so repeated calls stay cheap.
        return model.evaluate(x, u, params, t)

    names = list(model.state_names)
    return control.nlsys(
        updfcn,
        None,
        states=names,
        inputs=list(model.input_names),
        outputs=names,
        params=values,
        name=model.name,
    )
