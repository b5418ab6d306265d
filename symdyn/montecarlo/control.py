"""The ``[control]`` section of a campaign spec: the state feedback every sample runs under.

.. code-block:: toml

    [control]
    at = "hover"                    # the point regulated to: x_ref and u0 (its inputs)
    lqr = { Q = { x = 1.0, y = 1.0, z = 10.0 }, R = [0.1, 0.1, 0.1, 0.1] }
    # or a gain of your own instead of lqr, m rows of n numbers:
    # K = [[...], ...]

Every sample then runs ``u = clip(u0 - K (x - x_ref), lower, upper)`` at every stage of every
step, the model's input bounds as the saturation (at the nominal parameters), in both
engines (:class:`~symdyn.montecarlo.engines.LinearLaw`). ``lqr`` designs ``K`` once, by
:func:`symdyn.lqr` on the linearisation at ``at`` at the nominal parameters; its weights are
the diagonal (a list of n or m numbers, or a table of names; a state a table leaves out
weighs 0, an input must be given) or the whole matrix (a list of rows). The table of the
campaign gains a column ``clipped``: whether a sample's feedback met its bounds. For a model
with attitude quaternions (:attr:`symdyn.Model.quaternions`) LQR designs on the
multiplicative error state (:func:`symdyn.linearize_error_state`: ``Q`` weighs ``dtheta_x``,
``dtheta_y``, ``dtheta_z`` in place of ``q0..q3``, n - 1 numbers per quaternion), and runs
as ``K E`` on the full state, ``E`` the error state's map (linear in ``q``).

With ``[noise]`` (:mod:`symdyn.montecarlo.noise`), an input a noise source drives is a
disturbance the controller does not command (a wind, a density multiplier): LQR leaves it
out and its row of ``K`` is zero. ``commands = ["T1", ...]`` names the commanded inputs
instead, for noise on an actuator's own input (the noise then adds to the command).

``law = { sigma = "0.9 + 0.5*(gamma_hat + 0.2)" }`` is an expression law instead: each
commanded input as an expression of the states, their estimates ``<state>_hat`` (under
``[navigation]``), the parameters and ``t``, read by the project's safe expression reader;
the inputs it leaves out stay at the start point's values (plus their noise). It runs as part
of the campaign's equations (:mod:`symdyn.montecarlo.closed_loop`), saturated at the input
bounds there; the table's ``<input>_saturated`` holds the seconds the command spent beyond
them. Under ``[navigation]`` the LQR acts on the estimate too.

``define = { s_ref = "...", ... }`` names sub-expressions a law reads (a reference profile,
a drag estimate), in order: each may use the law's names and the definitions before it.
Without ``[navigation]``, ``<state>_hat`` is the state itself, so one law serves both.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import sympy as sp

from ..errors import DispersionError, ModelError
from ..model.model import Model
from ..model.params import BoundParams
from .dispersion import check_keys
from .engines import LinearLaw
from .noise import NoiseSpec

__all__ = ["ControlSpec", "campaign_law"]

_KEYS = ("at", "lqr", "K", "law", "define", "commands")


def _weights(value: Any, names: tuple[str, ...], what: str, every: bool) -> np.ndarray:
    """An LQR weight matrix from a list (the diagonal), rows, or a table of names."""
    n = len(names)
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in names]
        if unknown:
            raise DispersionError(f"[control] lqr.{what} names {unknown[0]!r}, not one of "
                                  f"{', '.join(names)}")  # fmt: skip
        missing = [k for k in names if k not in value]
        if every and missing:
            raise DispersionError(f"[control] lqr.{what} must weigh every input; missing: "
                                  f"{', '.join(missing)}")  # fmt: skip
        value = [value.get(k, 0.0) for k in names]
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DispersionError(f"[control] lqr.{what} must be numbers, got {value!r}") from None
    if array.shape == (n,):
        array = np.diag(array)
    if array.shape != (n, n) or not np.isfinite(array).all():
        raise DispersionError(f"[control] lqr.{what} must be {n} finite numbers (the diagonal) "
                              f"or {n} rows of {n}, got shape {array.shape}")  # fmt: skip
    return array


@dataclass(frozen=True)
class ControlSpec:
    """``[control]``: a linear state feedback about an operating point.

    Parameters
    ----------
    at : str
        The operating point: ``x_ref`` and ``u0``.
    K : sequence of sequences of float, optional
        The gain (m, n); or
    Q, R : weights, optional
        The LQR weights (see the module docstring).
    commands : sequence of str, optional
        The inputs the controller commands (LQR); by default those no noise source drives.
    law_text : mapping of str to str, optional
        An expression law: input name -> expression (``law`` in the file).
    define : mapping of str to str, optional
        Named sub-expressions of the law, in order (``define`` in the file).
    """

    at: str
    K: Any = None
    Q: Any = None
    R: Any = None
    commands: tuple[str, ...] | None = None
    law_text: Mapping[str, str] | None = None
    define: Mapping[str, str] | None = None

    def __post_init__(self) -> None:
        if self.define is not None and self.law_text is None:
            raise DispersionError("[control] define names sub-expressions of a law: give "
                                  "law = { input = \"expression\" } too")  # fmt: skip
        if self.law_text is not None:
            self._check_law()
            return
        if not isinstance(self.at, str) or not self.at:
            raise DispersionError(f"[control] at must name an operating point, not {self.at!r}")
        if (self.K is None) == (self.Q is None and self.R is None):
            raise DispersionError("[control] needs lqr = { Q = ..., R = ... }, a gain K or a "
                                  "law (one of them)")  # fmt: skip
        if self.K is None and (self.Q is None or self.R is None):
            raise DispersionError("[control] lqr needs both Q and R")
        if self.commands is not None:
            names = self.commands
            if isinstance(names, str) or not all(isinstance(c, str) and c for c in names):
                raise DispersionError(f"[control] commands must be a list of input names, not "
                                      f"{names!r}")  # fmt: skip
            object.__setattr__(self, "commands", tuple(names))

    def _check_law(self) -> None:
        law = self.law_text
        if not isinstance(law, Mapping) or not law:
            raise DispersionError(f"[control] law must be a table of input = \"expression\", "
                                  f"not {law!r}")  # fmt: skip
        if self.K is not None or self.Q is not None or self.R is not None:
            raise DispersionError("[control] takes a law or lqr or K, not more than one")
        for name, text in law.items():
            if not isinstance(text, str) or not text.strip():
                raise DispersionError(f"[control] law.{name} must be an expression (a string), "
                                      f"not {text!r}")  # fmt: skip
        object.__setattr__(self, "law_text", dict(law))
        if self.define is None:
            return
        if not isinstance(self.define, Mapping) or not self.define:
            raise DispersionError(f"[control] define must be a table of name = \"expression\", "
                                  f"not {self.define!r}")  # fmt: skip
        for name, text in self.define.items():
            if not name.isidentifier() or not isinstance(text, str) or not text.strip():
                raise DispersionError(f"[control] define.{name} must be a name = \"expression\" "
                                      f"(a string), not {text!r}")  # fmt: skip
        object.__setattr__(self, "define", dict(self.define))

    def command_laws(
        self, model: Model, params: BoundParams, estimate: Sequence[sp.Expr],
        disturbances: Sequence[str] = (),
    ) -> dict[int, sp.Expr]:  # fmt: skip
        """The commanded inputs' laws as expressions, by input index: the expression law, or
        ``u0 - K (xh - x_ref)`` of the estimate ``estimate`` (expressions; the states
        themselves without navigation) with the gain of :meth:`law`. An expression law reads
        ``<state>_hat`` as its entry of ``estimate`` where that differs from the state.

        Raises
        ------
        DispersionError
            An unknown input, or an expression that is not one of the states, estimates,
            parameters and ``t``.
        """
        names = model.input_names
        if self.law_text is None:
            law, u0 = self.law(model, params, disturbances)
            chosen = self.commands if self.commands is not None else [
                name for name in names if name not in disturbances]  # fmt: skip
            rows = [j for j in range(len(names)) if names[j] in chosen or law.K[j].any()]
            return {j: sp.Float(u0[j]) - sum(
                (sp.Float(law.K[j, l]) * (estimate[l] - sp.Float(law.x_ref[l]))
                 for l in range(model.n_states) if law.K[j, l]), sp.Integer(0))  # noqa: E741
                for j in rows}  # fmt: skip
        from ..model.expressions import parse_expression

        allowed = {**{s.name: s.symbol for s in model.states}, **{p.name: p.symbol for p in
                   model.params}, "t": model.namespace["t"]}  # fmt: skip
        allowed |= {f"{s.name}_hat": e for s, e in zip(model.states, estimate)}
        allowed |= self._definitions(allowed, names)
        out = {}
        for name, text in self.law_text.items():
            if name not in names:
                raise DispersionError(f"[control] law: model {model.name!r} has no input "
                                      f"{name!r}; its inputs are {', '.join(names)}")  # fmt: skip
            try:
                out[names.index(name)] = parse_expression(text, allowed)
            except Exception as exc:  # the reader's errors name the problem
                raise DispersionError(f"[control] law.{name}: {exc} (a law may use the states, "
                                      "their estimates <state>_hat, the parameters, t and "
                                      "the names of define)") from None  # fmt: skip
        return out

    def _definitions(self, allowed: Mapping[str, sp.Basic], inputs: Sequence[str]) -> dict[
            str, sp.Basic]:  # fmt: skip
        """``define``'s expressions by name, each read with the names before it."""
        from ..model.expressions import parse_expression

        out: dict[str, sp.Basic] = {}
        for name, text in (self.define or {}).items():
            if name in allowed or name in inputs:
                raise DispersionError(f"[control] define.{name}: the name is taken (a state, "
                                      "an estimate, a parameter, an input or t); choose "
                                      "another")  # fmt: skip
            try:
                out[name] = parse_expression(text, {**allowed, **out})
            except Exception as exc:  # the reader's errors name the problem
                raise DispersionError(f"[control] define.{name}: {exc}") from None
        return out

    @classmethod
    def from_dict(cls, d: Any) -> ControlSpec:
        """The section of a spec file (a mapping of ``at``, ``lqr`` or ``K``)."""
        if not isinstance(d, Mapping):
            raise DispersionError(f"[control] must be a table, got {d!r}")
        check_keys(d, _KEYS, "[control]")
        lqr = d.get("lqr")
        if lqr is not None:
            if not isinstance(lqr, Mapping):
                raise DispersionError(f"[control] lqr must be a table of Q and R, got {lqr!r}")
            check_keys(lqr, ("Q", "R"), "[control] lqr")
        return cls(d.get("at", ""), K=d.get("K"), Q=None if lqr is None else lqr.get("Q"),
                   R=None if lqr is None else lqr.get("R"), commands=d.get("commands"),
                   law_text=d.get("law"), define=d.get("define"))  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The section as the spec file writes it."""
        out: dict[str, Any] = {"at": self.at} if self.at else {}
        if self.law_text is not None:
            out["law"] = dict(self.law_text)
            if self.define is not None:
                out["define"] = dict(self.define)
        elif self.K is not None:
            out["K"] = _plain(self.K)
        else:
            out["lqr"] = {"Q": _plain(self.Q), "R": _plain(self.R)}
        if self.commands is not None:
            out["commands"] = list(self.commands)
        return out

    def law(
        self, model: Model, params: BoundParams | None = None, disturbances: Sequence[str] = ()
    ) -> tuple[LinearLaw, np.ndarray]:
        """The feedback at the nominal parameters ``params`` (the defaults when None), and its
        ``u0`` (m,): the inputs of the point ``at``.

        ``disturbances`` are inputs the controller does not command (those ``[noise]``
        drives): LQR leaves their columns of ``B`` out (``R`` weighs the others; a list of m
        numbers has their entries dropped) and their rows of ``K`` are zero.

        Raises
        ------
        DispersionError
            An unknown point, weights or a gain of the wrong shape, or an LQR problem
            :func:`symdyn.lqr` refuses (its message).
        """
        bound = model.bind(params)
        if self.law_text is not None:
            raise DispersionError(
                "[control] law is an expression law: it runs in the campaign's equations "
                "(symdyn.montecarlo.closed_loop), not as a gain"
            )
        points = tuple(op.name for op in model.operating_points)
        if self.at not in points:
            raise DispersionError(
                f"[control] at: model {model.name!r} has no operating point {self.at!r}; its "
                f"points are {', '.join(points) or 'none'}"
            )
        x_ref, u0 = model.operating_point_values(self.at, bound)
        n, m = model.n_states, model.n_inputs
        if self.K is not None:
            K = np.asarray(self.K, dtype=float)
            if K.shape != (m, n) or not np.isfinite(K).all():
                raise DispersionError(f"[control] K must be {m} rows of {n} finite numbers "
                                      f"(inputs by states), got shape {K.shape}")  # fmt: skip
        else:
            K = self._lqr(model, bound, disturbances)
        lower, upper = model.input_bounds(bound)
        law = LinearLaw(K, np.asarray(x_ref, dtype=float), np.asarray(lower, dtype=float),
                        np.asarray(upper, dtype=float))  # fmt: skip
        return law, np.asarray(u0, dtype=float)

    def _lqr(self, model: Model, bound: BoundParams, disturbances: Sequence[str]) -> np.ndarray:
        """The LQR gain (m, n), zero rows for the ``disturbances``."""
        from ..interop.control.regulator import lqr

        names = model.input_names
        if self.commands is not None:
            unknown = [c for c in self.commands if c not in names]
            if unknown:
                raise DispersionError(
                    f"[control] commands: model {model.name!r} has no input {unknown[0]!r}; "
                    f"its inputs are {', '.join(names)}"
                )
            disturbances = [name for name in names if name not in self.commands]
        commanded = [j for j, name in enumerate(names) if name not in disturbances]
        if not commanded:
            raise DispersionError(
                "[control] lqr: noise drives every input, so none is left to command; name the "
                "commanded inputs in commands = [...]"
            )
        sub = tuple(names[j] for j in commanded)
        lin, E = _linearization(model, self.at, bound)
        Q = _weights(self.Q, lin.state_names, "Q", every=False)
        R_value = self.R
        if (
            len(commanded) < len(names)
            and isinstance(R_value, Sequence)
            and len(R_value) == len(names)
            and not isinstance(R_value[0], Sequence)
        ):
            R_value = [R_value[j] for j in commanded]
        elif isinstance(R_value, Mapping):
            R_value = {k: v for k, v in R_value.items() if k not in disturbances}
        R = _weights(R_value, sub, "R", every=True)
        if len(commanded) < len(names):
            lin = replace(
                lin,
                B=np.asarray(lin.B, dtype=float)[:, commanded],
                input_names=sub,
                u0=np.asarray(lin.u0, dtype=float)[commanded],
            )
        try:
            gain = np.asarray(lqr(lin, Q, R)[0])
        except ModelError as exc:
            raise DispersionError(f"[control] lqr: {exc}") from None
        K = np.zeros((len(names), model.n_states))
        K[commanded] = gain @ E
        return K


def _linearization(model: Model, at: str, bound: BoundParams) -> tuple[Any, np.ndarray]:
    """The linearisation LQR designs on, and the map ``E`` from the full state to its state:
    the identity; for a model with quaternions, the multiplicative error state
    (:mod:`symdyn.linear.error_state`), where ``K E`` runs the error-state gain on ``x - x0``
    (the attitude error ``2 vec(q0^-1 (x) q)`` is linear in ``q``)."""
    from ..linear.error_state import error_maps, error_state
    from ..linear.linearize import linearize

    lin = linearize(model, at, params=bound)
    if not model.quaternions:
        return lin, np.eye(model.n_states)
    E, _, _ = error_maps(lin.state_names, np.asarray(lin.x0, dtype=float), model.quaternions)
    return error_state(lin, model.quaternions), E


def campaign_law(
    model: Model, control: ControlSpec | None, noise: NoiseSpec | None, params: BoundParams,
    u0: np.ndarray,
) -> tuple[LinearLaw | None, np.ndarray]:  # fmt: skip
    """The law every sample of a campaign runs under, and its ``u0``: ``[control]``'s
    feedback (the inputs ``[noise]`` drives left out of its design); with ``[noise]`` and no
    ``[control]``, the zero gain, so that ``u0`` plus the noise is clipped to the input
    bounds by the same code in both engines; None (constant inputs ``u0``) otherwise."""
    if control is not None:
        return control.law(model, params, noise.inputs if noise is not None else ())
    if noise is None:
        return None, u0
    lower, upper = (np.asarray(b, dtype=float) for b in model.input_bounds(params))
    n, m = model.n_states, model.n_inputs
    return LinearLaw(np.zeros((m, n)), np.zeros(n), lower, upper), u0


def _plain(value: Any) -> Any:
    """JSON- and TOML-safe: numbers as floats, arrays as lists, tables as dicts."""
    if isinstance(value, Mapping):
        return {str(k): float(v) for k, v in value.items()}
    if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str):
        return [_plain(v) for v in value]
    return float(value)
