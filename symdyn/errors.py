"""The exceptions symdyn raises.

Every error symdyn raises on bad input derives from :class:`SymdynError`, and also from the
built-in exception a Python user would expect (``ValueError``, ``LookupError``,
``ArithmeticError``), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

import errno

from .suggest import did_you_mean

__all__ = [
    "SymdynError",
    "ModelError",
    "UndeclaredSymbolError",
    "ParameterError",
    "ShapeError",
    "NonFiniteError",
    "UnknownModelError",
    "ModelFileNotFoundError",
    "SingularityError",
    "GimbalLockError",
    "SymbolicBudgetExceeded",
    "SymbolicMatrixError",
    "NoClosedFormError",
    "NoStructuralRuleError",
    "UnknownMethodError",
    "BudgetError",
    "TimeStepError",
    "NonFiniteTimeStepError",
    "UnstableStepError",
    "TrimError",
    "InfeasiblePointError",
    "TableauError",
    "MissingJacobianError",
    "NewtonError",
    "DivergenceError",
    "ExpressionError",
    "UndeclaredNameError",
    "InputSpecError",
    "TrajectoryFileError",
    "OutputError",
    "IntegratorError",
    "UntranslatableError",
    "UnsupportedExpressionError",
    "BatchError",
    "MissingFunctionError",
    "EventError",
    "DispersionError",
    "CampaignError",
    "CampaignDataError",
    "CampaignLockedError",
    "CampaignWriteError",
    "CampaignInterrupted",
]


class SymdynError(Exception):
    """Base class of every error symdyn raises."""


class ModelError(SymdynError, ValueError):
    """A model definition is inconsistent (names, shapes, symbols, options)."""


class UndeclaredSymbolError(ModelError):
    """An expression holds a symbol that is not a state, an input, a parameter or ``t``."""


class ParameterError(ModelError):
    """A parameter value is unknown, non-numeric, non-finite or violates a model constraint."""


class ShapeError(SymdynError, ValueError):
    """An array or vector has the wrong shape or length."""


class NonFiniteError(SymdynError, ValueError):
    """A numeric argument holds NaN or infinity."""


class UnknownModelError(SymdynError, LookupError):
    """No built-in model has this name and no model file exists at this path."""

    def __init__(self, name: str, available: tuple[str, ...]) -> None:
        self.name = name
        self.available = available
        hint = did_you_mean(name, available)
        super().__init__(
            f"unknown model {name!r}{f' ({hint})' if hint else ''}; built-in models are: "
            f"{', '.join(available)}. "
            "A path to a model file (a .py file defining build()) is accepted too."
        )

    def __str__(self) -> str:  # KeyError-style quoting would hide the message
        return str(self.args[0])


class ModelFileNotFoundError(UnknownModelError, FileNotFoundError):
    """A model path (it has a path separator or ends in ``.py``) names no file.

    Both an :class:`UnknownModelError` (what callers of :func:`symdyn.load_model` catch) and a
    ``FileNotFoundError`` with ``filename`` set. ``nearby`` (the ``.py`` files in the folder
    of ``path``, spelled as ``path`` is) gives the suggestion ``did you mean ...?``.
    """

    def __init__(
        self,
        path: str,
        available: tuple[str, ...],
        *,
        is_dir: bool = False,
        nearby: tuple[str, ...] = (),
    ) -> None:
        self.name = path
        self.available = available
        detail = " (it is a directory)" if is_dir else ""
        hint = did_you_mean(path, nearby)  # nearby: the model files beside the path given
        hint = f"{hint} " if hint else ""
        SymdynError.__init__(
            self,
            f"no such model file: {path}{detail}; {hint}give the path of an existing .py file "
            "that defines build(), or the name of a built-in model (a name with a path separator "
            f"or ending in .py is read as a path); built-in models are: {', '.join(available)}",
        )
        self.errno, self.strerror, self.filename = errno.ENOENT, "no such model file", path


class SingularityError(SymdynError, ArithmeticError):
    """The equations were evaluated at (or too near) a declared singularity."""


class GimbalLockError(SingularityError):
    """Euler-rate kinematics evaluated where cos(theta) = 0 (pitch at +-90 degrees)."""


class SymbolicBudgetExceeded(SymdynError, TimeoutError):
    """A symbolic computation ran past its wall-clock budget; use the numeric path instead."""


class SymbolicMatrixError(SymdynError, TypeError):
    """A symbolic matrix was given to a numeric routine, or a numeric array to a symbolic one."""


class NoClosedFormError(SymdynError, ArithmeticError):
    """The requested exact method does not apply to this matrix, or sympy found no closed form."""


class NoStructuralRuleError(NoClosedFormError):
    """An exact exponential was refused before any work: a block of the matrix matches none of
    the structural rules with bounded work; the message names the block, the rule it fails
    and the alternatives (numeric values, or sympy's general path on request)."""


class UnknownMethodError(SymdynError, ValueError):
    """A method name is not in its registry; the message lists the valid names."""


class BudgetError(SymdynError, ValueError):
    """A time budget is not a positive number of seconds (or ``None``)."""


class TimeStepError(SymdynError, ValueError):
    """A time step is not a positive real number."""


class NonFiniteTimeStepError(TimeStepError, NonFiniteError):
    """A time step is NaN or infinite; ``except`` either parent class catches it."""


class UnstableStepError(TimeStepError):
    """An explicit fixed-step run was refused: ``dt`` is outside the method's stability region.

    Raised before any step, from the linearisation at the start point (or, for a campaign,
    along its nominal trajectory); ``allow_unstable=True`` (``--allow-unstable``) runs anyway.
    ``method``, ``dt``, ``dt_max`` (the largest stable step for the offending mode, 0.0 if no
    step is stable) and ``eigenvalue`` (that mode) say why.
    """

    def __init__(
        self,
        message: str,
        *,
        method: str | None = None,
        dt: float | None = None,
        dt_max: float | None = None,
        eigenvalue: complex | None = None,
    ) -> None:
        super().__init__(message)
        self.method = method
        self.dt = dt
        self.dt_max = dt_max
        self.eigenvalue = eigenvalue


class TrimError(SymdynError, ValueError):
    """No trim exists, or it would violate the input bounds."""


class InfeasiblePointError(TrimError):
    """A named operating point needs inputs outside the model's bounds at these parameters."""


class TableauError(SymdynError, ValueError):
    """A Butcher tableau is malformed or violates one of its order conditions."""


class MissingJacobianError(SymdynError, TypeError):
    """An implicit method was called without the Jacobian d rhs/dx it needs."""


class NewtonError(SymdynError, ArithmeticError):
    """Newton's iteration of an implicit step did not converge (or met a singular matrix)."""


class DivergenceError(SymdynError, ArithmeticError):
    """A simulated state became non-finite.

    ``stability_limit`` is the explicit method's limit of ``|lambda| dt`` on the negative
    real axis (None for implicit methods); ``step``, ``t`` and ``rows`` (batch rows, or
    None for a single trajectory) say where.
    """

    def __init__(
        self,
        message: str,
        *,
        stability_limit: float | None = None,
        step: int | None = None,
        t: float | None = None,
        rows: tuple[int, ...] | None = None,
    ) -> None:
        super().__init__(message)
        self.stability_limit = stability_limit
        self.step = step
        self.t = t
        self.rows = rows


class ExpressionError(SymdynError, ValueError):
    """A text expression uses syntax, names or functions that are not allowed."""


class UndeclaredNameError(ExpressionError, UndeclaredSymbolError):
    """A text expression uses a name that is neither declared nor an allowed constant."""


class InputSpecError(SymdynError, TypeError):
    """An input specification is of a kind no input law accepts."""


class TrajectoryFileError(SymdynError, ValueError):
    """A file is not a trajectory written by :meth:`Trajectory.to_npz`."""


class OutputError(SymdynError, OSError):
    """An output folder is missing, not a folder or not writable, or files are in the way.

    ``errno`` says which (``ENOENT``, ``ENOTDIR``, ``EISDIR``, ``EACCES``, or the error of a
    failed ``mkdir``) and ``filename`` names the path (both None where a caller raised it
    with a message alone); ``str()`` is the message alone.
    """

    def __str__(self) -> str:  # OSError's "[Errno 2] ...: 'path'" would repeat the path
        return str(self.args[0]) if len(self.args) == 1 else super().__str__()


class IntegratorError(SymdynError, RuntimeError):
    """A CasADi integrator failed (its message kept); e.g. cvodes past a singularity."""


class UntranslatableError(SymdynError, TypeError):
    """A sympy expression holds a function or object that has no exact CasADi counterpart."""


class UnsupportedExpressionError(SymdynError, TypeError):
    """A model expression has no counterpart a code-generation target can print."""


class BatchError(SymdynError, ValueError):
    """An argument of the batch kernel is invalid (``n_threads``), or the kernel refused one."""


class MissingFunctionError(SymdynError, LookupError):
    """The compiled library lacks a function (``<model>_zoh`` where no exact ZOH existed)."""


class EventError(ModelError):
    """An event is ill-declared (name, expression, direction) or a model has no such event."""


class DispersionError(SymdynError, ValueError):
    """A dispersion spec is invalid: unknown names, bad distribution parameters, bad settings."""


class CampaignError(SymdynError, ValueError):
    """A Monte-Carlo campaign cannot run or be read: its output folder, manifest or settings."""


class CampaignDataError(CampaignError):
    """A campaign folder's data are damaged: a chunk file (truncated, empty, altered, not a
    zip, a copy of another chunk, wrong rows) or a manifest edited by hand.

    ``path`` names the file; ``symdyn montecarlo run ... --resume`` recomputes a damaged chunk.
    """

    def __init__(self, message: str, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class CampaignLockedError(CampaignError):
    """Another live process is writing the campaign folder (its lock file names it)."""


class CampaignWriteError(OutputError):
    """Writing a campaign's chunk failed mid-run (disk full, read-only folder, ...).

    The finished chunks are kept; ``--resume`` continues once the cause is removed.
    """


class CampaignInterrupted(KeyboardInterrupt):
    """A campaign was interrupted (Ctrl-C or SIGTERM) after writing its finished chunks.

    A ``KeyboardInterrupt``, so that it stops a program as Ctrl-C does.

    Attributes
    ----------
    done, total : int
        Chunks on disk, and chunks of the campaign.
    signum : int
        The signal that stopped it: 2 (SIGINT, Ctrl-C) or 15 (SIGTERM); the CLI exits with
        128 + signum (130 or 143).
    """

    def __init__(self, message: str, done: int, total: int, signum: int = 2) -> None:
        super().__init__(message)
        self.done = done
        self.total = total
        self.signum = signum
