"""A structure in the fluid is the same bits on 1 and 2 ranks, a 2-rank checkpoint continues on 1 rank bit for bit,
and a structure that fails stops both ranks.

The case is elastic-gate (the rubber gate hanging at x = 0.3975 from y = 0.1501, free below y = 0.079, water on
its +x face) at coarse spacings, 300 to 400 steps (0.02 s: the gate's tip moves 3 to 6 mm). Cut along x
(domain.slab_axis = 0) the balanced face lies in the water: measured at x = 0.4297 at dp = 0.005, 6.4 spacings
right of the gate, which lies in rank 1's halo (reach 0.069 m), but the gate's particles and the water within a
support of them all belong to rank 0;
cut along y it crosses the gate's free part (measured y = 0.0649), so both ranks own particles of the gate and
the water on them, and the owner rank gathers forces from both.

The restart runs at dp = 0.004 (the gate 1.25 spacings thick: its faces' layers apart; a whole number of spacings,
where they coincide, is tested in tests/coupling/test_structure.py). A continued run's summary
takes the earlier rows' loads from the time series (10 digits): its means were measured within 6.4e-11 of the
straight run's (asserted 1e-9); everything else agrees to the bit.

Runs are `psph` in subprocesses (`mpiexec -n 2` for two ranks) with a timeout, as in test_body_loads_ranks.py;
2 to 6 s each on one thread.
"""

import json
import re
import shutil
import subprocess

import h5py
import numpy as np
import pytest

from psph.launch import mpiexec, psph_command

pytestmark = [pytest.mark.mpi, pytest.mark.skipif(mpiexec() is None, reason="no mpiexec")]

STEPS = 300
GATE_X, CLAMP_Y = 0.3975, 0.079
QUIET = ("--quiet", "--threads", "1", "--set", "run.vtu=false", "--set", "run.pictures=false")


def psph(ranks, *args, timeout=300):
    return subprocess.run(psph_command("elastic-gate", *args, *QUIET, ranks=ranks), capture_output=True, text=True,
                          timeout=timeout)


def run_gate(ranks, out, dp, steps, axis, *extra):
    r = psph(ranks, "--dp", dp, "--steps", steps, "--out", out, "--set", f"domain.slab_axis={axis}", *extra)
    assert r.returncode == 0, r.stderr
    return out


def fields(path, group) -> dict:
    """Every dataset of the group, in id order, and the file's step and time."""
    with h5py.File(path) as f:
        g = f[group]
        order = np.argsort(g["id"][()])
        return {k: g[k][()][order] for k in g} | {"step": f.attrs["step"], "time": f.attrs["time"]}


def structure_group(path) -> dict:
    with h5py.File(path) as f:
        return {k: f["structure"][k][()] for k in f["structure"]}


def assert_same(a: dict, b: dict, what: str):
    assert a.keys() == b.keys(), what
    for k in a:
        assert np.array_equal(a[k], b[k]), f"{what}: {k} differs"


def snapshots(out) -> dict:
    """The run's snapshots by step."""
    snaps = [fields(p, "particles") for p in sorted((out / "snapshots").glob("snap_*.h5"))]
    return {int(s["step"]): s for s in snaps}


def assert_same_runs(one, two, what, steps=STEPS, stopped_at=()):
    """Checkpoint (particles and structure), snapshots, time series and the summary's loads and metrics. A run
    continued from a checkpoint holds one snapshot more for each earlier stop (the end of that run, at a step in
    `stopped_at`); the snapshots of both at the same steps agree."""
    state1, state2 = fields(one / "checkpoint.h5", "state"), fields(two / "checkpoint.h5", "state")
    assert state1["step"] == steps
    assert_same(state1, state2, f"{what}: checkpoint")
    s1, s2 = structure_group(one / "checkpoint.h5"), structure_group(two / "checkpoint.h5")
    assert {"u", "v", "a", "t", "dt", "applied"} <= s1.keys()
    assert_same(s1, s2, f"{what}: structure")
    snaps1, snaps2 = snapshots(one), snapshots(two)
    assert set(snaps2) - set(snaps1) == set(stopped_at) and set(snaps1) <= set(snaps2), (set(snaps1), set(snaps2))
    assert len(snaps1) >= 3   # the start, one at output_interval (0.02 s), the end
    for step, snap in snaps1.items():
        assert_same(snap, snaps2[step], f"{what}: snapshot of step {step}")
    assert (one / "timeseries.csv").read_bytes() == (two / "timeseries.csv").read_bytes(), what
    j1, j2 = (json.loads((d / "summary.json").read_text()) for d in (one, two))
    assert j1["films"] == j2["films"] == {"side_flips": 0}
    if not stopped_at:
        assert j1["bodies"] == j2["bodies"] and j1["metrics"] == j2["metrics"]   # every digit
    else:   # a continued run's means and maxima take the earlier rows from the time series, written to 10 digits
        assert j1["bodies"]["gate"]["last"] == j2["bodies"]["gate"]["last"]
        for k in ("mean",):
            for c, v in j1["bodies"]["gate"][k].items():
                assert j2["bodies"]["gate"][k][c] == pytest.approx(v, rel=1e-9, abs=1e-12), c
        assert j1["metrics"].keys() == j2["metrics"].keys()
        for c, v in j1["metrics"].items():
            assert j2["metrics"][c] == pytest.approx(v, rel=1e-9), c
    return state1, s1


@pytest.fixture(scope="module")
def one_rank(tmp_path_factory):
    return run_gate(1, tmp_path_factory.mktemp("gate") / "n1", 0.005, STEPS, 0)


@pytest.mark.parametrize("axis", [0, 1], ids=["cut-along-x", "cut-along-y"])
def test_elastic_gate_agrees_on_one_and_two_ranks(one_rank, tmp_path, axis):
    two = run_gate(2, tmp_path / "n2", 0.005, STEPS, axis)
    cuts = re.findall(r"bounds \[(.*)\]", (two / "log.txt").read_text())
    assert cuts, "no slab bounds in the 2-rank log"
    cut = float(cuts[0])
    state, structure = assert_same_runs(one_rank, two, f"slab axis {axis}")
    gate = state["body"] == 1
    assert gate.sum() == 240   # 30 along x 4 layers x 2 faces
    if axis == 0:   # in the water beside the gate, within the halo reach (0.069 m) of it
        assert GATE_X < cut < GATE_X + 0.04, cut
    else:           # through the gate's free part: both ranks own particles of it
        assert 0.0 < cut < CLAMP_Y, cut
        y = state["pos"][gate, 1]
        assert (y < cut).sum() > 20 and (y >= cut).sum() > 20
    # the gate moved: its tip is pushed out of the water (-x), and its particles followed
    assert structure["u"].reshape(-1, 3)[-1, 0] < -1e-3
    assert state["time"] > 0.02


def test_a_two_rank_checkpoint_continues_on_one_rank(tmp_path):
    """dp = 0.004 (the gate 1.25 spacings thick), cut along y through the gate: 400 steps (0.023 s) on 1 rank, and
    200 on 2 ranks then --restart on 1 rank to 400, agree to the bit (checkpoint, structure group, snapshots,
    series)."""
    steps = 400
    straight = run_gate(1, tmp_path / "straight", 0.004, steps, 1)
    half = run_gate(2, tmp_path / "half", 0.004, steps // 2, 1)
    assert fields(half / "checkpoint.h5", "state")["step"] == steps // 2
    assert structure_group(half / "checkpoint.h5")["t"] == fields(half / "checkpoint.h5", "state")["time"]
    cut = float(re.findall(r"bounds \[(.*)\]", (half / "log.txt").read_text())[0])
    assert 0.0 < cut < CLAMP_Y, cut
    resumed = tmp_path / "resumed"
    shutil.copytree(half, resumed)
    run_gate(1, resumed, 0.004, steps, 1, "--restart", resumed / "checkpoint.h5")
    assert_same_runs(straight, resumed, "restart", steps=steps, stopped_at=(steps // 2,))


def test_a_structure_failure_stops_both_ranks(tmp_path):
    """Newton may take one iteration to an unreachable residual: the owner rank's structure fails in the first
    step, the broadcast carries the failure, and every rank stops (a hang would hit the timeout), exit status 3,
    one line from rank 0 naming the structure, no traceback. The case is elastic-plate-hydrostatic at dp = 0.025
    (at 0.05 its slabs along x would be thinner than the halo) cut along x (measured at x = 0.521, through the
    plate)."""
    out = tmp_path / "out"
    r = subprocess.run(psph_command("elastic-plate-hydrostatic", "--dp", 0.025, "--steps", 20, "--out", out, *QUIET,
                                    "--set", "domain.slab_axis=0", "--set", "solid_numerics.newton_max_iterations=1",
                                    "--set", "solid_numerics.newton_tolerance=1e-30",
                                    "--set", "solid_numerics.newton_step_tolerance=1e-30", ranks=2),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("psph: diverged: the structure failed in its step"), r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["n_ranks"] == 2 and summary["steps"] == 0
    assert "the structure failed" in summary["message"]
    cut = float(re.findall(r"bounds \[(.*)\]", (out / "log.txt").read_text())[0])
    assert 0.0 < cut < 1.0, cut   # through the plate: both ranks own particles of it
    with h5py.File(out / "last_good.h5") as f:   # written collectively after the failure
        assert f.attrs["step"] == 0 and "structure" in f


def test_a_3d_membrane_in_water_agrees_on_one_and_two_ranks(tmp_path):
    """membrane-hydrostatic-3d (dp = 0.01, periodic in x and y) cut along x, through the film: 60 steps (0.012 s,
    the film's centre 0.1 mm down) on 1 and 2 ranks agree to the bit; both ranks own particles of the film and of
    the water on it, and the owner rank gathers the forces from both."""
    runs = []
    for ranks in (1, 2):
        out = tmp_path / f"n{ranks}"
        r = subprocess.run(psph_command("membrane-hydrostatic-3d", "--steps", 60, "--out", out, *QUIET,
                                        "--set", "domain.slab_axis=0", "--set", "run.output_interval=0.005",
                                        ranks=ranks), capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        runs.append(out)
    state, structure = assert_same_runs(*runs, "3D membrane", steps=60)
    cut = float(re.findall(r"bounds \[(.*)\]", (runs[1] / "log.txt").read_text())[0])
    film = state["body"] == 1
    x = state["pos"][film, 0]
    assert (x < cut).sum() > 100 and (x >= cut).sum() > 100, cut
    assert structure["u"].reshape(-1, 3)[:, 2].min() < -5e-5   # the film sags under the water


def test_the_clapping_wing_agrees_on_one_and_two_ranks(tmp_path):
    """clapping-wing in a smaller box (0.8 x 0.4 x 0.16 m, dp = 0.025), the flexible FE wing with its contact, the
    inlet making and the outlet removing particles: 25 steps on 1 and 2 ranks cut along the wind, through the
    wing, agree to the bit (particles, the wing's state, the lift, drag and root-force rows)."""
    runs = []
    for ranks in (1, 2):
        out = tmp_path / f"n{ranks}"
        r = subprocess.run(psph_command("clapping-wing", "--steps", 25, "--out", out, *QUIET,
                                        "--set", "clapping.box=[0.8, 0.4, 0.16]",
                                        "--set", "clapping.below=0.1", "--set", "run.output_interval=0.0005",
                                        "--set", "wing.model=fe", ranks=ranks),
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        runs.append(out)
    one, two = runs
    assert_same(fields(one / "checkpoint.h5", "state"), fields(two / "checkpoint.h5", "state"), "clapping wing")
    assert_same(structure_group(one / "checkpoint.h5"), structure_group(two / "checkpoint.h5"), "the wing")
    assert (one / "timeseries.csv").read_bytes() == (two / "timeseries.csv").read_bytes()
    rows = (one / "timeseries.csv").read_text().splitlines()
    header = rows[0].split(",")
    last = dict(zip(header, rows[-1].split(",")))
    assert float(last["lift"]) != 0.0 and float(last["root_lift"]) != 0.0
    cut = float(re.findall(r"bounds \[(.*)\]", (two / "log.txt").read_text())[0])
    assert -0.09 < cut < 0.0, cut   # through the wing's chord
