"""The stability guard stops a run that leaves the physical regime, names the cause, keeps the last good state."""

import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from psph.cases.build import build_particles
from psph.config import load_toml, parse_case
from psph.decomposition import Decomposition
from psph.errors import SimulationDiverged
from psph.guard import StabilityGuard
from psph.cases import find_case


@pytest.fixture(scope="module")
def dam_break():
    case = parse_case(load_toml(find_case("dam-break-2d")[1]))
    return case, build_particles(case)


def guard_for(case):
    return StabilityGuard(case, Decomposition(None, case.domain.min, case.domain.max, case.periodic, 2 * case.h))


@pytest.mark.parametrize("field, value, words", [
    ("rho", math.nan, "not finite"),
    ("vel", math.inf, "not finite"),
    ("rho", 2000.0, "density_band"),
])
def test_bad_particle_is_named(dam_break, field, value, words):
    case, ps = dam_break
    ps = ps.copy()
    ps[field][7] = value
    with pytest.raises(SimulationDiverged) as exc:
        guard_for(case).check(ps, step=12, t=0.5, dt=1e-4)
    msg = str(exc.value)
    assert "step 12" in msg and words in msg
    assert f"particle {int(ps['gid'][7])}" in msg


def test_particle_leaving_the_domain(dam_break):
    case, ps = dam_break
    ps = ps.copy()
    ps["pos"][3] = [100.0, 0.5]
    with pytest.raises(SimulationDiverged, match="left the domain"):
        guard_for(case).check(ps, step=1, t=0.0, dt=1e-4)


def test_dt_collapse(dam_break):
    case, ps = dam_break
    g = guard_for(case)
    g.check(ps, step=1, t=0.0, dt=1e-4)
    with pytest.raises(SimulationDiverged, match="time step collapsed"):
        g.check(ps, step=2, t=1e-4, dt=1e-4 * case.numerics.dt_floor / 10)


def test_healthy_state_passes(dam_break):
    case, ps = dam_break
    guard_for(case).check(ps, step=1, t=0.0, dt=1e-4)


def test_diverging_run_stops_with_diagnosis_and_keeps_last_good(tmp_path):
    """A Courant number of 1 without viscosity or density diffusion blows the dam break up within a
    hundred steps: exit 3, a diagnosis naming the step and particle, and the last good state kept."""
    out = tmp_path / "run"
    args = [sys.executable, "-m", "psph", "dam-break-2d", "--steps", "400", "--out", str(out), "--quiet",
            "--set", "numerics.cfl=1.0", "--set", "numerics.viscosity=none",
            "--set", "numerics.density_diffusion=none", "--set", "run.vtu=false"]
    r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert r.returncode == 3, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged"
    assert "density_band" in summary["message"] and "step" in summary["message"]
    with h5py.File(out / "last_good.h5") as f:
        rho = f["state/rho"][()]
        kind = f["state/kind"][()]
        step = f.attrs["step"]
        assert step < 400
    fluid = rho[kind == 0] / 1000.0
    assert np.all((fluid >= 0.8) & (fluid <= 1.25))  # the kept state is the last one inside the band
    assert (out / "snapshots" / "snap_00000.h5").exists()  # earlier output kept
    # the last good state is a checkpoint: restarted with the same settings, the run diverges again at the same
    # step with the same diagnosis (a user would restart it with a gentler numerics.cfl)
    r = subprocess.run(args + ["--restart", str(out / "last_good.h5")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 3, r.stderr
    again = json.loads((out / "summary.json").read_text())
    assert again["status"] == "diverged" and again["message"] == summary["message"]
    assert again["steps"] == 1 and again["total_steps"] == step + 1
