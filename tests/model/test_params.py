"""Parameters are bound once: ``Model.bind(params) -> BoundParams`` and its one check per call.

A spy wraps the one validating function (:func:`symdyn.model.params._validate`) and counts
its calls: every public entry point that takes parameter values checks them exactly once,
however many stages it runs, and a :class:`~symdyn.BoundParams` handed in is not checked
again. The tests of the object itself: a model's own binding passes through, another model's
is refused, it is immutable, and its errors are param_values' (the same class and words).
"""

from __future__ import annotations

import copy
import math
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

import symdyn
import symdyn.cli
import symdyn.cli._common
from symdyn import (
    BoundParams,
    Model,
    ParameterError,
    discretize,
    discretize_linearization,
    linearize,
    linearize_symbolic,
    load_model,
    numpy_rhs,
    simulate,
    trim,
)
from symdyn.compiled.compile import has_compiler
from symdyn.model import params as params_module
from symdyn.pipeline import run_pipeline

SPEC = """\
seed = 7

[simulation]
dt = 0.5
t_final = 600.0
event = "deploy"
start = "entry"

[params]
beta = { dist = "normal", mean = 146.0, std = 5.0 }

[inputs]
sigma = { dist = "uniform", low = 0.9, high = 1.1 }
"""


class Spy:
    """Counts the calls of the one parameter check while installed."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def reset(self) -> None:
        self.calls.clear()

    @property
    def count(self) -> int:
        return len(self.calls)


@pytest.fixture
def spy(monkeypatch: pytest.MonkeyPatch) -> Iterator[Spy]:
    counter = Spy()
    validate = params_module._validate

    def counting(model: Model, overrides: Any) -> dict[str, float]:
        counter.calls.append(model.name)
        return validate(model, overrides)

    monkeypatch.setattr(params_module, "_validate", counting)
    yield counter


@pytest.fixture(scope="module")
def quad() -> Model:
    return load_model("quadrotor")


@pytest.fixture(scope="module")
def mars() -> Model:
    return load_model("mars_entry")


@pytest.fixture(scope="module")
def di() -> Model:
    return load_model("double_integrator")


def checks(spy: Spy, call: Callable[[], Any]) -> int:
    """How many parameter checks ``call`` made (warnings of the call itself are not news)."""
    spy.reset()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        call()
    return spy.count


# ---------------------------------------------------------------------------- BoundParams


def test_bind_holds_values_in_declaration_order_and_the_array_in_p_order(quad):
    bound = quad.bind({"m": 1.2})
    assert list(bound.values) == list(quad.param_names) == list(bound.names)
    assert bound.values["m"] == 1.2 and bound.values["g"] == quad.defaults["g"]
    assert bound.array.dtype == np.float64 and bound.array.shape == (len(quad.p),)
    assert bound.array.tolist() == [bound.values[str(s)] for s in quad.p]
    assert bound.model is quad
    assert dict(quad.bind().values) == quad.defaults
    assert repr(bound).startswith("BoundParams('quadrotor', m=1.2, g=9.81,")


def test_param_values_is_the_bound_values(quad):
    assert quad.param_values({"m": 1.2}) == dict(quad.bind({"m": 1.2}).values)
    assert type(quad.param_values()) is dict


def test_a_binding_of_the_same_model_passes_through_unchecked(quad, spy):
    bound = quad.bind({"m": 1.2})
    spy.reset()
    assert quad.bind(bound) is bound
    assert quad.param_values(bound) == dict(bound.values)
    assert spy.count == 0


def test_a_binding_of_another_model_is_refused(quad, mars):
    with pytest.raises(
        ParameterError, match="bound to model 'mars_entry', not to model 'quadrotor'"
    ):
        quad.bind(mars.bind())
    twin = quad.with_defaults(m=1.0)  # the same name, another model object
    with pytest.raises(ParameterError, match=r"another model object of that name.*model\.bind"):
        twin.bind(quad.bind())
    with pytest.raises(ParameterError, match="bound to model 'mars_entry'"):
        simulate(quad, at="hover", t_final=0.1, dt=0.1, params=mars.bind())


def test_bound_params_are_immutable(quad):
    bound = quad.bind({"m": 1.2})
    with pytest.raises(AttributeError, match="immutable"):
        bound.values = {"m": 2.0}  # type: ignore[misc]
    with pytest.raises(AttributeError, match="immutable"):
        bound.extra = 1  # type: ignore[attr-defined]
    with pytest.raises(TypeError):
        bound.values["m"] = 2.0  # type: ignore[index]
    with pytest.raises(ValueError, match="read-only"):
        bound.array[0] = 2.0
    with pytest.raises(TypeError, match="bound.values"):
        dict(bound)  # not a mapping of overrides: a full, checked set
    with pytest.raises(TypeError, match="model.bind"):
        BoundParams(quad, {"m": -1.0})  # only bind() makes one: it checks


def test_equal_bindings_compare_equal(quad):
    assert quad.bind({"m": 1.2}) == quad.bind({"m": 1.2})
    assert hash(quad.bind({"m": 1.2})) == hash(quad.bind({"m": 1.2}))
    assert quad.bind({"m": 1.2}) != quad.bind({"m": 1.3})
    assert quad.bind() != quad.with_defaults(m=quad.defaults["m"]).bind()  # another model


def test_a_copy_is_the_binding_itself(quad):
    bound = quad.bind({"m": 1.2})
    assert copy.copy(bound) is bound and copy.deepcopy(bound) is bound
    assert quad.bind(copy.deepcopy({"p": bound})["p"]) is bound


BAD_OVERRIDES = [
    {"mass": 1.0},  # an unknown name
    {"m": "heavy"},
    {"m": None},
    {"m": True},
    {"m": 1 + 2j},
    {"m": [1.0]},
    {"m": sp.Symbol("q")},
    {"m": math.nan},
    {"m": math.inf},
    {"m": 0.0},  # a positive parameter
    {"m": -1.0},
    {"Iz": 0.05},  # the inertia's triangle inequality
    {"Ix": 0.0},
    {"D": -0.1},  # a nonnegative drag coefficient
]


@pytest.mark.parametrize("bad", BAD_OVERRIDES, ids=[repr(b) for b in BAD_OVERRIDES])
def test_bind_raises_exactly_what_param_values_raises(quad, bad):
    with pytest.raises(Exception) as by_bind:
        quad.bind(bad)
    with pytest.raises(Exception) as by_values:
        quad.param_values(bad)
    assert type(by_bind.value) is type(by_values.value)
    assert isinstance(by_bind.value, ParameterError)
    assert str(by_bind.value) == str(by_values.value)


def test_the_messages_are_the_old_ones(quad):
    with pytest.raises(ParameterError, match="no parameter 'mass'; parameters are m, g"):
        quad.bind({"mass": 1.0})
    with pytest.raises(
        ParameterError, match=r"parameter 'm' must be a real number, not 'x' \(str\)"
    ):
        quad.bind({"m": "x"})
    with pytest.raises(ParameterError, match="parameter 'm' must be finite, got nan"):
        quad.bind({"m": math.nan})
    with pytest.raises(ParameterError, match=r"parameter 'm' \(.*\) must be positive, got -1.0"):
        quad.bind({"m": -1.0})
    with pytest.raises(ParameterError, match="triangle inequality"):
        quad.bind({"Iz": 0.05})


# ---------------------------------------------------------------------------- one check per call


def test_simulate_checks_once_with_an_event_and_a_constant_input(mars, spy):
    run = lambda: simulate(mars, at="entry", u=[1.0], t_final=600.0, dt=0.5,  # noqa: E731
                           event="deploy", params={"beta": 140.0})  # fmt: skip
    assert checks(spy, run) == 1


@pytest.mark.parametrize("method", ["rk4", "backward-euler", "cvodes"])
def test_simulate_checks_once_with_every_kind_of_method(quad, spy, method):
    run = lambda: simulate(quad, at="hover", t_final=0.2, dt=0.1, method=method,  # noqa: E731
                           params={"m": 1.2})  # fmt: skip
    assert checks(spy, run) == 1


def test_simulate_with_an_expression_law_checks_once(quad, spy):
    law = {"T1": "m*g/4 + 0.01*sin(t)", "T2": "m*g/4", "T3": "m*g/4", "T4": "m*g/4"}
    run = lambda: simulate(quad, at="hover", u=law, t_final=0.2, dt=0.1)  # noqa: E731
    assert checks(spy, run) == 1


def test_a_bound_set_handed_in_is_not_checked_again(quad, mars, di, spy):
    bound, bound_mars, bound_di = quad.bind({"m": 1.2}), mars.bind(), di.bind({"m": 2.0})
    calls = [
        lambda: simulate(quad, at="hover", t_final=0.2, dt=0.1, params=bound),
        lambda: simulate(mars, at="entry", t_final=600.0, dt=0.5, event="deploy",
                         params=bound_mars),
        lambda: linearize(quad, "hover", params=bound),
        lambda: trim(quad, "hover", params=bound),
        lambda: numpy_rhs(quad, bound),
        lambda: symdyn.casadi_rhs(quad, values=bound),
        lambda: symdyn.compare(di, {"v": 1.0}, {"u": "sin(t)"}, t_final=0.2, dt=0.1,
                               methods=["rk4"], params=bound_di),
    ]  # fmt: skip
    for call in calls:
        assert checks(spy, call) == 0


def test_linearize_and_discretize_check_once(quad, spy):
    assert checks(spy, lambda: linearize(quad, "hover", params={"m": 1.2})) == 1
    lin = linearize(quad, "hover", params={"m": 1.2})
    # the discretisations take no parameter values: a Linearization holds checked numbers
    assert checks(spy, lambda: discretize_linearization(lin, 0.1)) == 0
    assert checks(spy, lambda: discretize(lin.A, lin.B, 0.1, "foh")) == 0
    assert checks(spy, lambda: linearize_symbolic(quad, "hover")) == 0


def test_the_numeric_backends_check_once(quad, spy):
    assert checks(spy, lambda: numpy_rhs(quad, {"m": 1.2})) == 1
    assert checks(spy, lambda: symdyn.parametric_rhs(quad)) == 0  # p is a runtime argument
    assert checks(spy, lambda: symdyn.casadi_rhs(quad, values={"m": 1.2})) == 1
    assert checks(spy, lambda: symdyn.casadi_jacobians(quad, values={"m": 1.2})) == 1
    assert checks(spy, lambda: symdyn.to_nlsys(quad, params={"m": 1.2})) == 1


def test_trim_and_compare_check_once(quad, di, spy):
    assert checks(spy, lambda: trim(quad, "hover", params={"m": 1.2})) == 1
    # two steps, two methods, the reference and the closed form: still one check
    run = lambda: symdyn.compare(di, {"v": 1.0}, {"u": "sin(t)"}, t_final=0.2,  # noqa: E731
                                 dt=[0.1, 0.05], methods=["euler", "rk4"],
                                 params={"m": 2.0})  # fmt: skip
    assert checks(spy, run) == 1


def test_the_linearisation_accuracy_checks_once(spy):
    from symdyn.linear.accuracy import linearization_accuracy

    bicycle = load_model("bicycle")
    run = lambda: linearization_accuracy(bicycle, "straight", directions=["theta"])  # noqa: E731
    assert checks(spy, run) == 1


def test_the_pipeline_checks_once(di, spy, tmp_path):
    # every target, and the C compile where a compiler exists (it loads the library back)
    reports = []
    run = lambda: reports.append(run_pipeline(di, out_dir=tmp_path, params={"m": 2.0}))  # noqa: E731
    assert checks(spy, run) == 1
    assert reports[0].linearization.params == {"m": 2.0}
    if has_compiler():
        assert reports[0].c.status == "compiled"


def test_generate_checks_once_per_target(di, spy, tmp_path):
    from symdyn.codegen import generate

    for target in ("python", "c", "batch-c"):
        run = lambda: generate(di, target, tmp_path, params={"m": 2.0})  # noqa: B023, E731
        assert checks(spy, run) == 1


@pytest.mark.skipif(not has_compiler(), reason="no C compiler")
def test_the_compiled_models_check_once(di, spy, tmp_path):
    from symdyn.compiled.batch import BatchKernel
    from symdyn.compiled.casadi_c import CompiledModel

    assert checks(spy, lambda: BatchKernel.build(di, {"m": 2.0}, cache=tmp_path)) == 1
    built: list[CompiledModel] = []
    run = lambda: built.append(CompiledModel.build(di, tmp_path / "c", params={"m": 2.0}))  # noqa: E731
    assert checks(spy, run) == 1
    bound = di.bind({"m": 4.0})
    spy.reset()
    assert built[0].f(0.0, [0.0, 1.0], [4.0], bound).tolist() == [1.0, 1.0]  # v, u/m
    assert spy.count == 0


@pytest.mark.parametrize(
    "backend", ["numpy", pytest.param("c", marks=pytest.mark.skipif(not has_compiler(),
                                                                    reason="no C compiler"))],
)  # fmt: skip
def test_a_campaign_checks_once_not_once_per_sample(mars, spy, tmp_path, backend):
    from symdyn.montecarlo import load_spec, run_campaign

    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC, encoding="utf-8")
    spec = load_spec(spec_file)
    run = lambda: run_campaign(mars, spec, 12, tmp_path / "campaign", chunk=4,  # noqa: E731
                               backend=backend, progress=False)  # fmt: skip
    assert checks(spy, run) == 1


# ---------------------------------------------------------------------------- the CLI


@pytest.fixture
def prebuilt(monkeypatch: pytest.MonkeyPatch, quad: Model, mars: Model, di: Model) -> None:
    """The CLI gets built models: building one checks its defaults, which is not the call's."""
    models = {"quadrotor": quad, "mars_entry": mars, "double_integrator": di}

    def load(name: str | Path, **options: Any) -> Model:
        assert not options
        return models[str(name)]

    monkeypatch.setattr(symdyn.cli._common, "load_model", load)
    monkeypatch.setattr(symdyn.pipeline, "load_model", load)


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "quadrotor", "--at", "hover", "--t-final", "0.2", "--dt", "0.1",
         "--param", "m=1.2", "--u", "T1=m*g/4"],
        ["compare", "double_integrator", "--t-final", "0.2", "--dt", "0.1", "--dt", "0.05",
         "--method", "rk4", "--param", "m=2", "--u", "u=m*sin(t)"],
        ["linearize", "quadrotor", "--at", "hover", "--param", "m=1.2"],
        ["discretize", "quadrotor", "--at", "hover", "--dt", "0.1", "--param", "m=1.2"],
        ["simulate", "mars_entry", "--at", "entry", "--t-final", "600", "--dt", "0.5",
         "--event", "deploy"],
    ],
    ids=lambda args: " ".join(args[:2]),
)  # fmt: skip
def test_the_commands_check_once(prebuilt, spy, args):
    spy.reset()
    result = CliRunner().invoke(symdyn.cli.main, args)
    assert result.exit_code == 0, result.output
    assert spy.count == 1


def test_the_pipeline_and_generate_commands_check_once(prebuilt, spy, tmp_path):
    for args in (
        ["pipeline", "double_integrator", "--out", str(tmp_path / "p"), "--param", "m=2"],
        ["generate", "double_integrator", "--target", "python", "--out", str(tmp_path / "g"),
         "--param", "m=2"],
        ["generate", "double_integrator", "--out", str(tmp_path / "g"), "--param", "m=2",
         "--check"],
    ):  # fmt: skip
        spy.reset()
        result = CliRunner().invoke(symdyn.cli.main, args)
        assert result.exit_code in (0, 1), result.output  # --check: 1 when stale
        assert spy.count == 1, args
