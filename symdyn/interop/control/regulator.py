"""LQR and discrete LQR with the checks python-control leaves out.

Symmetric (semi)definite weights, an ``(A, B)`` that is stabilizable (naming the states of the
modes no input reaches), and a closed loop that is stable: python-control's ``lqr`` and
``dlqr`` check none of these and return a gain that means nothing, or fail with a bare
"Failed to find a finite solution".

python-control is imported inside the functions (see :mod:`symdyn.interop.control`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import ModelError
from ...linear.discretize import Discretization
from ...linear.linearize import Linearization
from ...linear.matrix_checks import covariance
from .systems import to_ss

__all__ = ["dlqr", "lqr"]

# PBH rank test: a singular value of [A - lambda I, B] at or below this (relative to the size
# of [A, B]) counts as zero. sqrt(machine epsilon): eigenvalues of a defective A (the
# quadrotor's chains of integrators) are only accurate to about that.
_PBH_TOLERANCE = float(np.sqrt(np.finfo(float).eps))


def _weight(value: Any, size: int, name: str, *, definite: bool) -> np.ndarray:
    # python-control accepts an indefinite Q or R and returns a gain that means nothing
    return covariance(value, size, name, definite=definite)


def _pbh_modes(
    A: np.ndarray,
    B: np.ndarray,
    state_names: list[str],
    *,
    discrete: bool = False,
    unstable_only: bool = True,
) -> list[tuple[complex, list[str]]]:
    """PBH test: the unstable eigenvalues (Re >= 0, or |z| >= 1 when ``discrete``; every
    eigenvalue unless ``unstable_only``) where rank [A - lambda I, B] < n, each with the
    states its unreachable mode is made of.

    For the dual test (observability of ``(A, C)``) pass ``A.T, C.T``: the left null vector of
    ``[A' - lambda I, C']`` is then an eigenvector of ``A`` that ``C`` does not see, so the states
    named are those of the unobservable mode.
    """
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, B]), 2)))
    modes: list[tuple[complex, list[str]]] = []
    seen: list[complex] = []
    for lam in np.linalg.eigvals(A):
        stable = (
            abs(lam) < 1.0 - _PBH_TOLERANCE * scale
            if discrete
            else lam.real < -_PBH_TOLERANCE * scale
        )
        if (stable and unstable_only) or any(abs(lam - s) <= 1e-6 * scale for s in seen):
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
        modes.append((complex(lam), states))
    return modes


def _check_stabilizable(
    A: np.ndarray, B: np.ndarray, model: str, state_names: list[str], *, discrete: bool = False
) -> None:
    """PBH test: every unstable eigenvalue (Re >= 0, or |z| >= 1 when ``discrete``) must have
    rank [A - lambda I, B] = n."""
    problems = [
        f"eigenvalue {lam:.6g} (states {', '.join(states)})"
        for lam, states in _pbh_modes(A, B, state_names, discrete=discrete)
    ]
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
