"""Runs through the open boundaries: uniform flow stays uniform while particles are made and deleted; 1 and 2
ranks give the same bits (the zones cut by the slab face, both ranks making and deleting); a restart across
creations continues bit for bit."""

import json
import os
import shutil
import subprocess

import h5py
import numpy as np
import pytest

from psph.launch import mpiexec, psph_command
from tunnel import ACROSS, tunnel_toml

STEPS = 600   # about 0.1 s: the flow moves 10 spacings, so each inlet slot makes about 10 particles


def run(tmp_path, name, *args, ranks=1, slab_axis=-1):
    case = tmp_path / f"tunnel{slab_axis}.toml"
    case.write_text(tunnel_toml(slab_axis))
    out = tmp_path / name
    r = subprocess.run(psph_command(case, "--out", out, "--quiet", *map(str, args), ranks=ranks),
                       capture_output=True, text=True, timeout=600, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert r.returncode == 0, r.stderr
    return out


def final_state(out):
    snap = sorted((out / "snapshots").glob("snap_*.h5"))[-1]
    with h5py.File(snap) as f:
        g = f["particles"]
        order = np.argsort(g["id"][()])
        return {k: g[k][()][order] for k in g}


def test_uniform_flow_stays_uniform_through_inlet_and_outlet(tmp_path):
    out = run(tmp_path, "n1", "--steps", STEPS)
    s = final_state(out)
    summary = json.loads((out / "summary.json").read_text())
    zones = summary["open_boundaries"]
    assert zones["particles_created"] >= 8 * ACROSS and zones["backflow_deleted"] == 0
    # in = out: as many made as deleted, to within one column
    assert abs(zones["particles_created"] - zones["particles_deleted"]) <= ACROSS
    assert abs(zones["n_end"] - zones["n_start"]) <= ACROSS
    assert 0.0 < zones["seconds"] and 0.0 < zones["fraction_of_step"] < 1.0   # their share of the steady steps
    assert len(np.unique(s["id"])) == len(s["id"])
    fluid = s["kind"] == 0
    assert np.abs(s["vel"][fluid, 0] - 1.0).max() < 1e-3 and np.abs(s["vel"][fluid, 1]).max() < 1e-3
    assert np.abs(s["rho"][fluid] - 1.0).max() < 1e-3
    slots = 4 * ACROSS
    base = zones["n_start"] - slots
    # each slot holds exactly one inlet particle, its newest generation
    inlet = s["id"][s["kind"] == 2]
    assert sorted(((inlet - base) % slots).tolist()) == list(range(slots))
    made = s["id"][s["id"] >= base]
    newest = {}
    for g in made:
        newest[(g - base) % slots] = max(newest.get((g - base) % slots, 0), g)
    assert sorted(newest.values()) == sorted(inlet.tolist())


@pytest.mark.skipif(mpiexec() is None, reason="no mpiexec")
@pytest.mark.parametrize("slab_axis", [1, 0])   # 1: each zone cut by the slab face; 0: inlet and outlet apart
def test_one_and_two_ranks_agree_bit_for_bit_with_zones(tmp_path, slab_axis):
    a = final_state(run(tmp_path, "n1", "--steps", STEPS, slab_axis=slab_axis))
    b = final_state(run(tmp_path, "n2", "--steps", STEPS, ranks=2, slab_axis=slab_axis))
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), f"{k} differs between 1 and 2 ranks"
    if slab_axis == 1:   # both ranks made and deleted particles: their slabs halve the zones
        assert (a["id"] >= len(a["id"])).any()


def test_restart_across_creations_continues_bit_for_bit(tmp_path):
    straight = final_state(run(tmp_path, "straight", "--steps", STEPS))
    half = run(tmp_path, "half", "--steps", STEPS // 2)
    resumed = tmp_path / "resumed"
    shutil.copytree(half, resumed)
    run(tmp_path, "resumed", "--steps", STEPS, "--restart", resumed / "checkpoint.h5")
    again = final_state(resumed)
    for k in straight:
        assert np.array_equal(straight[k], again[k]), f"{k} differs after the restart"


@pytest.mark.skipif(mpiexec() is None, reason="no mpiexec")
def test_checkpoint_from_two_ranks_continues_on_one_bit_for_bit(tmp_path):
    straight = final_state(run(tmp_path, "straight", "--steps", STEPS, slab_axis=1))
    half = run(tmp_path, "half", "--steps", STEPS // 2, ranks=2, slab_axis=1)
    resumed = tmp_path / "resumed"
    shutil.copytree(half, resumed)
    run(tmp_path, "resumed", "--steps", STEPS, "--restart", resumed / "checkpoint.h5", slab_axis=1)
    again = final_state(resumed)
    for k in straight:
        assert np.array_equal(straight[k], again[k]), f"{k} differs after the restart on another rank count"


def test_fluid_leaving_where_there_is_no_outlet_still_stops_the_run(tmp_path):
    case = tmp_path / "no-outlet.toml"
    text = tunnel_toml()
    case.write_text(text[:text.index("[[outlets]]")] + text[text.index("[numerics]"):])
    r = subprocess.run(psph_command(case, "--out", tmp_path / "o", "--quiet", "--steps", str(STEPS)),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 3, r.stderr
    assert "(fluid) left the domain" in r.stderr
