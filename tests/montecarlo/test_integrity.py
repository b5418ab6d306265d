"""A campaign folder checks itself: chunk checksums and rows, the manifest's key, start-up
independent of n, memory checked up front, and a report that always shows its status table.

References: the bytes of an undamaged run (every repair must give them back exactly, the
chunk files and the table) and hashlib's SHA-256 of the files.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from symdyn.cli import main
from symdyn.errors import CampaignDataError, CampaignError, CampaignInterrupted
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo import memory as memory_module
from symdyn.montecarlo.integrity import campaign_key
from symdyn.montecarlo.memory import chunk_bytes, required_memory
from symdyn.montecarlo.storage import chunk_path, record_path, write_chunk

N, CHUNK = 40, 8  # five chunks


def _run(model, spec, out, n=N, **kw):
    kw.setdefault("backend", "numpy")
    return run_campaign(model, spec, n, out, progress=False, **kw)


def _files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "chunks").iterdir())}


@pytest.fixture(scope="module")
def pristine(decay, decay_fast_spec, tmp_path_factory) -> Path:
    """An undamaged campaign, the reference every repaired copy must equal bit for bit."""
    out = tmp_path_factory.mktemp("pristine") / "c"
    _run(decay, decay_fast_spec, out, chunk=CHUNK)
    return out


@pytest.fixture
def copy(pristine, tmp_path) -> Path:
    out = tmp_path / "copy"
    shutil.copytree(pristine, out)
    return out


def test_every_chunk_has_its_checksum_and_rows_and_the_manifest_its_key(pristine):
    manifest = json.loads((pristine / "_manifest.json").read_text())
    assert manifest["key"] == campaign_key(manifest)
    assert not (pristine / "_writer.lock").exists()  # released at the end of the run
    for i in range(5):
        record = json.loads(record_path(pristine, i).read_text())
        data = chunk_path(pristine, i).read_bytes()
        assert record["sha256"] == hashlib.sha256(data).hexdigest()
        assert (record["chunk"], record["start"], record["stop"], record["rows"]) == (
            i, 8 * i, 8 * i + 8, 8
        )  # fmt: skip
        assert record["bytes"] == len(data) and record["campaign"] == manifest["key"]


def _truncate(out: Path) -> None:
    path = chunk_path(out, 2)
    path.write_bytes(path.read_bytes()[:-100])


def _empty(out: Path) -> None:
    chunk_path(out, 2).write_bytes(b"")


def _flip(out: Path) -> None:
    path = chunk_path(out, 2)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01  # one bit of one byte, in the middle of an array
    path.write_bytes(bytes(data))


def _not_parquet(out: Path) -> None:
    chunk_path(out, 2).write_text("this is not a Parquet file\n")


def _duplicate(out: Path) -> None:
    shutil.copyfile(chunk_path(out, 0), chunk_path(out, 2))


def _duplicate_with_record(out: Path) -> None:
    shutil.copyfile(chunk_path(out, 0), chunk_path(out, 2))
    shutil.copyfile(record_path(out, 0), record_path(out, 2))


def _wrong_rows(out: Path) -> None:
    # a well-formed file with its own valid record, but 5 rows where the chunk has 8
    table = pq.read_table(chunk_path(out, 2))
    columns = {k: table.column(k).to_numpy()[:5] for k in table.column_names}
    write_chunk(out, 2, columns)


def _no_record(out: Path) -> None:
    record_path(out, 2).unlink()


DAMAGE = {
    "truncated": (_truncate, "truncated"),
    "empty": (_empty, "empty"),
    "flipped-byte": (_flip, "SHA-256 differs"),
    "not-parquet": (_not_parquet, "not a Parquet file"),
    "duplicate": (_duplicate, "a copy of chunk 0"),
    "duplicate-with-record": (_duplicate_with_record, "record is that of chunk 0"),
    "wrong-rows": (_wrong_rows, "holds samples 16 .. 20, not 16 .. 23"),
    "no-record": (_no_record, "no checksum record"),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_chunk_is_named_and_resume_repairs_it_bit_for_bit(
    decay, decay_fast_spec, pristine, copy, damage
):
    spoil, problem = DAMAGE[damage]
    spoil(copy)
    with pytest.raises(CampaignDataError) as caught:
        load_campaign(copy)
    message = str(caught.value)
    assert str(chunk_path(copy, 2)) in message and problem in message, message
    assert "symdyn montecarlo run ... --resume" in message
    assert caught.value.path == str(chunk_path(copy, 2))
    with pytest.raises(CampaignDataError):  # a partial read checks the chunks as well
        load_campaign(copy, allow_partial=True)
    with pytest.warns(UserWarning, match="chunk-000002.parquet is damaged"):
        resumed = _run(decay, decay_fast_spec, copy, resume=True)
    assert resumed.computed == 1  # that chunk, and only it
    assert _files(copy) == _files(pristine)  # the same bytes, records included
    a, b = load_campaign(copy).columns, load_campaign(pristine).columns
    assert all(a[k].tobytes() == b[k].tobytes() for k in b)


def test_a_chunk_file_beyond_the_campaign_is_refused_and_removed_by_resume(
    decay, decay_fast_spec, pristine, copy
):
    shutil.copyfile(chunk_path(copy, 4), chunk_path(copy, 5))
    with pytest.raises(CampaignDataError, match="beyond the campaign's 5 chunks"):
        load_campaign(copy)
    with pytest.warns(UserWarning, match="beyond the campaign's 5 chunks"):
        assert _run(decay, decay_fast_spec, copy, resume=True).computed == 0
    assert _files(copy) == _files(pristine)


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        ({"n_chunks": 3}, "n_chunks is 3, but n = 40 in chunks of 8 makes 5"),
        ({"n": 24, "n_chunks": 3}, "do not match its key"),  # consistent, but not the run's
        ({"chunk": 20, "n_chunks": 2}, "do not match its key"),
        ({"n": 0}, "n is 0, not an integer >= 1"),
    ],
    ids=["n_chunks", "n-and-n_chunks", "chunk", "n-zero"],
)
def test_a_hand_edited_manifest_never_passes_for_a_complete_campaign(
    decay, decay_fast_spec, copy, edit, problem
):
    # half the chunks gone, then the manifest edited so that the rest would look complete
    for i in (3, 4):
        chunk_path(copy, i).unlink()
        record_path(copy, i).unlink()
    path = copy / "_manifest.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **edit}, indent=2))
    for partial in (False, True):
        with pytest.raises(CampaignDataError, match="manifest") as caught:
            load_campaign(copy, allow_partial=partial)
        assert problem in str(caught.value) and str(path) in str(caught.value)
    with pytest.raises(CampaignDataError, match=problem.split(",")[0]):
        _run(decay, decay_fast_spec, copy, n=edit.get("n", N) or N, resume=True)


def test_cli_report_names_a_damaged_chunk_and_resume_repairs_it(decay_files, pristine, copy):
    model_file, _ = decay_files
    _flip(copy)
    runner = CliRunner()
    report = runner.invoke(main, ["montecarlo", "report", str(copy)])
    assert report.exit_code == 1, report.output
    assert "chunk-000002.parquet is damaged" in report.output and "--resume" in report.output
    assert "Traceback" not in report.output
    spec = copy.parent / "fast.toml"
    spec.write_text(
        "seed = 5\n[simulation]\ndt = 0.01\nt_final = 1.0\n"
        '[x0]\nx = { dist = "uniform", low = 0.5, high = 2.0 }\n'
        '[params]\nk = { dist = "normal", mean = 1.0, std = 0.05 }\n'
    )
    again = runner.invoke(main, ["montecarlo", "run", str(model_file), "--spec", str(spec),
                                 "--n", str(N), "--out", str(copy), "--resume"])  # fmt: skip
    assert again.exit_code == 0, again.output
    assert "1 chunk computed now" in again.output and "is damaged" in again.output
    assert _files(copy) == _files(pristine)
    assert runner.invoke(main, ["montecarlo", "report", str(copy)]).exit_code == 0


# ------------------------------------------------------------------- report's status table


def test_without_an_event_the_report_shows_the_codes_of_the_data_files(pristine):
    data = load_campaign(pristine)
    assert set(data.status.tolist()) == {2}  # no event: every sample ends no_event (2)
    text = CliRunner().invoke(main, ["montecarlo", "report", str(pristine)]).output
    row = next(line.split() for line in text.splitlines() if line.split()[:1] == ["no_event"])
    assert row == ["no_event", "2", str(N)]
    assert "statistics over the 40 samples with status no_event (2)" in text
    as_json = json.loads(
        CliRunner().invoke(main, ["montecarlo", "report", str(pristine), "--format", "json"]).output
    )
    codes = {s["name"]: s["code"] for s in as_json["statuses"]}
    assert codes["no_event"] == 2 and codes["event"] == 0 and as_json["n_ok"] == N


def test_a_campaign_where_no_sample_reaches_the_event_still_shows_its_table(decay, tmp_path):
    # x0 >= 0.5 and k ~ 1: x(1 s) >= 0.18 stays above 0.1, so no sample reaches the event
    spec = load_spec({"seed": 5, "simulation": {"dt": 0.01, "t_final": 1.0, "event": "low"},
                      "x0": {"x": {"dist": "uniform", "low": 0.5, "high": 2.0}},
                      "report": {"footprint": ["x", "t_end"]}})  # fmt: skip
    out = _run(decay, spec, tmp_path / "never", 16).out
    assert set(load_campaign(out).status.tolist()) == {2}
    for fmt in ("text", "json"):
        result = CliRunner().invoke(main, ["montecarlo", "report", str(out), "--format", fmt])
        assert result.exit_code == 0, result.output
        if fmt == "text":
            assert result.output.startswith("16 samples\n  status")
            assert "no footprint (x, t_end): it needs 3 samples with status event" in result.output
        else:
            report = json.loads(result.output)
            assert report["n_ok"] == 0 and report["footprint"] is None
            assert "no footprint" in report["notes"][0]


def test_the_status_table_comes_first_when_the_statistics_fail(pristine, monkeypatch):
    from symdyn.montecarlo import report as report_module

    def fails(*args, **kwargs):
        raise CampaignError("statistics impossible here")

    monkeypatch.setattr(report_module, "campaign_summary", fails)
    result = CliRunner().invoke(main, ["montecarlo", "report", str(pristine)])
    assert result.exit_code == 2
    assert result.stdout.startswith(f"{N} samples\n  status")
    assert "statistics impossible here" in result.output


# -------------------------------------------------------------- start-up and memory up front


def test_start_up_does_no_work_per_chunk_of_n(decay, decay_fast_spec, tmp_path):
    """10^15 samples in chunks of 8: 1.25e14 chunks, so anything built per chunk before the
    first one (a list of tasks, a scan of every chunk's file) would never finish."""

    def stop(i: int) -> None:
        raise KeyboardInterrupt

    out = tmp_path / "huge"
    with pytest.raises(CampaignInterrupted) as info:
        _run(decay, decay_fast_spec, out, n=10**15, chunk=8, on_chunk=stop)
    assert (info.value.done, info.value.total) == (1, 125_000_000_000_000)
    assert load_campaign(out, allow_partial=True).columns["index"].tolist() == list(range(8))
    manifest = (out / "_manifest.json").read_text()
    assert len(manifest) < 10_000  # no per-chunk state in the manifest


def test_a_chunk_too_large_for_the_memory_is_refused_before_any_work(
    decay, decay_fast_spec, tmp_path, monkeypatch
):
    # the verdict must not depend on this machine's free memory: 1 GiB, said the system
    monkeypatch.setattr(memory_module, "available_memory", lambda: 2**30)
    need = chunk_bytes(decay, decay_fast_spec, 10**7)
    assert need > 2**30  # the requirement, a closed form of the sizes
    with pytest.raises(CampaignError, match="chunk = 10000000 samples is too large") as caught:
        _run(decay, decay_fast_spec, tmp_path / "big", n=10**7, chunk=10**7)
    message = str(caught.value)
    suggested = int(message.split("--chunk ")[-1].split()[0])
    assert suggested % 32 == 0  # a multiple of the kernel's block
    assert required_memory(decay, decay_fast_spec, suggested, 1) <= 2**29  # half of it
    assert not (tmp_path / "big" / "_manifest.json").exists()  # refused before the manifest
    # two workers need two chunks' work (and the parent's chunks in flight): refused sooner
    per_worker = required_memory(decay, decay_fast_spec, 1000, 2)
    assert per_worker > 2 * chunk_bytes(decay, decay_fast_spec, 1000)
    monkeypatch.setattr(memory_module, "available_memory", lambda: 10**15)
    assert _run(decay, decay_fast_spec, tmp_path / "ok", n=16, chunk=16).computed == 1
