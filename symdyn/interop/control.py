"""The hand-off to python-control: ``StateSpace`` from a linearisation or a discretisation,
``NonlinearIOSystem`` from a model, and LQR (continuous and discrete) with the checks
python-control leaves out.

python-control is imported inside the functions, never at module level: symdyn's core (and
``import symdyn.interop``) must work, and stay fast, without it.

Two coordinate systems meet here, and the two systems differ on purpose:

- :func:`to_ss` is the *linearisation*: its states, inputs and outputs are the deviations
  ``dx = x - x0`` and ``du = u - u0`` from the linearisation point, named like the model's.
- :func:`to_nlsys` is the *model itself*: absolute ``x`` and ``u``, the same names.

python-control's ``StateSpace`` is ``dx' = A dx + B du``; it has no affine term, so the offset
``f0 = f(x0, u0)`` of a point that is not an equilibrium cannot be carried silently. :func:`to_ss`
refuses such a point unless asked (``allow_offset=True``) to carry ``f0`` as an extra input
column, :data:`OFFSET_INPUT`, to be held at 1. A :class:`~symdyn.linear.discretize.Discretization`
follows the same policy with its discrete offset, ``dx_{k+1} = Ad dx_k + Bd du_k + offset``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import sympy as sp

from ..errors import ModelError, ShapeError, SymbolicMatrixError
from ..linear.discretize import Discretization
from ..linear.linearize import EQUILIBRIUM_TOLERANCE, Linearization
from ..model.model import Model

if TYPE_CHECKING:  # annotations only: the import itself is deferred to the functions
    import control

__all__ = ["OFFSET_INPUT", "dlqr", "lqr", "to_nlsys", "to_ss"]

#: Name of the extra input that carries ``f0`` in ``to_ss(..., allow_offset=True)``.
OFFSET_INPUT = "f0_offset"

# PBH rank test: a singular value of [A - lambda I, B] at or below this (relative to the size
# of [A, B]) counts as zero. sqrt(machine epsilon): eigenvalues of a defective A (the
# quadrotor's chains of integrators) are only accurate to about that.
_PBH_TOLERANCE = float(np.sqrt(np.finfo(float).eps))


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
    ``C``, ``D``. Names come from the linearisation it was made from
    (:func:`symdyn.discretize_linearization`); :func:`symdyn.discretize` of bare matrices
    gets python-control's default names.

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
        source = d.linearization
        model = source.model if source is not None else None
        states = list(source.state_names) if source is not None else [f"x[{i}]" for i in range(n)]
        inputs = list(source.input_names) if source is not None else [f"u[{i}]" for i in range(m)]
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
    model: Model, *, params: Mapping[str, float] | None = None
) -> control.NonlinearIOSystem:
    """A python-control ``NonlinearIOSystem`` that integrates the model's own ``f``.

    The update function is ``updfcn(t, x, u, params) -> model.evaluate(x, u, params, t)``
    (python-control's signature), in absolute states and inputs (not deviations); the outputs
    are the states. States, inputs and outputs carry the model's names.

    Parameters
    ----------
    model : Model
    params : mapping of str to float, optional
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


def _weight(value: Any, size: int, name: str, *, definite: bool) -> np.ndarray:
    M = np.array(value, dtype=float)
    if M.shape != (size, size):
        raise ShapeError(f"{name} must have shape ({size}, {size}), got {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ShapeError(f"{name} holds NaN or infinity")
    if not np.allclose(M, M.T, rtol=1e-12, atol=0.0):
        raise ModelError(f"{name} must be symmetric")
    smallest = float(np.linalg.eigvalsh(M).min()) if size else 0.0
    scale = float(np.abs(M).max(initial=0.0))
    # python-control accepts an indefinite Q or R and returns a gain that means nothing.
    if definite and smallest <= 1e-12 * scale:
        raise ModelError(
            f"{name} must be positive definite; its smallest eigenvalue is {smallest:.3g}"
        )
    if not definite and smallest < -1e-12 * scale:
        raise ModelError(
            f"{name} must be positive semidefinite; its smallest eigenvalue is {smallest:.3g}"
        )
    return M


def _check_stabilizable(
    A: np.ndarray, B: np.ndarray, model: str, state_names: list[str], *, discrete: bool = False
) -> None:
    """PBH test: every unstable eigenvalue (Re >= 0, or |z| >= 1 when ``discrete``) must have
    rank [A - lambda I, B] = n."""
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    problems: list[str] = []
    seen: list[complex] = []
    for lam in np.linalg.eigvals(A):
        stable = (
            abs(lam) < 1.0 - _PBH_TOLERANCE * scale
            if discrete
            else lam.real < -_PBH_TOLERANCE * scale
        )
        if stable or any(abs(lam - s) <= 1e-6 * scale for s in seen):
            continue
        seen.append(lam)
        U, sigma, _ = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]))
        # Left singular vectors of the (near-)zero singular values span the modes that no
        # input reaches: name the states they are made of.
        null = U[:, sigma <= _PBH_TOLERANCE * scale]
        if null.shape[1] == 0:
            continue
        weight = np.abs(null).max(axis=1)
        states = [state_names[i] for i in np.flatnonzero(weight > 0.1 * weight.max())]
        problems.append(f"eigenvalue {complex(lam):.6g} (states {', '.join(states)})")
    if problems:
        raise ModelError(
            f"model {model!r}: (A, B) is not stabilizable, no input reaches the mode(s) with "
            f"{'; '.join(problems)} and {'|z| >= 1' if discrete else 'Re >= 0'}, so no LQR "
            "gain exists. Reduce the linearisation to the controllable states "
            "(lin.reduce([...])) or change the point or the parameters"
        )


def _undetectable_message(model: str, what: str, *, discrete: bool = False) -> str:
    where = "the unit circle" if discrete else "the imaginary axis"
    return (
        f"model {model!r}: no stabilizing LQR solution ({what}); (A, B) is stabilizable, "
        f"so a mode on {where} is not seen by Q (A, Q not detectable): weight those "
        "states in Q"
    )


def lqr(
    lin: Linearization, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The LQR gain of a linearisation: ``control.lqr`` after the checks it does not make.

    Minimises ``integral(dx' Q dx + du' R du) dt`` for ``dx' = A dx + B du``; the control law is
    ``u = u0 - K (x - x0)``. Before calling ``control.lqr`` it refuses what would give a
    meaningless gain or python-control's bare "Failed to find a finite solution": a symbolic
    linearisation or one at a point that is not an equilibrium (through :func:`to_ss`),
    ``Q`` not symmetric positive semidefinite or ``R`` not symmetric positive definite, and an
    ``(A, B)`` that is not stabilizable, naming the states of the unreachable modes. It also
    checks the result: python-control can return ``K = 0`` and a marginally stable loop
    without an error when ``Q`` leaves a marginal mode unweighted.

    Parameters
    ----------
    lin : Linearization
        Numeric, at an equilibrium.
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite, in the order of ``lin.state_names``.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite, in the order of ``lin.input_names``.

    Returns
    -------
    K : ndarray, shape (m, n)
        Gain; rows follow ``lin.input_names``, columns ``lin.state_names``.
    S : ndarray, shape (n, n)
        Stabilizing solution of ``A' S + S A - S B R^-1 B' S + Q = 0``.
    E : ndarray, shape (n,)
        Closed-loop eigenvalues, of ``A - B K``.

    Raises
    ------
    ModelError
        Symbolic or non-equilibrium linearisation, weights that are not (semi)definite or
        symmetric, ``(A, B)`` not stabilizable, or no stabilizing solution (a marginal mode
        that ``Q`` does not weight).
    ShapeError
        Weights of the wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import linearize, load_model
    >>> K, S, E = lqr(linearize(load_model("quadrotor"), "hover"), np.eye(12), np.eye(4))
    >>> K.shape, bool((E.real < 0).all())
    ((4, 12), True)

    The same gain straight from python-control, without the checks:
    ``control.lqr(to_ss(lin), Q, R)``.
    """
    import control

    sys = to_ss(lin)
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    Qm = _weight(Q, A.shape[0], "Q", definite=False)
    Rm = _weight(R, B.shape[1], "R", definite=True)
    _check_stabilizable(A, B, lin.model, list(lin.state_names))
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    try:
        K, S, E = control.lqr(A, B, Qm, Rm)
    except np.linalg.LinAlgError as exc:
        raise ModelError(_undetectable_message(lin.model, str(exc))) from exc
    # With a mode on the imaginary axis that Q does not see, python-control (scipy's ARE
    # solver) may return K = 0 and the open-loop poles without any error: check the result.
    if np.asarray(E).real.max(initial=-np.inf) >= -_PBH_TOLERANCE * scale:
        raise ModelError(
            _undetectable_message(lin.model, f"closed-loop eigenvalues {np.asarray(E)}")
        )
    return np.asarray(K), np.asarray(S), np.asarray(E)


def dlqr(
    d: Discretization, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discrete LQR gain of a discretisation: ``control.dlqr`` after the checks of :func:`lqr`.

    Minimises ``sum_k (dx_k' Q dx_k + du_k' R du_k)`` for ``dx_{k+1} = Ad dx_k + Bd du_k``;
    the control law, held over each step, is ``u_k = u0 - K (x_k - x0)``. As :func:`lqr`, it
    refuses (through :func:`to_ss`) a symbolic discretisation or one at a point that is not an
    equilibrium, weights that are not symmetric (semi)definite, an ``(Ad, Bd)`` that is not
    stabilizable (modes with ``|z| >= 1`` that no input reaches, named by their states), and
    checks that the closed loop is stable (python-control does not).

    Parameters
    ----------
    d : Discretization
        Numeric, from :func:`symdyn.discretize_linearization` at an equilibrium (or
        :func:`symdyn.discretize`), by any method but ``"foh"``: the first-order hold's state
        is ``xi_k = x_k - Bd1 u_k``, not ``x_k``, so ``u_k = u0 - K (x_k - x0)`` would not be
        the law the gain was designed for.
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite, in the order of the state names.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite, in the order of the input names.

    Returns
    -------
    K : ndarray, shape (m, n)
        Gain; rows follow the inputs, columns the states.
    S : ndarray, shape (n, n)
        Stabilizing solution of ``Ad' S Ad - S - Ad' S Bd (R + Bd' S Bd)^-1 Bd' S Ad + Q = 0``.
    E : ndarray, shape (n,)
        Closed-loop eigenvalues, of ``Ad - Bd K`` (inside the unit circle).

    Raises
    ------
    ModelError
        A first-order hold, a non-equilibrium point, weights that are not (semi)definite or
        symmetric, ``(Ad, Bd)`` not stabilizable, or no stabilizing solution (a mode on the
        unit circle that ``Q`` does not weight).
    SymbolicMatrixError
        A discretisation that still holds free symbols (``Discretization.evaluate`` it).
    ShapeError
        Weights of the wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> from symdyn import discretize_linearization, linearize, load_model
    >>> d = discretize_linearization(linearize(load_model("quadrotor"), "hover"), 0.01)
    >>> K, S, E = dlqr(d, np.eye(12), np.eye(4))
    >>> K.shape, bool((np.abs(E) < 1).all())
    ((4, 12), True)

    The same gain straight from python-control, without the checks:
    ``control.dlqr(to_ss(d), Q, R)``.
    """
    import control

    if not isinstance(d, Discretization):
        raise ModelError(
            f"dlqr needs a Discretization (symdyn.discretize_linearization(lin, dt)), not "
            f"{type(d).__name__}; for a continuous linearisation use symdyn.lqr"
        )
    sys = to_ss(d)
    if d.Bd1 is not None:
        raise ModelError(
            f"model {sys.name!r}: dlqr needs the state x_k itself, but a first-order hold's "
            "state is xi_k = x_k - Bd1 u_k; discretise with method='zoh' (the input held over "
            "each step, as u_k = u0 - K (x_k - x0) is)"
        )
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    Qm = _weight(Q, A.shape[0], "Q", definite=False)
    Rm = _weight(R, B.shape[1], "R", definite=True)
    _check_stabilizable(A, B, sys.name, list(sys.state_labels), discrete=True)
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    try:
        K, S, E = control.dlqr(A, B, Qm, Rm)
    except np.linalg.LinAlgError as exc:
        raise ModelError(_undetectable_message(sys.name, str(exc), discrete=True)) from exc
    # as in lqr: a mode on the unit circle that Q does not see may come back unmoved, silently
    if np.abs(np.asarray(E)).max(initial=0.0) >= 1.0 - _PBH_TOLERANCE * scale:
        raise ModelError(
            _undetectable_message(
                sys.name, f"closed-loop eigenvalues {np.asarray(E)}", discrete=True
            )
        )
    return np.asarray(K), np.asarray(S), np.asarray(E)
