"""The README runs as written: every ```python and ```console block executes.

The blocks are read from README.md by a small fenced-block extractor (no plugin: the
console blocks need a runner of their own anyway) and each becomes one test, named after
the README line of its opening fence (``python-L52``, ``console-L40``), run in a fresh
temporary folder:

- a ```python block is compiled under README.md's own path and line numbers (a traceback
  points at the README line) and executed in a fresh namespace, so it must bring its own
  imports and data;
- a ```console block runs its ``$ `` commands one after another with bash (a line ending in
  ``\\`` continues on the next; lines without ``$ `` are output and are not run); each
  command must exit 0. The folder is the tour's "repository root": it holds copies of the
  repository's models/ and generated/; ``symdyn`` is the test's own environment's (its
  folder comes first on PATH), so ``source .venv/bin/activate`` is skipped.

The "in essence" quadrotor block must also derive the built-in quadrotor's f.

Not run: the ```bash quick-start blocks (``<!-- quickstart:... -->``) and the documentation
build (``<!-- docs:build -->``): CI runs them, they create virtual environments; and any block
preceded by an ``<!-- illustrative -->`` line.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
ILLUSTRATIVE = "<!-- illustrative -->"
QUICKSTART = re.compile(r"<!-- (quickstart:\w+|docs:build) -->")
#: What the tour's folder needs from the repository (it runs "from the repository root").
REPO_COPIES = ("models", "generated")
ACTIVATE = re.compile(r"^(source|\.) \.venv/bin/activate$")
COMMAND_TIMEOUT = 300


@dataclass(frozen=True)
class Block:
    lang: str
    line: int  # 1-based line of the opening fence
    text: str
    marker: str  # the non-blank line before the fence ("" if none)

    @property
    def id(self) -> str:
        return f"{self.lang}-L{self.line}"


def readme_blocks(text: str) -> list[Block]:
    """The fenced code blocks of a Markdown text, in order."""
    blocks: list[Block] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        opening = re.match(r"^(`{3,}|~{3,})\s*([\w+-]*)", lines[i])
        if not opening:
            i += 1
            continue
        fence, lang = opening.groups()
        before = next((s.strip() for s in reversed(lines[:i]) if s.strip()), "")
        end = i + 1
        while end < len(lines) and not (
            lines[end].startswith(fence[0] * len(fence)) and not lines[end].strip(fence[0]).strip()
        ):
            end += 1
        if end == len(lines):
            raise ValueError(f"README.md:{i + 1}: code block is never closed")
        blocks.append(Block(lang, i + 1, "\n".join(lines[i + 1 : end]) + "\n", before))
        i = end + 1
    return blocks


def console_commands(block: Block) -> list[tuple[int, str]]:
    """``(line, command)`` for each ``$ `` command of a console block, continuations joined."""
    commands: list[tuple[int, str]] = []
    lines = block.text.splitlines()
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            i += 1  # output shown in the README
            continue
        start, parts = i, [lines[i][2:]]
        while parts[-1].rstrip().endswith("\\") and i + 1 < len(lines):
            i += 1
            parts.append(lines[i])
        commands.append((block.line + 1 + start, "\n".join(parts)))
        i += 1
    return commands


ALL_BLOCKS = readme_blocks(README.read_text(encoding="utf-8"))
RUN = [b for b in ALL_BLOCKS if b.marker != ILLUSTRATIVE and not QUICKSTART.fullmatch(b.marker)]
PYTHON = [b for b in RUN if b.lang == "python"]
CONSOLE = [b for b in RUN if b.lang == "console"]


def test_readme_blocks_are_all_accounted_for():
    # Every block is python (run), console (run), a CI quick-start, illustrative, or plain
    # text (a layout tree, no language); no block in another language is silently skipped.
    langs = {b.lang for b in ALL_BLOCKS}
    assert langs <= {"python", "console", "bash", ""}, langs
    assert [b.marker for b in ALL_BLOCKS if b.lang == "bash"] == [
        "<!-- quickstart:main -->",
        "<!-- quickstart:test -->",
        "<!-- docs:build -->",
    ]
    assert PYTHON and CONSOLE
    for block in CONSOLE:
        assert console_commands(block), f"README.md:{block.line}: console block without '$ '"


def _shift_lines(code, offset: int):
    """``code`` with every line number moved down by ``offset`` (nested functions too), so
    that a traceback shows the README's own lines, from the block's first line."""
    consts = tuple(
        _shift_lines(c, offset) if isinstance(c, type(code)) else c for c in code.co_consts
    )
    return code.replace(co_firstlineno=code.co_firstlineno + offset, co_consts=consts)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    yield tmp_path


@pytest.mark.parametrize("block", PYTHON, ids=[b.id for b in PYTHON])
def test_python_block_runs(block, in_tmp):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    code = _shift_lines(compile(block.text, str(README), "exec"), block.line)
    try:
        exec(code, {"__name__": "__readme__"})
    finally:
        plt.close("all")


@pytest.mark.parametrize("block", CONSOLE, ids=[b.id for b in CONSOLE])
def test_console_block_runs(block, in_tmp):
    for name in REPO_COPIES:
        shutil.copytree(ROOT / name, in_tmp / name)
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    for line, command in console_commands(block):
        if ACTIVATE.match(command.strip()):
            continue  # the test already runs in symdyn's environment
        done = subprocess.run(
            ["bash", "-c", command], cwd=in_tmp, env=env, capture_output=True, text=True,
            timeout=COMMAND_TIMEOUT,
        )  # fmt: skip
        assert done.returncode == 0, (
            f"README.md:{line}: `{command}` exited with {done.returncode}\n"
            f"--- stdout\n{done.stdout[-4000:]}\n--- stderr\n{done.stderr[-4000:]}"
        )


def test_quadrotor_in_essence_is_the_built_in_quadrotor(in_tmp):
    # The README's "the quadrotor model file is, in essence" block derives the same f as
    # models/quadrotor.py (plus layout, untilted, exact attitude kinematics).
    import symdyn

    (block,) = [b for b in PYTHON if '"my_quadrotor"' in b.text]
    namespace: dict = {"__name__": "__readme__"}
    exec(_shift_lines(compile(block.text, str(README), "exec"), block.line), namespace)
    built_in = symdyn.load_model("quadrotor")
    assert namespace["model"].f == built_in.f
    assert namespace["model"].state_names == built_in.state_names
    assert namespace["model"].input_names == built_in.input_names
