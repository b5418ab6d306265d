"""The distributions of a dispersion spec: normal, uniform, truncated normal, choice, constant.

Each is a frozen dataclass whose fields are its keys in a spec file, checked when it is made,
with ``ppf`` (the inverse CDF, vectorised: sampling is ``ppf`` of reproducible uniforms, see
:mod:`symdyn.montecarlo.seeds`) and ``support``. :func:`distribution_from` reads one from a
spec entry (a number, or a table with key ``dist``).

To add one: write a frozen dataclass deriving from :class:`AbstractDistribution` whose fields
are its file keys, check them in ``__post_init__``, implement ``ppf`` and ``support``, and
register it in :data:`DISTRIBUTIONS` (and add it to the :data:`Distribution` union).
"""

from __future__ import annotations

import abc
import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtr, ndtri
from scipy.stats import truncnorm

from ..checks import finite_real
from ..errors import DispersionError
from ..suggest import with_hint

__all__ = [
    "AbstractDistribution",
    "Normal",
    "Uniform",
    "TruncatedNormal",
    "Choice",
    "Constant",
    "Distribution",
    "DISTRIBUTIONS",
    "MIN_TRUNCATED_MASS",
    "distribution_from",
]

#: Below this probability mass a truncation interval is refused (sampling it is meaningless).
MIN_TRUNCATED_MASS = 1e-12


def _real(value: object, what: str) -> float:
    """A finite real number as a float; bools, strings and NaN/inf are refused."""
    return finite_real(value, what, error=DispersionError)


def _reals(value: object, what: str) -> tuple[float, ...]:
    if isinstance(value, str | bytes | Mapping) or not isinstance(value, Sequence | np.ndarray):
        raise DispersionError(f"{what} must be a list of numbers, not {value!r}")
    return tuple(_real(v, f"{what}[{k}]") for k, v in enumerate(value))


class AbstractDistribution(abc.ABC):
    """A univariate distribution, sampled by its inverse CDF.

    Subclasses are frozen dataclasses whose fields are the keys of the spec file; ``dist``
    is the name the file uses for them.
    """

    dist: ClassVar[str]

    @abc.abstractmethod
    def ppf(self, u: ArrayLike) -> np.ndarray:
        """The inverse CDF at ``u``.

        Parameters
        ----------
        u : array_like, any shape
            Probabilities in the open interval (0, 1).

        Returns
        -------
        ndarray of float64, the shape of ``u``
        """

    @property
    @abc.abstractmethod
    def support(self) -> tuple[float, float]:
        """``(low, high)``: the smallest interval holding every value (may be +-inf)."""

    @property
    def median(self) -> float:
        """``ppf(0.5)``: a value in the support, used as the nominal value."""
        return float(self.ppf(np.array([0.5]))[0])

    @property
    @abc.abstractmethod
    def moments(self) -> tuple[float, float]:
        """``(mean, variance)`` in closed form (linear covariance analysis starts from them)."""

    def to_dict(self) -> dict[str, Any]:
        """The spec-file form, ``{"dist": name, key: value, ...}``, JSON- and TOML-safe."""
        out: dict[str, Any] = {"dist": self.dist}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


@dataclass(frozen=True)
class Normal(AbstractDistribution):
    """The normal distribution N(mean, std**2); ``std = 0`` is the constant ``mean``.

    Parameters
    ----------
    mean : float
    std : float
        >= 0.

    Examples
    --------
    >>> Normal(146.0, 5.0).ppf([0.5]).tolist()
    [146.0]
    >>> Normal(146.0, 5.0).to_dict()
    {'dist': 'normal', 'mean': 146.0, 'std': 5.0}
    """

    dist: ClassVar[str] = "normal"
    mean: float
    std: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean", _real(self.mean, "normal: mean"))
        object.__setattr__(self, "std", _real(self.std, "normal: std"))
        if self.std < 0:
            raise DispersionError(
                f"normal: std must be >= 0 (0 makes the value constant), got {self.std}"
            )

    def ppf(self, u: ArrayLike) -> np.ndarray:
        return self.mean + self.std * ndtri(np.asarray(u, dtype=float))

    @property
    def support(self) -> tuple[float, float]:
        if self.std == 0:
            return (self.mean, self.mean)
        return (-math.inf, math.inf)

    @property
    def moments(self) -> tuple[float, float]:
        """``(mean, std^2)``."""
        return float(self.mean), float(self.std) ** 2


@dataclass(frozen=True)
class Uniform(AbstractDistribution):
    """The uniform distribution on ``[low, high]``.

    Parameters
    ----------
    low, high : float
        ``low < high``.

    Examples
    --------
    >>> Uniform(0.22, 0.26).support
    (0.22, 0.26)
    >>> Uniform(0.0, 4.0).ppf([0.25, 0.5]).tolist()
    [1.0, 2.0]
    """

    dist: ClassVar[str] = "uniform"
    low: float
    high: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "low", _real(self.low, "uniform: low"))
        object.__setattr__(self, "high", _real(self.high, "uniform: high"))
        if not self.low < self.high:
            raise DispersionError(
                f"uniform: low must be < high, got low = {self.low}, high = {self.high} "
                "(a fixed value is a plain number)"
            )
        if not math.isfinite(self.high - self.low):
            raise DispersionError("uniform: high - low overflows; use a narrower interval")

    def ppf(self, u: ArrayLike) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        # clip: low + (high - low) u may round past high for u close to 1
        return np.clip(self.low + (self.high - self.low) * u, self.low, self.high)

    @property
    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    @property
    def moments(self) -> tuple[float, float]:
        """``((low + high) / 2, (high - low)^2 / 12)``."""
        return (self.low + self.high) / 2, (self.high - self.low) ** 2 / 12


@dataclass(frozen=True)
class TruncatedNormal(AbstractDistribution):
    """N(mean, std**2) restricted to ``[low, high]``.

    Parameters
    ----------
    mean : float
    std : float
        > 0.
    low, high : float
        ``low < high``, finite; the interval must hold a probability of at least
        :data:`MIN_TRUNCATED_MASS` under N(mean, std**2).

    Examples
    --------
    >>> d = TruncatedNormal(1.0, 0.1, 0.7, 1.3)
    >>> d.support
    (0.7, 1.3)
    >>> round(float(d.ppf([0.5])[0]), 12)
    1.0
    """

    dist: ClassVar[str] = "truncnorm"
    mean: float
    std: float
    low: float
    high: float

    def __post_init__(self) -> None:
        for name in ("mean", "std", "low", "high"):
            object.__setattr__(self, name, _real(getattr(self, name), f"truncnorm: {name}"))
        if not self.std > 0:
            raise DispersionError(
                f"truncnorm: std must be > 0, got {self.std} (a fixed value is a plain number)"
            )
        if not self.low < self.high:
            raise DispersionError(
                f"truncnorm: low must be < high, got low = {self.low}, high = {self.high}"
            )
        a, b = self._bounds
        # the tail on the side away from the mean keeps its digits: 1 - ndtr(a) would not
        mass = float(ndtr(b) - ndtr(a)) if a <= 0 else float(ndtr(-a) - ndtr(-b))
        if not mass >= MIN_TRUNCATED_MASS:
            raise DispersionError(
                f"truncnorm: [{self.low}, {self.high}] holds a probability of {mass:.3g} "
                f"under N({self.mean}, {self.std}**2), below {MIN_TRUNCATED_MASS:g}: move the "
                "interval towards the mean or widen std"
            )

    @property
    def _bounds(self) -> tuple[float, float]:
        return ((self.low - self.mean) / self.std, (self.high - self.mean) / self.std)

    def ppf(self, u: ArrayLike) -> np.ndarray:
        a, b = self._bounds
        x = truncnorm.ppf(np.asarray(u, dtype=float), a, b, loc=self.mean, scale=self.std)
        return np.clip(x, self.low, self.high)

    @property
    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    @property
    def moments(self) -> tuple[float, float]:
        """The truncated normal's mean and variance (``scipy.stats.truncnorm``)."""
        from scipy import stats

        a, b = self._bounds
        mean, var = stats.truncnorm(a, b, loc=self.mean, scale=self.std).stats("mv")
        return float(mean), float(var)


@dataclass(frozen=True)
class Choice(AbstractDistribution):
    """A discrete distribution on a few values, with optional weights.

    Parameters
    ----------
    values : sequence of float
        At least one, finite.
    weights : sequence of float, optional
        One per value, >= 0, not all 0; normalised to :attr:`probabilities`. Equal when
        omitted.

    Examples
    --------
    >>> d = Choice([0.9, 1.0, 1.1], weights=[1, 2, 1])
    >>> d.probabilities
    (0.25, 0.5, 0.25)
    >>> d.ppf([0.1, 0.5, 0.9]).tolist()
    [0.9, 1.0, 1.1]
    """

    dist: ClassVar[str] = "choice"
    values: tuple[float, ...]
    weights: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        values = _reals(self.values, "choice: values")
        if not values:
            raise DispersionError("choice: values must hold at least one number")
        object.__setattr__(self, "values", values)
        if self.weights is None:
            return
        weights = _reals(self.weights, "choice: weights")
        if len(weights) != len(values):
            raise DispersionError(
                f"choice: weights must give one weight per value ({len(values)}), got "
                f"{len(weights)}"
            )
        if any(w < 0 for w in weights) or not math.fsum(weights) > 0:
            raise DispersionError(
                f"choice: weights must be >= 0 and not all 0, got {list(weights)}"
            )
        object.__setattr__(self, "weights", weights)

    @property
    def probabilities(self) -> tuple[float, ...]:
        """The normalised weights, one per value."""
        if self.weights is None:
            return (1.0 / len(self.values),) * len(self.values)
        total = math.fsum(self.weights)
        return tuple(w / total for w in self.weights)

    def ppf(self, u: ArrayLike) -> np.ndarray:
        weights = np.ones(len(self.values)) if self.weights is None else np.array(self.weights)
        # dividing by the last partial sum ends the table at exactly 1, and a zero weight
        # repeats its predecessor's bound exactly, so it owns an empty interval
        cumulative = np.cumsum(weights)
        cumulative /= cumulative[-1]
        index = np.searchsorted(cumulative, np.asarray(u, dtype=float), side="right")
        return np.array(self.values)[np.minimum(index, len(self.values) - 1)]

    @property
    def support(self) -> tuple[float, float]:
        drawn = [v for v, p in zip(self.values, self.probabilities) if p > 0]
        return (min(drawn), max(drawn))

    @property
    def moments(self) -> tuple[float, float]:
        """The weighted mean and variance of the values."""
        values, weights = np.array(self.values), np.array(self.probabilities)
        mean = float(weights @ values)
        return mean, float(weights @ (values - mean) ** 2)


@dataclass(frozen=True)
class Constant(AbstractDistribution):
    """A fixed value (a plain number in the spec file).

    Examples
    --------
    >>> Constant(125000.0).ppf([0.1, 0.9]).tolist()
    [125000.0, 125000.0]
    """

    dist: ClassVar[str] = "constant"
    value: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _real(self.value, "constant: value"))

    def ppf(self, u: ArrayLike) -> np.ndarray:
        return np.full(np.shape(u), self.value)

    @property
    def support(self) -> tuple[float, float]:
        return (self.value, self.value)

    @property
    def moments(self) -> tuple[float, float]:
        """``(value, 0)``."""
        return float(self.value), 0.0


#: The distributions a spec may name, by their ``dist`` key.
Distribution = Normal | Uniform | TruncatedNormal | Choice | Constant

#: ``dist`` name -> distribution class.
DISTRIBUTIONS: Mapping[str, type[AbstractDistribution]] = MappingProxyType(
    {cls.dist: cls for cls in (Normal, Uniform, TruncatedNormal, Choice, Constant)}
)


def _keys_of(cls: type[AbstractDistribution]) -> tuple[list[str], list[str]]:
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    required = [f.name for f in fields if f.default is dataclasses.MISSING]
    optional = [f.name for f in fields if f.default is not dataclasses.MISSING]
    return required, optional


def distribution_from(value: object, where: str) -> AbstractDistribution:
    """The distribution a spec entry describes: a number (a constant) or a ``dist`` table.

    Parameters
    ----------
    value : float, mapping or AbstractDistribution
        A number, or a mapping with key ``dist`` (one of :data:`DISTRIBUTIONS`) and exactly
        that distribution's keys (``{"dist": "normal", "mean": 1.0, "std": 0.1}``). A
        distribution is returned unchanged.
    where : str
        The entry's place, e.g. ``"params.beta"``, for error messages.

    Returns
    -------
    AbstractDistribution

    Raises
    ------
    DispersionError
        For an unknown ``dist``, unknown or missing keys, or invalid values; the message
        names ``where`` and what is allowed.

    Examples
    --------
    >>> distribution_from({"dist": "uniform", "low": 0.22, "high": 0.26}, "params.LD")
    Uniform(low=0.22, high=0.26)
    >>> distribution_from(125000, "x0.h")
    Constant(value=125000.0)
    """
    if isinstance(value, AbstractDistribution):
        return value
    if isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_):
        cls: type[AbstractDistribution] = Constant
        arguments: dict[str, object] = {"value": value}
    elif isinstance(value, Mapping):
        names = ", ".join(map(repr, DISTRIBUTIONS))
        if "dist" not in value:
            raise DispersionError(
                f"{where}: a table needs the key 'dist', one of {names} (or give a number)"
            )
        name = value["dist"]
        if not isinstance(name, str) or name not in DISTRIBUTIONS:
            message = f"{where}: unknown dist {name!r}; known are {names}"
            hint = with_hint(message, name, DISTRIBUTIONS) if isinstance(name, str) else message
            raise DispersionError(hint)
        cls = DISTRIBUTIONS[name]
        required, optional = _keys_of(cls)
        given = [k for k in value if k != "dist"]
        unknown = [k for k in given if k not in required + optional]
        missing = [k for k in required if k not in given]
        if unknown or missing:
            allowed = ", ".join(required + [f"{k} (optional)" for k in optional])
            problems = [f"unknown key(s) {', '.join(map(repr, unknown))}"] if unknown else []
            problems += [f"missing key(s) {', '.join(map(repr, missing))}"] if missing else []
            message = f"{where}: {'; '.join(problems)}; dist = {name!r} takes {allowed}"
            raise DispersionError(with_hint(message, unknown, required + optional))
        arguments = {k: value[k] for k in given}
    else:
        raise DispersionError(
            f"{where}: must be a number or a table with key 'dist' (one of "
            f"{', '.join(DISTRIBUTIONS)}), not {value!r}"
        )
    try:
        return cls(**arguments)
    except DispersionError as exc:
        raise DispersionError(f"{where}: {exc}") from None
