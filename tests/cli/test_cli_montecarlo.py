"""``symdyn montecarlo run|report`` through click's CliRunner.

References: the Python API (:func:`symdyn.montecarlo.run_campaign`, which the CLI must
reproduce bit for bit) and the documented usage errors (exit 2 with a message that says what
to do). The SIGINT test of a real process is in test_montecarlo_runner.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from symdyn import load_model
from symdyn.cli import main
from symdyn.montecarlo import load_campaign, load_spec, run_campaign, storage

SPEC = """\
seed = 11

[simulation]
dt = 0.25
t_final = 600.0
event = "deploy"

[x0]
gamma = { dist = "normal", mean = -0.2705, std = 0.002 }

[params]
beta = { dist = "uniform", low = 130.0, high = 160.0 }

[report]
footprint = ["s", "V"]
"""


@pytest.fixture
def spec_file(tmp_path: Path) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(SPEC)
    return path


def _invoke(*args: str):
    return CliRunner().invoke(main, ["montecarlo", *args], catch_exceptions=False)


def _run_args(spec: Path, out: Path, n: str = "12", *extra: str) -> list[str]:
    return ["run", "mars_entry", "--spec", str(spec), "--n", n, "--out", str(out),
            "--backend", "numpy", *extra]  # fmt: skip


def test_run_equals_the_python_api_and_reports(spec_file, tmp_path):
    out = tmp_path / "cli"
    result = _invoke(*_run_args(spec_file, out, "12", "--chunk", "5"))
    assert result.exit_code == 0, result.output
    assert "backend: numpy" in result.output and "3 chunks" in result.output
    api = run_campaign(load_model("mars_entry"), load_spec(spec_file), 12, tmp_path / "api",
                       backend="numpy", progress=False)  # fmt: skip
    a, b = load_campaign(out).columns, load_campaign(api.out).columns
    assert all(a[k].tobytes() == b[k].tobytes() for k in a)

    text = _invoke("report", str(out))
    assert text.exit_code == 0, text.output
    assert "event" in text.output and "footprint (s, V)" in text.output
    as_json = _invoke("report", str(out), "--format", "json")
    report = json.loads(as_json.output)
    assert report["n_samples"] == 12 and report["n_ok"] == 12
    assert report["columns"]["s"]["mean"] == pytest.approx(float(np.mean(a["s"])), rel=1e-12)
    plot = tmp_path / "fp.png"
    drawn = CliRunner().invoke(main, ["montecarlo", "report", str(out), "--plot", str(plot)])
    assert drawn.exit_code == 0, drawn.output
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("patch", "message"),
    [
        (("n", "0"), "n must be an integer >= 1"),
        (("n", "-4"), "n must be an integer >= 1"),
        (("spec", 'beta = { dist = "uniform", low = 130.0, high = 160.0 }',
          'bogus = { dist = "uniform", low = 130.0, high = 160.0 }'), "no parameter 'bogus'"),
        (("spec", 'std = 0.002', 'std = -0.002'), "std"),
        (("spec", 'low = 130.0, high = 160.0', 'low = 160.0, high = 130.0'), "low"),
    ],
)  # fmt: skip
def test_usage_errors_exit_2(spec_file, tmp_path, patch, message):
    n = "8"
    if patch[0] == "n":
        n = patch[1]
    else:
        spec_file.write_text(SPEC.replace(patch[1], patch[2]))
    out = tmp_path / "out"
    result = _invoke(*_run_args(spec_file, out, n))
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (out / "_manifest.json").exists()


def test_output_folder_errors_exit_2(spec_file, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    result = _invoke(*_run_args(spec_file, blocker / "out"))
    assert result.exit_code == 2 and "cannot write to the output folder" in result.output

    out = tmp_path / "done"
    assert _invoke(*_run_args(spec_file, out, "4")).exit_code == 0
    again = _invoke(*_run_args(spec_file, out, "4"))
    assert again.exit_code == 2
    assert "--resume" in again.output and "--force" in again.output
    forced = _invoke(*_run_args(spec_file, out, "4", "--force"))
    assert forced.exit_code == 0 and "1 chunk" in forced.output
    resumed = _invoke(*_run_args(spec_file, out, "4", "--resume"))
    assert resumed.exit_code == 0 and "0 chunks computed now" in resumed.output
    both = _invoke(*_run_args(spec_file, out, "4", "--resume", "--force"))
    assert both.exit_code == 2 and "exclude each other" in both.output
    missing = _invoke(*_run_args(tmp_path / "nope.toml", tmp_path / "x", "4"))
    assert missing.exit_code == 2 and "nope.toml" in missing.output


def test_report_errors_exit_2(spec_file, tmp_path):
    result = _invoke("report", str(tmp_path))
    assert result.exit_code == 2 and "no _manifest.json" in result.output
    out = tmp_path / "r"
    assert _invoke(*_run_args(spec_file, out, "4")).exit_code == 0
    bad = _invoke("report", str(out), "--footprint", "s,nothing")
    assert bad.exit_code == 2 and "nothing" in bad.output
    one = _invoke("report", str(out), "--footprint", "s")
    assert one.exit_code == 2 and "two column names" in one.output
    # --plot is an output file: a file where its folder should be, or a folder in its place,
    # is refused (a missing folder is created: test_report_plot_folder_is_created)
    (tmp_path / "a-file").write_text("")
    (tmp_path / "a-folder.png").mkdir()
    for plot in (tmp_path / "a-file" / "f.png", tmp_path / "a-folder.png"):
        refused = _invoke("report", str(out), "--plot", str(plot))
        assert refused.exit_code == 2 and "cannot write" in refused.output, refused.output
    wrong = _invoke("report", str(out), "--plot", str(tmp_path / "f.jpg"))
    assert wrong.exit_code == 2 and ".png, .pdf or .svg" in wrong.output
    assert not (tmp_path / "f.jpg").exists()


def test_report_plot_folder_is_created(spec_file, tmp_path):
    """One rule for output files: a missing folder of --plot is created, as --out's."""
    out = tmp_path / "r"
    assert _invoke(*_run_args(spec_file, out, "4")).exit_code == 0
    plot = tmp_path / "no" / "such" / "f.png"
    drawn = _invoke("report", str(out), "--plot", str(plot))
    assert drawn.exit_code == 0, drawn.output
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_by_a_discrete_column(tmp_path):
    spec = tmp_path / "choice.toml"
    spec.write_text(SPEC + '\n[inputs]\nsigma = { dist = "choice", values = [0.9, 1.1] }\n')
    out = tmp_path / "by"
    assert _invoke(*_run_args(spec, out, "10")).exit_code == 0
    text = _invoke("report", str(out), "--by", "inputs.sigma")
    assert text.exit_code == 0, text.output
    assert "== inputs.sigma = 0.9 (" in text.output and "== inputs.sigma = 1.1 (" in text.output
    report = json.loads(_invoke("report", str(out), "--by", "inputs.sigma", "--format",
                                "json").output)  # fmt: skip
    values = report["groups"]["values"]
    assert [v["value"] for v in values] == [0.9, 1.1]
    assert sum(v["summary"]["n_samples"] for v in values) == report["n_samples"] == 10
    # ten samples of a continuous column: ten groups of one, too few for a footprint
    bad = _invoke("report", str(out), "--by", "params.beta")
    assert bad.exit_code == 2 and "at least 3 points" in bad.output


@pytest.fixture(scope="module")
def edl_campaign(tmp_path_factory) -> Path:
    """A small campaign of the README's built-in spec whose event-fixed h varies by rounding.

    The parachute deploys at h = 10 km; the README's 10 000-sample run (C backend) ended 9999
    samples there exactly and one (sample 7235) one ulp above. This campaign's h is set the
    same way: every 7th sample one ulp above 10 km, through the storage API.
    """
    out = tmp_path_factory.mktemp("edl") / "edl"
    run = _invoke("run", "mars_entry", "--spec", "mars_entry_edl", "--n", "60", "--out",
                  str(out), "--backend", "numpy", "--no-progress")  # fmt: skip
    assert run.exit_code == 0, run.output
    path = storage.chunk_path(out, 0)
    table = pq.read_table(path)  # the chunk file read by pyarrow itself, not by symdyn
    columns = {name: table.column(name).to_numpy().copy() for name in table.column_names}
    assert (columns["status"] == 0).all()
    # 4 eps: the located h is 10 km to a few roundings (see stats.CONSTANT_EPS), whatever the
    # backend; the ulp steps set below are the variation under test
    np.testing.assert_allclose(columns["h"], 10_000.0, rtol=4 * np.finfo(float).eps)
    columns["h"] = np.full_like(columns["h"], 10_000.0)
    columns["h"][::7] = np.nextafter(10_000.0, np.inf)
    storage.write_chunk(out, 0, columns)
    return out


def test_report_of_a_rounding_constant_column(edl_campaign, tmp_path):
    """h varies by one ulp: the plot is written, and its statistics show zero spread."""
    h = load_campaign(edl_campaign).columns["h"]
    assert np.ptp(h) > 0
    plot = tmp_path / "footprint.png"
    drawn = _invoke("report", str(edl_campaign), "--plot", str(plot))
    assert drawn.exit_code == 0, drawn.output
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    row = next(line.split() for line in drawn.stdout.splitlines() if line.split()[:1] == ["h"])
    assert row[1:4] == ["m", "10000", "0"]  # unit, mean, std
    assert set(row[4:]) == {"10000"}  # min, percentiles, max
    report = json.loads(_invoke("report", str(edl_campaign), "--format", "json").output)
    column = report["columns"]["h"]
    assert column["std"] == 0.0
    assert column["min"] == column["max"] == column["mean"] == 10_000.0
    assert column["percentiles"] == [10_000.0] * len(report["percentiles"])
    names = report["covariance"]["names"]
    matrix = np.array(report["covariance"]["matrix"])
    np.testing.assert_array_equal(matrix[names.index("h")], 0.0)


def test_report_footprint_on_a_rounding_constant_column_exits_2(edl_campaign):
    result = _invoke("report", str(edl_campaign), "--footprint", "s,h")
    assert result.exit_code == 2, result.output
    assert "'h' is constant" in result.output


def test_plotting_failure_exits_1_not_2(edl_campaign, tmp_path, monkeypatch):
    """A failure inside matplotlib is no usage error: exit 1, the cause named."""
    from symdyn.montecarlo import plots

    def broken(*args, **kwargs):
        raise ValueError("Too many bins for data range. Cannot create 50 finite-sized bins.")

    monkeypatch.setattr(plots, "plot_histograms", broken)
    plot = tmp_path / "f.png"
    result = _invoke("report", str(edl_campaign), "--plot", str(plot))
    assert result.exit_code == 1, result.output
    assert "cannot plot the report: " in result.output and "Too many bins" in result.output
    assert "Usage:" not in result.output and not plot.exists()
    # the usage errors stay usage errors
    bad_dir = _invoke("report", str(tmp_path / "nothing"), "--plot", str(plot))
    assert bad_dir.exit_code == 2 and "no _manifest.json" in bad_dir.output
    bad_by = _invoke("report", str(edl_campaign), "--by", "nothing", "--plot", str(plot))
    assert bad_by.exit_code == 2 and "no column 'nothing'" in bad_by.output


@pytest.mark.parametrize("h_up", [False, True], ids=["exact", "one-ulp"])
def test_report_figure_shows_a_constant_end_state_as_its_value(edl_campaign, tmp_path,
                                                               monkeypatch, h_up):  # fmt: skip
    """h exactly 10 km, or one ulp above in some samples: either way a panel 'h: constant',
    beside the histograms of the other end states."""
    import shutil

    from symdyn.montecarlo import plots

    out = tmp_path / "copy"
    shutil.copytree(edl_campaign, out)
    if not h_up:
        table = pq.read_table(storage.chunk_path(out, 0))
        columns = {name: table.column(name).to_numpy().copy() for name in table.column_names}
        columns["h"] = np.full_like(columns["h"], 10_000.0)
        storage.write_chunk(out, 0, columns)
    titles: list[str] = []
    real = plots.plot_histograms

    def spy(*args, **kwargs):
        axes = real(*args, **kwargs)
        titles.extend(ax.get_title() for ax in axes)
        return axes

    monkeypatch.setattr(plots, "plot_histograms", spy)
    result = _invoke("report", str(out), "--plot", str(tmp_path / "f.png"))
    assert result.exit_code == 0, result.output
    assert [t.split(":")[0] for t in titles] == ["t_end", "h", "V", "gamma", "s"]
    assert titles[1] == "h: constant"


def test_force_deletes_only_a_symdyn_campaign(spec_file, tmp_path):
    # --force replaces symdyn's own outputs only: a folder with someone else's _manifest.json
    # (or no manifest at all) is refused, and nothing in it is touched
    for name, content in (("web", '{"name": "my app"}'), ("notes", None)):
        folder = tmp_path / name
        (folder / "chunks").mkdir(parents=True)
        (folder / "chunks" / "chunk-000000.parquet").write_text("mine")
        if content is not None:
            (folder / "_manifest.json").write_text(content)
        before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
        refused = _invoke(*_run_args(spec_file, folder, "4", "--force"))
        assert refused.exit_code == 2, refused.output
        assert "--force deletes only a symdyn campaign" in refused.output
        assert "choose a new --out folder" in refused.output
        assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before
    # an empty folder, or one a failed first run left (an empty chunks/), is not refused
    empty = tmp_path / "empty"
    (empty / "chunks").mkdir(parents=True)
    assert _invoke(*_run_args(spec_file, empty, "4", "--force")).exit_code == 0
    # a symdyn campaign is deleted and run again
    assert _invoke(*_run_args(spec_file, empty, "4", "--force")).exit_code == 0
    assert load_campaign(empty).complete


def test_out_is_created_with_its_parents(spec_file, tmp_path):
    out = tmp_path / "a" / "b" / "campaign"
    assert _invoke(*_run_args(spec_file, out, "4")).exit_code == 0
    assert (out / "_manifest.json").is_file()
