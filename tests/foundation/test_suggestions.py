"""Close-match suggestions: the one helper (symdyn.suggest) and every "unknown X" error."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

import symdyn
from symdyn import load_model
from symdyn.cli import main
from symdyn.codegen.generate import get_target
from symdyn.errors import SymdynError
from symdyn.linear.discretize import discretize
from symdyn.linear.expm import expm_symbolic
from symdyn.linear.trim import trim
from symdyn.montecarlo.dispersion import Dispersion, check_keys
from symdyn.montecarlo.distributions import distribution_from
from symdyn.montecarlo.engines import select_engine
from symdyn.simulation.compare import compare
from symdyn.simulation.integrators import get_stepper
from symdyn.simulation.simulate import simulate
from symdyn.suggest import CUTOFF, MAX_SUGGESTIONS, close_matches, did_you_mean, unknown, with_hint

# ------------------------------------------------------------------------------ the helper


def test_a_close_match_is_suggested():
    assert close_matches("quadrotr", ["bicycle", "quadrotor", "mars_entry"]) == ["quadrotor"]
    assert did_you_mean("quadrotr", ["bicycle", "quadrotor"]) == "did you mean 'quadrotor'?"


def test_no_close_match_means_no_suggestion():
    assert close_matches("submarine", ["bicycle", "quadrotor"]) == []
    assert did_you_mean("submarine", ["bicycle", "quadrotor"]) == ""
    assert with_hint("unknown model 'submarine'", "submarine", ["quadrotor"]) == (
        "unknown model 'submarine'"
    )
    assert "did you mean" not in unknown("model", "submarine", ["bicycle", "quadrotor"])


def test_the_cutoff_is_difflibs_ratio():
    # 'mas' against 'mass': ratio 2 * 3 / 7 = 0.857 >= 0.6; against 'm': 2 * 1 / 4 = 0.5 < 0.6
    assert CUTOFF == 0.6
    assert close_matches("mas", ["mass"]) == ["mass"]
    assert close_matches("mas", ["m"]) == []


def test_several_matches_best_first_and_at_most_three():
    choices = ["rk1", "rk2", "rk3", "rk4", "euler"]
    found = close_matches("rk", choices)
    assert len(found) == MAX_SUGGESTIONS == 3 and set(found) <= {"rk1", "rk2", "rk3", "rk4"}
    assert close_matches("rk44", ["rk4", "rk2", "euler"])[0] == "rk4"
    assert re.fullmatch(r"did you mean '\w+', '\w+' or '\w+'\?", did_you_mean("rk", choices))
    assert did_you_mean("rk", ["rk2", "rk4"]) in (
        "did you mean 'rk2' or 'rk4'?",
        "did you mean 'rk4' or 'rk2'?",
    )


def test_case_is_ignored_and_a_case_only_difference_comes_first():
    assert close_matches("Quadrotor", ["quadrotor", "bicycle"]) == ["quadrotor"]
    assert close_matches("ZOH", ["foh", "zoh", "tustin"])[0] == "zoh"
    assert close_matches("IX", ["Ix", "Iy", "Iz"])[0] == "Ix"  # 'ix' matches 'iy' too


def test_with_hint_appends_one_suggestion_per_unknown_name():
    message = "no parameters 'mm', 'gg', 'zzz'"
    assert with_hint(message, ["mm", "gg", "zzz"], ["m", "g"]) == (
        f"{message}; did you mean 'm' for 'mm', 'g' for 'gg'?"
    )
    assert with_hint("no state 'phy'", ["phy"], ["phi", "theta"]) == (
        "no state 'phy'; did you mean 'phi'?"
    )
    assert with_hint("nothing unknown", [], ["a"]) == "nothing unknown"


def test_unknown_lists_few_choices_sorted():
    assert unknown("backend", "numpi", ["numpy", "c", "auto"]) == (
        "unknown backend 'numpi'; did you mean 'numpy'? valid are: auto, c, numpy"
    )
    assert unknown("backend", "x", []) == "unknown backend 'x'; there are none"
    many = [f"name{i:02d}" for i in range(20)]
    assert "valid are" not in unknown("name", "zzz", many)


# ------------------------------------------------------------------------------ call sites


def _quadrotor():
    return load_model("quadrotor")


def _mars():
    return load_model("mars_entry")


def _di():
    return load_model("double_integrator")


A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])

#: (what, call, the suggestion the error must name)
CALLS: list[tuple[str, Callable[[], object], str]] = [
    ("load_model", lambda: load_model("quadrotr"), "quadrotor"),
    ("load_model case", lambda: load_model("Quadrotor"), "quadrotor"),
    ("operating point", lambda: _quadrotor().operating_point("hovr"), "hover"),
    ("event", lambda: _mars().event("deplo"), "deploy"),
    ("Model.symbol", lambda: _quadrotor().symbol("thetta"), "theta"),
    ("as_vector", lambda: _di().vector({"x": 0.0, "vv": 1.0}, "x"), "v"),
    ("parameter", lambda: _quadrotor().bind({"Ixx": 1.0}), "Ix"),
    ("model option", lambda: load_model("quadrotor", max_trust=2.0), "max_thrust"),
    ("get_stepper", lambda: get_stepper("rk5"), "rk4"),
    (
        "simulate method",
        lambda: simulate(_di(), {"x": 0.0, "v": 0.0}, t_final=1.0, dt=0.1, method="cvode"),
        "cvodes",
    ),
    (
        "compare methods",
        lambda: compare(_di(), {"x": 0.0, "v": 0.0}, t_final=1.0, dt=0.1, methods=["rk4", "eulr"]),
        "euler",
    ),
    ("discretize", lambda: discretize(A, B, 0.1, method="tustn"), "tustin"),
    ("expm", lambda: expm_symbolic(sp.Matrix(A), sp.Symbol("t"), method="triangulr"), "triangular"),
    ("trim method", lambda: trim(_quadrotor(), "hover", method="numerc"), "numeric"),
    ("trim free state", lambda: trim(_quadrotor(), "hover", free_states=["phy"]), "phi"),
    ("get_target", lambda: get_target("pyton"), "python"),
    ("spec keys", lambda: check_keys({"sed": 1}, ("seed", "x0"), "dispersion"), "seed"),
    (
        "dispersion name",
        lambda: Dispersion.from_dict({"seed": 1, "params": {"betta": 1.0}}).validate(_mars()),
        "beta",
    ),
    ("dispersion section", lambda: Dispersion.from_dict({"seed": 1, "parms": {}}), "params"),
    ("dist", lambda: distribution_from({"dist": "normall"}, "x0.h"), "normal"),
    ("dist key", lambda: distribution_from({"dist": "normal", "meen": 1}, "x0.h"), "mean"),
    ("backend", lambda: select_engine(_di(), backend="nympy"), "numpy"),
]


@pytest.mark.parametrize(("what", "call", "meant"), CALLS, ids=[c[0] for c in CALLS])
def test_every_unknown_name_error_says_what_was_meant(what, call, meant):
    with pytest.raises(SymdynError, match=rf"did you mean [^;]*'{meant}'"):
        call()


CLI_CASES = [
    (["simulat"], "simulate"),  # click's own suggestion for commands
    (["simulate", "quadrotr", "--t-final", "1", "--dt", "0.1"], "quadrotor"),
    (["simulate", "quadrotor", "--t-final", "1", "--dt", "0.1", "--x0", "phy=0.1"], "phi"),
    (["simulate", "quadrotor", "--t-final", "1", "--dt", "0.1", "--u", "T11=1"], "T1"),
    (["simulate", "quadrotor", "--t-final", "1", "--dt", "0.1", "--param", "Ixx=1"], "Ix"),
    (["simulate", "quadrotor", "--t-final", "1", "--dt", "0.1", "--method", "rk45"], "rk4"),
    (["linearize", "quadrotor", "--at", "hovr"], "hover"),
    (["generate", "quadrotor", "--target", "pyton", "--out", "."], "python"),
]


@pytest.mark.parametrize(("args", "meant"), CLI_CASES, ids=[" ".join(a[:3]) for a, _ in CLI_CASES])
def test_the_cli_says_what_was_meant(args, meant, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert re.search(rf"[Dd]id you mean [^;]*'{meant}'", result.output), result.output


def test_close_matches_are_found_in_one_place():
    # one rule for every suggestion: difflib's matcher is called only by symdyn.suggest
    package = Path(symdyn.__file__).parent
    callers = [
        path.relative_to(package).as_posix()
        for path in package.rglob("*.py")
        if "get_close_matches" in path.read_text(encoding="utf-8")
    ]
    assert callers == ["suggest.py"]
