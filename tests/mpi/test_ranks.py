"""1-rank and 2-rank runs agree bit for bit; checkpoints cross rank counts; ranks without particles run;
decomposition errors are clean; slab migration and halos hold their invariants on 3 ranks.

Each run is `mpiexec -n N python ...` in a subprocess with a timeout, so an MPI hang fails the
test instead of stalling CI.
"""

import os
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.launch import mpiexec, on_ranks, psph_command

pytestmark = pytest.mark.mpi

MPIEXEC = mpiexec()


SLAB_CHECKS = Path(__file__).with_name("slab_checks.py")
# one column of particles, narrower than a neighbour cell, moving along the slab axis: on 2 ranks the
# balanced cut leaves one rank empty, the column then crosses it, and the rebalance hands it back
COLUMN = """
[case]
name = "column"
dim = 2
[domain]
min = [0.0, 0.0]
max = [2.0, 1.0]
slab_axis = 0
[fluid]
rho0 = 1000.0
gravity = [0.0, -9.81]
hydrostatic_start = true
[[fluid.blocks]]
min = [0.5, 0.2]
max = [0.52, 0.8]
velocity = [1.0, 0.0]
[numerics]
dp = 0.02
sound_speed = 20.0
[run]
t_end = 1.0
"""


def launch(ranks, cmd, timeout):
    return subprocess.run(on_ranks(ranks, cmd), capture_output=True, text=True, timeout=timeout)


def psph(ranks, *args, timeout=300):
    return subprocess.run(psph_command(*args, "--quiet", ranks=ranks), capture_output=True, text=True, timeout=timeout)


def final_state(out: Path) -> dict:
    snap = sorted((out / "snapshots").glob("snap_*.h5"))[-1]
    with h5py.File(snap) as f:
        g = f["particles"]
        order = np.argsort(g["id"][()])
        return {k: g[k][()][order] for k in g} | {"step": f.attrs["step"], "time": f.attrs["time"]}


def assert_same(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), f"field {k} differs between rank counts"


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec (install the project's mpich dependency)")
@pytest.mark.parametrize("case, steps, precision", [
    ("taylor-green-2d", 60, "float64"),   # periodic in both axes, slab axis periodic
    ("poiseuille-2d", 60, "float64"),     # mDBC no-slip walls, periodic along the slabs
    ("dam-break-2d", 120, "float64"),     # DBC walls, free surface, particles migrating between slabs
    ("dam-break-3d", 10, "float64"),      # 3D, periodic span
    ("cavity-2d", 100, "float64"),        # a sliding lid: its surface velocity travels in the halos
    ("channel-2d", 100, "float64"),       # an inlet and an outlet beside mDBC walls: particles made and deleted
    # float32 sums each lane's candidates: the same only because halos and images hold whole cells
    ("taylor-green-2d", 60, "float32"),   # (it differed from step 24 on while a halo could cut a cell)
    ("poiseuille-2d", 60, "float32"),
    ("dam-break-2d", 120, "float32"),
    ("dam-break-3d", 10, "float32"),
])
def test_one_and_two_ranks_agree_bit_for_bit(tmp_path, case, steps, precision):
    runs = {}
    for n in (1, 2):
        r = psph(n, case, "--steps", steps, "--out", tmp_path / f"n{n}", "--set", "run.vtu=false",
                 "--set", f'numerics.precision="{precision}"')
        assert r.returncode == 0, r.stderr
        runs[n] = final_state(tmp_path / f"n{n}")
    assert runs[1]["step"] == steps
    assert len(np.unique(runs[2]["id"])) == len(runs[1]["id"])  # migration lost or doubled nobody
    assert_same(runs[1], runs[2])


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_checkpoint_from_two_ranks_restarts_on_one_and_two(tmp_path):
    case = "dam-break-2d"
    assert psph(1, case, "--steps", 60, "--out", tmp_path / "straight").returncode == 0
    r = psph(2, case, "--steps", 30, "--out", tmp_path / "half")
    assert r.returncode == 0, r.stderr
    for n in (1, 2):
        out = tmp_path / f"resumed{n}"
        shutil.copytree(tmp_path / "half", out)
        r = psph(n, case, "--steps", 60, "--out", out, "--restart", out / "checkpoint.h5")
        assert r.returncode == 0, r.stderr
        assert_same(final_state(tmp_path / "straight"), final_state(out))


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_slabs_thinner_than_the_support_are_refused(tmp_path):
    # dp = 0.2 on the unit square: the halo reach exceeds half the domain, so two slabs cannot hold it
    r = psph(2, "taylor-green-2d", "--dp", 0.2, "--steps", 2, "--out", tmp_path / "o", timeout=120)
    assert r.returncode == 2
    assert "fewer ranks" in r.stderr and "room for 1" in r.stderr
    assert r.stderr.count("psph: error") == 1  # from rank 0 only, one line
    assert "Traceback" not in r.stderr


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_a_rank_without_particles_runs_and_agrees(tmp_path):
    case = tmp_path / "column.toml"
    case.write_text(COLUMN)
    args = (case, "--steps", 160, "--set", "run.vtu=false")
    assert psph(1, *args, "--out", tmp_path / "n1").returncode == 0
    r = psph(2, *args, "--out", tmp_path / "n2", timeout=120)
    assert r.returncode == 0, r.stderr
    cuts = re.findall(r"bounds \[(.*)\]", (tmp_path / "n2" / "log.txt").read_text())
    assert len(set(cuts)) == 2  # the column crossed the first cut, and the slabs were re-cut behind it
    assert_same(final_state(tmp_path / "n1"), final_state(tmp_path / "n2"))


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
@pytest.mark.parametrize("check", ["relay_after_recut", "crowd_leaves_ranks_empty", "periodic_halo_is_complete",
                                   "weighted_balance_evens_the_work"])
def test_slab_invariants_on_three_ranks(check):
    r = launch(3, [sys.executable, str(SLAB_CHECKS), check], timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count(": ok") == 3


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_a_particle_past_the_neighbour_slab_stops_every_rank(tmp_path):
    r = launch(3, [sys.executable, str(SLAB_CHECKS), "far_move_in_a_step_is_refused"], timeout=120)
    assert r.returncode == 0, r.stderr
    assert "1 report from 3 ranks: particle 0 went from slab 0 to slab 2 in one step" in r.stdout
    assert "numerics.cfl" in r.stdout


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_rebalancing_keeps_results_bit_for_bit(tmp_path):
    """A zero imbalance threshold re-cuts the slabs whenever the cut can move; with the slabs side by side
    along the spreading surge (x), it moves by step 350. The particles change owner, the results do not."""
    args = ("dam-break-2d", "--steps", 400, "--set", "run.vtu=false", "--set", "domain.slab_axis=0")
    assert psph(1, *args, "--out", tmp_path / "n1").returncode == 0
    r = psph(2, *args, "--set", "run.rebalance_threshold=1e-9", "--out", tmp_path / "n2")
    assert r.returncode == 0, r.stderr
    assert "rebalanced slabs" in (tmp_path / "n2" / "log.txt").read_text()
    assert_same(final_state(tmp_path / "n1"), final_state(tmp_path / "n2"))


def test_launcher_and_mpi_mismatch_is_refused(tmp_path):
    """A launcher that reports 2 processes while MPI sees a lone rank: two copies would race on the output."""
    env = dict(os.environ, PMI_SIZE="2")
    r = subprocess.run([sys.executable, "-m", "psph", "taylor-green-2d", "--steps", "1", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120, env={k: str(v) for k, v in env.items()})
    assert r.returncode == 2
    assert "mpi4py is built against another MPI" in r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
@pytest.mark.parametrize("case", builtin_cases())
def test_every_builtin_case_runs_on_two_ranks(case, tmp_path):
    r = psph(2, case, "--steps", 2, "--set", "run.vtu=false", "--out", tmp_path / "o", timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["n_ranks"] == 2 and summary["status"] == "completed" and summary["steps"] >= 1
