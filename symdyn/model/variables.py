"""Declarations of a model's named quantities: states, inputs and parameters.

Each declaration carries a name (a Python identifier, so that equations printed with it can be
read back), a unit, a one-line description and, for LaTeX output, an optional LaTeX name. The
sympy symbol of a declaration is created from its name with ``sympy.Symbol`` (never by parsing),
so names that collide with sympy's built-ins (``I``, ``E``, ``S``, ``N``, ``O``, ``Q``,
``gamma``, ...) are ordinary symbols here.
"""

from __future__ import annotations

import keyword
import math
import numbers
import re
from dataclasses import dataclass

import sympy as sp

from ..errors import ModelError

__all__ = [
    "State", "Input", "Parameter", "RESERVED_NAMES", "check_identifier", "identifier_suggestion",
]  # fmt: skip

#: Names a state, input or parameter may not take: ``t`` is the time symbol of every model.
RESERVED_NAMES: frozenset[str] = frozenset({"t"})


def identifier_suggestion(name: str) -> str:
    """An identifier close to ``name``: other characters become ``_`` (``"a/b"`` -> ``"a_b"``).

    Examples
    --------
    >>> identifier_suggestion("a/b"), identifier_suggestion("1x"), identifier_suggestion("class")
    ('a_b', '_1x', 'class_')
    """
    text = re.sub(r"\W", "_", name).strip("_") or "x"
    if not text.isidentifier():  # starts with a digit
        text = "_" + text
    return text + "_" if keyword.iskeyword(text) else text


def check_identifier(name: object, what: str) -> str:
    """``name`` if it is a Python identifier (not a keyword); else a ModelError suggesting one.

    Parameters
    ----------
    name : object
        The name to check.
    what : str
        What it names, for the message (``"state"``, ``"model"``).

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    ModelError
        Naming the bad name, what is allowed, and an identifier close to it; a name that must
        read differently on screen belongs in the declaration's ``latex`` (display) name.
    """
    if isinstance(name, str) and name.isidentifier() and not keyword.iskeyword(name):
        return name
    if not isinstance(name, str):
        raise ModelError(f"{what} name must be a str (a Python identifier), not {name!r}")
    hint = f"e.g. {identifier_suggestion(name)!r}" if name else "e.g. 'x'"
    reason = "is a Python keyword" if keyword.iskeyword(name) else "is not a valid identifier"
    raise ModelError(
        f"{what} name {name!r} {reason}: use letters, digits and underscores, not starting "
        f"with a digit ({hint}), so equations can be read back and files named after it stay "
        "in their folder; a name that must read differently on screen goes in the display "
        "(latex) name"
    )


def _check_name(name: object, what: str) -> None:
    check_identifier(name, what)
    if name in RESERVED_NAMES:
        raise ModelError(f"{what} name {name!r} is reserved for time; choose another name")


@dataclass(frozen=True)
class State:
    """A state variable of a model.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"theta"``.
    unit : str
        Unit, e.g. ``"rad"``.
    description : str
        One line, e.g. ``"pitch angle (3-2-1 Euler)"``.
    latex : str, optional
        LaTeX name; sympy's default rendering of ``name`` when omitted.
    """

    name: str
    unit: str = ""
    description: str = ""
    latex: str | None = None

    def __post_init__(self) -> None:
        _check_name(self.name, "state")

    @property
    def symbol(self) -> sp.Symbol:
        """The sympy symbol of this state."""
        return sp.Symbol(self.name)


@dataclass(frozen=True)
class Input:
    """A control input of a model, with optional bounds.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"T1"``.
    unit, description, latex : str
        As for :class:`State`.
    lower, upper : float or sympy expression of parameters, optional
        Bounds of the input; ``None`` means unbounded. A one-sided thruster has ``lower=0``.
    psd : float or sympy expression of parameters, optional
        The power spectral density (unit^2 s, > 0) of a white disturbance the input carries:
        the model's declared process noise ``w``, which enters ``f`` through ``df/du`` of
        this input (the filters' ``G``, exact). ``None``: no declared noise. An input that
        only carries noise (a gust, nominally 0) is declared like any other.
    """

    name: str
    unit: str = ""
    description: str = ""
    latex: str | None = None
    lower: float | sp.Expr | None = None
    upper: float | sp.Expr | None = None
    psd: float | sp.Expr | None = None

    def __post_init__(self) -> None:
        _check_name(self.name, "input")
        psd = self.psd
        if psd is not None and not isinstance(psd, sp.Basic):
            if isinstance(psd, bool) or not isinstance(psd, numbers.Real):
                raise ModelError(f"input {self.name!r}: psd must be a number, a sympy "
                                 f"expression of parameters, or None, not {psd!r}")  # fmt: skip
            if not (math.isfinite(psd) and float(psd) > 0.0):
                raise ModelError(f"input {self.name!r}: psd must be a finite number > 0 (or "
                                 f"None: no declared noise), not {psd!r}")  # fmt: skip
        for bound in (self.lower, self.upper):
            # Strings are refused rather than parsed: sympify would run them as code.
            ok = (
                bound is None
                or isinstance(bound, sp.Basic)
                or (isinstance(bound, numbers.Real) and not isinstance(bound, bool))
            )
            if not ok:
                raise ModelError(
                    f"input {self.name!r}: a bound must be a number, a sympy expression of "
                    f"parameters, or None (unbounded), not {bound!r}"
                )
            if isinstance(bound, numbers.Real) and not math.isfinite(bound):
                raise ModelError(
                    f"input {self.name!r}: bounds must be finite numbers or None (unbounded)"
                )

    @property
    def symbol(self) -> sp.Symbol:
        """The sympy symbol of this input."""
        return sp.Symbol(self.name)

    @property
    def psd_unit(self) -> str:
        """The unit of :attr:`psd`: the input's unit squared times seconds (``"N^2 s"``)."""
        unit = self.unit if self.unit.isalnum() or not self.unit else f"({self.unit})"
        return f"{unit}^2 s" if unit else "s"


@dataclass(frozen=True)
class Parameter:
    """A model parameter with a default value.

    Parameters
    ----------
    name : str
        Identifier, e.g. ``"m"``.
    default : float
        Default value; must be a finite real number.
    unit, description, latex : str
        As for :class:`State`.
    positive : bool
        Whether the value must be strictly positive (masses, lengths, gravity).
    """

    name: str
    default: float
    unit: str = ""
    description: str = ""
    latex: str | None = None
    positive: bool = False

    def __post_init__(self) -> None:
        _check_name(self.name, "parameter")
        if isinstance(self.default, bool) or not isinstance(self.default, (int, float)):
            raise ModelError(
                f"parameter {self.name!r}: default must be a real number, not {self.default!r}"
            )
        if not math.isfinite(self.default):
            raise ModelError(f"parameter {self.name!r}: default {self.default!r} is not finite")
        if self.positive and self.default <= 0:
            raise ModelError(
                f"parameter {self.name!r} must be positive, but its default is {self.default!r}"
            )

    @property
    def symbol(self) -> sp.Symbol:
        """The sympy symbol of this parameter."""
        return sp.Symbol(self.name)
