"""The steady-state Kalman estimator (``dlqe``) and observability, with the checks
python-control leaves out.

python-control's ``dlqe`` hands any ``A, G, C, QN, RN`` of the right shapes to scipy's Riccati
solver. When an unstable mode is invisible to every measurement, or a mode on the unit circle
gets no process noise, it returns a gain whose estimator error never decays, and raises no
error: the ZOH double integrator with ``G = 0`` gives ``L = 0`` and ``E = [1, 1]``.
:func:`dlqe` refuses both cases before and after the solve, and names the modes by their
states. python-control also requires ``G QN G'`` to be symmetric to an absolute machine
epsilon, which the rounding of the product can break: it then fails with "QN must be a
symmetric matrix" (a random 4-state system with two noises is enough). :func:`dlqe` hands it
the symmetrised product instead.

:func:`observability` gives the rank of the observability matrix, the PBH
(Popov-Belevitch-Hautus) unobservable modes and, for a stable ``A``, the infinite-horizon
Gramian.

The rank tests use the tolerance of the PBH test in :mod:`.regulator` (sqrt(machine epsilon),
relative). python-control is imported inside the functions (see
:mod:`symdyn.interop.control`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ModelError, ShapeError
from ...linear.discretization import Discretization, read_only
from ...linear.linearize import Linearization
from ...linear.matrix_checks import numeric_array
from .regulator import _PBH_TOLERANCE, _pbh_modes, _weight
from .systems import _numeric, _numeric_discretization

__all__ = ["Observability", "dlqe", "observability"]

_HINT = "give numbers (substitute the symbols first, or evaluate the Discretization)"


def _real_matrix(value: Any, name: str, shape: tuple[int | None, int | None]) -> np.ndarray:
    """``value`` as a finite real 2-D array; ``None`` in ``shape`` accepts any size >= 1."""
    M = numeric_array(value, name, _HINT)
    if np.iscomplexobj(M):
        raise ShapeError(f"{name} must be real")
    wanted = ", ".join("any" if s is None else str(s) for s in shape)
    if M.ndim != 2 or 0 in M.shape or any(s is not None and s != k for s, k in zip(shape, M.shape)):
        raise ShapeError(f"{name} must be a 2-D array of shape ({wanted}), got shape {M.shape}")
    return M


def _measurement(C: Any, n: int) -> np.ndarray:
    """``C`` of shape (p, n); a 1-D ``C`` is one measurement, as python-control reads it."""
    M = numeric_array(C, "C", _HINT)
    return _real_matrix(M.reshape(1, -1) if M.ndim == 1 else M, "C", (None, n))


def _system(A: Any, what: str, discrete: bool | None) -> tuple[np.ndarray, list[str], str, bool]:
    """``(A, state names, who (for messages), discrete)`` of an array, a Linearization or a
    Discretization."""
    if isinstance(A, Discretization):
        if discrete is False:
            raise ModelError(
                f"{what}: a Discretization is discrete-time (its Ad); leave discrete out, or "
                "pass its continuous Linearization instead"
            )
        d = _numeric_discretization(A, what)
        model = d.linearization.model if d.linearization is not None else None
        who = f"model {model!r}" if model is not None else what
        return np.asarray(d.Ad, dtype=float), list(d.state_names), who, True
    if isinstance(A, Linearization):
        if discrete:
            raise ModelError(
                f"{what}: a Linearization is continuous-time (its A); for the discrete "
                "system pass symdyn.discretize_linearization(lin, dt)"
            )
        _numeric(A, what)
        return np.asarray(A.A, dtype=float), list(A.state_names), f"model {A.model!r}", False
    M = _real_matrix(A, "A", (None, None))
    if M.shape[0] != M.shape[1]:
        raise ShapeError(f"A must be square, shape (n, n); got shape {M.shape}")
    return M, [f"x[{i}]" for i in range(M.shape[0])], what, bool(discrete)


def _modes_text(modes: list[tuple[complex, list[str]]]) -> str:
    return "; ".join(f"eigenvalue {lam:.6g} (states {', '.join(s)})" for lam, s in modes)


def _check_detectable(A: np.ndarray, C: np.ndarray, who: str, names: list[str]) -> None:
    """The dual PBH test: every eigenvalue with ``|z| >= 1`` seen by ``C``."""
    modes = _pbh_modes(A.T, C.T, names, discrete=True)
    if modes:
        raise ModelError(
            f"{who}: (A, C) is not detectable, no measurement sees the mode(s) with "
            f"{_modes_text(modes)} and |z| >= 1, so no estimator gain makes the error in those "
            "states decay. Measure one of those states (add a row to C), or reduce the model "
            "to the states that are seen"
        )


def _undriven_message(
    who: str, A: np.ndarray, G: np.ndarray, QN: np.ndarray, names: list[str], what: str
) -> str:
    """Why a detectable ``(A, C)`` still gives no stable estimator: a mode on the unit circle
    that the process noise ``G QN^(1/2)`` does not drive, named when the PBH test finds it."""
    w, V = np.linalg.eigh(QN)
    drive = G @ (V * np.sqrt(np.clip(w, 0.0, None)))
    scale = max(1.0, float(np.linalg.norm(np.hstack([A, drive]), 2)))
    modes = [
        (lam, states)
        for lam, states in _pbh_modes(A, drive, names, discrete=True)
        if abs(lam) < 1.0 + _PBH_TOLERANCE * scale  # outside the circle is no obstacle
    ]
    named = f": {_modes_text(modes)}" if modes else ""
    return (
        f"{who}: no stable estimator ({what}); (A, C) is detectable, so a mode on the unit "
        f"circle gets no process noise (A, G QN^(1/2) is not stabilizable there){named}. The "
        "filter would trust the model in those states forever and its gain leaves them "
        "unmoved: add process noise on those states (a column of G that reaches them, with "
        "its variance in QN)"
    )


def dlqe(
    A: Discretization | np.ndarray, G: Any, C: Any, QN: Any, RN: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steady-state discrete Kalman gain: ``control.dlqe`` after the checks it does not make.

    For ``x[k+1] = A x[k] + B u[k] + G w[k]`` and ``y[k] = C x[k] + D u[k] + v[k]``, with
    white noises ``E{w w'} = QN``, ``E{v v'} = RN`` and ``E{w v'} = 0``, the estimator is
    python-control's one-step predictor
    ``xe[k+1] = A xe[k] + B u[k] + L (y[k] - C xe[k] - D u[k])``. The arguments, their order
    and the results are those of ``control.dlqe(A, G, C, QN, RN)``. Before the solve it refuses
    wrong shapes, non-finite or complex entries, ``QN`` not symmetric positive semidefinite,
    ``RN`` not symmetric positive definite and an ``(A, C)`` that is not detectable. After the
    solve it checks that the estimator is stable; python-control checks neither. It hands
    python-control ``G = I`` and the symmetrised ``G QN G'`` (the same Riccati equation), which
    python-control's symmetry test to an absolute eps would otherwise refuse for some ``G``.

    Parameters
    ----------
    A : array_like, shape (n, n), or Discretization
        The state transition matrix; a numeric :class:`~symdyn.Discretization` stands for its
        ``Ad`` and gives the state names for the messages. Only ``Ad`` is used, so every
        method and an offset are accepted. With ``"foh"`` the state of the recursion is
        ``xi[k] = x[k] - Bd1 u[k]``: the same gain and error covariance, but the estimate is of
        ``xi`` and the measurement reads ``C xi[k] + (D + C Bd1) u[k]``.
    G : array_like, shape (n, q)
        How the discrete process noise ``w[k]`` enters the state: 2-D, one row per state. No
        default, also with a Discretization: ``Bd`` is right for noise on the held input, the
        identity for a ``QN`` that is already the discrete state noise covariance (e.g. ``Qd``
        of a Van Loan discretisation).
    C : array_like, shape (p, n)
        The measurement matrix; a 1-D ``C`` is one measurement.
    QN : array_like, shape (q, q)
        Covariance of ``w[k]``, symmetric positive semidefinite.
    RN : array_like, shape (p, p)
        Covariance of ``v[k]``, symmetric positive definite.

    Returns
    -------
    L : ndarray, shape (n, p)
        Estimator gain of the predictor form, ``L = A P C' (C P C' + RN)^-1``. The gain of
        the measurement update (filter form) is ``M = P C' (C P C' + RN)^-1``, and ``L = A M``.
    P : ndarray, shape (n, n)
        The a-priori (one-step prediction) error covariance ``E{(x[k] - xe[k])(...)'}``, the
        stabilizing solution of the discrete Riccati equation
        ``P = A P A' - A P C' (C P C' + RN)^-1 C P A' + G QN G'``. The a-posteriori
        covariance, after the update with ``y[k]``, is ``(I - M C) P``. (python-control's
        docstring shows the continuous equation; its code solves this one.)
    E : ndarray, shape (n,)
        Estimator eigenvalues, of ``A - L C``, inside the unit circle.

    Raises
    ------
    ModelError
        A continuous Linearization, a weight that is not symmetric or (semi)definite (the
        smallest eigenvalue named), ``(A, C)`` not detectable (the unseen modes named by their
        states: ``x[i]`` for arrays), or no stable estimator (a mode on the unit circle that no
        process noise drives, named).
    ShapeError
        A matrix of the wrong shape (named), complex, or not numeric.
    NonFiniteError
        NaN or infinity.
    SymbolicMatrixError
        Free symbols, in a matrix or a Discretization.

    Examples
    --------
    The ZOH double integrator (``m = 1``) with its position measured, the force noise
    entering as the input does (``G = Bd``):

    >>> import numpy as np
    >>> from symdyn import discretize_linearization, linearize, load_model
    >>> d = discretize_linearization(linearize(load_model("double_integrator"), "rest"), 0.1)
    >>> L, P, E = dlqe(d, d.Bd, [[1.0, 0.0]], [[4.0]], [[0.25]])
    >>> L.round(6).tolist(), bool((np.abs(E) < 1).all())
    ([[0.280913], [0.34729]], True)

    Measuring the velocity only leaves the position unseen:

    >>> from symdyn import ModelError
    >>> try:
    ...     dlqe(d, d.Bd, [[0.0, 1.0]], [[4.0]], [[0.25]])
    ... except ModelError as exc:
    ...     print(exc)  # doctest: +ELLIPSIS
    model 'double_integrator': (A, C) is not detectable, ... eigenvalue 1+0j (states x) ...

    The same gain straight from python-control, without the checks (and where
    ``G QN G'`` is symmetric to the last bit): ``control.dlqe(d.Ad, d.Bd, C, QN, RN)``.
    """
    import control

    if isinstance(A, Linearization):
        raise ModelError(
            f"model {A.model!r}: dlqe is discrete-time; discretise the linearisation first "
            "(symdyn.discretize_linearization(lin, dt)) and pass the Discretization"
        )
    Ad, names, who, _ = _system(A, "dlqe", discrete=True)
    n = Ad.shape[0]
    Gm = _real_matrix(G, "G", (n, None))
    Cm = _measurement(C, n)
    QNm = _weight(QN, Gm.shape[1], "QN", definite=False)
    RNm = _weight(RN, Cm.shape[0], "RN", definite=True)
    _check_detectable(Ad, Cm, who, names)
    # python-control tests symmetry to an absolute eps (G QN G' of entries ~10 fails with
    # "QN must be a symmetric matrix"): hand it G = I and the noise covariance G QN G'
    # symmetrised, the same Riccati equation; (M + M')/2 is symmetric to the last bit
    noise = Gm @ QNm @ Gm.T
    try:
        L, P, E = control.dlqe(Ad, np.eye(n), Cm, (noise + noise.T) / 2, (RNm + RNm.T) / 2)
    except np.linalg.LinAlgError as exc:  # scipy: "Failed to find a finite solution."
        raise ModelError(_undriven_message(who, Ad, Gm, QNm, names, str(exc))) from exc
    E = np.asarray(E)
    # a marginal mode that no noise drives comes back unmoved (|z| = 1), without an error;
    # the scale and tolerance are those of the detectability test, on the pair (A', C')
    scale = max(1.0, float(np.linalg.norm(np.hstack([Ad.T, Cm.T]), 2)))
    if np.abs(E).max(initial=0.0) >= 1.0 - _PBH_TOLERANCE * scale:
        raise ModelError(_undriven_message(who, Ad, Gm, QNm, names, f"estimator eigenvalues {E}"))
    return np.asarray(L), np.asarray(P), E


@dataclass(frozen=True, eq=False)
class Observability:
    """What :func:`observability` finds about a pair ``(A, C)``.

    Attributes
    ----------
    n : int
        Number of states.
    rank : int
        Rank of :attr:`matrix`; the pair is observable when ``rank == n``.
    matrix : ndarray, shape (n p, n)
        The observability matrix ``[C; C A; ...; C A^(n-1)]`` (read-only).
    gramian : ndarray, shape (n, n), or None
        The infinite-horizon observability Gramian ``W``, for a stable ``A``:
        ``A' W + W A + C' C = 0`` (continuous) or ``W = A' W A + C' C`` (discrete). None when
        ``A`` is not stable (the integral or sum diverges); :attr:`note` says why.
    note : str
        Why :attr:`gramian` is None; empty when it is not.
    unobservable_modes : tuple of complex
        The eigenvalues of ``A`` where the PBH matrix ``[A - lambda I; C]`` loses rank, stable
        ones included, each repeated eigenvalue once.
    unobservable_states : tuple of tuple of str
        For each of :attr:`unobservable_modes`, the states its eigenvector is made of.
    state_names : tuple of str
        The names used: a model's, or ``x[0], x[1], ...`` for arrays.
    discrete : bool
        Whether ``A`` is a discrete-time transition matrix.
    detectable : bool
        Whether every unobservable mode is stable (``Re < 0``, or ``|z| < 1``): what a stable
        estimator (:func:`dlqe`) needs.
    """

    n: int
    rank: int
    matrix: np.ndarray
    gramian: np.ndarray | None
    note: str
    unobservable_modes: tuple[complex, ...]
    unobservable_states: tuple[tuple[str, ...], ...]
    state_names: tuple[str, ...]
    discrete: bool
    detectable: bool

    @property
    def observable(self) -> bool:
        """Whether the observability matrix has full rank ``n``."""
        return self.rank == self.n


def _rank(A: np.ndarray, C: np.ndarray) -> int:
    """The rank of the observability matrix, computed on ``(A / a, C / c)``.

    With ``a = ||A||_2`` and ``c = ||C||_2`` block ``k`` is divided by ``c a^k``: an invertible
    row scaling, so the rank is unchanged, but no block outgrows the others (``||A||^(n-1)``
    would bury the first rows of a 12-state model). A singular value at or below sqrt(eps)
    times the largest counts as zero, the tolerance of the PBH tests: the small singular
    values of a nearly defective ``A`` are only that accurate.
    """
    a = float(np.linalg.norm(A, 2)) or 1.0
    c = float(np.linalg.norm(C, 2))
    if c == 0.0:
        return 0
    block, blocks = C / c, [C / c]
    for _ in range(A.shape[0] - 1):
        block = block @ (A / a)
        blocks.append(block)
    sigma = np.linalg.svd(np.vstack(blocks), compute_uv=False)
    return int(np.count_nonzero(sigma > _PBH_TOLERANCE * sigma[0]))


def _gramian(A: np.ndarray, C: np.ndarray, discrete: bool) -> tuple[np.ndarray | None, str]:
    """The infinite-horizon Gramian for a stable ``A`` (scipy's Lyapunov solvers), else the
    reason it does not exist."""
    import scipy.linalg

    scale = max(1.0, float(np.linalg.norm(A, 2)))
    eigenvalues = np.linalg.eigvals(A)
    if discrete:
        unstable = eigenvalues[np.abs(eigenvalues) >= 1.0 - _PBH_TOLERANCE * scale]
    else:
        unstable = eigenvalues[eigenvalues.real >= -_PBH_TOLERANCE * scale]
    if unstable.size:
        where = "|z| >= 1" if discrete else "Re >= 0"
        return None, (
            f"A is not stable (eigenvalue {complex(unstable[0]):.6g}, {where}): the "
            "infinite-horizon Gramian does not exist; use the rank and the unobservable modes"
        )
    CtC = C.T @ C
    if discrete:
        W = scipy.linalg.solve_discrete_lyapunov(A.T, CtC)  # W = A' W A + C' C
    else:
        W = scipy.linalg.solve_continuous_lyapunov(A.T, -CtC)  # A' W + W A = -C' C
    return read_only((W + W.T) / 2), ""  # symmetrised: the solvers' rounding only


def observability(
    A: Linearization | Discretization | np.ndarray, C: Any, *, discrete: bool | None = None
) -> Observability:
    """Observability of ``(A, C)``: the rank, the unobservable modes and the Gramian.

    python-control's ``obsv`` and ``gram`` give the matrix and the Gramian, but not the
    modes a rank drop stands for, and ``gram`` raises for an unstable ``A``. Here the rank of
    the observability matrix comes with the PBH test, which names the states of each mode
    ``C`` does not see, and whether the pair is detectable.

    Parameters
    ----------
    A : array_like, shape (n, n), Linearization or Discretization
        The state matrix. A numeric :class:`~symdyn.Linearization` stands for its ``A``
        (continuous-time), a :class:`~symdyn.Discretization` for its ``Ad`` (discrete-time);
        both give the state names.
    C : array_like, shape (p, n)
        The measurement matrix, in the state order; a 1-D ``C`` is one measurement.
    discrete : bool, optional
        Whether an array ``A`` is discrete-time (it decides stability: ``|z| < 1`` or
        ``Re < 0``); False when left out. For a Linearization or a Discretization it is
        implied, and a contradicting value raises.

    Returns
    -------
    Observability

    Raises
    ------
    ModelError
        ``discrete`` contradicting the kind of ``A``, or a symbolic Linearization.
    ShapeError
        A matrix of the wrong shape (named), complex, or not numeric.
    NonFiniteError
        NaN or infinity.
    SymbolicMatrixError
        A symbolic matrix or Discretization.

    Notes
    -----
    The rank uses singular values relative to the largest, with the tolerance sqrt(eps) of
    the PBH test (see :func:`symdyn.lqr`), on a scaled matrix (block ``k`` divided by
    ``||C|| ||A||^k``: the same rank, better conditioned). The unobservable modes come from
    the PBH test itself. For a well-conditioned pair ``n - rank`` is the dimension of the
    subspace those modes span. A discretisation with a very short step is nearly
    unobservable: position over one step says little about velocity.

    Examples
    --------
    The double integrator with its velocity measured only: the position is unobservable.

    >>> from symdyn import linearize, load_model
    >>> obs = observability(linearize(load_model("double_integrator"), "rest"), [[0.0, 1.0]])
    >>> obs.rank, obs.unobservable_modes, obs.unobservable_states, obs.detectable
    (1, (0j,), (('x',),), False)
    >>> obs.gramian is None, obs.note.split(":")[0]
    (True, 'A is not stable (eigenvalue 0+0j, Re >= 0)')

    A stable first-order system ``x' = -2 x``, ``y = x``: ``W = 1 / (2 * 2)``.

    >>> observability([[-2.0]], [[1.0]]).gramian.tolist()
    [[0.25]]
    """
    Am, names, _, disc = _system(A, "observability", discrete)
    n = Am.shape[0]
    Cm = _measurement(C, n)
    blocks = [Cm]
    for _ in range(n - 1):
        blocks.append(blocks[-1] @ Am)
    modes = _pbh_modes(Am.T, Cm.T, names, discrete=disc, unstable_only=False)
    gramian, note = _gramian(Am, Cm, disc)
    return Observability(
        n=n,
        rank=_rank(Am, Cm),
        matrix=read_only(np.vstack(blocks)),
        gramian=gramian,
        note=note,
        unobservable_modes=tuple(lam for lam, _ in modes),
        unobservable_states=tuple(tuple(states) for _, states in modes),
        state_names=tuple(names),
        discrete=disc,
        detectable=not _pbh_modes(Am.T, Cm.T, names, discrete=disc),
    )
