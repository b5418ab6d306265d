"""The dispersion of a Monte-Carlo campaign: the seed and one distribution per dispersed quantity.

A :class:`Dispersion` names what varies (initial states ``x0``, parameters ``params``, inputs
``inputs`` held constant over a trajectory), checks it against a model, and draws samples:
sample ``i`` of target ``section.name`` depends only on the seed, ``i`` and the name
(:mod:`symdyn.montecarlo.seeds`). It is the ``seed`` and the ``[x0]``, ``[params]`` and
``[inputs]`` tables of a spec file (:mod:`symdyn.montecarlo.spec`).

:data:`SECTIONS`, :func:`check_keys` and :func:`unknown_name` are shared with
:mod:`symdyn.montecarlo.spec`; they are not in ``__all__`` and not public API.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.special import ndtr

from ..checks import count
from ..errors import DispersionError
from ..suggest import did_you_mean, with_hint
from .distributions import AbstractDistribution, Constant, Distribution, Normal, distribution_from
from .seeds import check_seed, target_key, uniforms

if TYPE_CHECKING:  # only the annotations need the model
    from ..model.model import Model
    from ..model.params import BoundParams

__all__ = ["POSITIVE_NORMAL_SIGMAS", "Dispersion"]

#: A normal distribution is accepted on a positive parameter when mean >= this many std:
#: P(X <= 0) = Phi(-8) ~ 6e-16.
POSITIVE_NORMAL_SIGMAS = 8.0


#: The sections of dispersed quantities, in the order of their targets.
SECTIONS = ("x0", "params", "inputs")


def _freeze_section(section: str, entries: object) -> Mapping[str, AbstractDistribution]:
    if not isinstance(entries, Mapping):
        raise DispersionError(
            f"[{section}] must be a table of name = distribution, not {entries!r}"
        )
    out = {}
    for name, value in entries.items():
        if not isinstance(name, str) or not name.isidentifier():
            raise DispersionError(f"[{section}]: {name!r} is not a model name (an identifier)")
        out[name] = distribution_from(value, f"{section}.{name}")
    return MappingProxyType(out)


def unknown_name(
    where: str, model: Model, kind: str, name: str, known: Sequence[str], hint: str = ""
) -> DispersionError:
    """The error for a ``name`` the model does not have: its close match, if any, and the list.

    ``hint`` follows "none" when ``known`` is empty (what to do instead).
    """
    hint = did_you_mean(name, known)
    maybe = f" ({hint})" if hint else ""
    listed = ", ".join(known) if known else f"none{hint}"
    return DispersionError(
        f"{where}: model {model.name!r} has no {kind} {name!r}{maybe}; its {kind}s are: {listed}"
    )


def check_keys(given: Mapping[str, object], allowed: Sequence[str], where: str) -> None:
    """Refuse keys of ``given`` (a table of the spec file at ``where``) not in ``allowed``."""
    unknown = [k for k in given if k not in allowed]
    if unknown:
        message = (
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed are "
            f"{', '.join(allowed)}"
        )
        raise DispersionError(with_hint(message, unknown, allowed))


@dataclass(frozen=True)
class Dispersion:
    """The seed and the distributions of a campaign's dispersed quantities.

    Parameters
    ----------
    seed : int
        Non-negative; with a target's name and a sample's index it determines the sample.
    x0, params, inputs : mapping of str to distribution
        Initial states (overriding the start point), model parameters, and inputs held
        constant over each trajectory. Values may also be numbers (constants) or spec-file
        tables (:func:`distribution_from`).

    Raises
    ------
    DispersionError
        For a bad seed, a name that is not an identifier, or a bad distribution.

    Examples
    --------
    >>> d = Dispersion(2026, x0={"h": 125000.0}, params={"beta": Normal(146.0, 5.0)})
    >>> d.targets
    ('x0.h', 'params.beta')
    >>> d.sample(0, 3)["x0.h"].tolist()
    [125000.0, 125000.0, 125000.0]
    """

    seed: int
    x0: Mapping[str, Distribution] = field(default_factory=dict)
    params: Mapping[str, Distribution] = field(default_factory=dict)
    inputs: Mapping[str, Distribution] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", check_seed(self.seed))
        for section in SECTIONS:
            object.__setattr__(self, section, _freeze_section(section, getattr(self, section)))
        # Two targets with the same key would draw the same uniforms: perfectly correlated.
        keys: dict[int, str] = {}
        for target in self.targets:
            other = keys.setdefault(target_key(target), target)
            if other != target:
                raise DispersionError(
                    f"targets {other!r} and {target!r} share a CRC-32 key and would be drawn "
                    "from the same uniforms; rename one of them"
                )

    @property
    def targets(self) -> tuple[str, ...]:
        """Names ``section.name`` of the dispersed quantities: x0, then params, then inputs."""
        return tuple(f"{s}.{name}" for s in SECTIONS for name in getattr(self, s))

    def items(self) -> tuple[tuple[str, AbstractDistribution], ...]:
        """``(target, distribution)`` pairs, in :attr:`targets` order."""
        return tuple((f"{s}.{n}", d) for s in SECTIONS for n, d in getattr(self, s).items())

    def validate(self, model: Model, params: BoundParams | None = None) -> None:
        """Check the names and supports against a model (at ``params``, bound by the caller).

        Raises :class:`~symdyn.errors.DispersionError` for a name the model does not
        declare (with a close match, if any), for a distribution on a positive parameter
        whose support reaches 0 or below (a normal with ``mean >= 8 std`` is accepted: it
        falls below 0 with probability below 1e-15), and for a distribution on an input
        whose support leaves the input's bounds at the default parameters.
        """
        declared = {
            "x0": model.state_names,
            "params": model.param_names,
            "inputs": model.input_names,
        }
        kinds = {"x0": "state", "params": "parameter", "inputs": "input"}
        for section in SECTIONS:
            for name in getattr(self, section):
                if name not in declared[section]:
                    raise unknown_name(section, model, kinds[section], name, declared[section])
        positive = {p.name for p in model.params if p.positive}
        for name, dist in self.params.items():
            if name in positive and not _stays_positive(dist):
                if isinstance(dist, Normal):
                    reach = (
                        f"falls to 0 or below with probability {ndtr(-dist.mean / dist.std):.2g}"
                    )
                else:
                    reach = f"reaches {dist.support[0]}"
                raise DispersionError(
                    f"params.{name}: parameter {name!r} must be positive, but {dist} {reach}; "
                    "use a truncnorm with low > 0 (or a uniform with low > 0; a normal needs "
                    f"mean >= {POSITIVE_NORMAL_SIGMAS:g} std)"
                )
        if self.inputs:
            lower, upper = model.input_bounds(params)
            for name, dist in self.inputs.items():
                j = model.input_names.index(name)
                low, high = dist.support
                if low < lower[j] or high > upper[j]:
                    raise DispersionError(
                        f"inputs.{name}: {dist} spans [{low}, {high}], outside the bounds "
                        f"[{lower[j]}, {upper[j]}] of input {name!r}; use a distribution "
                        "within them (a truncnorm or a uniform)"
                    )

    def sample(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The values of samples ``start .. stop - 1`` of every target.

        Parameters
        ----------
        start, stop : int
            ``0 <= start <= stop``.

        Returns
        -------
        dict of str to ndarray of float64, each shape (stop - start,)
            By target, in :attr:`targets` order. Sample ``i`` of a target depends only on the
            seed, ``i`` and the target's name.

        Raises
        ------
        DispersionError
            For a bad range.
        """
        for what, value in (("start", start), ("stop", stop)):
            count(value, f"sample: {what}", error=DispersionError, minimum=None)
        if not 0 <= start <= stop:
            raise DispersionError(f"sample: need 0 <= start <= stop, got {start}, {stop}")
        indices = np.arange(start, stop, dtype=np.int64)
        out = {}
        for target, dist in self.items():
            u = uniforms(self.seed, indices, target_key(target))
            out[target] = np.asarray(dist.ppf(u), dtype=np.float64)
        return out

    def to_dict(self) -> dict[str, Any]:
        """``{"seed": ..., "x0": {...}, "params": {...}, "inputs": {...}}``, empty sections
        left out and constants written as plain numbers (as in the spec file)."""
        out: dict[str, Any] = {"seed": self.seed}
        for section in SECTIONS:
            entries = getattr(self, section)
            if entries:
                out[section] = {
                    name: dist.value if isinstance(dist, Constant) else dist.to_dict()
                    for name, dist in entries.items()
                }
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Dispersion:
        """The dispersion of a :meth:`to_dict` mapping (``seed`` is required).

        Examples
        --------
        >>> Dispersion.from_dict({"seed": 1, "params": {"m": 2.0}}).params["m"]
        Constant(value=2.0)
        """
        if not isinstance(d, Mapping):
            raise DispersionError(f"a dispersion must be a mapping, not {type(d).__name__}")
        check_keys(d, ("seed", *SECTIONS), "dispersion")
        if "seed" not in d:
            raise DispersionError(
                "the spec has no seed: give one (seed = 2026 at the top of the file), so "
                "that the campaign can be reproduced"
            )
        return cls(
            d["seed"],
            x0=d.get("x0", {}),
            params=d.get("params", {}),
            inputs=d.get("inputs", {}),
        )


def _stays_positive(dist: AbstractDistribution) -> bool:
    if isinstance(dist, Normal) and dist.std > 0:
        return dist.mean > 0 and dist.mean >= POSITIVE_NORMAL_SIGMAS * dist.std
    return dist.support[0] > 0
