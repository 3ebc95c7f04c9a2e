"""An interrupted run loses nothing: SIGINT and SIGTERM (on 1 and 2 ranks) stop it at the end of a step with a
checkpoint, a summary marked interrupted and a line saying how to go on; kill -9 between two periodic
checkpoints leaves the last one intact. Continued from its checkpoint, the run ends with the same bits, and the
same time series, as a run that was never stopped."""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from psph.launch import psph_command

CASE = ("dam-break-2d", "--steps", "250", "--set", "run.vtu=false")   # about 10 ms a step
TIMEOUT = 300


def state(path: Path) -> dict:
    with h5py.File(path) as f:
        fields = {k: f["state"][k][()] for k in f["state"]}
        step = int(f.attrs["step"])
    order = np.argsort(fields["id"])
    return {"step": step, **{k: v[order] for k, v in fields.items()}}


def assert_same_run(out: Path, reference: Path):
    a, b = state(out / "checkpoint.h5"), state(reference / "checkpoint.h5")
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert (out / "timeseries.csv").read_text() == (reference / "timeseries.csv").read_text()


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reference") / "out"
    r = subprocess.run(psph_command(*CASE, "--out", out, "--quiet"), capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    return out


def start(out: Path, ranks: int, *extra) -> subprocess.Popen:
    """The case in a new process, printing a progress line every step."""
    return subprocess.Popen(psph_command(*CASE, "--out", out, "--set", "run.progress_interval=1e-6", *extra,
                                         ranks=ranks),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def wait_for_step(proc: subprocess.Popen, step: int) -> None:
    """Read progress lines until the run has passed `step` (compiling and loading kernels come first)."""
    deadline = time.monotonic() + TIMEOUT
    for line in proc.stdout:
        if line.startswith("step") and int(line.split()[1]) >= step:
            return
        assert time.monotonic() < deadline, "no progress"
    raise AssertionError(f"the run ended before step {step}: {proc.wait()} {proc.stderr.read()}")


def finish(proc: subprocess.Popen) -> tuple[int, str]:
    _, err = proc.communicate(timeout=TIMEOUT)
    return proc.returncode, err


def restart(out: Path, ranks: int) -> subprocess.CompletedProcess:
    return subprocess.run(psph_command(*CASE, "--restart", out / "checkpoint.h5", "--out", out, "--quiet",
                                       ranks=ranks), capture_output=True, text=True, timeout=TIMEOUT)


@pytest.mark.parametrize("signum, ranks", [
    (signal.SIGINT, 1), (signal.SIGTERM, 1),
    pytest.param(signal.SIGINT, 2, marks=pytest.mark.mpi), pytest.param(signal.SIGTERM, 2, marks=pytest.mark.mpi),
], ids=["sigint-1-rank", "sigterm-1-rank", "sigint-2-ranks", "sigterm-2-ranks"])
def test_signal_stops_cleanly_and_the_run_continues_to_the_same_bits(tmp_path, reference, signum, ranks):
    """Under mpiexec the signal goes to the launcher, which passes it on to every rank (as Ctrl-C in a terminal,
    or a scheduler's SIGTERM at the time limit, reach them)."""
    out = tmp_path / "out"
    proc = start(out, ranks)
    wait_for_step(proc, 30)
    proc.send_signal(signum)
    code, err = finish(proc)
    assert code == 128 + signum, err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and signal.Signals(signum).name in summary["message"]
    stopped_at = state(out / "checkpoint.h5")["step"]
    assert 30 <= stopped_at < 250 and summary["total_steps"] == stopped_at
    hint = [line for line in err.splitlines() if "continue with:" in line]
    assert len(hint) == 1 and f"--restart {out / 'checkpoint.h5'}" in hint[0]   # said once, on 2 ranks too
    r = restart(out, ranks)
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
    assert_same_run(out, reference)


def _rank_pids(out: Path) -> dict[int, int]:
    """{rank: pid} of the psph processes writing to `out` (found by their command lines and MPI environment)."""
    pids = {}
    for proc in Path("/proc").iterdir():
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0")
            if b"psph" in cmd and str(out).encode() in cmd:
                env = dict(e.split(b"=", 1) for e in (proc / "environ").read_bytes().split(b"\0") if b"=" in e)
                if b"PMI_RANK" in env:
                    pids[int(env[b"PMI_RANK"])] = int(proc.name)
        except (OSError, ValueError):
            continue
    return pids


@pytest.mark.mpi
def test_signal_to_one_rank_stops_them_all(tmp_path, reference):
    """A signal that reaches rank 1 alone (a scheduler signalling one process) stops every rank at the same step,
    and rank 0 names it."""
    out = tmp_path / "out"
    proc = start(out, 2)
    wait_for_step(proc, 30)
    pids = _rank_pids(out)
    assert sorted(pids) == [0, 1], pids
    os.kill(pids[1], signal.SIGTERM)
    code, err = finish(proc)
    assert code == 143, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and "SIGTERM" in summary["message"]
    r = restart(out, 1)
    assert r.returncode == 0, r.stderr
    assert_same_run(out, reference)


@pytest.mark.mpi
def test_periodic_checkpoints_on_two_ranks(tmp_path, reference):
    """Checkpoints every few steps on 2 ranks (rank 0's clock decides for all): no rank waits alone, and the
    run ends with the same bits."""
    out = tmp_path / "out"
    r = subprocess.run(psph_command(*CASE, "--out", out, "--quiet", "--set", "run.checkpoint_interval=0.05",
                                    ranks=2), capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert_same_run(out, reference)


def test_kill_between_checkpoints_keeps_the_last_one(tmp_path, reference):
    """kill -9 cannot be caught: what is left is the last periodic checkpoint (written atomically, so a kill in
    the middle of a write leaves the one before), and a lock that no process holds, which the next run reclaims."""
    out = tmp_path / "out"
    proc = start(out, 1, "--set", "run.checkpoint_interval=0.05")
    wait_for_step(proc, 30)
    deadline = time.monotonic() + 60
    while not (out / "checkpoint.h5").exists():
        assert time.monotonic() < deadline and proc.poll() is None, "no periodic checkpoint"
        time.sleep(0.01)
    # A few steps past the first checkpoint, and well before the end: a fixed sleep here let a fast machine
    # finish all 250 steps first.
    wait_for_step(proc, int(next(line for line in proc.stdout if line.startswith("step")).split()[1]) + 3)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.kill()
    proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == -signal.SIGKILL
    assert state(out / "checkpoint.h5")["step"] < 250
    r = restart(out, 1)
    assert r.returncode == 0, r.stderr
    assert "reclaimed the lock" in r.stderr and f"pid {proc.pid}" in r.stderr
    assert_same_run(out, reference)


def test_second_run_into_a_busy_output_is_refused(tmp_path):
    """While a run holds --out, another (even with --overwrite) is refused and changes nothing there."""
    out = tmp_path / "out"
    proc = start(out, 1, "--steps", "100000")   # long enough to outlast the second run on a busy machine
    try:
        wait_for_step(proc, 5)
        case_toml = (out / "case.toml").read_text()
        r = subprocess.run(psph_command("hydrostatic-2d", "--steps", "2", "--out", out, "--overwrite", "--quiet"),
                           capture_output=True, text=True, timeout=TIMEOUT)
        assert r.returncode == 2 and "Traceback" not in r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "in use by a running psph" in lines[0] and f"pid {proc.pid}" in lines[0]
        assert (out / "case.toml").read_text() == case_toml
    finally:
        proc.send_signal(signal.SIGINT)
        code, err = finish(proc)
    assert code == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["case"] == "dam-break-2d" and summary["status"] == "interrupted"


def test_stale_lock_is_reclaimed(tmp_path):
    """A lock file naming a process, but held by none, is what a killed run leaves: the next run takes it over."""
    out = tmp_path / "out"
    out.mkdir()
    (out / ".psph.lock").write_text(json.dumps({"pid": 999999, "host": "elsewhere", "started": "yesterday"}))
    r = subprocess.run(psph_command("hydrostatic-2d", "--steps", "2", "--out", out, "--quiet", "--overwrite"),
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert "psph: warning: reclaimed the lock" in r.stderr and "pid 999999 on elsewhere" in r.stderr
    assert (out / ".psph.lock").read_text() == ""   # released when the run ended


def test_partial_write_of_a_killed_run_is_removed(tmp_path):
    """A temporary file a kill left half-written is cleared away when the run continues (the file it was to
    replace is whole)."""
    out = tmp_path / "out"
    r = subprocess.run(psph_command("hydrostatic-2d", "--steps", "2", "--out", out, "--quiet"),
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    partial = out / "checkpoint.h5.tmp12345"
    partial.write_bytes(b"half an HDF5 file")
    r = subprocess.run(psph_command("hydrostatic-2d", "--steps", "4", "--out", out,
                                    "--restart", out / "checkpoint.h5"), capture_output=True, text=True,
                       timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert not partial.exists() and "removed checkpoint.h5.tmp12345" in r.stdout


def test_resume_line_names_the_same_case_and_overrides():
    from psph.cli import _resume_command

    line = _resume_command(["dam-break-2d", "--dp", "0.01", "--set", "numerics.cfl=0.1", "--overwrite",
                            "--out", "runs/x"], Path("runs/x"), ranks=2)
    assert line == ("mpirun -n 2 psph dam-break-2d --dp 0.01 --set numerics.cfl=0.1 "
                    "--restart runs/x/checkpoint.h5 --out runs/x")
