"""The loads on a body are the same bits on 1 and 2 ranks, with the body cut by the slab face, and a run restarted
from a 2-rank checkpoint on 1 rank continues them bit for bit.

Runs are `psph` in subprocesses (`mpiexec -n 2` for two ranks) with a timeout, as in test_ranks.py.
"""

import csv
import json
import re
import shutil
import subprocess

import pytest

from psph.launch import mpiexec, psph_command

pytestmark = [pytest.mark.mpi, pytest.mark.skipif(mpiexec() is None, reason="no mpiexec")]

# water sloshing past a disk (centre x = 0.4, the middle of the tank: the balanced 2-rank cut runs through it)
SLOSHING = """
[case]
name = "disk-loads"
dim = 2
[domain]
min = [-0.2, -0.2]
max = [1.0, 0.9]
slab_axis = 0
[fluid]
rho0 = 1000.0
nu = 1e-3
gravity = [0.0, -9.81]
hydrostatic_start = true
jitter = 0.1
blocks = [{{min = [0.0, 0.0], max = [0.8, 0.6], velocity = [0.4, 0.1]}}]
[[walls]]
type = "disk"
centre = [0.4, 0.3]
radius = 0.1
body = "cylinder"
[[walls]]
type = "box"
min = [0.0, 0.0]
max = [0.8, 0.7]
open_sides = ["+y"]
[[bodies]]
name = "cylinder"
moment_centre = [0.4, 0.3]
reference_speed = 0.4
reference_length = 0.2
[numerics]
dp = 0.02
sound_speed = 35.0
viscosity = "{viscosity}"
boundary = "{boundary}"
no_slip = {no_slip}
[run]
t_end = 10.0
vtu = false
pictures = false
"""
SCHEMES = {"dbc-artificial": dict(viscosity="artificial", boundary="dbc", no_slip="false"),
           "mdbc-no-slip-laminar": dict(viscosity="laminar", boundary="mdbc", no_slip="true")}


def psph(ranks, *args, timeout=300):
    return subprocess.run(psph_command(*args, "--quiet", ranks=ranks), capture_output=True, text=True,
                          timeout=timeout)


def body_columns(out) -> list[list[str]]:
    """The rows of the time series' cylinder_* columns, as written."""
    with open(out / "timeseries.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    names = [c for c in rows[0] if c.startswith("cylinder_")]
    assert names[:2] == ["cylinder_fx", "cylinder_fy"] and names[-3:] == ["cylinder_mz", "cylinder_cd", "cylinder_cl"]
    return [[r["step"]] + [r[c] for c in names] for r in rows]


def body_summary(out) -> dict:
    return json.loads((out / "summary.json").read_text())["bodies"]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_body_loads_agree_on_one_and_two_ranks(tmp_path, scheme):
    case = tmp_path / "case.toml"
    case.write_text(SLOSHING.format(**SCHEMES[scheme]))
    for n in (1, 2):
        r = psph(n, case, "--steps", 60, "--out", tmp_path / f"n{n}")
        assert r.returncode == 0, r.stderr
    cuts = re.findall(r"bounds \[(.*)\]", (tmp_path / "n2" / "log.txt").read_text())
    assert 0.3 < float(cuts[0]) < 0.5   # the slab face runs through the disk
    one, two = body_columns(tmp_path / "n1"), body_columns(tmp_path / "n2")
    assert len(one) == 61 and float(one[-1][2]) != 0.0
    assert one == two
    assert body_summary(tmp_path / "n1") == body_summary(tmp_path / "n2")   # every digit of the floats


def test_a_two_rank_checkpoint_continues_the_loads_on_one_rank(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(SLOSHING.format(**SCHEMES["mdbc-no-slip-laminar"]))
    assert psph(1, case, "--steps", 40, "--out", tmp_path / "straight").returncode == 0
    r = psph(2, case, "--steps", 20, "--out", tmp_path / "half")
    assert r.returncode == 0, r.stderr
    resumed = tmp_path / "resumed"
    shutil.copytree(tmp_path / "half", resumed)
    r = psph(1, case, "--steps", 40, "--out", resumed, "--restart", resumed / "checkpoint.h5")
    assert r.returncode == 0, r.stderr
    assert body_columns(resumed) == body_columns(tmp_path / "straight")
    assert body_summary(resumed)["cylinder"]["last"] == body_summary(tmp_path / "straight")["cylinder"]["last"]
