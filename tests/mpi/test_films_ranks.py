"""A film is the same bits on 1 and 2 ranks with the slab face running through its wall layers: the side labels
travel in the halos, so a ghost of the other rank is masked as it would be on one rank.

thin-plate-hydrostatic and its 3D twin (periodic across z) at dp = 0.02, cut along x (the film at x = 0.4 in a
domain -0.1..0.9: the balanced cut was measured at x = 0.341 in 2D, among the film's +face wall layers at
x = 0.33..0.39). Runs are `psph` in
subprocesses (`mpiexec -n 2` for two ranks) with a timeout, as in test_ranks.py; about 10 s each on one thread.
"""

import json
import re
import subprocess

import h5py
import numpy as np
import pytest

from psph.launch import mpiexec, psph_command

pytestmark = [pytest.mark.mpi, pytest.mark.skipif(mpiexec() is None, reason="no mpiexec")]

STEPS = 300
X_FILM, DP, LAYERS = 0.4, 0.02, 4


def psph(ranks, *args, timeout=300):
    return subprocess.run(psph_command(*args, "--quiet", ranks=ranks), capture_output=True, text=True,
                          timeout=timeout)


def fields(path, group) -> dict:
    """Every dataset of the group, in id order, and the file's step and time."""
    with h5py.File(path) as f:
        g = f[group]
        order = np.argsort(g["id"][()])
        return {k: g[k][()][order] for k in g} | {"step": f.attrs["step"], "time": f.attrs["time"]}


def assert_same(a: dict, b: dict, what: str):
    assert a.keys() == b.keys(), what
    for k in a:
        assert np.array_equal(a[k], b[k]), f"{what}: field {k} differs between rank counts"


@pytest.mark.parametrize("case, steps, layers", [("thin-plate-hydrostatic", STEPS, LAYERS),
                                                  ("thin-plate-hydrostatic-3d", 100, 5)])
def test_thin_plate_agrees_on_one_and_two_ranks(tmp_path, case, steps, layers):
    for n in (1, 2):
        r = psph(n, case, "--dp", DP, "--steps", steps, "--out", tmp_path / f"n{n}",
                 "--set", "domain.slab_axis=0", "--set", "run.vtu=false", "--set", "run.pictures=false")
        assert r.returncode == 0, r.stderr
    one, two = tmp_path / "n1", tmp_path / "n2"
    cuts = re.findall(r"bounds \[(.*)\]", (two / "log.txt").read_text())
    assert cuts, "no slab bounds in the 2-rank log"
    # the first cut lies among the film's wall layers (within `layers` spacings of it)
    assert abs(float(cuts[0]) - X_FILM) < layers * DP, cuts[0]

    state1, state2 = fields(one / "checkpoint.h5", "state"), fields(two / "checkpoint.h5", "state")
    assert state1["step"] == steps
    assert "side" in state1
    assert set(np.unique(state1["side"])) == {-1.0, 0.0, 1.0}
    assert len(np.unique(state2["id"])) == len(state1["id"])   # migration lost or doubled nobody
    assert_same(state1, state2, "checkpoint")
    snaps1 = sorted((one / "snapshots").glob("snap_*.h5"))
    snaps2 = sorted((two / "snapshots").glob("snap_*.h5"))
    assert [p.name for p in snaps1] == [p.name for p in snaps2] and len(snaps1) >= 2
    for p1, p2 in zip(snaps1, snaps2):
        assert_same(fields(p1, "particles"), fields(p2, "particles"), p1.name)
    assert (one / "timeseries.csv").read_bytes() == (two / "timeseries.csv").read_bytes()

    s1, s2 = (json.loads((d / "summary.json").read_text()) for d in (one, two))
    assert s1["films"] == s2["films"] == {"side_flips": 0}
    assert s1["bodies"] == s2["bodies"]   # every digit of the plate's loads
    assert s1["metrics"] == s2["metrics"]
    assert s1["metrics"]["particles_crossed"] == 0
