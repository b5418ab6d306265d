"""Progress bars (issue 15, item 4): a widget in Jupyter, a text bar on a terminal, silent else.

References: tqdm's own classes (``tqdm.std.tqdm``, ``tqdm.notebook.tqdm``) and its text
format (``"3/3"``, ``"100%"``); a stream whose ``isatty`` says True stands for a terminal, a
module table with ``ipykernel`` and a shell that has a ``kernel`` for a Jupyter kernel.
"""

from __future__ import annotations

import importlib.util
import io
import subprocess
import sys
import types
import warnings

import pytest
from tqdm.std import tqdm as text_tqdm

import symdyn.progress
from symdyn.progress import in_ci, in_jupyter, is_interactive, progress_bar


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


@pytest.fixture(autouse=True)
def not_ci(monkeypatch):
    monkeypatch.delenv("CI", raising=False)  # the suite itself may run under CI


def fake_kernel(monkeypatch) -> None:
    """``sys.modules`` as in a Jupyter kernel: ipykernel loaded, a shell with a kernel."""
    shell = types.SimpleNamespace(kernel=object())
    ipython = types.ModuleType("IPython")
    ipython.get_ipython = lambda: shell
    monkeypatch.setitem(sys.modules, "ipykernel", types.ModuleType("ipykernel"))
    monkeypatch.setitem(sys.modules, "IPython", ipython)


def test_not_interactive_means_no_bar(capsys):
    assert not is_interactive()  # pytest captures stderr: not a terminal
    bar = progress_bar(range(3), desc="quiet", unit="run")
    assert list(bar) == [0, 1, 2]  # a disabled bar still iterates
    bar.close()
    with progress_bar(total=2, desc="quiet") as bar:
        bar.update(2)
    assert capsys.readouterr().err == ""


def test_enabled_true_writes_a_text_bar_on_the_given_file(capsys):
    out = io.StringIO()
    with progress_bar(total=3, desc="models", unit="model", enabled=True, file=out) as bar:
        assert type(bar) is text_tqdm
        bar.update(3)
    assert "models: 100%" in out.getvalue() and "3/3" in out.getvalue()
    assert capsys.readouterr().err == ""  # only the given file


def test_enabled_true_defaults_to_stderr(capsys):
    for _ in progress_bar(range(2), desc="runs", enabled=True):
        pass
    assert "runs: 100%" in capsys.readouterr().err


def test_a_terminal_gets_a_bar_unless_disabled_or_under_ci(monkeypatch):
    term = Terminal()
    assert is_interactive(term)
    list(progress_bar(range(2), desc="shown", file=term))
    assert "shown: 100%" in term.getvalue()
    quiet = Terminal()
    list(progress_bar(range(2), desc="off", enabled=False, file=quiet))
    assert quiet.getvalue() == ""
    monkeypatch.setenv("CI", "true")
    assert in_ci() and not is_interactive(term)
    ci = Terminal()
    list(progress_bar(range(2), file=ci))
    assert ci.getvalue() == ""
    monkeypatch.setenv("CI", "0")  # set, but saying no
    assert not in_ci()


def test_jupyter_is_detected_without_importing_ipython(monkeypatch):
    assert not in_jupyter()
    fake_kernel(monkeypatch)
    assert in_jupyter() and is_interactive(io.StringIO())  # a kernel's stderr is no tty
    monkeypatch.setattr(sys.modules["IPython"], "get_ipython", lambda: None)  # plain IPython
    assert not in_jupyter()
    monkeypatch.delitem(sys.modules, "IPython")
    assert not in_jupyter()


def test_jupyter_without_ipywidgets_gets_the_text_bar_and_no_warning(monkeypatch, capsys):
    fake_kernel(monkeypatch)
    monkeypatch.setitem(sys.modules, "ipywidgets", None)  # "import ipywidgets" fails
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with progress_bar(total=2, desc="campaign", unit="sample") as bar:
            assert type(bar) is text_tqdm
            bar.update(2)
    assert caught == []  # tqdm.auto here warns "IProgress not found"
    assert "campaign: 100%" in capsys.readouterr().err


def test_jupyter_with_ipywidgets_gets_the_notebook_widget(monkeypatch):
    pytest.importorskip("ipywidgets")
    from tqdm.notebook import tqdm as notebook_tqdm

    monkeypatch.setattr(symdyn.progress, "in_jupyter", lambda: True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with progress_bar(total=2, desc="widget") as bar:
            assert isinstance(bar, notebook_tqdm)
            bar.update(2)
        with progress_bar(total=1, enabled=False) as off:
            assert type(off) is text_tqdm and off.disable  # disabled: no widget at all
    assert [str(w.message) for w in caught] == []
    with progress_bar(total=1, enabled=True, file=io.StringIO()) as text:
        assert type(text) is text_tqdm  # an explicit file gets text, even in Jupyter


def test_importing_the_module_does_not_import_tqdm():
    code = "import sys, symdyn.progress; print('tqdm' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"


def test_a_real_kernel_is_detected_and_gets_a_bar_without_warnings():
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    code = (
        "import warnings\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        "    from symdyn.progress import in_jupyter, progress_bar\n"
        "    bar = progress_bar(range(3), desc='kernel', enabled=True)\n"
        "    assert list(bar) == [0, 1, 2]\n"
        "print(in_jupyter(), type(bar).__module__, [str(w.message) for w in caught])\n"
    )
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(code)])
    nbclient.NotebookClient(notebook, timeout=60, kernel_name="python3").execute()
    printed = "".join(
        o.get("text", "") for o in notebook.cells[0].outputs if o.get("name") == "stdout"
    )
    # the kernel inherits this environment: the widget exactly when ipywidgets is installed
    expected = "tqdm.notebook" if importlib.util.find_spec("ipywidgets") else "tqdm.std"
    assert printed.strip() == f"True {expected} []"
