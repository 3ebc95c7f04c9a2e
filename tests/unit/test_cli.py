"""`psph` on the command line, in a subprocess: listing, the files of a short run, and a bit-identical
restart (bad input has its own suite in tests/bad_input)."""

import json
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.launch import psph_command

BUILTINS = ("dam-break-2d", "poiseuille-2d", "taylor-green-2d", "hydrostatic-2d", "hydrostatic-3d")
TIMEOUT = 120  # s: a few steps take ~5-10 s including numba start-up


def psph(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(psph_command(*args), capture_output=True, text=True, timeout=TIMEOUT, cwd=cwd)


def last_snapshot(out: Path) -> Path:
    snaps = sorted((out / "snapshots").glob("snap_*.h5"))
    assert snaps, f"no snapshots in {out}"
    return snaps[-1]


def read_state(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        p = f["particles"]
        order = np.argsort(p["id"][()], kind="stable")
        state = {k: p[k][()][order] for k in ("id", "pos", "vel", "rho")}
        state["step"] = int(f.attrs["step"])
        state["time"] = float(f.attrs["time"])
    return state


# ---- listing --------------------------------------------------------------------------------

def test_list_shows_the_builtin_cases():
    r = psph("--list")
    assert r.returncode == 0, r.stderr
    names = [line.split()[0] for line in r.stdout.splitlines() if line.strip()]
    assert set(BUILTINS) <= set(names)
    assert sorted(names) == sorted(builtin_cases())
    assert "Martin & Moyce" in r.stdout  # descriptions are shown


def test_keys_prints_every_section_and_key():
    r = psph("--keys")
    assert r.returncode == 0, r.stderr
    for section in ("[case]", "[domain]", "[fluid]", "[numerics]", "[run]", "[walls]", "[coupling]", "[contact]",
                    "[clapping]"):
        assert section in r.stdout
    for key in ("dp", "sound_speed", "kernel", "t_end", "rho0", "open_sides"):
        assert any(line.split()[:1] == [key] for line in r.stdout.splitlines()), key
    assert "required" in r.stdout


def test_help_names_the_options():
    r = psph("--help")
    assert r.returncode == 0
    for option in ("--dp", "--t-end", "--steps", "--out", "--set", "--restart", "--overwrite", "--list"):
        assert option in r.stdout


# ---- a short real run -----------------------------------------------------------------------

SUMMARY_KEYS = ("case", "dim", "n_particles", "n_ranks", "steps", "t_end", "wall_seconds",
                "particle_steps_per_second", "peak_memory_bytes", "status", "metrics")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """hydrostatic-2d for 5 steps (one run shared by the output checks below)."""
    out = tmp_path_factory.mktemp("short") / "out"
    r = psph("hydrostatic-2d", "--steps", 5, "--out", out, "--quiet")
    return r, out


def test_short_run_exits_cleanly(short_run):
    r, _ = short_run
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    assert "step " not in r.stdout  # --quiet: no progress lines


def test_short_run_summary(short_run):
    _, out = short_run
    summary = json.loads((out / "summary.json").read_text())
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    assert not missing
    assert summary["case"] == "hydrostatic-2d"
    assert summary["dim"] == 2
    assert summary["status"] == "completed"
    assert summary["steps"] == 5
    assert summary["n_ranks"] == 1
    assert summary["n_particles"] > 0
    assert summary["t_end"] > 0 and summary["wall_seconds"] > 0
    assert summary["particle_steps_per_second"] > 0 and summary["peak_memory_bytes"] > 0
    # the steady step time leaves out the first step (kernel loading) and the output: 4 of them fit the wall time
    assert 0 < 4 * summary["steady_seconds_per_step"] < summary["wall_seconds"]
    assert isinstance(summary["metrics"], dict) and summary["metrics"]


def _brute_force_pairs(snapshot, support):
    """Pairs inside the support, all against all, as the kernel counts them (wall-wall pairs skipped)."""
    with h5py.File(snapshot) as f:
        pos, kind = f["particles/pos"][:], f["particles/kind"][:]
    r = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    inside = (r < support) & ~np.eye(len(pos), dtype=bool)
    return int((inside & ~((kind[:, None] != 0) & (kind[None, :] != 0))).sum())


def test_short_run_pair_rate(short_run):
    """The pairs-per-second figure rests on a pair count: the mean of the first and last states' counts."""
    _, out = short_run
    s = json.loads((out / "summary.json").read_text())
    snaps = sorted((out / "snapshots").glob("snap_*.h5"))
    expected = (_brute_force_pairs(snaps[0], 2 * s["h"]) + _brute_force_pairs(snaps[-1], 2 * s["h"])) / 2
    assert s["pairs_per_evaluation"] == expected
    assert s["rhs_evaluations"] == 2 * s["steps"]  # symplectic: two evaluations per step
    interaction = s["phase_seconds"]["interaction"]
    assert s["pair_interactions_per_second"] == pytest.approx(expected * s["rhs_evaluations"] / interaction)


def test_short_run_timeseries_and_log(short_run):
    _, out = short_run
    rows = [line.split(",") for line in (out / "timeseries.csv").read_text().strip().splitlines()]
    header = rows[0]
    assert {"step", "time", "dt", "mass"} <= set(header)
    assert len(header) == len(set(header)), f"duplicate columns in {header}"
    assert len(rows) >= 2 and all(len(r) == len(header) for r in rows)
    assert rows[1][header.index("step")] == "0"  # the initial state
    log = (out / "log.txt").read_text()
    assert "hydrostatic-2d" in log and "completed" in log


def test_short_run_snapshots(short_run):
    _, out = short_run
    summary = json.loads((out / "summary.json").read_text())
    snaps = sorted((out / "snapshots").glob("*.h5"))
    assert snaps
    for path in snaps:
        with h5py.File(path, "r") as f:
            ids = f["particles/id"][()]
            assert len(ids) == summary["n_particles"]
            assert np.array_equal(np.sort(ids), np.unique(ids))
            assert f["particles/pos"].shape == (len(ids), 2)
    assert read_state(snaps[-1])["step"] == 5
    vtus = sorted((out / "snapshots").glob("*.vtu"))
    assert len(vtus) == len(snaps)
    pvd = (out / "particles.pvd").read_text()
    for vtu in vtus:
        assert f'file="snapshots/{vtu.name}"' in pvd


def test_short_run_checkpoint(short_run):
    _, out = short_run
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert int(f.attrs["step"]) == 5
        assert "case_toml" in f.attrs
        assert "id" in f["state"]   # the same name as in snapshots


# ---- restart --------------------------------------------------------------------------------

def test_restart_is_bit_identical(tmp_path):
    a, b = tmp_path / "A", tmp_path / "B"
    for args in (["--steps", 20, "--out", a],
                 ["--steps", 10, "--out", b],
                 ["--restart", b / "checkpoint.h5", "--steps", 20, "--out", b]):
        r = psph("hydrostatic-2d", *args, "--quiet")
        assert r.returncode == 0, (args, r.stderr)
    sa, sb = read_state(last_snapshot(a)), read_state(last_snapshot(b))
    assert sa["step"] == sb["step"] == 20
    start = read_state(a / "snapshots" / "snap_00000.h5")
    assert start["step"] == 0 and not np.array_equal(start["vel"], sa["vel"])  # the state did evolve
    assert np.array_equal(sa["id"], sb["id"])
    for k in ("pos", "vel", "rho"):
        assert np.array_equal(sa[k], sb[k]), f"{k}: max |A - B| = {np.abs(sa[k] - sb[k]).max():.3g}"
    assert sa["time"] == sb["time"]
    summary = json.loads((b / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 10
    # the restarted run carries on the earlier run's record: the same time series and metrics, and a
    # ParaView list holding both parts (B has one snapshot more: the end of its first part, at step 10)
    assert (a / "timeseries.csv").read_text() == (b / "timeseries.csv").read_text()
    assert json.loads((a / "summary.json").read_text())["metrics"] == summary["metrics"]
    assert (b / "particles.pvd").read_text().count("<DataSet") == 3
