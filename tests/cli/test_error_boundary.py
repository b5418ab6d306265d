"""The ``symdyn`` CLI's one error boundary: every failure of issue 13 through the command line.

Reference: issue 13 ("no crash escapes as a traceback") and :mod:`symdyn.cli._boundary`'s
table: a usage error exits 2, the system (disk, memory, damaged files) and bugs exit 1,
Ctrl-C exits 130; each is one message on stderr and no traceback, unless ``--debug``
(or ``SYMDYN_DEBUG=1``) asks for it. Outputs are checked before the work, and an existing
file is replaced only with ``--force``.

Failures the tests cannot cause for real (a full disk, a read-only file system, memory
running out, Ctrl-C, a bug) are injected by monkeypatching the function that would raise
them; the rest (model files, input laws, grids, paths) are real.
"""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import symdyn.cli.simulate_cmd as simulate_cmd
import symdyn.files
from symdyn.cli import main
from symdyn.cli._boundary import translate
from symdyn.errors import CampaignInterrupted, ModelError, TimeStepError
from symdyn.simulation import simulate as simulate_module
from symdyn.simulation.simulate import MAX_GRID_STEPS, time_grid

SCENARIO = ("double_integrator", "--x0", "v=1", "--t-final", "1", "--dt", "0.1")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def cli(*args: str, env: dict[str, str] | None = None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def assert_one_message(result, code: int, *fragments: str) -> str:
    """Exit ``code``, no exception escaped, one ``error:`` paragraph on stderr holding
    ``fragments``, and no traceback anywhere; returns stderr."""
    assert result.exit_code == code, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(
        result.exception
    )
    assert "Traceback" not in result.output
    errors = [line for line in result.stderr.splitlines() if line.lower().startswith("error:")]
    assert len(errors) == 1, result.stderr
    for fragment in fragments:
        assert fragment in errors[0], errors[0]
    return result.stderr


# ---------------------------------------------------------------------- model files


MODEL_FILES = {
    "syntax": ("def build(:\n    pass\n", "syntax error at line 1"),
    "import": ("import no_such_module_xyz\n\ndef build():\n    pass\n",
               "ModuleNotFoundError at line 1: No module named 'no_such_module_xyz'"),
    "build raises": ("def build():\n    raise RuntimeError('boom')\n",
                     "build() in {path} failed: RuntimeError at line 2: boom"),
    "build divides by zero": ("def build():\n    return 1 / 0\n", "ZeroDivisionError at line 2"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(MODEL_FILES))
def test_a_broken_model_file_is_a_usage_error_naming_the_file(tmp_path, case):
    source, message = MODEL_FILES[case]
    path = tmp_path / "broken.py"
    path.write_text(source, encoding="utf-8")
    for command in (["show", path], [*["simulate", path], "--t-final", "1", "--dt", "0.1"]):
        result = cli(*command)
        assert_one_message(result, 2, message.format(path=path), str(path))
    debug = cli("--debug", "show", path)
    assert isinstance(debug.exception, ModelError)  # CliRunner keeps what Python would print
    assert debug.exception.__cause__ is not None  # the user's own exception, chained


def test_a_missing_model_file_suggests_the_files_beside_it(tmp_path):
    (tmp_path / "quadrotor.py").write_text("def build():\n    pass\n", encoding="utf-8")
    (tmp_path / "mars_entry.py").write_text("def build():\n    pass\n", encoding="utf-8")
    result = cli("show", tmp_path / "quadrotr.py")
    stderr = assert_one_message(result, 2, f"no such model file: {tmp_path / 'quadrotr.py'}")
    assert f"did you mean '{tmp_path / 'quadrotor.py'}'?" in stderr
    assert "mars_entry.py'" not in stderr  # only the close name, not the shared folder


# ---------------------------------------------------------------------- input values


@pytest.mark.parametrize(
    ("law", "message"),
    [
        ("delta=log(-1)", "'log(-1)' is complex (I*pi)"),
        ("delta=asin(2)", "'asin(2)' is complex"),
        ("delta=0.1*t*log(-2)", "is complex"),
        ("delta=sqrt(-1 - y)", "input law is not finite at t = 0.0"),
    ],
)
def test_a_complex_or_nan_input_law_is_a_usage_error_naming_u(law, message):
    result = cli("simulate", "bicycle", "--t-final", "1", "--dt", "0.1", "--u", law)
    assert_one_message(result, 2, message)
    assert "'--u'" in result.stderr or "input law" in result.stderr


@pytest.mark.parametrize("option", ["--x0", "--param"])
def test_complex_numbers_are_refused_where_numbers_are_read(option):
    value = "x=1j" if option == "--x0" else "m=1+2j"
    result = cli("simulate", *SCENARIO, option, value)
    assert_one_message(result, 2, option, "VALUE must be a number")


def test_a_grid_of_1e15_steps_is_refused_before_allocating():
    result = cli("simulate", "bicycle", "--t-final", "1e12", "--dt", "1e-3")
    assert_one_message(result, 2, "1e+15 steps", "limit of 1e+09 steps", "raise dt")
    # t_final / dt overflowing to inf is refused the same way (round(inf) would raise)
    with pytest.raises(TimeStepError, match="inf steps"):
        time_grid(1e300, 1e-300)


def test_the_grid_cap_is_exact(monkeypatch):
    # the cap is a fixed number of steps (not the machine's memory): K = cap passes, cap + 1
    # is refused; a cap of 10 keeps the test's arrays small
    monkeypatch.setattr(simulate_module, "MAX_GRID_STEPS", 10)
    grid, steps = time_grid(1.0, 0.1)
    assert steps == 10 and grid.shape == (11,)
    with pytest.raises(TimeStepError, match="11 steps is more than symdyn's limit of 1e"):
        time_grid(1.1, 0.1)
    assert MAX_GRID_STEPS == 10**9  # the documented value


# ---------------------------------------------------------------------- outputs


def _no_run(*args, **kwargs):
    raise AssertionError("the run started although its output was refused")


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_an_existing_output_needs_force(tmp_path, option):
    path = tmp_path / ("traj.csv" if option == "--out" else "traj.png")
    path.write_bytes(b"the user's file\n")
    refused = cli("simulate", *SCENARIO, option, path)
    assert_one_message(refused, 2, f"{path} exists", "--force to overwrite")
    assert path.read_bytes() == b"the user's file\n"
    forced = cli("simulate", *SCENARIO, option, path, "--force")
    assert forced.exit_code == 0, forced.output
    head = path.read_bytes()[:8]
    assert head == PNG_SIGNATURE if option == "--plot" else head.startswith(b"t [s],")
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temporary left


@pytest.mark.parametrize("option", ["--plot", "--plot-error"])
def test_compare_refuses_an_existing_figure_before_running(tmp_path, monkeypatch, option):
    path = tmp_path / "figure.svg"
    path.write_text("<svg/>", encoding="utf-8")
    monkeypatch.setattr(simulate_cmd, "compare", _no_run)
    result = cli("compare", *SCENARIO, "--method", "rk4", option, path)
    assert_one_message(result, 2, f"{path} exists", "--force")
    assert path.read_text(encoding="utf-8") == "<svg/>"


def test_montecarlo_report_refuses_an_existing_figure_before_reading(tmp_path):
    path = tmp_path / "report.png"
    path.write_bytes(b"mine")
    result = cli("montecarlo", "report", tmp_path / "no_campaign_here", "--plot", path)
    assert_one_message(result, 2, f"{path} exists", "--force")  # not "no campaign"
    assert path.read_bytes() == b"mine"


def test_an_unwritable_folder_is_refused_before_the_run(tmp_path, monkeypatch):
    # Tests may run as root, for whom a read-only folder is writable: os.access decides.
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: real(p, mode) and not (Path(p) == locked and mode & os.W_OK)
    )
    monkeypatch.setattr(simulate_cmd, "simulate", _no_run)
    monkeypatch.setattr(simulate_cmd, "compare", _no_run)
    for command in (["simulate", *SCENARIO, "--out", locked / "t.csv"],
                    ["simulate", *SCENARIO, "--plot", locked / "t.png"],
                    ["compare", *SCENARIO, "--plot", locked / "t.png"],
                    ["compare", *SCENARIO, "--plot-error", locked / "e.png"]):  # fmt: skip
        assert_one_message(cli(*command), 2, f"output folder {locked} is not writable")
    assert list(locked.iterdir()) == []


@pytest.mark.parametrize(
    ("code", "advice"),
    [(errno.ENOSPC, "the disk is full"), (errno.EROFS, "read-only"), (errno.EDQUOT, "quota")],
)
def test_a_failed_write_is_one_message_exit_1(tmp_path, monkeypatch, code, advice):
    def fail(fd: int) -> None:
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(symdyn.files.os, "fsync", fail)  # the disk refuses the data
    path = tmp_path / "traj.csv"
    result = cli("simulate", *SCENARIO, "--out", path)
    assert_one_message(result, 1, f"cannot write {path}: {os.strerror(code)}", advice)
    assert list(tmp_path.iterdir()) == []  # atomic: no partial file, no temporary


# ---------------------------------------------------------------------- injected failures


def _raising(exc: BaseException):
    def run(*args, **kwargs):
        raise exc

    return run


def _damaged_npz(tmp_path: Path) -> Path:
    path = tmp_path / "chunk.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("x.npy", b"\x93NUMPY\x01\x00\x10\x00{bad header    }")  # npy magic, bad header
    return path


def test_memory_error_says_what_was_asked_and_how_to_reduce_it(monkeypatch):
    asked = "Unable to allocate 7.11 PiB for an array with shape (1000000000000001,)"
    monkeypatch.setattr(simulate_cmd, "simulate", _raising(MemoryError(asked)))
    result = cli("simulate", *SCENARIO)
    assert_one_message(result, 1, "out of memory (unable to allocate 7.11 PiB", "--t-final")


def test_a_damaged_data_file_is_one_message_exit_1(tmp_path, monkeypatch):
    path = _damaged_npz(tmp_path)

    def read_member(*args, **kwargs):  # numpy's reader meets a damaged header: its ValueError
        return np.load(path)["x"]

    def read_missing(*args, **kwargs):  # numpy's reader lacks a member: its KeyError
        return np.load(path)["y"]

    def read_not_zip(*args, **kwargs):
        return zipfile.ZipFile(tmp_path / "truncated.npz")

    (tmp_path / "truncated.npz").write_bytes(b"PK\x03\x04 truncated")
    for reader in (read_member, read_missing, read_not_zip):
        monkeypatch.setattr(simulate_cmd, "simulate", reader)
        result = cli("simulate", *SCENARIO)
        assert_one_message(result, 1, "a data file could not be read", "damaged")


@pytest.mark.parametrize(
    ("exc", "message"),
    [
        (KeyboardInterrupt(), "error: interrupted"),
        (CampaignInterrupted("interrupted after 2 of 5 chunks; resume with --resume", 2, 5),
         "error: interrupted after 2 of 5 chunks; resume with --resume"),
    ],
)  # fmt: skip
def test_ctrl_c_exits_130(monkeypatch, exc, message):
    monkeypatch.setattr(simulate_cmd, "simulate", _raising(exc))
    result = cli("simulate", *SCENARIO)
    assert_one_message(result, 130, message.removeprefix("error: "))
    assert "Aborted!" not in result.output


def test_a_bug_is_a_short_message_pointing_at_debug(monkeypatch):
    monkeypatch.setattr(simulate_cmd, "simulate", _raising(ZeroDivisionError("float division")))
    result = cli("simulate", *SCENARIO)
    assert_one_message(result, 1, "ZeroDivisionError: float division", "--debug", "report it")
    for debug in (cli("--debug", "simulate", *SCENARIO),
                  cli("simulate", *SCENARIO, env={"SYMDYN_DEBUG": "1"})):  # fmt: skip
        assert isinstance(debug.exception, ZeroDivisionError)  # re-raised as it is


def test_an_os_error_of_the_system_names_its_file(monkeypatch):
    missing = OSError(errno.ENOENT, "No such file or directory", "/opt/cc")
    monkeypatch.setattr(simulate_cmd, "simulate", _raising(missing))
    assert_one_message(cli("simulate", *SCENARIO), 1, "/opt/cc: No such file or directory")


def test_every_command_runs_inside_the_boundary():
    import click

    def commands(group: click.Group, prefix: str = ""):
        for name, command in group.commands.items():
            yield f"{prefix}{name}", command
            if isinstance(command, click.Group):
                yield from commands(command, f"{prefix}{name} ")

    found = dict(commands(main))
    assert {"simulate", "compare", "generate", "montecarlo run", "montecarlo report"} <= set(found)
    unguarded = [n for n, c in found.items() if not getattr(c.callback, "__symdyn_guarded__", 0)]
    assert unguarded == []


def test_translate_lets_through_what_click_handles():
    assert translate(SystemExit(3)) is None
    assert translate(OSError(errno.EPIPE, "Broken pipe")) is None  # click pacifies stdout
    assert translate(GeneratorExit()) is None


def test_warnings_are_printed_once_each(monkeypatch):
    import warnings

    def noisy(*args, **kwargs):
        for _ in range(3):
            warnings.warn("rotor 1 saturated", RuntimeWarning, stacklevel=1)
        raise KeyboardInterrupt

    monkeypatch.setattr(simulate_cmd, "simulate", noisy)
    result = cli("simulate", *SCENARIO)
    assert result.stderr.count("warning: rotor 1 saturated") == 1, result.stderr


# ---------------------------------------------------------------------- a real process


@pytest.mark.parametrize("debug", [[], ["--debug"]])
def test_a_real_process_shows_a_traceback_only_with_debug(debug):
    # CliRunner catches what escapes; a real interpreter prints it: the user's view
    args = [sys.executable, "-m", "symdyn", *debug, "simulate", "bicycle",
            "--t-final", "1e12", "--dt", "1e-3"]  # fmt: skip
    done = subprocess.run(args, capture_output=True, text=True, timeout=120, check=False)
    if debug:
        assert done.returncode == 1  # Python's exit code for an uncaught exception
        assert "Traceback (most recent call last)" in done.stderr
        assert "TimeStepError" in done.stderr
    else:
        assert done.returncode == 2
        assert "Traceback" not in done.stderr and "Error:" in done.stderr
    assert done.stdout == ""
