"""Monte-Carlo campaigns end to end: reproducibility, resume, executors, events, statistics.

References: every sample's outcome is checked against scipy.integrate.solve_ivp (DOP853 with a
terminal event) on a few samples; bit-for-bit equality is demanded between runs that differ
only in chunking, workers, executors or interruption; the footprint statistics of a fixed seed
are a regression file (tests/golden/montecarlo, rewritten by ``pytest --update-golden``).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.integrate import solve_ivp

from symdyn import Model, load_model
from symdyn.compiled.compile import has_compiler
from symdyn.errors import CampaignError, CampaignInterrupted, DispersionError
from symdyn.montecarlo import (
    campaign_summary,
    dask_executor,
    load_campaign,
    load_spec,
    run_campaign,
)
from symdyn.montecarlo import runner as runner_module
from symdyn.montecarlo.storage import chunk_path

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "montecarlo"

SPEC = """\
seed = 2026

[simulation]
dt = 0.2
t_final = 600.0
event = "deploy"
start = "entry"

[x0]
gamma = { dist = "normal", mean = -0.2705, std = 0.0017 }
V = { dist = "normal", mean = 5800.0, std = 2.0 }

[params]
beta = { dist = "normal", mean = 146.0, std = 5.0 }
LD = { dist = "uniform", low = 0.22, high = 0.26 }
k_rho = { dist = "truncnorm", mean = 1.0, std = 0.1, low = 0.7, high = 1.3 }

[inputs]
sigma = { dist = "choice", values = [0.9, 1.0, 1.1], weights = [1, 2, 1] }

[report]
footprint = ["s", "V"]
"""


needs_cc = pytest.mark.skipif(not has_compiler(), reason="no C compiler")
BACKENDS = [pytest.param("c", marks=needs_cc), "numpy"]


@pytest.fixture(scope="module")
def model() -> Model:
    return load_model("mars_entry")


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "edl.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def spec(spec_file: Path):
    return load_spec(spec_file)


def _run(model, spec, out, n, **kw):
    return run_campaign(model, spec, n, out, progress=False, **kw)


def _same_bits(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        assert a[k].tobytes() == b[k].tobytes(), f"column {k} differs"


def _tripwire(what: str):
    def tripped(*args, **kwargs):
        raise AssertionError(f"{what} was reached")

    return tripped


@pytest.mark.parametrize("backend", BACKENDS)
def test_result_does_not_depend_on_the_chunk_size(model, spec, tmp_path, backend):
    one = _run(model, spec, tmp_path / "one", 40, chunk=40, backend=backend)
    many = _run(model, spec, tmp_path / "many", 40, chunk=7, backend=backend)
    assert (one.n_chunks, many.n_chunks) == (1, 6)
    a, b = load_campaign(tmp_path / "one"), load_campaign(tmp_path / "many")
    _same_bits(a.columns, b.columns)
    assert a.columns["index"].tolist() == list(range(40))
    assert (a.status == 0).all()  # every sample reached the deployment altitude
    assert a.manifest["backend"]["name"] == {"c": "batch-c", "numpy": "numpy"}[backend]


@needs_cc
def test_kernel_and_numpy_agree_to_rounding(model, spec, tmp_path):
    c = load_campaign(_run(model, spec, tmp_path / "c", 24, backend="c").out).columns
    py = load_campaign(_run(model, spec, tmp_path / "py", 24, backend="numpy").out).columns
    # two code paths (NumPy's ufuncs, the fast C build with FMA and libmvec's 4-ulp vector
    # sin/cos/exp): measured <= 2.7e-15 relative over 256 samples, and as much between the
    # strict and fast C builds at x86-64 v2/v3/baseline; 1e-12 leaves 370 times that
    for k in ("t_end", "V", "gamma", "s"):
        np.testing.assert_allclose(c[k], py[k], rtol=1e-12, atol=0)


def test_outcomes_match_scipy_solve_ivp(model, spec, tmp_path):
    """Five samples re-integrated by DOP853 (rtol 1e-12) from the campaign's own columns."""
    data = load_campaign(_run(model, spec, tmp_path / "ref", 5, backend="numpy").out).columns
    f = model.evaluate
    defaults = model.param_values()
    x0_nominal, u_nominal = model.operating_point_values("entry")
    for i in range(5):
        params = dict(defaults)
        x0, u = x0_nominal.copy(), u_nominal.copy()
        for name, col in data.items():
            section, _, key = name.partition(".")
            if section == "params":
                params[key] = col[i]
            elif section == "x0":
                x0[model.state_names.index(key)] = col[i]
            elif section == "inputs":
                u[model.input_names.index(key)] = col[i]

        def deploy(t, x):
            return x[0] - params["h_deploy"]

        deploy.terminal, deploy.direction = True, -1
        sol = solve_ivp(
            lambda t, x: f(x, u, params, t=t),
            (0.0, 600.0),
            x0,
            method="DOP853",
            rtol=1e-12,
            atol=1e-9,
            events=deploy,
        )
        t_ref, x_ref = sol.t_events[0][0], sol.y_events[0][0]
        # RK4 at dt = 0.2 s over ~1000 steps and the Hermite crossing: errors O(dt^4),
        # measured ~1e-6 s and ~1e-4 m here; the bounds leave a factor of ~100
        assert abs(data["t_end"][i] - t_ref) < 1e-4
        assert abs(data["s"][i] - x_ref[3]) < 1e-2
        assert abs(data["V"][i] - x_ref[1]) < 1e-4
        assert data["h"][i] == pytest.approx(params["h_deploy"], abs=1e-6)


@needs_cc
def test_local_processes_equal_the_serial_run(model, spec_file, spec, tmp_path):
    # workers rebuild the model from its file: load it by path as a user would
    serial = _run(model, spec, tmp_path / "serial", 48, chunk=48)
    pooled = _run(model, spec, tmp_path / "pooled", 48, chunk=10, workers=2)
    assert pooled.n_chunks == 5
    _same_bits(load_campaign(serial.out).columns, load_campaign(pooled.out).columns)


@needs_cc
def test_dask_local_cluster_equals_the_local_run(model, spec, tmp_path):
    pytest.importorskip("distributed")
    local = _run(model, spec, tmp_path / "local", 32, chunk=32)
    with dask_executor(None, n_workers=2) as executor:
        dask = _run(model, spec, tmp_path / "dask", 32, chunk=8, executor=executor)
    assert dask.computed == 4
    _same_bits(load_campaign(local.out).columns, load_campaign(dask.out).columns)


def test_interrupted_run_resumes_to_the_same_bits(model, spec, tmp_path):
    out = tmp_path / "cut"

    def stop_after_two(i: int) -> None:
        if i == 1:
            raise KeyboardInterrupt

    with pytest.raises(CampaignInterrupted) as info:
        _run(model, spec, out, 30, chunk=6, backend="numpy", on_chunk=stop_after_two)
    assert (info.value.done, info.value.total) == (2, 5)
    files = sorted(p.name for p in (out / "chunks").iterdir())
    # whole chunks with their records (size, rows, SHA-256), no temporaries
    assert files == ["_chunk-000000.json", "_chunk-000001.json", "chunk-000000.parquet",
                     "chunk-000001.parquet"]  # fmt: skip
    with pytest.raises(CampaignError, match="missing"):
        load_campaign(out)
    assert load_campaign(out, allow_partial=True).columns["index"].tolist() == list(range(12))
    with pytest.raises(CampaignError, match="already holds a campaign"):
        _run(model, spec, out, 30, backend="numpy")
    with pytest.raises(CampaignError, match="chunk 6"):
        _run(model, spec, out, 30, chunk=5, resume=True)
    resumed = _run(model, spec, out, 30, resume=True)
    assert (resumed.computed, resumed.backend) == (3, "numpy")  # the manifest's backend
    whole = _run(model, spec, tmp_path / "whole", 30, chunk=11, backend="numpy")
    _same_bits(load_campaign(out).columns, load_campaign(whole.out).columns)


def test_sigint_stops_the_cli_and_resume_finishes(model, spec_file, spec, tmp_path):
    out = tmp_path / "sig"
    cmd = [
        sys.executable,
        "-m",
        "symdyn",
        "montecarlo",
        "run",
        "mars_entry",
        "--spec",
        str(spec_file),
        "--n",
        "120",
        "--out",
        str(out),
        "--chunk",
        "2",
        "--backend",
        "numpy",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # a guard against a hang, not a speed test: start-up and two chunks take seconds; 300 s
    # (as the resume's limit below) is far beyond what a slow or loaded machine needs
    deadline = time.monotonic() + 300
    while not chunk_path(out, 1).exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no chunk written within 300 s"
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    # Promptness after Ctrl-C is the feature, so it keeps a bound: the CLI finishes the chunk
    # in hand (2 samples, well under a second here) and writes nothing more. 60 s is sized
    # for a slow or loaded machine, many times that chunk's work; only a CLI that ignored
    # the signal and ran on through its 60 chunks (or hung) would exceed it.
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("the CLI was still running 60 s after SIGINT")
    assert proc.returncode == 130, err
    assert "--resume" in err
    names = [p.name for p in (out / "chunks").iterdir() if p.suffix == ".parquet"]
    records = [p.name for p in (out / "chunks").iterdir() if p.suffix == ".json"]
    assert sorted("_" + n.replace(".parquet", ".json") for n in names) == sorted(records)
    assert names and all(n.startswith("chunk-") for n in names)
    assert len(names) < 60  # it stopped early
    for name in names:  # every file left is a whole chunk
        assert pq.read_table(out / "chunks" / name).column("index").to_numpy().shape == (2,)
    again = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    whole = _run(model, spec, tmp_path / "whole", 120, chunk=64, backend="numpy")
    _same_bits(load_campaign(out).columns, load_campaign(whole.out).columns)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_diverged_samples_are_flagged_not_averaged(tmp_path):
    # x' = x^2 blows up at t = 1/x0: samples with x0 well above 1 diverge before t = 1
    (tmp_path / "blowup.py").write_text(
        textwrap.dedent("""\
        import sympy as sp
        from symdyn import Model, OperatingPoint, State

        def build():
            x = sp.Symbol("x")
            return Model("blowup", [State("x")], [], [], [x**2],
                         operating_points=[OperatingPoint("start", x={"x": 0.5}, u={})])
        """)
    )
    blowup = load_model(tmp_path / "blowup.py")
    spec = load_spec(
        {
            "seed": 3,
            "simulation": {"dt": 0.01, "t_final": 1.0},
            "x0": {"x": {"dist": "uniform", "low": 0.2, "high": 3.0}},
        }
    )
    run = _run(blowup, spec, tmp_path / "out", 200, backend="numpy")
    data = load_campaign(run.out)
    x0, status = data.columns["x0.x"], data.status
    assert (status[x0 > 1.5] == 1).all() and (status[x0 < 0.9] == 2).all()
    assert np.isnan(data.columns["x"][status == 1]).all()
    ok = status == 2
    far = x0 < 0.7  # far from the blow-up RK4 at dt = 0.01 is accurate: x(1) = x0 / (1 - x0)
    np.testing.assert_allclose(data.columns["x"][far], x0[far] / (1 - x0[far]), rtol=1e-6)
    summary = campaign_summary(data)
    assert summary.counts["diverged"] == int((status == 1).sum()) > 0
    assert summary.n_ok == int(ok.sum())
    assert json.loads(json.dumps(summary.to_dict()))["columns"]["x"]["mean"] == pytest.approx(
        data.columns["x"][ok].mean(), rel=1e-12
    )


def test_footprint_statistics_regression(model, spec, tmp_path, update_golden):
    """Mean and covariance of the deployment footprint (s, V) for seed 2026, 256 samples."""
    data = load_campaign(_run(model, spec, tmp_path / "fp", 256).out)
    assert (data.status == 0).all()
    xy = np.column_stack([data.columns["s"], data.columns["V"]])
    got = {
        "n": int(xy.shape[0]),
        "mean": xy.mean(axis=0).tolist(),
        "cov": np.cov(xy.T).ravel().tolist(),
        "t_end_percentiles": np.percentile(data.columns["t_end"], [5, 50, 95]).tolist(),
    }
    path = GOLDEN / "mars_entry-edl-footprint.json"
    if update_golden or not path.exists():
        GOLDEN.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(got, indent=2) + "\n")
        if not update_golden:
            pytest.fail(f"wrote the missing golden file {path}; commit it")
    want = json.loads(path.read_text())
    assert got["n"] == want["n"]
    # The golden file was written on another machine, by whichever engine "auto" found there;
    # here it may be NumPy or the C kernel, built strict or fast at any x86-64 level, with
    # any libm. Measured (AMD EPYC, AVX2, glibc 2.36, gcc 12, NumPy 2.4, scipy 1.17): the
    # statistics of the numpy engine, the strict C build and the fast C builds at x86-64 v3,
    # v2 and baseline (FMA or not, libmvec or scalar libm) differ from this file by at most
    # 4.5e-15 relative, every sample by at most 2.7e-15 (so no sample changes status, and
    # every statistic, percentiles included, is continuous in the samples' values). The
    # draws go through ndtri and truncnorm.ppf, which depend on libm and the scipy version:
    # they are within 1 ulp of the exact quantiles here (checked against mpmath), and
    # moving every draw by 1 ulp moves the statistics by 4.5e-15 at most (a relative
    # change delta of every draw moves them by 16 delta). rtol 1e-12 is 200 times that
    # noise floor, and would still hold with every draw off by 6e-14 relative (~280 ulps,
    # against <= 1 ulp for an accurate ppf). Any change of the integrator, the step, the
    # event location or the sampling moves the statistics far more (RK4's own error in
    # t_end is ~1e-6 s, 5e-9 relative).
    for key in ("mean", "cov", "t_end_percentiles"):
        np.testing.assert_allclose(got[key], want[key], rtol=1e-12, atol=0, err_msg=key)
    # the summary's own footprint ellipses agree with the statistics above
    fp = campaign_summary(data).footprint
    np.testing.assert_allclose(fp[0].center, got["mean"], rtol=1e-12)


# ---------------------------------------------------------------------------- bad input


def test_bad_counts_and_folders(model, spec, tmp_path, monkeypatch):
    for n in (0, -3, 2.5, True):
        with pytest.raises(CampaignError, match="n must be an integer"):
            _run(model, spec, tmp_path / "x", n)
    with pytest.raises(CampaignError, match="chunk must be"):
        _run(model, spec, tmp_path / "x", 10, chunk=0)
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder")
    # refused before any work: a bound on work, not on seconds (the engine, which compiles,
    # and the sampling are tripwires here; the refusal must come before either)
    with monkeypatch.context() as patch:
        for where, name in ((runner_module, "select_engine"), (type(spec.dispersion), "sample")):
            patch.setattr(where, name, _tripwire(f"{where.__name__}.{name}"))
        with pytest.raises(CampaignError, match="cannot write to the output folder"):
            _run(model, spec, blocker / "sub", 10)
    with pytest.raises(CampaignError, match="no campaign to resume"):
        _run(model, spec, tmp_path / "empty", 10, resume=True)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("keep me")
    with pytest.raises(CampaignError, match="not empty"):
        _run(model, spec, tmp_path / "busy", 10)
    # --force replaces symdyn's outputs only: a folder of someone else's is refused
    with pytest.raises(CampaignError, match="--force deletes only a symdyn campaign"):
        _run(model, spec, tmp_path / "busy", 4, force=True, backend="numpy")
    assert [p.name for p in (tmp_path / "busy").iterdir()] == ["notes.txt"]
    assert (tmp_path / "busy" / "notes.txt").read_text() == "keep me"
    # in a campaign's folder --force deletes the campaign and keeps the other files
    _run(model, spec, tmp_path / "mine", 4, backend="numpy")
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    _run(model, spec, tmp_path / "mine", 4, force=True, backend="numpy")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    # a run that failed before its first chunk leaves an empty chunks/: not in the way
    (tmp_path / "failed" / "chunks").mkdir(parents=True)
    assert _run(model, spec, tmp_path / "failed", 4, backend="numpy").computed == 1


@pytest.mark.parametrize(
    "manifest", [None, '{"name": "my app"}', "not json"], ids=["none", "another", "broken"]
)
def test_force_refuses_a_folder_of_user_files_and_deletes_nothing(
    model, spec, tmp_path, monkeypatch, manifest
):
    """run_campaign(force=True) deletes only a symdyn campaign: the guard is the library's."""
    out = tmp_path / "user"
    (out / "chunks").mkdir(parents=True)
    (out / "chunks" / "chunk-000000.parquet").write_text("mine")  # a name symdyn's chunks have
    (out / "notes.txt").write_text("keep me")
    if manifest is not None:
        (out / "_manifest.json").write_text(manifest)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with monkeypatch.context() as patch:  # refused before any work
        for where, name in ((runner_module, "select_engine"), (type(spec.dispersion), "sample")):
            patch.setattr(where, name, _tripwire(f"{where.__name__}.{name}"))
        with pytest.raises(CampaignError) as refused:
            _run(model, spec, out, 4, force=True)
    assert "--force deletes only a symdyn campaign" in str(refused.value)
    assert "choose a new --out folder" in str(refused.value)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == sorted(
        [Path("chunks"), *(p.relative_to(out) for p in before)]
    )


def test_spec_must_fit_the_model(model, tmp_path):
    bad = load_spec(
        {
            "seed": 1,
            "simulation": {"dt": 0.2, "t_final": 10.0},
            "params": {"bta": {"dist": "normal", "mean": 146.0, "std": 5.0}},
        }
    )
    with pytest.raises(DispersionError, match="beta"):
        _run(model, bad, tmp_path / "x", 10)
    assert not (tmp_path / "x").exists()


def test_resume_refuses_another_spec(model, spec, tmp_path):
    _run(model, spec, tmp_path / "r", 4, backend="numpy")
    other = load_spec({**spec.to_dict(), "seed": 7})
    with pytest.raises(CampaignError, match="another spec"):
        _run(model, other, tmp_path / "r", 4, resume=True)


def test_statistics_per_bank_angle(model, spec, tmp_path):
    from symdyn.montecarlo import campaign_summaries

    data = load_campaign(_run(model, spec, tmp_path / "by", 60, backend="numpy").out)
    groups = campaign_summaries(data, "inputs.sigma")
    assert list(groups) == [0.9, 1.0, 1.1]  # the spec's choice values, in order
    assert sum(g.n_samples for g in groups.values()) == 60
    for value, part in groups.items():
        rows = data.columns["inputs.sigma"] == value
        j = part.names.index("s")
        assert part.mean[j] == pytest.approx(data.columns["s"][rows].mean(), rel=1e-12)
        assert part.footprint is not None  # the spec's [report] footprint, per group
    with pytest.raises(CampaignError, match="distinct values"):
        campaign_summaries(data, "params.beta")
    with pytest.raises(CampaignError, match="no column 'nope'"):
        campaign_summaries(data, "nope")


def test_reading_a_campaign_leaves_a_writer_s_temporary_file_alone(model, spec, tmp_path):
    out = _run(model, spec, tmp_path / "live", 4, backend="numpy").out
    writing = out / "chunks" / ".chunk-000001.parquet.abc.tmp"  # a chunk being written elsewhere
    writing.write_bytes(b"partial")
    load_campaign(out)
    assert writing.exists()
    _run(model, spec, out, 4, resume=True)  # the writer cleans up what it left
    assert not writing.exists()


def test_a_model_built_in_python_is_refused_for_workers_before_any_work(decay, decay_spec,
                                                                        tmp_path):  # fmt: skip
    # workers rebuild the model from its file: one built in Python has none
    built = Model(decay.name, states=decay.states, inputs=decay.inputs, params=decay.params,
                  f=list(decay.f))  # fmt: skip
    assert built.source is None
    with pytest.raises(CampaignError, match="built in Python.*with workers=1"):
        run_campaign(built, decay_spec, 8, tmp_path / "w", workers=2, progress=False)
    assert not (tmp_path / "w").exists()  # refused before the folder was made
    done = run_campaign(built, decay_spec, 8, tmp_path / "one", workers=1, progress=False)
    assert done.computed >= 1
