"""Result objects render themselves: ``to_text``, ``to_dict``, ``to_latex``, ``to_csv``.

For every object the CLI prints (``Linearization``, ``Discretization``, ``Trajectory``,
``Comparison``, ``AccuracyReport``, ``PipelineReport``, ``CampaignReport``):

- ``to_dict()`` is JSON: it survives ``json.dumps(..., allow_nan=False)`` and reads back equal;
- the CLI prints ``to_text()`` (``--format text``), ``json.dumps(to_dict(), indent=2)``
  (``--format json``), ``to_latex()``, ``to_csv()``: the object is either computed here the
  same way (deterministic results) or caught on its way to the CLI by a spy on the library
  call (results holding wall times, which differ from run to run);
- ``str(obj) == obj.to_text()``;
- CSV parses with :mod:`csv`, with the names of the rows and columns, and its numbers read
  back *exactly* as the object's floats: they are written with ``repr``, the shortest string
  that round-trips (so no tolerance is needed); symbolic entries read back with sympify.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp
from click.testing import CliRunner

from symdyn import linearize, linearize_symbolic, load_model
from symdyn.cli import main
from symdyn.linear.accuracy import linearization_accuracy
from symdyn.linear.discretize import discretize, discretize_linearization
from symdyn.simulation.simulate import simulate
from symdyn.simulation.trajectory import Trajectory


def cli(*args: str) -> str:
    result = CliRunner().invoke(main, list(args), catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result.stdout


def spy(monkeypatch: pytest.MonkeyPatch, where: Any, name: str) -> list[Any]:
    """Record what ``where.name`` returns (the object the command renders)."""
    seen: list[Any] = []
    real: Callable[..., Any] = getattr(where, name)

    def recording(*args: Any, **kwargs: Any) -> Any:
        seen.append(real(*args, **kwargs))
        return seen[-1]

    monkeypatch.setattr(where, name, recording)
    return seen


def assert_json(obj: Any) -> dict[str, Any]:
    data = obj.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    return data


def assert_text(obj: Any, printed: str) -> None:
    assert printed == obj.to_text() + "\n"  # click.echo adds the newline
    assert str(obj) == obj.to_text()


def csv_blocks(text: str) -> dict[str, list[list[str]]]:
    """The blocks of symdyn's CSV: name -> rows (the header row first), split at empty rows."""
    assert text.endswith("\n")
    blocks: dict[str, list[list[str]]] = {}
    current: list[list[str]] | None = None
    for row in csv.reader(io.StringIO(text)):
        if not row:
            current = None
        elif current is None:
            current = blocks.setdefault(row[0], [row])
        else:
            current.append(row)
    return blocks


def read_block(
    rows: list[list[str]], row_names: tuple[str, ...], col_names: tuple[str, ...]
) -> list[list[str]]:
    assert rows[0][1:] == list(col_names)
    assert [r[0] for r in rows[1:]] == list(row_names)
    return [r[1:] for r in rows[1:]]


def assert_exact(cells: list[list[str]], matrix: Any) -> None:
    """CSV cells equal to the matrix: floats exactly (repr round-trips), expressions by sympy."""
    if isinstance(matrix, sp.MatrixBase):
        m = sp.Matrix(matrix)
        assert (len(cells), len(cells[0]) if cells else 0) == m.shape
        for i, row in enumerate(cells):
            for j, cell in enumerate(row):
                read = sp.sympify(cell, locals={str(s): s for s in m.free_symbols})
                assert read == m[i, j], (i, j, cell)  # str of an expression: exact
        return
    expected = np.asarray(matrix, dtype=float).reshape(len(cells), -1)
    got = np.array([[float(c) for c in row] for row in cells]).reshape(expected.shape)
    np.testing.assert_array_equal(got, expected)  # exact: written with repr


# ------------------------------------------------------------------ Linearization


LINEARIZE_CASES = [
    ("quadrotor", "--at", "hover"),
    ("bicycle", "--at", "straight", "--param", "L=2"),
]


def _linearization(model: str, *args: str) -> Any:
    m = load_model(model)
    params = {"L": 2.0} if "--param" in args else None
    return m, linearize(m, args[1], params=params, warn=False)


@pytest.mark.parametrize("case", LINEARIZE_CASES, ids=lambda c: c[0])
def test_linearization_renders_what_the_cli_prints(case: tuple[str, ...]) -> None:
    model, lin = _linearization(*case)
    assert_text(lin, cli("linearize", *case))
    data = assert_json(lin)
    assert cli("linearize", *case, "--format", "json") == json.dumps(data, indent=2) + "\n"
    latex = cli("linearize", *case, "--format", "latex")
    assert latex == lin.to_latex(model.latex_names) + "\n"
    assert cli("linearize", *case, "--format", "csv") == lin.to_csv()


@pytest.mark.parametrize("case", LINEARIZE_CASES, ids=lambda c: c[0])
def test_linearization_csv_reads_back_exactly(case: tuple[str, ...]) -> None:
    _, lin = _linearization(*case)
    blocks = csv_blocks(lin.to_csv())
    assert list(blocks) == ["states", "inputs", "A", "B"]
    x, u = lin.state_names, lin.input_names
    states = read_block(blocks["states"], x, ("x0", "f0"))
    assert_exact([[r[0]] for r in states], lin.x0)
    assert_exact([[r[1]] for r in states], lin.f0)
    assert_exact(read_block(blocks["inputs"], u, ("u0",)), lin.u0)
    assert_exact(read_block(blocks["A"], x, x), lin.A)
    assert_exact(read_block(blocks["B"], x, u), lin.B)


def test_a_symbolic_linearization_renders_and_reads_back() -> None:
    model = load_model("bicycle")
    lin = linearize_symbolic(model, "straight", warn=False)
    assert_text(lin, cli("linearize", "bicycle", "--at", "straight", "--symbolic"))
    assert_json(lin)
    blocks = csv_blocks(lin.to_csv())
    x, u = lin.state_names, lin.input_names
    assert_exact(read_block(blocks["A"], x, x), lin.A)
    assert_exact(read_block(blocks["B"], x, u), lin.B)
    printed = cli("linearize", "bicycle", "--at", "straight", "--symbolic", "--format", "csv")
    assert printed == lin.to_csv()


# ------------------------------------------------------------------ Discretization


def test_discretization_renders_what_the_cli_prints() -> None:
    model = load_model("bicycle")  # not an equilibrium: the offset is printed too
    args = ("bicycle", "--at", "straight", "--dt", "0.5", "--method", "foh")
    d = discretize_linearization(linearize(model, "straight", warn=False), 0.5, "foh")
    assert d.offset is not None and d.Bd1 is not None
    assert_text(d, cli("discretize", *args))
    data = assert_json(d)
    assert list(data)[-6:] == ["dt", "method", "Ad", "Bd", "Bd1", "offset"]
    assert cli("discretize", *args, "--format", "json") == json.dumps(data, indent=2) + "\n"
    latex = cli("discretize", *args, "--format", "latex")
    assert latex == d.to_latex(model.latex_names) + "\n"
    printed = cli("discretize", *args, "--format", "csv")
    assert printed == d.to_csv()
    blocks = csv_blocks(printed)
    assert list(blocks) == ["Ad", "Bd", "Bd1", "offset"]
    x, u = model.state_names, model.input_names
    assert_exact(read_block(blocks["Ad"], x, x), d.Ad)
    assert_exact(read_block(blocks["Bd"], x, u), d.Bd)
    assert_exact(read_block(blocks["Bd1"], x, u), d.Bd1)
    assert_exact(read_block(blocks["offset"], x, ("offset",)), d.offset)


def test_the_json_keys_of_a_discretization() -> None:
    lin = linearize(load_model("quadrotor"), "hover")
    data = discretize_linearization(lin, 0.02).to_dict()
    assert list(data) == [*lin.to_dict(), "dt", "method", "Ad", "Bd"]
    assert data["dt"] == 0.02


def test_a_symbolic_discretization_renders_and_reads_back(monkeypatch) -> None:
    import symdyn.cli.discretize_cmd as command

    seen = spy(monkeypatch, command, "discretize_linearization")
    printed = cli("discretize", "double_integrator", "--at", "rest", "--symbolic")
    (d,) = seen
    assert_text(d, printed)
    assert d.to_dict()["dt"] == "dt"  # a symbol: its string
    assert_json(d)
    blocks = csv_blocks(d.to_csv())
    x, u = ("x", "v"), ("u",)
    assert_exact(read_block(blocks["Ad"], x, x), d.Ad)
    assert_exact(read_block(blocks["Bd"], x, u), d.Bd)


def test_a_discretization_without_names_numbers_its_states() -> None:
    d = discretize(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), 0.1)
    text = d.to_text()
    assert text.startswith("zoh discretisation, dt = 0.1\n")
    assert "  x1  " in text and "u1" in text and str(d) == text
    assert csv_blocks(d.to_csv())["Bd"][0] == ["Bd", "u1"]
    assert list(assert_json(d)) == ["dt", "method", "Ad", "Bd"]


# ------------------------------------------------------------------ Trajectory


SIMULATE = ("mars_entry", "--at", "entry", "--t-final", "600", "--dt", "0.5", "--event",
            "deploy")  # fmt: skip


def test_a_trajectory_renders_what_simulate_prints(monkeypatch) -> None:
    import symdyn.cli.simulate_cmd as command

    seen = spy(monkeypatch, command, "simulate")
    text = cli("simulate", *SIMULATE)
    as_json = cli("simulate", *SIMULATE, "--format", "json")
    traj = seen[0]
    assert_text(traj, text)
    assert "event 'deploy'" in traj.to_text()  # its notes
    summary = traj.summary_dict(600.0)
    assert as_json == json.dumps(summary, indent=2) + "\n"
    assert summary["t_final"] == 600.0 and summary["t_end"] < 600.0  # stopped by the event
    # the same run from the library gives the same text (nothing of it is a wall time)
    again = simulate(load_model("mars_entry"), None, None, t_final=600.0, dt=0.5, at="entry",
                     event="deploy")  # fmt: skip
    assert again.to_text() == traj.to_text()


def test_a_trajectory_to_dict_holds_names_units_and_arrays() -> None:
    model = load_model("double_integrator")
    traj = simulate(model, {"v": 1.0}, {"u": "sin(t)"}, t_final=1.0, dt=0.1)
    data = assert_json(traj)
    assert data["states"] == ["x", "v"] and data["state_units"] == [s.unit for s in model.states]
    assert data["inputs"] == ["u"] and len(data["input_units"]) == 1
    assert "wall_time" not in data  # a measurement, not part of the result
    for key in ("t", "x", "u", "saturated"):
        np.testing.assert_array_equal(np.array(data[key]), getattr(traj, key))  # exact


def test_a_trajectory_csv_text_is_the_file(tmp_path: Path) -> None:
    traj = simulate(load_model("double_integrator"), {"v": 1.0}, None, t_final=1.0, dt=0.1)
    text = traj.to_csv()
    assert traj.to_csv(tmp_path / "run.csv").read_text(encoding="utf-8") == text
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["t [s]", "x [m]", "v [m/s]", "u [N]"]  # units in the titles
    table = np.array([[float(c) for c in row] for row in rows[1:]])
    # %.17g round-trips a double: exact
    np.testing.assert_array_equal(table, np.hstack([traj.t[:, None], traj.x, traj.u]))


def test_a_batch_trajectory_prints_one_column_per_run() -> None:
    x = np.array([[[0.0], [1.0]], [[0.5], [2.0]]])  # (K+1, N, n) = (2, 2, 1)
    traj = Trajectory(np.array([0.0, 0.5]), x, np.zeros((2, 2, 0)), ("x",), (), ("m",), (),
                      "toy", "euler", 0.5, np.zeros((2, 2, 0), bool))  # fmt: skip
    assert traj.to_text().splitlines() == [
        "toy: euler, dt = 0.5 s, 1 steps to t = 0.5 s, 0 f evaluations, 2 runs",
        "  x   0.5   2",
    ]
    assert traj.summary_dict()["x_final"] == [[0.5], [2.0]]
    assert_json(traj)


# ------------------------------------------------------------------ Comparison


def test_a_comparison_renders_what_compare_prints(monkeypatch) -> None:
    import symdyn.cli.simulate_cmd as command

    args = ("double_integrator", "--x0", "v=1", "--u", "u=sin(t)", "--t-final", "1",
            "--dt", "0.1", "--dt", "0.05", "--methods", "euler,rk4")  # fmt: skip
    seen = spy(monkeypatch, command, "compare")
    text = cli("compare", *args)
    as_json = cli("compare", *args, "--format", "json")
    assert_text(seen[0], text)
    assert seen[0].table() == seen[0].to_text() + "\n"  # the older name
    assert as_json == json.dumps(assert_json(seen[1]), indent=2) + "\n"
    rows = list(csv.DictReader(io.StringIO(seen[0].to_csv())))
    assert [(r["method"], float(r["dt"])) for r in rows] == [(r.method, r.dt) for r in seen[0].rows]
    assert [float(r["max_error"]) for r in rows] == [r.max_error for r in seen[0].rows]


# ------------------------------------------------------------------ AccuracyReport


def test_an_accuracy_report_renders_what_envelope_prints() -> None:
    report = linearization_accuracy(load_model("bicycle"), "straight", threshold=0.01)
    assert_text(report, cli("envelope", "bicycle"))
    assert report.table() == report.to_text() + "\n"
    data = assert_json(report)
    assert cli("envelope", "bicycle", "--format", "json") == json.dumps(data, indent=2) + "\n"
    rows = list(csv.DictReader(io.StringIO(report.to_csv())))
    assert [r["name"] for r in rows] == [d.name for d in report.directions]
    for row, d in zip(rows, report.directions):
        assert float(row["error_at_reference"]) == d.error_at_reference  # exact: repr
        assert float(row["envelope"]) == d.envelope  # inf reads back as inf
        assert row["slope"] == ("" if d.slope is None else repr(d.slope))


# ------------------------------------------------------------------ PipelineReport


def test_a_pipeline_report_renders_what_pipeline_prints(monkeypatch, tmp_path: Path) -> None:
    import symdyn.cli.pipeline_cmd as command

    seen = spy(monkeypatch, command, "run_pipeline")
    out = str(tmp_path / "code")
    text = cli("pipeline", "double_integrator", "--out", out)
    as_json = cli("pipeline", "double_integrator", "--out", out, "--force", "--format", "json")
    assert_text(seen[0], text)
    assert seen[0].summary() == seen[0].to_text() + "\n"  # the older name
    assert as_json == json.dumps(assert_json(seen[1]), indent=2) + "\n"


# ------------------------------------------------------------------ Monte-Carlo report

SPEC = """\
seed = 3

[simulation]
dt = 0.5
t_final = 600.0
event = "deploy"

[x0]
gamma = { dist = "normal", mean = -0.2705, std = 0.002 }

[params]
beta = { dist = "choice", values = [130.0, 160.0] }

[report]
footprint = ["s", "V"]
"""


def test_a_campaign_report_renders_what_report_prints(monkeypatch, tmp_path: Path) -> None:
    import symdyn.montecarlo.report as report_module
    from symdyn.montecarlo import load_spec, run_campaign

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "campaign"
    run_campaign(load_model("mars_entry"), load_spec(spec), 8, out, backend="numpy",
                 progress=False)  # fmt: skip
    seen = spy(monkeypatch, report_module, "campaign_report")
    for extra in ((), ("--by", "params.beta")):
        text = cli("montecarlo", "report", str(out), *extra)
        as_json = cli("montecarlo", "report", str(out), *extra, "--format", "json")
        report, again = seen[-2:]
        assert_text(report, text)
        assert as_json == json.dumps(assert_json(again), indent=2) + "\n"
        assert str(report.summary) == report.summary.to_text() == report.summary.format_text()
    assert "== params.beta = 130 (" in text and set(json.loads(as_json)["groups"]) == {
        "by",
        "values",
    }
