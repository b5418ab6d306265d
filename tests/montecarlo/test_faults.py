"""Campaigns under faults: signals (no orphan survives), one writer at a time (the lock), and a
disk that fills up or turns read-only mid-run.

References: the bits of an uninterrupted run (every interrupted or failed run must resume to
them exactly) and the processes the operating system lists (psutil).
"""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from click.testing import CliRunner

from symdyn.cli import main
from symdyn.errors import CampaignInterrupted, CampaignLockedError, CampaignWriteError
from symdyn.montecarlo import load_campaign, run_campaign
from symdyn.montecarlo import storage as storage_module
from symdyn.montecarlo.lock import LOCK
from symdyn.montecarlo.storage import chunk_path, record_path

N = 16  # eight chunks of 2 samples, ~0.2 s each with the full decay spec (1500 steps)


def _run(model, spec, out, n=N, **kw):
    kw.setdefault("backend", "numpy")
    return run_campaign(model, spec, n, out, progress=False, **kw)


def _same_bits(out: Path, reference: Path) -> None:
    a, b = load_campaign(out).columns, load_campaign(reference).columns
    assert sorted(a) == sorted(b)
    assert all(a[k].tobytes() == b[k].tobytes() for k in b)


@pytest.fixture(scope="module")
def reference(decay, decay_spec, tmp_path_factory) -> Path:
    """The uninterrupted run, in one chunk (the table does not depend on the chunk size)."""
    out = tmp_path_factory.mktemp("reference") / "whole"
    _run(decay, decay_spec, out, chunk=N)
    return out


def _start(decay_files, out: Path, workers: int) -> subprocess.Popen[str]:
    model_file, spec_file = decay_files
    cmd = [sys.executable, "-m", "symdyn", "montecarlo", "run", str(model_file), "--spec",
           str(spec_file), "--n", str(N), "--chunk", "2", "--out", str(out), "--backend",
           "numpy", "--workers", str(workers), "--no-progress"]  # fmt: skip
    # a session of its own: its process group is all of it, workers and resource tracker
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    # a guard against a hang, not a speed test: start-up and a chunk take a few seconds
    deadline = time.monotonic() + 120
    while not record_path(out, 0).exists():
        if proc.poll() is not None:
            pytest.fail(f"the run ended early: {proc.communicate()}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail("no chunk written within 120 s")
        time.sleep(0.02)
    return proc


def _group(pgid: int) -> list[psutil.Process]:
    found = []
    for p in psutil.process_iter():
        try:
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                found.append(p)
        except (ProcessLookupError, psutil.Error):
            continue
    return found


def _no_survivors(proc: subprocess.Popen[str], family: list[psutil.Process]) -> None:
    """Every process of the run (its descendants when signalled, and its process group) is
    gone within 5 s of the parent's end."""
    _, alive = psutil.wait_procs(family, timeout=5)
    deadline = time.monotonic() + 5
    while _group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive, f"left running: {[p.cmdline() for p in alive]}"
    assert not _group(proc.pid), "a process of the run's group survived"


def _second_writer_is_refused(decay, decay_spec, out: Path, proc: subprocess.Popen[str]) -> None:
    owner = json.loads((out / LOCK).read_text())
    assert owner["pid"] == proc.pid and owner["host"] == socket.gethostname()
    for how in ({"force": True, "chunk": 5}, {"resume": True}):
        with pytest.raises(CampaignLockedError, match=f"process {proc.pid} on") as refused:
            _run(decay, decay_spec, out, **how)
        assert "a second writer would corrupt it" in str(refused.value)
    assert proc.poll() is None  # the first writer runs on, untouched


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["SIGINT", "SIGTERM", "SIGKILL"])  # fmt: skip
def test_a_signal_stops_the_run_leaves_no_orphan_and_resume_gives_the_same_bits(
    decay, decay_spec, decay_files, reference, tmp_path, signum, workers
):
    out = tmp_path / "run"
    proc = _start(decay_files, out, workers)
    family = psutil.Process(proc.pid).children(recursive=True)
    assert len(family) >= (0 if workers == 1 else workers)
    if (signum, workers) == (signal.SIGINT, 1):  # once: a second writer beside a live run
        _second_writer_is_refused(decay, decay_spec, out, proc)
    if signum == signal.SIGINT:
        os.killpg(proc.pid, signum)  # Ctrl-C: the terminal signals the whole group
    else:
        os.kill(proc.pid, signum)  # kill(1): the parent only
    try:
        _, err = proc.communicate(timeout=60)  # a hang guard: it stops at once
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"still running 60 s after {signal.Signals(signum).name}")
    expected = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -signal.SIGKILL}
    assert proc.returncode == expected[signum], err
    if signum != signal.SIGKILL:
        assert "--resume" in err and "Traceback" not in err
        assert not (out / LOCK).exists()  # released on the way out
    _no_survivors(proc, family)
    assert not list((out / "chunks").glob(".chunk-*.tmp")) or signum == signal.SIGKILL
    if signum == signal.SIGKILL:  # its lock is left behind, stale: taken over with a warning
        with pytest.warns(UserWarning, match="no longer runs: taking it over"):
            _run(decay, decay_spec, out, resume=True)
    else:
        _run(decay, decay_spec, out, resume=True)
    _same_bits(out, reference)


def test_a_lock_of_a_live_process_of_another_host_or_a_dead_one(decay, decay_fast_spec, tmp_path):
    out = tmp_path / "locked"
    (out / "chunks").mkdir(parents=True)
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = {"pid": sleeper.pid, "host": socket.gethostname(), "started": "then"}
        (out / LOCK).write_text(json.dumps(lock))
        with pytest.raises(CampaignLockedError, match=f"process {sleeper.pid} on"):
            _run(decay, decay_fast_spec, out, 4)
    finally:
        sleeper.kill()
        sleeper.wait()
    (out / LOCK).write_text(json.dumps({**lock, "host": "elsewhere.example"}))
    with pytest.raises(CampaignLockedError, match=f"if it has ended, delete {out / LOCK}"):
        _run(decay, decay_fast_spec, out, 4)
    (out / LOCK).write_text(json.dumps(lock))  # the sleeper is gone: a stale lock
    with pytest.warns(UserWarning, match=f"process {sleeper.pid} .* no longer runs"):
        assert _run(decay, decay_fast_spec, out, 4).computed == 1
    assert not (out / LOCK).exists()


# ----------------------------------------------------------------- disk full, read-only


def _failing_write(monkeypatch, at: int, code: int) -> None:
    real = storage_module.atomic_write_all

    def write(files):
        if Path(files[0][0]).name == f"chunk-{at:06d}.parquet":
            raise OSError(code, os.strerror(code), str(files[0][0]))
        return real(files)

    monkeypatch.setattr(storage_module, "atomic_write_all", write)


@pytest.mark.parametrize(
    ("code", "workers"),
    [(errno.ENOSPC, 1), (errno.EROFS, 1), (errno.EACCES, 1),
     pytest.param(errno.ENOSPC, 2, marks=pytest.mark.slow)],
    ids=["ENOSPC", "EROFS", "EACCES", "ENOSPC-2-workers"],
)  # fmt: skip
def test_a_failed_chunk_write_stops_cleanly_and_resume_continues(
    decay, decay_fast_spec, tmp_path, monkeypatch, code, workers
):
    out = tmp_path / "full"
    with monkeypatch.context() as patch:
        _failing_write(patch, at=3, code=code)
        with pytest.raises(CampaignWriteError) as caught:
            _run(decay, decay_fast_spec, out, 16, chunk=2, workers=workers)
    error = caught.value
    assert error.errno == code and error.filename == str(chunk_path(out, 3))
    message = str(error)
    assert str(chunk_path(out, 3)) in message and os.strerror(code) in message
    assert errno.errorcode[code] in message and "--resume" in message
    assert ("free some space" in message) == (code == errno.ENOSPC)
    names = sorted(p.name for p in (out / "chunks").iterdir())
    kept = sorted({int(name.lstrip("_")[6:12]) for name in names})  # in any order
    expected = [
        f"{pre}chunk-{i:06d}.{s}" for i in kept for pre, s in (("_", "json"), ("", "parquet"))
    ]
    assert names == sorted(expected)
    assert 3 not in kept and (workers > 1 or kept == [0, 1, 2])
    assert not (out / LOCK).exists()  # released; no temporaries (listing above)
    assert _workers_gone()
    load_campaign(out, allow_partial=True)  # what is kept verifies
    assert _run(decay, decay_fast_spec, out, 16, resume=True).computed == 8 - len(kept)
    whole = _run(decay, decay_fast_spec, tmp_path / "whole", 16)
    _same_bits(out, whole.out)


def _workers_gone() -> bool:
    """No worker process of ours is left within 5 s (multiprocessing's resource tracker, one
    per process and kept for its life, is not a worker)."""
    children = [p for p in psutil.Process().children(recursive=True)
                if "resource_tracker" not in " ".join(p.cmdline())]  # fmt: skip
    _, alive = psutil.wait_procs(children, timeout=5)
    return not alive


def test_a_read_only_folder_mid_run(decay, decay_fast_spec, tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root ignores file permissions (the EACCES case is simulated above)")
    out = tmp_path / "ro"

    def freeze(i: int) -> None:
        if i == 1:
            (out / "chunks").chmod(0o555)

    try:
        with pytest.raises(CampaignWriteError, match="make the folder writable"):
            _run(decay, decay_fast_spec, out, 16, chunk=2, on_chunk=freeze)
    finally:
        (out / "chunks").chmod(0o755)
    assert _run(decay, decay_fast_spec, out, 16, resume=True).computed == 6


def test_cli_disk_full_exits_1_with_one_message(decay_files, tmp_path, monkeypatch):
    model_file, _ = decay_files
    spec = tmp_path / "fast.toml"
    spec.write_text("seed = 5\n[simulation]\ndt = 0.01\nt_final = 1.0\n"
                    '[x0]\nx = { dist = "uniform", low = 0.5, high = 2.0 }\n')  # fmt: skip
    _failing_write(monkeypatch, at=1, code=errno.ENOSPC)
    out = tmp_path / "cli"
    result = CliRunner().invoke(main, ["montecarlo", "run", str(model_file), "--spec", str(spec),
                                       "--n", "8", "--chunk", "2", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 1, result.output
    assert "No space left on device" in result.output and "--resume" in result.output
    assert "Traceback" not in result.output and "Usage:" not in result.output


def test_interrupt_before_the_first_chunk_leaves_a_resumable_folder(
    decay, decay_fast_spec, tmp_path, monkeypatch
):
    """Ctrl-C while the run starts (here: as the chunks are verified) is an interruption with
    the resume hint, never a bare KeyboardInterrupt, and the lock is released."""
    out = tmp_path / "early"
    _run(decay, decay_fast_spec, out, 8, chunk=2, on_chunk=lambda i: None)
    chunk_path(out, 3).unlink()
    record_path(out, 3).unlink()
    from symdyn.montecarlo import runner as runner_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner_module, "verified_chunks", interrupted)
    with pytest.raises(CampaignInterrupted, match="finish with --resume") as info:
        _run(decay, decay_fast_spec, out, 8, resume=True)
    assert info.value.signum == signal.SIGINT and not (out / LOCK).exists()
    monkeypatch.undo()
    assert _run(decay, decay_fast_spec, out, 8, resume=True).computed == 1


@pytest.mark.slow
def test_a_trillion_samples_start_at_once_and_stop_on_ctrl_c(decay_files, tmp_path):
    """--n 10^12 (2.4e8 chunks): the first chunks are written as for a small run, Ctrl-C
    stops it with exit 130 and the resume hint, and --resume continues the same campaign."""
    model_file, spec_file = decay_files
    out = tmp_path / "trillion"
    cmd = [sys.executable, "-m", "symdyn", "montecarlo", "run", str(model_file), "--spec",
           str(spec_file), "--n", str(10**12), "--out", str(out), "--backend", "numpy",
           "--no-progress"]  # fmt: skip
    for attempt, extra in enumerate(([], ["--resume"])):
        proc = subprocess.Popen([*cmd, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)  # fmt: skip
        deadline = time.monotonic() + 120  # a hang guard: a chunk of 4096 takes about a second
        while not record_path(out, attempt).exists():
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                pytest.fail(f"no chunk {attempt} within 120 s: {proc.communicate()}")
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=60)  # a hang guard: it stops within a chunk
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            pytest.fail("still running 60 s after SIGINT")
        assert proc.returncode == 130, err
        assert "finish with --resume" in err and "Aborted" not in err
    manifest = json.loads((out / "_manifest.json").read_text())
    assert (manifest["n"], manifest["n_chunks"]) == (10**12, -(-(10**12) // 4096))
    assert load_campaign(out, allow_partial=True).columns["index"][-1] >= 2 * 4096 - 1
