"""The ``symdyn`` command line: ``models``, ``show`` and ``--version``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp
from click.testing import CliRunner, Result

import symdyn
from symdyn import load_model
from symdyn.cli import main

BUILTIN = ["bicycle", "double_integrator", "mars_entry", "point_mass_spacecraft", "quadrotor",
           "reaction_wheel_spacecraft"]  # fmt: skip

MODEL_FILE = '''\
"""Torsion spring with inertia I and stiffness E (names that sympy reads as constants)."""

import sympy as sp

from symdyn import Input, Model, Parameter, State


def build(stiffness=3.0):
    angle, rate, torque, I, E = sp.symbols("angle rate torque I E")
    return Model(
        "torsion", [State("angle", "rad"), State("rate", "rad/s")], [Input("torque", "N m")],
        [Parameter("I", 2.0, "kg m^2", positive=True), Parameter("E", stiffness, "N m/rad")],
        [rate, (torque - E * angle) / I],
    )
'''


def run(*args: str) -> Result:
    return CliRunner().invoke(main, list(args))


def show_json(*args: str) -> dict:
    result = run("show", *args, "--format", "json")
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


def test_version() -> None:
    result = run("--version")
    assert result.exit_code == 0
    assert symdyn.__version__ in result.output


def test_models_json_lists_the_builtin_models() -> None:
    result = run("models", "--format", "json")
    assert result.exit_code == 0
    rows = json.loads(result.output)
    assert [row["name"] for row in rows] == BUILTIN
    assert all(row["description"].strip() for row in rows)


def test_models_table_aligns_names_and_descriptions() -> None:
    lines = run("models").output.splitlines()
    assert [line.split()[0] for line in lines] == BUILTIN
    column = max(len(name) for name in BUILTIN) + 2
    assert all(line[column - 2 : column] == "  " and line[column] != " " for line in lines)


def test_show_quadrotor_json() -> None:
    data = show_json("quadrotor")
    assert list(data)[:6] == ["name", "states", "inputs", "params", "operating_points", "f"]
    assert data["states"] == ["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi",
                              "p", "q", "r"]  # fmt: skip
    assert data["params"] == {"m": 1.0, "g": 9.81, "l": 0.2, "k": 0.02, "Ix": 0.01,
                              "Iy": 0.01, "Iz": 0.02, "D": 0.1}  # fmt: skip
    assert data["operating_points"]["hover"]["u"] == pytest.approx(
        {name: 9.81 / 4 for name in ("T1", "T2", "T3", "T4")}
    )


@pytest.mark.parametrize("name", BUILTIN)
def test_show_json_f_reads_back_to_the_model_equations(name: str) -> None:
    model = load_model(name)
    texts = show_json(name)["f"]
    assert len(texts) == model.n_states
    for text, expr in zip(texts, model.f):
        if not set(model.namespace) & set(vars(sp)):  # gamma, beta, ... need the namespace
            assert sp.simplify(sp.sympify(text) - expr) == 0
        assert sp.simplify(sp.sympify(text, locals=dict(model.namespace)) - expr) == 0


def test_show_bicycle_text_has_the_heading_equation() -> None:
    result = run("show", "bicycle")
    assert result.exit_code == 0
    assert "d(theta)/dt = v*tan(delta)/L" in result.output


def test_show_latex() -> None:
    result = run("show", "quadrotor", "--format", "latex")
    assert result.exit_code == 0
    assert r"\begin{align*}" in result.output and r"\dot{\theta} &= " in result.output


def test_unknown_model_exits_2_and_names_the_valid_models() -> None:
    result = run("show", "submarine")
    assert result.exit_code == 2
    assert "submarine" in result.output
    assert all(name in result.output for name in BUILTIN)


def test_missing_model_file_exits_2_saying_no_such_file() -> None:
    result = run("show", "path/to/file.py")
    assert result.exit_code == 2
    assert "no such model file: path/to/file.py" in result.output
    assert "unknown model" not in result.output


def test_help_first_line_says_what_the_tool_does() -> None:
    """The group's first help line lists the stages, not only models and show."""
    result = run("--help")
    assert result.exit_code == 0
    lines = result.output.splitlines()
    first = next(line for line in lines[1:] if line.strip())  # after "Usage: ..."
    for word in ("linearis", "discretis", "simulate", "generate", "Monte-Carlo"):
        assert word in first, (word, first)


def test_option_layout_x_moves_the_rotor_arms() -> None:
    plus, cross = show_json("quadrotor"), show_json("quadrotor", "-o", "layout=x")
    assert not any("sqrt(2)" in f for f in plus["f"])
    assert any("sqrt(2)" in f for f in cross["f"])
    assert cross["operating_points"]["hover"]["u"]["T1"] == pytest.approx(9.81 / 4)


def test_option_values_are_read_as_json() -> None:
    data = show_json("quadrotor", "--option", "max_thrust=4.5", "-o", "layout=plus")
    assert data["input_bounds"]["T1"] == [0.0, 4.5]
    result = run("show", "quadrotor", "-o", "tilt=[0,0.1]", "-o", "max_thrust=null")
    assert result.exit_code == 0, result.output
    assert "tilt=[0, 0.1]" in result.output and "max_thrust=None" in result.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-o", "layout=hexa"], "hexa"),
        (["-o", "wings=2"], "wings"),
        (["-o", "layout"], "KEY=VALUE"),
        (["-o", "=x"], "KEY=VALUE"),
        (["-o", "layout=x", "-o", "layout=plus"], "twice"),
    ],
)
def test_bad_options_exit_2_with_a_message(args: list[str], message: str) -> None:
    result = run("show", "quadrotor", *args)
    assert result.exit_code == 2
    assert message in result.output


def test_show_a_model_file(tmp_path: Path) -> None:
    path = tmp_path / "torsion.py"
    path.write_text(MODEL_FILE, encoding="utf-8")
    data = show_json(str(path), "-o", "stiffness=5")
    assert data["name"] == "torsion"
    assert data["params"] == {"I": 2.0, "E": 5.0}
    assert data["description"].startswith("Torsion spring")
    inertia, stiffness, angle, torque = sp.symbols("I E angle torque")
    expected = (torque - stiffness * angle) / inertia
    local = {name: sp.Symbol(name) for name in ("angle", "rate", "torque", "I", "E", "t")}
    assert sp.sympify(data["f"][1], locals=local) == expected
    assert sp.sympify(data["f"][1]) != expected  # plain sympify reads I and E as constants
    missing = run("show", str(tmp_path / "absent.py"))
    assert missing.exit_code == 2 and "quadrotor" in missing.output


def _commands() -> list[list[str]]:
    commands = [[sys.executable, "-m", "symdyn"]]
    script = Path(sys.executable).with_name("symdyn")
    if script.is_file():
        commands.append([str(script)])
    return commands


@pytest.mark.parametrize("command", _commands(), ids=lambda c: "script" if len(c) == 1 else "-m")
def test_installed_command_runs(command: list[str], tmp_path: Path) -> None:
    # timeout: a guard against a hang, not a speed test (~3 s here)
    done = subprocess.run(
        [*command, "show", "quadrotor", "--format", "json"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["name"] == "quadrotor"
