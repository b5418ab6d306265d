"""``symdyn trim`` through click's CliRunner.

Reference: :func:`symdyn.trim` called directly with the same values (its own numbers are checked
against closed forms in tests/linear/test_trim.py: hover thrust m g / 4, forward flight's
tan(theta) = -D V / (m g)); the command must print the same numbers, parsable JSON, and fail
with exit 2 and the library's message on bad input or an impossible trim.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from symdyn import load_model, trim
from symdyn.cli import main

FORWARD = [n for n in load_model("quadrotor").state_names if n not in ("x", "y", "z")]


def run(*args: str):
    return CliRunner().invoke(main, list(args))


def test_trim_json_is_the_library_result():
    result = run("trim", "quadrotor", "--format", "json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data == json.loads(json.dumps(trim(load_model("quadrotor")).to_dict()))
    assert data["u"] == {f"T{i}": 9.81 / 4 for i in range(1, 5)}
    assert data["method"] == "symbolic" and data["expressions"]["T1"] == "g*m/4"
    assert data["start_defaulted"] == ["T1", "T2", "T3", "T4"] and len(data["notes"]) == 1


def test_trim_with_a_free_state_rows_values_and_params():
    rows = [a for name in FORWARD for a in ("--row", name)]
    result = run("trim", "quadrotor", "--x0", "vx=5", "--free", "theta", *rows,
                 "--param", "m=2", "--u", "T1=1", "--format", "json")  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    direct = trim(load_model("quadrotor"), x={"vx": 5.0}, u={"T1": 1.0}, free_states=["theta"],
                  rows=FORWARD, params={"m": 2.0})  # fmt: skip
    assert data["x"] == dict(direct.x) and data["u"] == dict(direct.u)
    assert data["params"]["m"] == 2.0 and data["unknowns"] == ["theta", "T1", "T2", "T3", "T4"]
    assert data["start"] == {"theta": 0.0, "T1": 1.0, "T2": 0.0, "T3": 0.0, "T4": 0.0}
    assert data["start_defaulted"] == ["theta", "T2", "T3", "T4"]


def test_trim_at_a_named_point_prints_a_table():
    result = run("trim", "quadrotor", "--at", "hover")
    assert result.exit_code == 0, result.output
    direct = trim(load_model("quadrotor"), "hover")
    assert result.stdout.rstrip("\n") == direct.to_text()
    assert "note:" not in result.stdout  # every start came from the point
    assert "  T1     2.4525  N      2.4525" in result.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--free", "thetaa"), "no state 'thetaa'; its states are x, y"),
        (("--row", "w"), "rows ['w'] are not states of 'quadrotor'"),
        (("--x0", "vx=5", "--free", "theta"), "d(x)/dt = 5 does not depend on the unknowns"),
        (("--at", "cruise"), "cruise"),
        (("--u", "T9=1"), "T9"),
    ],
)
def test_bad_trims_are_usage_errors_with_the_library_message(args, message):
    result = run("trim", "quadrotor", *args)
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.stderr.split())
    assert "Traceback" not in result.output


def test_an_impossible_trim_says_why():
    """Uniformly tilted rotors: a net -x force that no thrusts cancel (test_trim.py)."""
    result = run("trim", "quadrotor", "-o", "tilt=[0, 0.1]")
    assert result.exit_code == 2, result.output
    assert "no trim of 'quadrotor' exists" in result.stderr


def test_trim_is_listed_and_has_help():
    listing = run("--help")
    assert listing.exit_code == 0 and "trim" in listing.stdout
    help_ = run("trim", "--help")
    assert help_.exit_code == 0 and "--free NAME" in help_.stdout and "--row NAME" in help_.stdout
