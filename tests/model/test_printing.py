"""Printing: the JSON-ready dict, the plain-text report and the LaTeX block of a Model."""

from __future__ import annotations

import json

import pytest
import sympy as sp

from symdyn import Input, Model, Parameter, State, list_models, load_model
from symdyn.model.printing import model_to_dict, model_to_latex, model_to_text

BUILTIN = [info.name for info in list_models()]
REQUIRED_KEYS = ["name", "states", "inputs", "params", "operating_points", "f"]


@pytest.fixture(scope="module")
def quadrotor() -> Model:
    return load_model("quadrotor")


def _collision_model() -> Model:
    """A spring-mass model whose parameters are called I and E, like sympy's I and E."""
    x, v, u, inertia, stiffness = sp.symbols("x v u I E")
    return Model(
        "spring", [State("x", "m"), State("v", "m/s")], [Input("u", "N", lower=-stiffness)],
        [Parameter("I", 2.0, "kg", positive=True), Parameter("E", 3.0, "N/m")],
        [v, (u - stiffness * x) / inertia],
    )  # fmt: skip


@pytest.mark.parametrize("name", BUILTIN)
def test_dict_is_json_and_f_reads_back_exactly(name: str) -> None:
    model = load_model(name)
    data = json.loads(json.dumps(model_to_dict(model), allow_nan=False))
    assert list(data)[: len(REQUIRED_KEYS)] == REQUIRED_KEYS
    assert data["states"] == list(model.state_names)
    assert data["params"] == model.defaults
    assert len(data["f"]) == model.n_states
    for text, expr in zip(data["f"], model.f):
        assert sp.sympify(text, locals=dict(model.namespace)) == expr
        if not set(model.namespace) & set(vars(sp)):  # gamma, beta, ... need the namespace
            assert sp.simplify(sp.sympify(text) - expr) == 0


def test_quadrotor_dict_values(quadrotor: Model) -> None:
    data = model_to_dict(quadrotor)
    assert data["inputs"] == ["T1", "T2", "T3", "T4"]
    hover = {f"T{i}": 9.81 / 4 for i in range(1, 5)}
    assert data["operating_points"]["hover"]["u"] == pytest.approx(hover)
    assert set(data["operating_points"]["hover"]["x"].values()) == {0.0}
    assert data["operating_point_expressions"]["hover"]["u"]["T1"] == "g*m/4"
    assert data["input_bounds"]["T1"] == [0.0, None]  # unbounded above becomes null
    assert data["units"]["Ix"] == "kg m^2" and data["units"]["theta"] == "rad"


def test_symbolic_bounds_are_evaluated_at_the_defaults() -> None:
    data = model_to_dict(load_model("bicycle"))
    half_pi = 1.5707963267948966
    assert data["input_bounds"]["delta"] == pytest.approx([-half_pi, half_pi])
    assert model_to_dict(load_model("double_integrator"))["input_bounds"]["u"] == [None, None]


def test_names_that_collide_with_sympy_builtins_survive() -> None:
    model = _collision_model()
    data = model_to_dict(model)
    assert data["params"] == {"I": 2.0, "E": 3.0}
    assert data["input_bounds"]["u"] == [-3.0, None]
    read = sp.sympify(data["f"][1], locals=dict(model.namespace))
    assert read == model.f[1]
    assert sp.sympify(data["f"][1]) != model.f[1]  # plain sympify would read I as sqrt(-1)


def test_text_has_aligned_tables_and_equations(quadrotor: Model) -> None:
    text = model_to_text(quadrotor)
    lines = text.splitlines()
    assert lines[0] == "quadrotor" and quadrotor.description in text
    assert "NED" in text  # the conventions
    states = lines[lines.index("States:") + 1 : lines.index("States:") + 15]
    assert [line.split()[0] for line in states[2:]] == list(quadrotor.state_names)
    unit_column = states[0].index("unit")
    assert all(line[unit_column - 2 : unit_column] == "  " for line in states)
    assert {line[unit_column:].split()[0] for line in states[2:]} >= {"m", "m/s", "rad"}
    assert "  g     9.81     m/s^2   gravitational acceleration" in lines
    assert "T1 = g*m/4" in text
    equations = lines[lines.index("Equations:") + 1 :]
    assert len(equations) == 12
    assert len({line.index(" = ") for line in equations}) == 1  # the '=' line up
    assert "  d(theta)/dt = q*cos(phi) - r*sin(phi)" in equations


def test_text_shows_symbolic_bounds_and_options() -> None:
    text = model_to_text(load_model("bicycle", input="curvature"))
    assert "options: input='curvature'" in text
    assert "(-oo, oo)" in text
    assert "[-pi/2, pi/2]" in model_to_text(load_model("bicycle"))
    assert "d(theta)/dt = kappa*v" in text


def test_latex_uses_declared_latex_names(quadrotor: Model) -> None:
    latex = model_to_latex(quadrotor)
    rows = latex.split("\\begin{align*}\n")[1].split("\n\\end{align*}")[0].split(" \\\\\n")
    assert len(rows) == quadrotor.n_states and all(" &= " in row for row in rows)
    assert rows[3].startswith(r"\dot{v_x} &= ") and r"D_b v_x" in rows[3]
    assert rows[7] == r"\dot{\theta} &= q \cos{\left(\phi \right)} - r \sin{\left(\phi \right)}"
    assert "I_x" in rows[9] and "Ix" not in latex.split("\n", 1)[1]


def test_latex_of_a_velocity_named_xdot_is_ddot() -> None:
    latex = model_to_latex(load_model("point_mass_spacecraft"))
    assert r"\ddot{z} &= \frac{- f_{z-} + f_{z+} - g m}{m}" in latex
    assert r"\dot{x} &= \dot{x}" in latex


def test_events_are_listed_in_text_and_json() -> None:
    model = load_model("mars_entry")
    text = model_to_text(model)
    assert "Events:\n  deploy: h - h_deploy falls through 0 (terminal)" in text
    (event,) = model_to_dict(model)["events"]
    assert event == {
        "name": "deploy",
        "expr": "h - h_deploy",
        "direction": -1,
        "terminal": True,
        "description": model.event("deploy").description,
    }
    assert model_to_dict(load_model("quadrotor"))["events"] == []
