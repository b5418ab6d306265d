"""Finding built-in models, loading model files, and packaging of models/ in a wheel."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from click.testing import CliRunner

from symdyn import (
    Model,
    ModelError,
    ModelFileNotFoundError,
    SymdynError,
    UnknownModelError,
    list_models,
    load_model,
)
from symdyn.cli import main
from symdyn.model.registry import builtin_models_dir

ROOT = Path(__file__).resolve().parents[2]
BUILTIN = {"bicycle", "double_integrator", "mars_entry", "point_mass_spacecraft", "quadrotor",
           "reaction_wheel_spacecraft"}  # fmt: skip


def test_builtin_models_are_listed_with_descriptions():
    infos = list_models()
    assert {i.name for i in infos} == BUILTIN
    assert all(i.description and "\n" not in i.description for i in infos)


def test_every_builtin_model_builds_and_names_its_source():
    for info in list_models():
        model = load_model(info.name)
        assert isinstance(model, Model)
        assert model.name == info.name
        assert Path(model.source) == info.path
        assert model.description == info.description


def test_model_from_a_file_path(tmp_path):
    path = tmp_path / "my_cart.py"
    path.write_text(
        textwrap.dedent(
            '''
            """A user's cart on a rail with viscous friction."""
            import sympy as sp
            from symdyn import Model, State, Input, Parameter

            def build(c: float = 0.5):
                x, v, F, m = sp.symbols("x v F m")
                return Model("cart", [State("x"), State("v")], [Input("F")],
                             [Parameter("m", 2.0, positive=True)], [v, (F - c * v) / m])
            '''
        )
    )
    model = load_model(path, c=1.0)
    assert model.description == "A user's cart on a rail with viscous friction."
    assert model.evaluate([0.0, 1.0], [3.0]).tolist() == [1.0, 1.0]
    assert load_model(str(path)).evaluate([0.0, 1.0], [3.0]).tolist() == [1.0, 1.25]


def test_edited_model_file_is_loaded_again(tmp_path):
    path = tmp_path / "tweak.py"
    body = (
        '"""A tweakable model."""\n'
        "from symdyn import Model, State\n"
        "def build():\n"
        "    return Model('tweak', [State('x')], [], [], [{rate}])\n"
    )
    path.write_text(body.format(rate=1))
    assert load_model(path).evaluate([0.0]).tolist() == [1.0]
    path.write_text(body.format(rate=2))
    assert load_model(path).evaluate([0.0]).tolist() == [2.0]


def test_model_file_without_build(tmp_path):
    path = tmp_path / "empty.py"
    path.write_text('"""Nothing here."""\n')
    with pytest.raises(ModelError, match="must define a function build"):
        load_model(path)


def test_missing_model_file(tmp_path):
    with pytest.raises(UnknownModelError, match="built-in models are"):
        load_model(tmp_path / "missing.py")


@pytest.mark.parametrize("text", ["path/to/file.py", "file.py", "path/to/model"])
def test_a_path_that_does_not_exist_is_no_such_file_not_an_unknown_name(text):
    """A name with a path separator or ending in .py is a path; a missing one is a missing
    file (FileNotFoundError and SymdynError), not an unknown built-in model."""
    with pytest.raises(ModelFileNotFoundError) as info:
        load_model(text)
    assert isinstance(info.value, FileNotFoundError) and isinstance(info.value, SymdynError)
    assert isinstance(info.value, UnknownModelError)  # what the CLI and callers catch
    message = str(info.value)
    assert message.startswith(f"no such model file: {text}")
    assert "unknown model" not in message and info.value.filename == text
    with pytest.raises(UnknownModelError, match="unknown model 'hexacopter'"):
        load_model("hexacopter")  # no separator, no .py: a name


def test_no_top_level_models_package_is_importable_from_the_library():
    # symdyn never imports models/ as a package: model files run under a private name
    load_model("quadrotor")
    assert "models" not in sys.modules
    assert not (builtin_models_dir() / "__init__.py").exists()


def test_plain_wheel_ships_the_models_inside_the_package(tmp_path):
    """`pip install .` path: build the wheel, check its contents, run it from a bare folder."""
    pytest.importorskip("hatchling")
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(wheel_dir), str(ROOT)],
        check=True,
    )  # fmt: skip
    (wheel,) = wheel_dir.glob("symdyn-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert not any(n.startswith("models/") for n in names), "no top-level models package"
    for model in BUILTIN:
        assert f"symdyn/_builtin_models/{model}.py" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    env = {**os.environ, "PYTHONPATH": str(site)}
    code = (
        "import symdyn, pathlib; from symdyn import load_model, list_models;"
        "print(pathlib.Path(symdyn.__file__).parent);"
        "print(sorted(m.name for m in list_models()));"
        "print(load_model('quadrotor').operating_point('hover').u['T1'])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
        capture_output=True, text=True,
    ).stdout.splitlines()  # fmt: skip
    assert Path(out[0]) == site / "symdyn"
    assert out[1] == str(sorted(BUILTIN))
    assert out[2] == "g*m/4"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("def build(:\n", r"syntax error at line 1, column 11: 'def build\(:' \(invalid syntax\)"),
        ("import symdyn_no_such_module\n", r"ModuleNotFoundError at line 1: No module named"),
        ("x = 1\ny = 1 / 0\n", r"ZeroDivisionError at line 2: division by zero"),
    ],
    ids=["syntax", "import", "raises"],
)
def test_a_broken_model_file_is_a_model_error_naming_file_and_line(tmp_path, text, expected):
    """The user's file fails while it is executed: a ModelError naming the file and the line,
    the original exception chained for ``--debug``-style inspection, never a bare traceback."""
    path = tmp_path / "broken.py"
    path.write_text(text)
    with pytest.raises(
        ModelError, match=rf"cannot load model file .*broken\.py: {expected}"
    ) as info:
        load_model(path)
    assert info.value.__cause__ is not None


def test_the_cli_shows_a_broken_model_file_in_one_message(tmp_path):
    path = tmp_path / "broken.py"
    path.write_text("def build(:\n")
    result = CliRunner().invoke(main, ["show", str(path)])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    assert result.output.count(str(path)) == 1, result.output
    assert "syntax error at line 1" in result.output
