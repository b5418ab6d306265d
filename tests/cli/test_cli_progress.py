"""Progress bars where the work takes long: generate, compare, the compiler (issue 15, item 4).

Each command's bar goes to stderr and only there (stdout keeps its output, unchanged); it is
shown with ``--progress``, never with ``--no-progress``, and by default only where somebody
watches (:func:`symdyn.progress.is_interactive`: under CliRunner nobody does). The compiler's
one-step bar shows only when it compiles, not on a cache hit.

References: tqdm's text format (``"1/1"``, ``"100%"``); the output of the same command
without the bar.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest
from click.testing import CliRunner

import symdyn.compiled.library_cache as library_cache
import symdyn.progress
import symdyn.simulation.compare
from symdyn.cli import main
from symdyn.compiled.library_cache import cached_library


@pytest.fixture(autouse=True)
def not_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)


def generate(out: Path, *flags: str) -> object:
    result = CliRunner().invoke(main, ["generate", "double_integrator", "--target", "python",
                                       "--out", str(out), "--force", *flags])  # fmt: skip
    assert result.exit_code == 0, result.output
    return result


def test_generate_progress_prints_a_bar_on_stderr_only(tmp_path):
    shown = generate(tmp_path / "a", "--progress")
    assert "generate python" in shown.stderr and "1/1" in shown.stderr
    assert "double_integrator" in shown.stderr  # the model being generated
    quiet = generate(tmp_path / "b", "--no-progress")
    assert quiet.stderr == ""
    assert shown.stdout.replace(str(tmp_path / "a"), "") == quiet.stdout.replace(
        str(tmp_path / "b"), ""
    )  # the paths written, nothing of the bar
    assert generate(tmp_path / "c").stderr == ""  # default: nobody watches CliRunner


def test_generate_check_counts_models_times_targets(tmp_path):
    out = tmp_path / "gen"
    generate(out, "--no-progress")
    result = CliRunner().invoke(main, ["generate", "double_integrator", "--target", "python",
                                       "--out", str(out), "--check", "--progress"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert result.stdout == "fresh\n" and "check" in result.stderr and "1/1" in result.stderr


COMPARE = ["compare", "double_integrator", "--x0", "v=1", "--u", "u=1", "--t-final", "1",
           "--dt", "0.1", "--method", "euler", "--method", "rk4", "--format", "json"]  # fmt: skip


def test_compare_progress_counts_the_runs(monkeypatch):
    monkeypatch.setattr(symdyn.simulation.compare, "PROGRESS_DELAY", 0.0)  # no wait
    shown = CliRunner().invoke(main, [*COMPARE, "--progress"])
    assert shown.exit_code == 0, shown.output
    # the bar over the 2 runs (removed when done: a quick run leaves its first frame only)
    assert "double_integrator compare" in shown.stderr and "0/2 [" in shown.stderr
    quiet = CliRunner().invoke(main, [*COMPARE, "--no-progress"])
    assert quiet.exit_code == 0 and quiet.stderr == ""
    rows = [[r["method"], r["dt"]] for r in json.loads(shown.stdout)["rows"]]
    assert rows == [[r["method"], r["dt"]] for r in json.loads(quiet.stdout)["rows"]]
    assert rows == [["euler", 0.1], ["rk4", 0.1], ["analytic", 0.1]]


def test_a_quick_compare_shows_no_bar_before_its_delay(capsys):
    from symdyn import load_model
    from symdyn.simulation.compare import compare

    compare(load_model("double_integrator"), {"v": 1.0}, {"u": "1"}, t_final=0.2, dt=0.1,
            methods=["euler"], progress=True)  # fmt: skip
    assert capsys.readouterr().err == ""  # done long before PROGRESS_DELAY (1 s)


def test_the_compiler_notice_shows_only_when_it_compiles(tmp_path, monkeypatch, capsys):
    compiled: list[Path] = []

    def fake_compile(sources, library, **kw):  # the compiler's work, without a compiler
        compiled.append(library)
        Path(library).write_bytes(b"library")

    monkeypatch.setattr(library_cache, "compile_shared", fake_compile)
    monkeypatch.setattr(library_cache, "find_compiler", lambda: "cc")
    monkeypatch.setattr(symdyn.progress, "is_interactive", lambda file=None: True)
    source = SimpleNamespace(name="tiny.c", text="int tiny(void) { return 1; }\n")
    first = cached_library(tmp_path, [source], "tiny.c", ["-O0"], fast=False)
    assert len(compiled) == 1 and first.is_file()
    assert "compiling tiny.c" in capsys.readouterr().err
    again = cached_library(tmp_path, [source], "tiny.c", ["-O0"], fast=False)
    assert again == first and len(compiled) == 1  # a cache hit: no compiler, no notice
    assert capsys.readouterr().err == ""


def test_the_compiler_is_silent_when_nobody_watches(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(library_cache, "compile_shared",
                        lambda sources, library, **kw: Path(library).write_bytes(b"x"))  # fmt: skip
    source = SimpleNamespace(name="tiny.c", text="int tiny(void) { return 1; }\n")
    library_cache.compile_library(tmp_path, [source], "tiny.c", ["-O0"], fast=False)
    assert capsys.readouterr().err == ""
