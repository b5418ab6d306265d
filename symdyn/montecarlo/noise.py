"""The ``[noise]`` section of a campaign spec: random processes in time that drive inputs.

.. code-block:: toml

    [noise]
    gust = { input = "w", process = "gauss-markov", sigma = 2.0, tau = 3.0 }
    jitter = { input = "w", process = "white", psd = 0.01 }
    drift = { input = "b", process = "random-walk", psd = 1e-4, sigma = 0.1 }
    offset = { input = "b", process = "bias", sigma = 0.05 }
    imu = { reading = "V_nav", process = "random-walk", psd = 1e-3 }

Each source adds a sampled path ``d_k`` to an input of the model over step ``k`` (held over the
step, at all its stages: a zero-order hold), on top of the input's value (the start point,
``[inputs]``, or the ``u0`` of ``[control]``), the sum clipped to the input's bounds (a sample
whose input met them is ``clipped`` in the table). With ``z_k`` the source's standard normal
stream (:func:`symdyn.numeric.streams.normals`) and ``dt`` the campaign's step:

- ``white``, with two-sided power spectral density ``psd`` (input units squared times
  seconds): ``d_k = sqrt(psd / dt) z_k``. The hold gives the step integral of ``d`` the
  variance ``psd dt`` of the integral of white noise of that density over the step, the
  discretisation that makes the state covariance independent of ``dt`` to first order;
  the variance of ``d_k`` itself, ``psd / dt``, grows as the step shrinks, as it must.
- ``gauss-markov``, first order, stationary standard deviation ``sigma`` and correlation time
  ``tau`` (s): ``d_0 = sigma z_0``, ``d_k = phi d_k-1 + sigma sqrt(1 - phi^2) z_k``,
  ``phi = exp(-dt / tau)``: the stationary Ornstein-Uhlenbeck process sampled exactly at
  ``t_k`` (``E[d_j d_k] = sigma^2 phi^|j - k|``), for wind gusts or a density perturbation.
- ``gauss-markov`` with a correlation length ``length`` along a state ``along`` instead of
  ``tau`` (a density perturbation correlated over altitude: ``along = "h"``, ``length`` in
  its unit): correlated over the distance ``|along|`` moves, ``E[d(a) d(b)] = sigma^2
  exp(-|a - b| / length)``. Its correlation time depends on the state's rate, so it is no
  path drawn in advance: the campaign runs it as a state of its closed-loop model
  (:mod:`symdyn.montecarlo.closed_loop`), ``d' = -(r / length) d + sigma sqrt(2 r /
  length) w`` with ``r = |along'|`` and ``w`` white noise of unit density (a white source
  ``<name>_w``), started at its stationary spread (``[x0] <name>_gm``). RK4 over a step
  with ``w`` held gives the stationary variance ``sigma^2 (1 - (r dt / length)^2 / 12)``
  at a constant rate: a bias below 1e-4 while a step moves less than 3 % of the length.
- ``random-walk``, rate density ``psd`` (input units squared per second) and initial
  standard deviation ``sigma`` (default 0): ``d_0 = sigma z_0``,
  ``d_k = d_k-1 + sqrt(psd dt) z_k``: ``sigma z + sqrt(psd) W(t_k)`` exactly, variance
  ``sigma^2 + psd t_k`` (a gyro's bias instability, an accelerometer's drift).
- ``bias``: ``d_k = sigma z_0``, a constant per sample (a calibration error).

A source may add to a reading of ``[navigation]`` instead of an input (``reading = "V_nav"``):
on top of the reading's white noise of its ``sigma``, what the filter assumes, it drives the
closed-loop model's noise input ``v_<reading>`` (:mod:`symdyn.montecarlo.closed_loop`). A
random walk there is the error of an inertial navigation's velocity, which builds up over
the flight (velocity random walk, a drifting accelerometer bias) and which the filter,
believing the reading white, follows.

The streams come from a counter-based generator keyed by the campaign seed, the source's
name, the sample and the step (:func:`source_key`), so a sample's noise is the same whatever
the chunking, the workers, the engine (the batch kernel draws the same bits in C) or the
order, and adding a source leaves the others' draws unchanged. The paths (``phi``, the
recursion, the sums) are computed in NumPy for both engines.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ..errors import DispersionError
from ..model.model import Model
from .dispersion import check_keys
from .seeds import seed_words, target_key

__all__ = ["PROCESSES", "NoiseSource", "NoiseSpec", "source_key"]

#: The processes and the settings each takes (required, optional).
PROCESSES: Mapping[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "white": (("psd",), ()),
    "gauss-markov": (("sigma",), ("tau", "length", "along")),
    "random-walk": (("psd",), ("sigma",)),
    "bias": (("sigma",), ()),
}


class _Draws(Protocol):
    def normals(self, key: tuple[int, int], samples: np.ndarray, steps: int) -> np.ndarray: ...


def source_key(seed: int, source: str) -> tuple[int, int]:
    """The Philox key of a noise source: two words of the campaign seed and the source's name
    (:func:`symdyn.montecarlo.seeds.seed_words` of ``"noise.<name>"`` at indices 0 and 1).

    Examples
    --------
    >>> k = source_key(2026, "gust")
    >>> k == source_key(2026, "gust") and k != source_key(2026, "bias")
    True
    """
    words = seed_words(seed, [0, 1], target_key(f"noise.{source}"))
    return int(words[0]), int(words[1])


def _positive(value: Any, what: str, zero: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    number = float(value) if ok else math.nan
    if not (math.isfinite(number) and (number >= 0.0 if zero else number > 0.0)):
        sign = ">= 0" if zero else "> 0"
        raise DispersionError(f"{what} must be a finite number {sign}, got {value!r}")
    return number


@dataclass(frozen=True)
class NoiseSource:
    """One noise source: a process (see the module docstring) added to one input.

    Parameters
    ----------
    name : str
        The source's name (its stream's key).
    input : str
        The input it drives (``v_<reading>`` for a reading's).
    process : str
        One of :data:`PROCESSES`.
    psd, sigma, tau, length : float, optional
        The process's settings.
    along : str, optional
        The state along whose path ``length`` is measured.
    reading : str, optional
        The ``[navigation]`` reading whose noise it adds to (then ``input`` is
        ``v_<reading>``, or empty to be set so).
    """

    name: str
    input: str
    process: str
    psd: float | None = None
    sigma: float | None = None
    tau: float | None = None
    length: float | None = None
    along: str | None = None
    reading: str | None = None

    @property
    def in_distance(self) -> bool:
        """Whether the process is correlated over a distance (``length``), not a time."""
        return self.length is not None

    def __post_init__(self) -> None:
        where = f"[noise] {self.name}"
        if self.reading is not None:
            if not isinstance(self.reading, str) or not self.reading:
                raise DispersionError(f"{where}: reading must name a reading, not "
                                      f"{self.reading!r}")  # fmt: skip
            if self.input not in ("", f"v_{self.reading}"):
                raise DispersionError(f"{where}: give input or reading, not both")
            if self.length is not None:
                raise DispersionError(f"{where}: a reading's noise is correlated in time")
            object.__setattr__(self, "input", f"v_{self.reading}")
        if self.process not in PROCESSES:
            raise DispersionError(f"{where}: process must be one of {', '.join(PROCESSES)}, "
                                  f"not {self.process!r}")  # fmt: skip
        if not isinstance(self.input, str) or not self.input:
            raise DispersionError(f"{where}: input must name an input, not {self.input!r}")
        required, optional = PROCESSES[self.process]
        if self.process == "gauss-markov" and (self.tau is None) == (self.length is None):
            raise DispersionError(f"{where}: a gauss-markov process needs tau (a time) or "
                                  "length and along (a distance along a state): one")  # fmt: skip
        if (self.length is None) != (self.along is None):
            raise DispersionError(f"{where}: length and along go together (along names the "
                                  "state whose path length measures)")  # fmt: skip
        if self.along is not None and (not isinstance(self.along, str) or not self.along):
            raise DispersionError(f"{where}: along must name a state, not {self.along!r}")
        for key in ("psd", "sigma", "tau", "length"):
            value = getattr(self, key)
            if key in required and value is None:
                raise DispersionError(f"{where}: a {self.process} process needs {key}")
            takes = (*required, *optional)
            if value is not None and key not in takes:
                raise DispersionError(f"{where}: a {self.process} process takes "
                                      f"{', '.join(takes)}, not {key}")  # fmt: skip
            if value is not None:
                object.__setattr__(self, key, _positive(value, f"{where}: {key}", key == "sigma"))

    def variance(self, k: np.ndarray | int, dt: float) -> np.ndarray:
        """The variance of ``d_k`` (the theory the tests compare sample variances with)."""
        k = np.asarray(k, dtype=float)
        psd, sigma = self.psd or 0.0, self.sigma or 0.0
        if self.process == "white":
            return np.full_like(k, psd / dt)
        if self.process == "random-walk":
            return sigma**2 + psd * k * dt
        return np.full_like(k, sigma**2)

    def recursion(self, dt: float) -> tuple[float, float]:
        """``(phi, c)`` of the step ``d_k+1 = phi d_k + c z_k+1`` (see the module docstring):
        white ``(0, sqrt(psd / dt))``, Gauss-Markov ``(exp(-dt / tau), sigma sqrt(1 -
        phi^2))``, random walk ``(1, sqrt(psd dt))``, bias ``(1, 0)``. LinCov propagates the
        same step. A process over a distance has none (it runs as a state)."""
        if self.in_distance:
            raise DispersionError(f"[noise] {self.name} is correlated over a distance: it runs "
                                  "as a state of the closed-loop model, not as a path")  # fmt: skip
        psd, sigma, tau = self.psd or 0.0, self.sigma or 0.0, self.tau or 1.0  # as checked
        if self.process == "white":
            return 0.0, math.sqrt(psd / dt)
        if self.process == "gauss-markov":
            return math.exp(-dt / tau), sigma * math.sqrt(-math.expm1(-2.0 * dt / tau))
        if self.process == "random-walk":
            return 1.0, math.sqrt(psd * dt)
        return 1.0, 0.0

    def path(self, z: np.ndarray, dt: float) -> np.ndarray:
        """The path ``d`` (steps, N) of the standard normals ``z`` (steps, N)."""
        out = np.empty_like(z)
        if not z.shape[0]:
            return out
        phi, c = self.recursion(dt)
        if self.process == "white":  # no memory: every step at once
            np.multiply(z, c, out=out)
        elif self.process == "bias":
            out[:] = (self.sigma or 0.0) * z[0]
        else:  # gauss-markov, random-walk: from sigma z_0 (the stationary or initial spread)
            out[0] = (self.sigma or 0.0) * z[0]
            for k in range(1, z.shape[0]):
                out[k] = phi * out[k - 1] + c * z[k]
        return out

    def to_dict(self) -> dict[str, Any]:
        """The source as the spec file writes it."""
        d: dict[str, Any] = ({"reading": self.reading} if self.reading is not None
                             else {"input": self.input}) | {"process": self.process}  # fmt: skip
        d.update({k: getattr(self, k) for k in ("psd", "sigma", "tau", "length", "along")
                  if getattr(self, k) is not None})  # fmt: skip
        return d


@dataclass(frozen=True)
class NoiseSpec:
    """``[noise]``: the sources, in the spec's order (their sums are taken in it)."""

    sources: tuple[NoiseSource, ...]

    def __post_init__(self) -> None:
        names = [s.name for s in self.sources]
        if not names or len(set(names)) != len(names):
            raise DispersionError("[noise] must name one or more sources, each once")

    @classmethod
    def from_dict(cls, d: Any) -> NoiseSpec:
        """The section of a spec file: a table of sources by name."""
        if not isinstance(d, Mapping) or not d:
            raise DispersionError(f"[noise] must be a table of sources by name, got {d!r}")
        sources = []
        for name, entry in d.items():
            if not isinstance(entry, Mapping):
                raise DispersionError(f"[noise] {name} must be a table (input, process, ...), "
                                      f"got {entry!r}")  # fmt: skip
            check_keys(entry, ("input", "reading", "process", "psd", "sigma", "tau", "length",
                               "along"), f"[noise] {name}")  # fmt: skip
            sources.append(NoiseSource(str(name), entry.get("input", ""),
                                       entry.get("process", ""), entry.get("psd"),
                                       entry.get("sigma"), entry.get("tau"),
                                       entry.get("length"), entry.get("along"),
                                       entry.get("reading")))  # fmt: skip
        return cls(tuple(sources))

    def to_dict(self) -> dict[str, Any]:
        """The section as the spec file writes it."""
        return {s.name: s.to_dict() for s in self.sources}

    @property
    def inputs(self) -> tuple[str, ...]:
        """The inputs the sources drive, each once, in order."""
        return tuple(dict.fromkeys(s.input for s in self.sources))

    def validate(self, model: Model) -> None:
        """Refuse a source that drives an input the model does not have, adds to a reading
        it does not declare, or is measured along a state it does not have."""
        readings = tuple(m.name for m in model.measurements)
        for s in self.sources:
            if s.reading is not None:
                if s.reading not in readings:
                    raise DispersionError(
                        f"[noise] {s.name}: model {model.name!r} has no reading {s.reading!r}; "
                        f"its readings are {', '.join(readings) or 'none'}"
                    )
                continue
            if s.along is not None and s.along not in model.state_names:
                raise DispersionError(
                    f"[noise] {s.name}: along must name a state of model {model.name!r} "
                    f"({', '.join(model.state_names)}), not {s.along!r}"
                )
            if s.input not in model.input_names:
                raise DispersionError(
                    f"[noise] {s.name}: model {model.name!r} has no input {s.input!r}; its "
                    f"inputs are {', '.join(model.input_names) or 'none'} (a disturbance "
                    "must be an input of the model)"
                )

    def offsets(
        self, draws: _Draws, seed: int, samples: np.ndarray, n_steps: int, dt: float,
        model: Model,
    ) -> np.ndarray:  # fmt: skip
        """Every sample's offsets of the inputs over each step, ``(N, n_steps, m)``.

        ``draws`` is the campaign's engine (its :meth:`normals`). The array is a view of
        one laid out as the batch kernel reads it (input, step, sample), so no engine copies
        it.
        """
        samples = np.asarray(samples, dtype=np.int64)
        table = np.zeros((model.n_inputs, n_steps, samples.size))
        for source in self.sources:
            z = draws.normals(source_key(seed, source.name), samples, n_steps)
            table[model.input_names.index(source.input)] += source.path(
                np.ascontiguousarray(z.T), dt
            )
        return table.transpose(2, 1, 0)
