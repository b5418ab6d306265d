"""Parameter values bound to a model: checked once, then handed down as one object.

:meth:`Model.bind(params) <symdyn.model.model.Model.bind>` applies overrides to a model's
defaults and checks them (known names, real and finite values, positive parameters positive,
the model's constraints such as a physical inertia tensor) and returns a :class:`BoundParams`.
Every later stage takes the bound object, or binds what it is given, which is free for a
:class:`BoundParams` of the same model: one public call checks its parameters once.

``Model.param_values(overrides)`` is ``dict(model.bind(overrides).values)``.
"""

from __future__ import annotations

import math
import numbers
import weakref
from collections.abc import Iterable, Iterator, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..errors import NonFiniteError, ParameterError
from ..suggest import with_hint

if TYPE_CHECKING:  # the model module builds on this one
    from .model import Model

__all__ = ["BoundParams", "bind"]

#: How many parameter vectors per model remember that they passed the constraints.
_CACHE_SIZE = 1024

# Model -> parameter vectors that already passed the model's constraints: code that binds the
# same plain mapping again and again (``Model.evaluate`` in a loop) checks the constraints once.
_PASSED: weakref.WeakKeyDictionary[Any, set[tuple[float, ...]]] = weakref.WeakKeyDictionary()

# Only bind() makes a BoundParams: a constructed one would skip the checks.
_TOKEN = object()


def _real_number(value: Any, what: str, error: type[Exception]) -> float:
    """``value`` as a finite float, or ``error`` saying what it must be."""
    if isinstance(value, (bool, np.bool_)):
        raise error(f"{what} must be a real number, not {value!r}")
    if isinstance(value, sp.Basic):
        if not value.is_number or not value.is_real:
            raise error(f"{what} must be a real number, not the expression {value}")
        value = float(value)
    if not isinstance(value, numbers.Real):
        raise error(f"{what} must be a real number, not {value!r} ({type(value).__name__})")
    out = float(value)
    if not math.isfinite(out):
        raise (NonFiniteError if error is not ParameterError else error)(
            f"{what} must be finite, got {out!r}"
        )
    return out


def check_param_names(model: Model, names: Iterable[str]) -> None:
    """Raise :class:`ParameterError` for a name in ``names`` that is not a parameter of ``model``
    (with close-match suggestions): the one wording of that error."""
    unknown = [k for k in names if k not in model.param_names]
    if unknown:
        message = (
            f"model {model.name!r} has no parameter {', '.join(map(repr, unknown))}; "
            f"parameters are {', '.join(model.param_names) or 'none'}"
        )
        raise ParameterError(with_hint(message, unknown, model.param_names))


def _validate(model: Model, overrides: Mapping[str, Any] | None) -> dict[str, float]:
    """The model's defaults with ``overrides`` applied, checked: the one parameter check.

    Raises
    ------
    ParameterError
        For an unknown name, a non-numeric or non-finite value, a non-positive value of a
        positive parameter, or a violated model constraint.
    """
    values = model.defaults
    overrides = dict(overrides or {})
    check_param_names(model, overrides)
    for key, value in overrides.items():
        values[key] = _real_number(value, f"parameter {key!r}", ParameterError)
    for p in model.params:
        if p.positive and values[p.name] <= 0.0:
            raise ParameterError(
                f"parameter {p.name!r} ({p.description or p.unit}) must be positive, "
                f"got {values[p.name]!r}"
            )
    point = tuple(values.values())
    passed = _PASSED.setdefault(model, set())
    if point not in passed:
        by_symbol = {sp.Symbol(k): v for k, v in values.items()}
        for c in model.constraints:
            c.check(by_symbol)
        if len(passed) >= _CACHE_SIZE:
            passed.clear()
        passed.add(point)
    return values


class BoundParams:
    """A model's parameter values, checked: ``values`` by name and ``array`` in ``model.p`` order.

    Made by :meth:`Model.bind <symdyn.model.model.Model.bind>` (never directly) and immutable;
    every stage that takes ``params`` accepts it and does not check it again. It belongs to the
    one model object that bound it: another model refuses it.

    Attributes
    ----------
    model : Model
        The model that checked the values.
    values : mapping of str to float
        Every parameter's value, in declaration order (read-only).
    array : ndarray of float64, shape (np,)
        The same values in ``model.p`` order (read-only).

    Examples
    --------
    >>> from symdyn import load_model
    >>> bound = load_model("double_integrator").bind({"m": 2.0})
    >>> bound
    BoundParams('double_integrator', m=2.0)
    >>> dict(bound.values), bound.array.tolist()
    ({'m': 2.0}, [2.0])
    """

    __slots__ = ("_model", "_values", "_array", "__weakref__")

    _model: Model
    _values: Mapping[str, float]
    _array: np.ndarray

    def __init__(self, model: Model, values: Mapping[str, float], *, _token: object = None) -> None:
        if _token is not _TOKEN:
            raise TypeError("BoundParams are made by model.bind(params), which checks them")
        array = np.array(list(values.values()), dtype=np.float64)
        array.flags.writeable = False
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_values", MappingProxyType(dict(values)))
        object.__setattr__(self, "_array", array)

    @property
    def model(self) -> Model:
        """The model that checked the values."""
        return self._model

    @property
    def values(self) -> Mapping[str, float]:
        """Every parameter's value by name, in declaration order (read-only)."""
        return self._values

    @property
    def array(self) -> np.ndarray:
        """The values as a read-only float64 array, shape (np,), in ``model.p`` order."""
        return self._array

    @property
    def names(self) -> tuple[str, ...]:
        """The parameter names, in declaration order."""
        return tuple(self._values)

    def __iter__(self) -> Iterator[str]:
        raise TypeError(
            "BoundParams is not a mapping: use bound.values (by name) or bound.array (in order)"
        )

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("BoundParams is immutable: bind new values with model.bind(...)")

    def __delattr__(self, name: str) -> None:
        raise AttributeError("BoundParams is immutable")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BoundParams):
            return NotImplemented
        return self._model is other._model and dict(self._values) == dict(other._values)

    def __hash__(self) -> int:
        return hash((id(self._model), tuple(self._values.items())))

    def __copy__(self) -> BoundParams:
        return self  # immutable

    def __deepcopy__(self, memo: dict[int, Any]) -> BoundParams:
        return self  # immutable, and it belongs to its model object

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"BoundParams({self._model.name!r}{', ' if shown else ''}{shown})"


def bind(model: Model, params: Mapping[str, Any] | BoundParams | None = None) -> BoundParams:
    """``params`` checked for ``model`` (see :meth:`symdyn.model.model.Model.bind`).

    Raises
    ------
    ParameterError
        Bad values (:func:`_validate`), or a :class:`BoundParams` of another model.
    """
    if isinstance(params, BoundParams):
        if params.model is not model:
            same = " (another model object of that name)" if params.model.name == model.name else ""
            raise ParameterError(
                f"these parameters were bound to model {params.model.name!r}{same}, not to "
                f"model {model.name!r}: bind them to it with "
                "model.bind(dict(bound.values)), or pass the plain mapping"
            )
        return params
    return BoundParams(model, _validate(model, params), _token=_TOKEN)
