"""``symdyn generate`` and ``symdyn pipeline``: bad input, atomic writes, staleness, the report."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from symdyn import list_models, load_model
from symdyn.cli import main
from symdyn.codegen import TARGETS, get_target, render_files
from symdyn.pipeline import run_pipeline

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
BUILTIN = [info.name for info in list_models()]

UNDECLARED = '''\
"""A model whose f holds a symbol that is neither a state, an input nor a parameter."""

import sympy as sp

from symdyn import Input, Model, State


def build():
    x, u, k = sp.symbols("x u k")
    return Model("leaky", [State("x")], [Input("u")], [], [-k * x + u])
'''


SLIDER = '''\
"""A point mass on a line, pushed by u (and slowed by DRAG)."""

import sympy as sp

from symdyn import Input, Measurement, Model, OperatingPoint, Parameter, State


def build():
    x, v, u, m, c = sp.symbols("x v u m c")
    return Model(
        "slider", [State("x"), State("v")], [Input("u")],
        [Parameter("m", 1.0, positive=True), Parameter("c", 0.5)], [v, (u - DRAG) / m],
        operating_points=(OperatingPoint("rest", {"x": 0, "v": 0}, {"u": 0}),),
        measurements=(Measurement("x_fix", x, 0.01, "m"),),
    )
'''


def run(*args: str) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def require(target: str) -> None:
    """Skip when a target's module is not written yet (the c and batch-c targets arrive apart)."""
    try:
        get_target(target)
    except (ImportError, AttributeError) as exc:
        pytest.skip(f"target {target!r} is not available yet: {exc}")


def leftovers(folder: Path) -> list[str]:
    """Temporary files of an atomic write (``.<name>.<random>``)."""
    return sorted(p.name for p in folder.rglob(".*"))


# ----------------------------------------------------------------------------- bad input


def test_unknown_target_is_a_usage_error(tmp_path: Path) -> None:
    result = run("generate", "quadrotor", "--target", "fortran", "--out", tmp_path)
    assert result.exit_code == 2
    assert "'fortran' is not one of" in result.output


def test_unknown_model_is_a_usage_error(tmp_path: Path) -> None:
    result = run("generate", "submarine", "--target", "python", "--out", tmp_path)
    assert result.exit_code == 2
    assert "unknown model 'submarine'" in result.output and "quadrotor" in result.output


def test_model_or_all_is_required(tmp_path: Path) -> None:
    assert "give a MODEL" in run("generate", "--target", "python", "--out", tmp_path).output
    both = run("generate", "quadrotor", "--all", "--target", "python", "--out", tmp_path)
    assert both.exit_code == 2 and "not both" in both.output


def test_missing_output_folder_is_created(tmp_path: Path) -> None:
    # --out's one rule: a path that is created when missing
    missing = tmp_path / "nope" / "deeper"
    result = run("generate", "double_integrator", "--target", "python", "--out", missing)
    assert result.exit_code == 0, result.output
    assert (missing / "double_integrator.py").is_file()
    # --check only reads: a missing folder is an error there, and is not created
    checked = run("generate", "double_integrator", "--out", tmp_path / "absent", "--check")
    assert checked.exit_code == 2
    assert "does not exist; create it first" in checked.output
    assert not (tmp_path / "absent").exists()
    assert "Missing option '--out'" in run("generate", "quadrotor", "--target", "python").output


def test_output_that_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("not a folder")
    result = run("generate", "--all", "--target", "python", "--out", tmp_path / "file")
    assert result.exit_code == 2
    assert "is not a folder" in result.output


def test_unwritable_output_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Tests may run as root, for whom a read-only folder is writable: os.access decides.
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: real(p, mode) and not (Path(p) == locked and mode & os.W_OK)
    )
    for args in (["quadrotor"], ["--all"]):
        result = run("generate", *args, "--target", "python", "--out", locked)
        assert result.exit_code == 2
        assert f"output folder {locked} is not writable" in result.output
    assert list(locked.iterdir()) == []
    # --check writes nothing, so it needs no write access
    assert (
        run("generate", "quadrotor", "--target", "python", "--out", locked, "--check").exit_code
        == 1
    )


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root may write anywhere")
def test_read_only_folder(tmp_path: Path) -> None:
    tmp_path.chmod(0o555)
    try:
        result = run("generate", "quadrotor", "--target", "python", "--out", tmp_path)
    finally:
        tmp_path.chmod(0o755)
    assert result.exit_code == 2 and "not writable" in result.output


def test_undeclared_symbol_is_a_usage_error(tmp_path: Path) -> None:
    model_file = tmp_path / "leaky.py"
    model_file.write_text(UNDECLARED)
    result = run("generate", model_file, "--target", "python", "--out", tmp_path)
    assert result.exit_code == 2
    assert "symbols that are not declared: k" in result.output


def test_a_target_that_cannot_generate_is_a_usage_error(tmp_path: Path) -> None:
    model_file = tmp_path / "bessel.py"
    model_file.write_text(UNDECLARED.replace("-k * x", "sp.besselj(0, x)").replace("k =", "_ ="))
    result = run("generate", model_file, "--target", "python", "--out", tmp_path)
    assert result.exit_code == 2
    assert "the python target cannot print besselj: NumPy has no such function" in result.output


def test_bad_parameters_and_options_are_usage_errors(tmp_path: Path) -> None:
    args = ["generate", "quadrotor", "--target", "python", "--out", tmp_path]
    assert "must be positive" in run(*args, "--param", "m=-1").output
    assert "no parameter 'mass'" in run(*args, "--param", "mass=1").output
    assert "layout must be" in run(*args, "-o", "layout=y").output
    assert "not to --all" in run("generate", "--all", *args[2:], "--param", "m=2").output


# ----------------------------------------------------------------------------- writing


def test_existing_files_need_force(tmp_path: Path) -> None:
    args = ["generate", "double_integrator", "--target", "python", "--out", tmp_path]
    first = run(*args)
    assert first.exit_code == 0, first.output
    path = tmp_path / "double_integrator.py"
    assert first.output.strip() == str(path)
    edited = path.read_text() + "# edited by hand\n"
    path.write_text(edited)
    refused = run(*args)
    assert refused.exit_code == 2
    assert "already exist" in refused.output and "--force" in refused.output
    assert path.read_text() == edited
    forced = run(*args, "--force")  # a file symdyn generated: replaced on request
    assert forced.exit_code == 0, forced.output
    assert path.read_text().startswith("# generated by symdyn from models/double_integrator.py")
    assert "edited by hand" not in path.read_text()
    assert leftovers(tmp_path) == []


def test_the_model_s_own_source_is_never_overwritten(tmp_path: Path) -> None:
    # symdyn generate lander.py --target python --out . --force replaced the user's lander.py
    source = (ROOT / "models" / "double_integrator.py").read_bytes()
    lander = tmp_path / "lander.py"
    lander.write_bytes(source.replace(b'"double_integrator"', b'"lander"'))
    before = lander.read_bytes()
    for force in ([], ["--force"]):
        result = run("generate", lander, "--target", "python", "--out", tmp_path, *force)
        assert result.exit_code == 2, result.output
        assert str(lander) in result.output
        assert "is the model's source" in result.output and "another --out" in result.output
        assert "--force" not in result.output  # forcing would not help
    assert lander.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lander.py"]


def test_a_file_symdyn_did_not_write_is_never_replaced(tmp_path: Path) -> None:
    require("c")
    mine = tmp_path / "double_integrator.c"  # a hand-written file with a generated file's name
    mine.write_text("/* my controller */\nint main(void) { return 0; }\n")
    for force in ([], ["--force"]):
        result = run("generate", "double_integrator", "--target", "c", "--out", tmp_path, *force)
        assert result.exit_code == 2, result.output
        assert str(mine) in result.output
        assert "not generated by symdyn" in result.output and "another --out" in result.output
    assert mine.read_text() == "/* my controller */\nint main(void) { return 0; }\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["double_integrator.c"]  # nothing else
    assert leftovers(tmp_path) == []


def test_a_failed_write_leaves_nothing_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "double_integrator.py"
    old = "# generated by symdyn from models/double_integrator.py; do not edit\nold\n"
    path.write_text(old)

    def full_disk(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    result = run("generate", "double_integrator", "--target", "python", "--out", tmp_path,
                 "--force")  # fmt: skip
    assert result.exit_code == 1  # the disk, not the user (symdyn's error boundary)
    assert f"error: cannot write {path}: No space left on device" in result.stderr
    assert "disk is full" in result.stderr and "Traceback" not in result.output
    assert path.read_text() == old
    assert leftovers(tmp_path) == []


def test_check_exit_codes(tmp_path: Path) -> None:
    args = ["generate", "bicycle", "--target", "python", "--out", tmp_path]
    missing = run(*args, "--check")
    assert missing.exit_code == 1
    assert "--- /dev/null" in missing.output and "stale: regenerate with" in missing.output
    assert list(tmp_path.iterdir()) == []  # --check writes nothing
    assert run(*args).exit_code == 0
    fresh = run(*args, "--check")
    assert (fresh.exit_code, fresh.output) == (0, "fresh\n")
    other = run(*args, "--check", "--param", "v=2.5")
    assert other.exit_code == 1 and "+DEFAULT_P = numpy.array([2.5, 1.0]" in other.output
    path = tmp_path / "bicycle.py"
    path.write_text(path.read_text().replace("numpy.cos(theta)", "numpy.cos(2*theta)"))
    stale = run(*args, "--check")
    assert stale.exit_code == 1
    assert "-    dx[..., 0] = v*numpy.cos(2*theta)" in stale.output
    assert "+    dx[..., 0] = v*numpy.cos(theta)" in stale.output


def test_all_writes_one_folder_per_model(tmp_path: Path) -> None:
    result = run("generate", "--all", "--target", "python", "--out", tmp_path)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == BUILTIN
    for name in BUILTIN:
        assert (tmp_path / name / f"{name}.py").is_file()
    assert run("generate", "--all", "--target", "python", "--out", tmp_path).exit_code == 2
    assert (
        run("generate", "--all", "--target", "python", "--out", tmp_path, "--check").exit_code == 0
    )
    shutil.rmtree(tmp_path / "bicycle")
    stale = run("generate", "--all", "--target", "python", "--out", tmp_path, "--check")
    assert stale.exit_code == 1 and "bicycle/bicycle.py (new)" in stale.output
    assert leftovers(tmp_path) == []


def test_generating_twice_gives_the_same_bytes(tmp_path: Path) -> None:
    for folder in ("one", "two"):
        (tmp_path / folder).mkdir()
        assert (
            run("generate", "quadrotor", "--target", "python", "--out", tmp_path / folder).exit_code
            == 0
        )
    assert (tmp_path / "one/quadrotor.py").read_bytes() == (
        tmp_path / "two/quadrotor.py"
    ).read_bytes()


def test_a_changed_model_shows_as_stale(tmp_path: Path) -> None:
    source = (ROOT / "models" / "double_integrator.py").read_text()
    original, changed = tmp_path / "original", tmp_path / "changed"
    for folder, text in ((original, source), (changed, source.replace('"m", 1.0', '"m", 2.5'))):
        folder.mkdir()
        (folder / "double_integrator.py").write_text(text)
    assert source != (changed / "double_integrator.py").read_text()
    out = tmp_path / "out"
    out.mkdir()
    assert (
        run(
            "generate", original / "double_integrator.py", "--target", "python", "--out", out
        ).exit_code
        == 0
    )
    assert run("generate", original / "double_integrator.py", "--target", "python", "--out", out,
               "--check").exit_code == 0  # fmt: skip
    stale = run("generate", changed / "double_integrator.py", "--target", "python", "--out", out,
                "--check")  # fmt: skip
    assert stale.exit_code == 1
    assert "-DEFAULT_P = numpy.array([1.0], dtype=float)" in stale.output
    assert "+DEFAULT_P = numpy.array([2.5], dtype=float)" in stale.output
    assert "model hash" in stale.output


@pytest.mark.parametrize("target", list(TARGETS))
def test_generation_needs_no_c_compiler(
    target: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    require(target)
    monkeypatch.setenv("CC", "no-such-compiler")
    result = run("generate", "double_integrator", "--target", target, "--out", tmp_path)
    assert result.exit_code == 0, result.output


# ----------------------------------------------------------------------------- generated/


@pytest.mark.parametrize("target", list(TARGETS))
def test_committed_generated_code_is_fresh(target: str) -> None:
    require(target)
    result = run("generate", "--all", "--target", target, "--out", GENERATED, "--check")
    assert result.exit_code == 0, (
        f"generated/ is stale for {target}; run `symdyn generate --all --target {target} "
        f"--out generated --force`:\n{result.output}"
    )
    assert result.output == "fresh\n"


def test_committed_python_code_is_fresh_under_another_hash_seed() -> None:
    """Generation is deterministic: no set or dict order leaks into the code."""
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    command = [sys.executable, "-m", "symdyn", "generate", "--all", "--target", "python",
               "--out", str(GENERATED), "--check"]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout == "fresh\n"


# ----------------------------------------------------------------------------- pipeline


@pytest.fixture(scope="module")
def quadrotor_json(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("pipeline")
    result = CliRunner().invoke(
        main, ["pipeline", "quadrotor", "--out", str(out), "--format", "json"]
    )
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_pipeline_json(quadrotor_json: dict) -> None:
    data = quadrotor_json
    assert set(data) == {
        "model", "states", "inputs", "operating_point", "equilibrium", "f0", "eigenvalues",
        "max_real_eigenvalue", "dt", "method", "spectral_radius_Ad", "out_dir", "files",
        "targets", "c", "timings",
    }  # fmt: skip
    assert data["model"] == "quadrotor" and len(data["states"]) == 12
    assert (data["operating_point"], data["equilibrium"]) == ("hover", True)
    assert (data["dt"], data["method"]) == (0.01, "zoh")
    assert data["max_real_eigenvalue"] == 0.0  # positions and angles integrate
    assert data["spectral_radius_Ad"] == pytest.approx(1.0)
    assert len(data["eigenvalues"]["real"]) == 12
    assert set(data["targets"]) == set(TARGETS)
    assert data["targets"]["python"]["files"] == [str(Path(data["out_dir"]) / "quadrotor.py")]
    assert all(Path(p).is_file() for p in data["files"])
    assert {"derive", "linearize", "discretize", "generate python"} <= set(data["timings"])
    assert data["c"]["status"] in ("compiled", "skipped")


def test_pipeline_summary_in_a_fresh_folder() -> None:
    result = CliRunner().invoke(main, ["pipeline", "double_integrator", "--dt", "0.1"])
    assert result.exit_code == 0, result.output
    text = result.output
    assert "double_integrator: 2 states [x, v], 1 input [u]" in text
    assert "operating point rest: equilibrium" in text
    assert "Ad (zoh, dt = 0.1): spectral radius 1" in text
    folder = Path(text.split("code in ")[1].split(":\n")[0])
    assert (folder / "double_integrator.py").is_file()
    assert "timings: derive" in text
    shutil.rmtree(folder)


def test_pipeline_without_a_compiler_skips_c(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("CC", "no-such-compiler")
    report = run_pipeline("bicycle", out_dir=tmp_path)
    assert not report.is_equilibrium  # x' = v driving straight
    assert "not an equilibrium (f0 != 0 in d/dt of x)" in report.summary()
    assert report.c.status == "skipped"
    assert "C: skipped (" in report.summary()
    assert report.to_dict()["f0"] == [1.0, 0.0, 0.0]


def test_pipeline_bad_input(tmp_path: Path) -> None:
    assert "unknown model" in run("pipeline", "submarine").output
    assert run("pipeline", "quadrotor", "--dt", "0").exit_code == 2
    blocker = tmp_path.parent / f"{tmp_path.name}-a-file"
    blocker.write_text("")
    blocked = run("pipeline", "quadrotor", "--out", blocker / "out")
    assert blocked.exit_code == 2 and "cannot write to the output folder" in blocked.output
    blocker.unlink()
    at = run("pipeline", "quadrotor", "--at", "cruise", "--out", tmp_path)
    assert at.exit_code == 2 and "no operating point 'cruise'" in at.output
    assert list(tmp_path.iterdir()) == []


def test_symdyn_pipeline_quadrotor_end_to_end() -> None:
    """The README's main job, as a user types it."""
    command = [sys.executable, "-m", "symdyn", "pipeline", "quadrotor"]
    # a guard against a hang, not a speed test: ~10 s here (compiling C included); 600 s is
    # far beyond what a slow or loaded machine needs
    result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "quadrotor: 12 states" in result.stdout
    assert "operating point hover: equilibrium" in result.stdout
    folder = Path(result.stdout.split("code in ")[1].split(":\n")[0])
    assert (folder / "quadrotor.py").is_file()
    shutil.rmtree(folder)


# ------------------------------------------------------------- --check over every target


def test_check_without_target_checks_every_target(tmp_path: Path) -> None:
    """Reference: the files generate wrote a moment earlier (fresh, exit 0), then the same
    model file with a term added to f (stale in every target: exit 1, a diff per target, and
    the command that regenerates each); --target narrows the check."""
    model_file = tmp_path / "model" / "slider.py"
    model_file.parent.mkdir()
    model_file.write_text(SLIDER.replace("DRAG", "0"))
    out = tmp_path / "out"
    out.mkdir()
    for target in TARGETS:
        require(target)
        assert run("generate", model_file, "--target", target, "--out", out).exit_code == 0
    fresh = run("generate", model_file, "--out", out, "--check")
    assert fresh.exit_code == 0 and fresh.output == "fresh\n", fresh.output

    model_file.write_text(SLIDER.replace("DRAG", "c * v"))  # a term added to f
    stale = run("generate", model_file, "--out", out, "--check")
    assert stale.exit_code == 1
    diffed = {Path(line.split()[1]).name for line in stale.output.splitlines()
              if line.startswith("--- ")}  # fmt: skip
    for target in TARGETS:
        own = {f.name for f in render_files(load_model(model_file), target)}
        assert own & diffed, f"no diff for target {target}"
        assert f"--target {target} --out {out} --force" in stale.output
    narrowed = run("generate", model_file, "--target", "python", "--out", out, "--check")
    assert narrowed.exit_code == 1 and "--target c " not in narrowed.output


def test_a_model_without_measurements_has_no_filter_to_generate(tmp_path: Path) -> None:
    """--target ekf-c is a usage error that says why; --check of every target passes over it
    (the other targets are checked as before)."""
    model_file, out = tmp_path / "model" / "slider.py", tmp_path / "out"
    model_file.parent.mkdir()
    model_file.write_text(SLIDER.replace("DRAG", "0").replace(
        '        measurements=(Measurement("x_fix", x, 0.01, "m"),),\n', ""))  # fmt: skip
    refused = run("generate", model_file, "--target", "ekf-c", "--out", out)
    assert refused.exit_code == 2 and "declares no measurements" in refused.output
    assert not list(out.glob("*_ekf.*"))
    require("c")
    for target in (t for t in TARGETS if t != "ekf-c"):
        assert run("generate", model_file, "--target", target, "--out", out).exit_code == 0
    fresh = run("generate", model_file, "--out", out, "--check")
    assert fresh.exit_code == 0 and fresh.output == "fresh\n", fresh.output


def test_writing_still_needs_a_target(tmp_path: Path) -> None:
    result = run("generate", "double_integrator", "--out", tmp_path)
    assert result.exit_code == 2 and "give --target" in result.output and "--check" in result.output


def test_a_bad_model_leaves_no_output_folder_behind(tmp_path: Path) -> None:
    """--out is created when missing, but only once the models loaded: nothing is left."""
    for command in (["generate", "submarine", "--target", "python"], ["pipeline", "submarine"]):
        out = tmp_path / command[0]
        result = run(*command, "--out", out)
        assert result.exit_code == 2 and "unknown model 'submarine'" in result.output
        assert not out.exists(), command
