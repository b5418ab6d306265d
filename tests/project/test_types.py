"""Types: mypy is clean on the whole package at the stated strictness (issue 15, item 2).

The strictness is ``[tool.mypy]`` in pyproject.toml, on ``symdyn/``: mypy's defaults, every
function annotated (``disallow_untyped_defs``, ``disallow_incomplete_defs``) and every body
checked (``check_untyped_defs``), with ``warn_redundant_casts`` and ``warn_unused_configs``;
libraries without type information are ``Any``. What is relaxed is written there, by module
(and error code); this file keeps that list from growing unnoticed. The check runs in the
normal suite (15 to 40 s without a cache, which it neither reads nor writes).

Reference: mypy itself (``python -m mypy``, its exit status); PEP 561 for ``py.typed``.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]

#: The strict settings of the whole package.
STRICT = (
    "disallow_untyped_defs",
    "disallow_incomplete_defs",
    "check_untyped_defs",
    "warn_redundant_casts",
    "warn_unused_configs",
)

#: What is relaxed per module: nothing. Growing this needs a reason in pyproject.toml.
RELAXED: dict[str, dict[str, object]] = {}

#: Libraries read as ``Any``: they ship no type information (py.typed or stubs).
UNTYPED = {"control", "dask", "distributed", "pandas", "pyarrow", "scipy", "sympy", "tqdm"}


def test_the_package_is_marked_typed():
    """PEP 561: without the marker, type checkers ignore the annotations of an installed copy."""
    marker = ROOT / "symdyn" / "py.typed"
    assert marker.is_file()
    assert marker.read_bytes() == b""


def test_the_configuration_checks_the_whole_package_at_the_stated_strictness():
    assert CONFIG["files"] == ["symdyn"]
    assert {flag: CONFIG.get(flag) for flag in STRICT} == dict.fromkeys(STRICT, True)
    for flag in ("ignore_errors", "ignore_missing_imports", "follow_imports"):
        assert flag not in CONFIG, f"[tool.mypy] sets {flag} for the whole package"
    relaxed, untyped = {}, set()
    for override in map(dict, CONFIG["overrides"]):
        modules = override.pop("module")
        modules = [modules] if isinstance(modules, str) else modules
        if override.get("ignore_missing_imports"):
            assert override == {"ignore_missing_imports": True}, modules
            untyped |= {m.removesuffix(".*") for m in modules}
        else:
            relaxed |= dict.fromkeys(modules, override)
    assert untyped == UNTYPED
    assert not any(m == "symdyn" or m.startswith("symdyn.") for m in untyped)
    assert relaxed == RELAXED


@pytest.mark.skipif(
    importlib.util.find_spec("mypy") is None,
    reason="mypy is not installed (it is in the [test] extra: pip install -e '.[test]')",
)
def test_mypy_is_clean_on_the_package():
    """``python -m mypy`` (the configuration in pyproject.toml) exits 0: no error anywhere."""
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", os.devnull, "--no-error-summary"],
        cwd=ROOT, capture_output=True, text=True,
        env={**os.environ, "MYPY_FORCE_COLOR": "0", "TERM": "dumb"},
    )  # fmt: skip
    errors = [line for line in result.stdout.splitlines() if ": error:" in line]
    assert result.returncode == 0 and not errors, result.stdout + result.stderr
