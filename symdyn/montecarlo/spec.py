"""The dispersion spec of a Monte-Carlo campaign: what varies, how, and what is simulated.

A :class:`Spec` holds a :class:`Dispersion` (the seed and one distribution per dispersed
quantity: initial states ``x0``, parameters ``params``, inputs ``inputs`` held constant over a
trajectory) and the simulation settings (time step, final time, terminal event, start point).
It is read from a TOML file by :func:`load_spec`; :meth:`Spec.to_dict` gives the same
structure back, JSON- and TOML-safe.

A complete spec file:

.. code-block:: toml

    seed = 2026                     # required: reproducibility is explicit

    [simulation]
    dt = 0.1                        # s, > 0
    t_final = 600.0                 # s, >= dt
    event = "deploy"                # optional: a terminal event of the model
    start = "entry"                 # optional: operating point of the nominal x0 and u

    [x0]                            # overrides of the start point's states
    gamma = { dist = "normal", mean = -0.2705, std = 0.0017 }
    h = 125000.0                    # a number is a constant

    [params]
    beta = { dist = "normal", mean = 146.0, std = 5.0 }
    LD = { dist = "uniform", low = 0.22, high = 0.26 }
    k_rho = { dist = "truncnorm", mean = 1.0, std = 0.1, low = 0.7, high = 1.3 }

    [inputs]                        # held constant over each trajectory
    sigma = { dist = "choice", values = [0.9, 1.0, 1.1], weights = [1, 2, 1] }

    [report]                        # optional
    footprint = ["s", "V"]          # the footprint's columns: end states, t_end, targets

A ``[control]`` section (:mod:`symdyn.montecarlo.control`) flies every sample under a state
feedback instead of constant inputs (and excludes ``[inputs]``); a ``[noise]`` section
(:mod:`symdyn.montecarlo.noise`) adds random processes in time to inputs; a ``[navigation]``
section (:mod:`symdyn.montecarlo.navigation`) flies a filter in the loop.

Every dispersed quantity is a *target* named ``section.name`` (``"params.beta"``). Sample
``i`` of target ``T`` is ``dist.ppf(u)`` of the uniform ``u`` that
:func:`symdyn.montecarlo.seeds.uniforms` derives from ``(seed, i, T)`` alone, so a sample is
the same whatever the chunking, the workers, the order, or the other targets.

The distributions (``dist = ...`` in the file) are registered by name in
:data:`DISTRIBUTIONS`. To add one: write a frozen dataclass deriving from
:class:`AbstractDistribution` whose fields are its file keys, check them in
``__post_init__``, implement ``ppf`` and ``support``, and register it (and add it to the
:data:`Distribution` union).
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from ..checks import time_step
from ..errors import DispersionError
from .control import ControlSpec
from .dispersion import SECTIONS, Dispersion, check_keys, unknown_name
from .distributions import (
    DISTRIBUTIONS,
    AbstractDistribution,
    Choice,
    Constant,
    Distribution,
    Normal,
    TruncatedNormal,
    Uniform,
    _real,
    distribution_from,
)
from .navigation import NavigationSpec
from .noise import NoiseSpec

if TYPE_CHECKING:  # only the annotations need the model
    from ..model.model import Model
    from ..model.params import BoundParams

__all__ = [
    "AbstractDistribution",
    "Normal",
    "Uniform",
    "TruncatedNormal",
    "Choice",
    "Constant",
    "Distribution",
    "DISTRIBUTIONS",
    "distribution_from",
    "Dispersion",
    "Spec",
    "load_spec",
]

_SIMULATION_KEYS = ("dt", "t_final", "event", "start", "updates")
_REPORT_KEYS = ("footprint",)
_TOP_KEYS = ("seed", "simulation", *SECTIONS, "control", "noise", "navigation", "report")


@dataclass(frozen=True)
class Spec:
    """A campaign: its dispersion and its simulation settings.

    Parameters
    ----------
    dispersion : Dispersion
    dt : float
        Time step, > 0.
    t_final : float
        Final time, >= ``dt``.
    event : str, optional
        A terminal event of the model that ends each trajectory.
    start : str, optional
        The operating point giving the nominal ``x0`` and ``u``; the model's first one when
        omitted.
    footprint : (str, str), optional
        The two outcome columns of the report's footprint (``[report] footprint = ["s",
        "V"]``): end states, ``t_end`` or dispersed targets.
    control : ControlSpec, optional
        A state feedback every sample runs under (``[control]``,
        :mod:`symdyn.montecarlo.control`) instead of constant inputs.
    noise : NoiseSpec, optional
        Random processes in time added to inputs (``[noise]``,
        :mod:`symdyn.montecarlo.noise`).
    navigation : NavigationSpec, optional
        A filter in the loop (``[navigation]``, :mod:`symdyn.montecarlo.navigation`).
    updates : mapping of str to int, optional
        ``[simulation] updates = { reading = k }``: the discrete updates of a closed-loop
        model's filter, each reading's every ``k`` steps (what
        :func:`~symdyn.montecarlo.closed_loop.closed_loop` writes for ``[navigation] updates
        = "discrete"``; the map is :mod:`symdyn.montecarlo.filter_updates`).

    Raises
    ------
    DispersionError
        For bad settings.

    Examples
    --------
    >>> from symdyn import load_model
    >>> spec = Spec(Dispersion(7, x0={"v": Uniform(-1.0, 1.0)}), dt=0.01, t_final=1.0)
    >>> spec.validate(load_model("double_integrator"))
    >>> spec.to_dict()["simulation"]
    {'dt': 0.01, 't_final': 1.0}
    """

    dispersion: Dispersion
    dt: float
    t_final: float
    event: str | None = None
    start: str | None = None
    footprint: tuple[str, str] | None = None
    control: ControlSpec | None = None
    noise: NoiseSpec | None = None
    navigation: NavigationSpec | None = None
    updates: Mapping[str, int] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.dispersion, Dispersion):
            raise DispersionError(
                f"dispersion must be a Dispersion, not {type(self.dispersion).__name__}"
            )
        dt = time_step(self.dt, name="simulation.dt", error=DispersionError)
        t_final = _real(self.t_final, "simulation.t_final")
        if not t_final >= dt:
            raise DispersionError(
                f"simulation.t_final must be >= dt = {dt} (and > 0), got {t_final}"
            )
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "t_final", t_final)
        for what in ("event", "start"):
            value = getattr(self, what)
            if value is not None and (not isinstance(value, str) or not value):
                raise DispersionError(
                    f"simulation.{what} must be a name (a non-empty string), not {value!r}"
                )
        if self.footprint is not None:
            pair = self.footprint
            named = not isinstance(pair, str) and isinstance(pair, Sequence) and len(pair) == 2
            if not named or not all(isinstance(c, str) and c for c in pair) or pair[0] == pair[1]:
                raise DispersionError(
                    f"report.footprint must be two different column names, not {pair!r}"
                )
            object.__setattr__(self, "footprint", (pair[0], pair[1]))
        if self.control is not None:
            if not isinstance(self.control, ControlSpec):
                raise DispersionError(f"control must be a ControlSpec, not {self.control!r}")
            if self.dispersion.inputs:
                raise DispersionError("[inputs] and [control] both give the inputs: a campaign "
                                      "under feedback takes them from its law; leave [inputs] "
                                      "out")  # fmt: skip
        if self.noise is not None and not isinstance(self.noise, NoiseSpec):
            raise DispersionError(f"noise must be a NoiseSpec, not {self.noise!r}")
        if self.navigation is not None and not isinstance(self.navigation, NavigationSpec):
            raise DispersionError(f"navigation must be a NavigationSpec, not {self.navigation!r}")
        if self.updates is not None:
            ok = isinstance(self.updates, Mapping) and bool(self.updates)
            if not ok or not all(isinstance(k, int) and not isinstance(k, bool) and k >= 1
                                 for k in self.updates.values()):  # fmt: skip
                raise DispersionError(f"simulation.updates must map readings to whole numbers "
                                      f"of steps >= 1, not {self.updates!r}")  # fmt: skip
            object.__setattr__(self, "updates", dict(self.updates))

    def validate(self, model: Model, params: BoundParams | None = None) -> None:
        """Check the spec against a model (at ``params``, bound by the caller; the defaults).

        Raises :class:`~symdyn.errors.DispersionError` for anything
        :meth:`Dispersion.validate` refuses, an event or start point the model does not
        have, or (for a model without operating points) ``x0`` and ``inputs`` that do not
        give every state and input.
        """
        dispersion = self.dispersion
        if self.navigation is not None:  # [x0] may disperse the initial navigation errors
            errors = {f"{s}_err" for s in model.state_names}
            dispersion = replace(dispersion, x0={k: v for k, v in dispersion.x0.items()
                                                 if k not in errors})  # fmt: skip
        dispersion.validate(model, params)
        if self.event is not None:
            events = {e.name: e for e in getattr(model, "events", ())}
            if self.event not in events:
                hint = " (declare the event in the model, or leave event out)"
                raise unknown_name(
                    "simulation.event", model, "event", self.event, tuple(events), hint
                )
            if not getattr(events[self.event], "terminal", True):
                raise DispersionError(
                    f"simulation.event: event {self.event!r} of model {model.name!r} is not "
                    "terminal, so it cannot end a trajectory; name a terminal event"
                )
        if self.footprint is not None:
            columns = ("t_end", *model.state_names, *self.dispersion.targets)
            if self.navigation is not None:  # the closed loop's estimation errors
                columns += tuple(f"{s}_err" for s in model.state_names)
            for name in self.footprint:
                if name not in columns:
                    raise unknown_name("report.footprint", model, "column", name, columns, "")
        points = tuple(op.name for op in model.operating_points)
        if self.noise is not None:
            self.noise.validate(model)
            taken = self.navigation.measurements if self.navigation is not None else ()
            for source in self.noise.sources:  # a reading's noise: a reading the filter takes
                if source.reading is not None and not (
                    source.reading in taken or source.input in model.input_names
                ):
                    raise DispersionError(
                        f"[noise] {source.name}: reading {source.reading!r} is not one of "
                        f"[navigation] measurements ({', '.join(taken) or 'none'})"
                    )
        if self.navigation is not None:
            self.navigation.validate(model)
        if self.updates is not None:
            from .filter_updates import check_updates

            check_updates(model, self.updates)
        disturbances = self.noise.inputs if self.noise else ()
        if self.control is not None and self.control.law_text is not None:
            estimate = [x + sp.Symbol(f"{x}_err") if self.navigation else x for x in model.x]
            self.control.command_laws(model, model.bind(params), estimate, disturbances)
        elif self.control is not None:  # its point, its gain's shape, the LQR problem
            self.control.law(model, params, disturbances)
        if self.start is not None and self.start not in points:
            hint = " (leave start out and give every state in [x0] and input in [inputs])"
            raise unknown_name(
                "simulation.start", model, "operating point", self.start, points, hint
            )
        if not points:
            missing = [n for n in model.state_names if n not in self.dispersion.x0]
            missing += [n for n in model.input_names if n not in self.dispersion.inputs]
            if missing:
                raise DispersionError(
                    f"model {model.name!r} has no operating point to start from, so [x0] "
                    f"and [inputs] must give every state and input; missing: "
                    f"{', '.join(missing)}"
                )

    def nominal(
        self, model: Model, params: BoundParams | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The nominal initial state and input of the campaign.

        The start point's values at ``params`` (from :meth:`symdyn.Model.bind`; the defaults
        when None), with every quantity that the dispersion gives replaced by its median (a
        constant by its value).

        Returns
        -------
        x0 : ndarray, shape (n,)
        u : ndarray, shape (m,)

        Raises
        ------
        DispersionError
            If the spec does not fit the model (:meth:`validate`).

        Examples
        --------
        >>> from symdyn import load_model
        >>> spec = Spec(Dispersion(7, x0={"x": 2.0}), dt=0.1, t_final=1.0)
        >>> [a.tolist() for a in spec.nominal(load_model("double_integrator"))]
        [[2.0, 0.0], [0.0]]
        """
        params = model.bind(params)  # the defaults, checked once for both uses
        self.validate(model, params)
        start = self.start
        if start is None and model.operating_points:
            start = model.operating_points[0].name
        if start is None:
            x0, u = np.zeros(model.n_states), np.zeros(model.n_inputs)
        else:
            x0, u = model.operating_point_values(start, params)
        for vector, names, entries in (
            (x0, model.state_names, self.dispersion.x0),
            (u, model.input_names, self.dispersion.inputs),
        ):
            for name, dist in entries.items():
                vector[names.index(name)] = dist.median
        return x0, u

    def to_dict(self) -> dict[str, Any]:
        """The spec-file structure: ``seed``, ``simulation``, then the sections (JSON-safe)."""
        simulation: dict[str, Any] = {"dt": self.dt, "t_final": self.t_final}
        for what in ("event", "start"):
            if getattr(self, what) is not None:
                simulation[what] = getattr(self, what)
        if self.updates is not None:
            simulation["updates"] = dict(self.updates)
        d = self.dispersion.to_dict()
        out = {"seed": d.pop("seed"), "simulation": simulation, **d}
        if self.control is not None:
            out["control"] = self.control.to_dict()
        if self.noise is not None:
            out["noise"] = self.noise.to_dict()
        if self.navigation is not None:
            out["navigation"] = self.navigation.to_dict()
        if self.footprint is not None:
            out["report"] = {"footprint": list(self.footprint)}
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Spec:
        """The spec of a mapping with the spec file's structure (see the module docstring).

        Raises
        ------
        DispersionError
            For unknown top-level or ``[simulation]`` keys, a missing seed, ``dt`` or
            ``t_final``, or any invalid entry.
        """
        if not isinstance(d, Mapping):
            raise DispersionError(f"a spec must be a mapping, not {type(d).__name__}")
        check_keys(d, _TOP_KEYS, "spec")
        simulation = d.get("simulation")
        if not isinstance(simulation, Mapping):
            raise DispersionError(
                "the spec needs a [simulation] table with dt and t_final (and optionally "
                f"event, start), got {simulation!r}"
            )
        check_keys(simulation, _SIMULATION_KEYS, "[simulation]")
        missing = [k for k in ("dt", "t_final") if k not in simulation]
        if missing:
            raise DispersionError(f"[simulation] needs {' and '.join(missing)}")
        report = d.get("report", {})
        if not isinstance(report, Mapping):
            raise DispersionError(f"[report] must be a table, got {report!r}")
        check_keys(report, _REPORT_KEYS, "[report]")
        footprint = report.get("footprint")
        apart = ("simulation", "report", "control", "noise", "navigation")
        sections = {k: v for k, v in d.items() if k not in apart}
        return cls(
            Dispersion.from_dict(sections),
            dt=simulation["dt"],
            t_final=simulation["t_final"],
            event=simulation.get("event"),
            start=simulation.get("start"),
            updates=simulation.get("updates"),
            footprint=None if footprint is None else tuple(footprint),
            control=None if d.get("control") is None else ControlSpec.from_dict(d["control"]),
            noise=None if d.get("noise") is None else NoiseSpec.from_dict(d["noise"]),
            navigation=None
            if d.get("navigation") is None
            else NavigationSpec.from_dict(d["navigation"]),
        )


def _spec_path(source: str | os.PathLike[str]) -> Path:
    """A spec file: the path itself, or a built-in spec's name (``"mars_entry_edl"``)."""
    path = Path(source)
    if path.exists() or path.suffix or len(path.parts) != 1:
        return path
    from ..model.registry import builtin_models_dir

    builtin = builtin_models_dir() / f"{path.name}.toml"
    return builtin if builtin.is_file() else path


def load_spec(source: str | os.PathLike[str] | Mapping[str, Any]) -> Spec:
    """Read a campaign spec from a TOML file, or from a mapping of the same structure.

    Parameters
    ----------
    source : str, path or mapping
        A TOML file (layout in the module docstring), the name of a spec shipped with the
        built-in models (``"mars_entry_edl"``, the file ``models/mars_entry_edl.toml``), or
        a mapping such as :meth:`Spec.to_dict` gives.

    Returns
    -------
    Spec

    Raises
    ------
    DispersionError
        If the file cannot be read or is not valid TOML (with the file's name and the
        parser's message), or for any invalid entry.

    Examples
    --------
    >>> spec = load_spec({"seed": 1, "simulation": {"dt": 0.1, "t_final": 2.0},
    ...                   "params": {"m": {"dist": "uniform", "low": 1.0, "high": 2.0}}})
    >>> spec.dispersion.targets
    ('params.m',)
    """
    if isinstance(source, Mapping):
        return Spec.from_dict(source)
    if not isinstance(source, str | os.PathLike):
        raise DispersionError(
            f"a spec is a TOML file path or a mapping, not {type(source).__name__}"
        )
    path = _spec_path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DispersionError(f"cannot read the spec file {path}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DispersionError(f"{path} is not valid TOML: {exc}") from None
    try:
        return Spec.from_dict(data)
    except DispersionError as exc:
        raise DispersionError(f"{path}: {exc}") from None
