"""A campaign folder is a Parquet dataset that other tools read; old NPZ folders convert.

References: the table symdyn reads back (:func:`load_campaign`, which verifies every file)
against what pandas, pyarrow and Dask read from the same folder without symdyn (and polars and
DuckDB where installed); the conversion against the NPZ arrays read by ``numpy.load`` itself.

``tests/golden/montecarlo/npz-campaign-v2`` is a campaign written by symdyn at commit 52d7daa,
the last one with the NPZ format: ``symdyn montecarlo run mars_entry --spec
models/mars_entry_edl.toml --n 12 --chunk 4 --backend numpy`` (its manifest names the
checkout it ran from).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

import symdyn.montecarlo.convert as convert_module
from symdyn import load_model
from symdyn.cli import main
from symdyn.errors import CampaignDataError, CampaignError
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.chunkfile import encode_chunk
from symdyn.montecarlo.convert import convert_campaign
from symdyn.montecarlo.storage import MANIFEST, chunk_path

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "montecarlo" / "npz-campaign-v2"
N, CHUNK = 12, 4


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """The golden campaign's run, written now (Parquet): mars_entry's EDL spec, 12 samples."""
    out = tmp_path_factory.mktemp("pq") / "edl"
    model, spec = load_model("mars_entry"), load_spec(ROOT / "models" / "mars_entry_edl.toml")
    run_campaign(model, spec, N, out, chunk=CHUNK, backend="numpy", progress=False)
    return out


def _same(frame_columns: dict[str, np.ndarray], data) -> None:
    assert list(frame_columns) == data.keys()
    for name in data.keys():
        got = frame_columns[name]
        assert got.dtype == data[name].dtype, name
        np.testing.assert_array_equal(got, data[name], strict=True)  # stored exactly


def test_pandas_reads_the_folder_as_the_campaign_table(campaign):
    pd = pytest.importorskip("pandas")
    frame = pd.read_parquet(campaign)
    data = load_campaign(campaign)
    assert len(frame) == N
    _same({k: frame[k].to_numpy() for k in frame.columns}, data)


def test_pyarrow_and_dask_read_it_too(campaign):
    data = load_campaign(campaign)
    table = pq.read_table(campaign)
    _same({k: table.column(k).to_numpy() for k in table.column_names}, data)
    dd = pytest.importorskip("dask.dataframe")
    frame = dd.read_parquet(str(campaign)).compute()
    _same({k: frame[k].to_numpy() for k in frame.columns}, data)


def test_polars_and_duckdb_read_the_chunk_files_by_glob(campaign):
    data = load_campaign(campaign)
    pattern = str(campaign / "chunks" / "*.parquet")
    pl = pytest.importorskip("polars")
    frame = pl.read_parquet(pattern)
    _same({k: frame[k].to_numpy() for k in frame.columns}, data)
    duckdb = pytest.importorskip("duckdb")
    query = f"select count(*), sum(t_end) from read_parquet('{pattern}')"
    count, total = duckdb.sql(query).fetchall()[0]
    # a sum of 12 positive times: duckdb's order of addition may differ from NumPy's by an ulp
    # of each partial sum, so 12 eps relative bounds the difference
    assert count == N and abs(total - data["t_end"].sum()) <= 12 * np.finfo(float).eps * total


def test_a_chunk_file_names_its_campaign_and_is_deterministic(campaign):
    manifest = json.loads((campaign / MANIFEST).read_text())
    meta = pq.read_schema(chunk_path(campaign, 1)).metadata
    assert meta[b"symdyn.campaign"].decode() == manifest["key"]
    assert meta[b"symdyn.chunk"] == b"1"
    table = pq.read_table(chunk_path(campaign, 1))
    columns = {k: table.column(k).to_numpy() for k in table.column_names}
    # the writer's options are fixed: the same columns give the file's bytes again
    assert encode_chunk(columns, manifest["key"], 1) == chunk_path(campaign, 1).read_bytes()


def test_a_reader_beside_a_running_campaign_sees_only_whole_chunks(campaign, tmp_path):
    pd = pytest.importorskip("pandas")
    out = tmp_path / "partial"
    shutil.copytree(campaign, out)
    chunk_path(out, 2).unlink()
    (out / "chunks" / "_chunk-000002.json").unlink()
    (out / "chunks" / ".chunk-000002.parquet.abc.tmp").write_bytes(b"half")  # being written
    (out / "_writer.lock").write_text("{}")
    assert pd.read_parquet(out)["index"].tolist() == list(range(2 * CHUNK))


# ---------------------------------------------------------------- the NPZ format, converted


@pytest.fixture
def legacy(tmp_path) -> Path:
    out = tmp_path / "old"
    shutil.copytree(GOLDEN, out)
    return out


def _npz_columns(folder: Path) -> dict[str, np.ndarray]:
    files = [np.load(folder / "chunks" / f"chunk-{i:06d}.npz") for i in range(N // CHUNK)]
    return {name: np.concatenate([f[name] for f in files]) for name in files[0].files}


def test_an_npz_folder_is_refused_with_how_to_convert_it(legacy):
    with pytest.raises(CampaignError, match=r"NPZ format.*symdyn montecarlo convert"):
        load_campaign(legacy)
    result = CliRunner().invoke(main, ["montecarlo", "report", str(legacy)])
    assert result.exit_code == 2 and "symdyn montecarlo convert" in result.output


def test_conversion_keeps_every_value_and_the_key(legacy, campaign):
    old = _npz_columns(legacy)
    key = json.loads((legacy / "manifest.json").read_text())["key"]
    assert convert_campaign(legacy) == N // CHUNK
    data = load_campaign(legacy)
    assert data.manifest["key"] == key and data.manifest["converted_from"]
    assert sorted(p.name for p in legacy.rglob("*") if p.is_file()) == sorted(
        [MANIFEST] + [f"{pre}chunk-{i:06d}.{s}" for i in range(3)
                      for pre, s in (("_", "json"), ("", "parquet"))]
    )  # fmt: skip
    for name, values in old.items():  # copies: exactly the NPZ arrays, dtypes included
        np.testing.assert_array_equal(data[name], values, strict=True)
    # and the numbers are those this version computes for the same run: rtol 1e-9, because
    # the golden file was computed on one machine and this run on another may round exp,
    # sqrt and the event's location differently in the last place, which ~1000 RK4 steps
    # amplify by far less than 1e6
    fresh = load_campaign(campaign)
    np.testing.assert_array_equal(data.status, fresh.status)
    for name in ("t_end", "h", "V", "s"):
        np.testing.assert_allclose(data[name], fresh[name], rtol=1e-9)
    assert convert_campaign(legacy) == 0  # a Parquet campaign: nothing to do


def test_cli_convert(legacy):
    runner = CliRunner()
    first = runner.invoke(main, ["montecarlo", "convert", str(legacy)])
    assert first.exit_code == 0 and "converted 3 chunks" in first.output, first.output
    again = runner.invoke(main, ["montecarlo", "convert", str(legacy)])
    assert again.exit_code == 0 and "nothing to convert" in again.output
    report = runner.invoke(main, ["montecarlo", "report", str(legacy)])
    assert report.exit_code == 0 and "12 samples" in report.output
    empty = runner.invoke(main, ["montecarlo", "convert", str(legacy.parent / "nothing")])
    assert empty.exit_code == 2 and "not a campaign folder" in empty.output


def test_a_damaged_npz_chunk_stops_the_conversion_and_nothing_is_removed(legacy):
    path = legacy / "chunks" / "chunk-000001.npz"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    before = {p: p.read_bytes() for p in legacy.rglob("*") if p.is_file()}
    result = CliRunner().invoke(main, ["montecarlo", "convert", str(legacy)])
    assert result.exit_code == 1 and "chunk-000001.npz is damaged" in result.output
    assert "SHA-256 differs" in result.output
    # every chunk is checked before anything is written: the folder is as it was
    assert {p: p.read_bytes() for p in legacy.rglob("*") if p.is_file()} == before


def test_an_interrupted_conversion_finishes_when_run_again(legacy, monkeypatch):
    old = _npz_columns(legacy)

    def interrupted(out, n_chunks):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(convert_module, "_remove_old", interrupted)
        with pytest.raises(KeyboardInterrupt):
            convert_campaign(legacy)
    assert (legacy / MANIFEST).is_file() and (legacy / "manifest.json").is_file()
    assert convert_campaign(legacy) == 0  # only the old files were left to remove
    assert not (legacy / "manifest.json").exists()
    data = load_campaign(legacy)
    for name, values in old.items():
        np.testing.assert_array_equal(data[name], values, strict=True)


def test_force_replaces_an_npz_campaign(legacy):
    model, spec = load_model("mars_entry"), load_spec(ROOT / "models" / "mars_entry_edl.toml")
    with pytest.raises(CampaignError, match="symdyn montecarlo convert"):
        run_campaign(model, spec, 4, legacy, chunk=4, backend="numpy", resume=True,
                     progress=False)  # fmt: skip
    run_campaign(model, spec, 4, legacy, chunk=4, backend="numpy", force=True, progress=False)
    assert sorted(p.name for p in legacy.rglob("*") if p.is_file()) == [
        "_chunk-000000.json", MANIFEST, "chunk-000000.parquet"
    ]  # fmt: skip
    assert len(load_campaign(legacy)) == 4


def test_a_not_parquet_chunk_is_named(campaign, tmp_path):
    out = tmp_path / "bad"
    shutil.copytree(campaign, out)
    chunk_path(out, 0).write_bytes(b"PK\x03\x04 an npz file under a Parquet name")
    with pytest.raises(CampaignDataError, match="not a Parquet file"):
        load_campaign(out)
