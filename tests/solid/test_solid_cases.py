"""The structure-only cases from `psph CASE`: Turek & Hron (2006) CSM1-3 tip displacement (and frequency)
within 2 % of the benchmark, the cantilever against the elastica and Euler-Bernoulli's frequencies, Hencky's
membranes, the quasi-flexible wing's static check, the dry flapping FE wing (a few steps), the output a user
opens, and bad structural input stopped before compute."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")


def psph(*args, launcher=(), timeout=900):
    return subprocess.run([*launcher, sys.executable, "-m", "psph", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


def summary_of(tmp_path, name, *extra, launcher=()):
    out = tmp_path / name
    r = psph(name, "--out", out, "--quiet", *extra, launcher=launcher)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "summary.json").read_text()), out


@pytest.mark.parametrize("name", ["turek-hron-csm1", "turek-hron-csm2"])
def test_static_tip_displacement(tmp_path, name):
    s, out = summary_of(tmp_path, name)
    assert s["status"] == "completed" and s["kind"] == "structure"
    assert s["metrics"]["ux_rel_error"] < 0.02
    assert s["metrics"]["uy_rel_error"] < 0.02
    assert (out / "solid.pvd").exists() and (out / "snapshots" / "solid_0000.vtu").exists()


def test_cantilever_elastica_and_modes(tmp_path):
    s, out = summary_of(tmp_path, "cantilever-elastica")
    m = s["metrics"]
    assert m["load_parameter_PL2_over_EI"] == pytest.approx(2.0)
    assert m["tip_deflection_rel_error"] < 0.005 and m["tip_shortening_rel_error"] < 0.005
    for k in (1, 2, 3):
        assert m[f"frequency_{k}_rel_error"] < 0.01
    # a small tip load: Euler-Bernoulli's P L^3 / 3 EI, which cubic beam elements give exactly at the nodes
    assert m["small_load_euler_bernoulli_m"] < 0 and m["small_load_tip_deflection_rel_error"] < 1e-5
    assert (out / "snapshots" / "solid_0000.vtu").exists()


def test_csm3_swing(tmp_path):
    s, out = summary_of(tmp_path, "turek-hron-csm3")
    m = s["metrics"]
    for name in ("ux", "uy"):
        for what in ("mean", "amplitude", "frequency"):
            assert m[f"{name}_{what}_rel_error"] < 0.02, (name, what)
    assert m["energy_drift_over_peak_energy"] < 1e-3   # trapezoidal rule, no damping
    assert s["steps"] == 2000
    assert (out / "tip_displacement.png").stat().st_size > 10_000
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert rows[0].startswith("step,time,ux_tip,uy_tip") and len(rows) == 2002


@pytest.mark.skipif(MPIEXEC is None, reason="no mpiexec")
def test_structure_case_under_two_ranks(tmp_path):
    s, _ = summary_of(tmp_path, "turek-hron-csm1", launcher=(MPIEXEC, "-n", "2"))
    assert s["n_ranks"] == 2 and s["metrics"]["uy_rel_error"] < 0.02


@pytest.mark.parametrize("args, message", [
    (["--set", "solid.youngs_modulu=1e6"], "solid.youngs_modulu: unknown key (did you mean 'youngs_modulus'?)"),
    (["--set", "solid_numerics.dt=0"], "solid_numerics.dt: a dynamic analysis needs a time step"),
    (["--set", "solid.gravity=[0.0, 0.0]"], "the structure carries no load"),
    (["--set", "solid.poisson_ratio=0.5"], "solid.poisson_ratio: must be at most 0.499"),
    (["--set", "solid.elements_along=0"], "solid.elements_along: must be at least 1"),
    (["--dp", "0.01"], "--dp: a structure-only case has no particle spacing"),
    (["--set", "numerics.dp=0.01"], "unknown section 'numerics'"),
    (["--set", "solid.tip_moment=1.0"], "solid.tip_moment: a tip moment needs rotational dofs"),
    (["--set", "solid.model='beam'"], "solid.model: beam elements model the cantilever strip only"),
])
def test_bad_structural_input(tmp_path, args, message):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("earlier output")
    r = psph("turek-hron-csm3", "--out", out, "--overwrite", *args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert (out / "keep.txt").read_text() == "earlier output"


def test_newton_failure_exits_3_with_diagnosis(tmp_path):
    out = tmp_path / "div"
    r = psph("turek-hron-csm3", "--out", out, "--set", "solid_numerics.dt=2.0", "--set", "run.t_end=10.0",
             "--set", "solid_numerics.newton_max_iterations=2")
    assert r.returncode == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and "did not converge" in s["message"]
    assert (out / "snapshots" / "solid_0000.vtu").exists()   # the last good state stays


@pytest.mark.parametrize("name, deflection, stress", [("membrane-square", 1e-3, 0.006), ("membrane-disk", 2e-3, 0.01)])
def test_hencky_membrane_cases(tmp_path, name, deflection, stress):
    """The clamped membranes (21 spacings across the square, 10 along the disk's radius) against the Foppl
    solutions: measured +0.076 % and -0.49 % (square, and 0.59 % from Vlassak & Nix), +0.12 % and -0.69 % (disk)."""
    s, out = summary_of(tmp_path, name)
    m = s["metrics"]
    assert s["dim"] == 3 and m["load_parameter_pa_over_Et"] == pytest.approx(4.5e-4)
    assert m["centre_deflection_rel_error"] < deflection and m["centre_stress_rel_error"] < stress
    assert m["bending_energy_share"] < 0.005
    if name == "membrane-square":
        assert m["foppl_deflection_coefficient"] == pytest.approx(0.72203, abs=1e-5)
        assert m["vlassak_nix_rel_error"] < 0.01
    mesh = meshio.read(out / "snapshots" / "solid_0000.vtu")
    assert mesh.points[:, 2].max() == pytest.approx(m["centre_deflection_over_size"], rel=1e-3)


def test_quasi_flexible_static_case(tmp_path):
    """The 140 mm quasi-flexible wing, 1 mN normal on an interior node of the third panel, link springs on: the
    deflection the springs give by hand, to round-off and the O(rotation) nonlinearity (measured 2e-9)."""
    s, out = summary_of(tmp_path, "quasi-flexible-static")
    m = s["metrics"]
    assert m["loaded_panel"] == 2 and min(m["corner_weights"]) > 0.2
    assert m["normal_deflection_rel_error"] < 1e-6 and m["static_moment_residual"] < 1e-10
    assert 0 < m["other_panels_max_displacement_m"] < m["normal_deflection_m"]   # the links pass it on
    assert (out / "snapshots" / "solid_0000.vtu").exists()


def test_wing_flap_dry_writes_the_deformed_wing(tmp_path):
    """Five steps of the in-vacuo flapping case: the deformed wing (film triangles and rods) goes to ParaView,
    the tip leaves the rigid wing's path, and the energy balance holds: kinetic + strain energy - the drive's work
    drifts by 8.5e-5 of the kinetic energy (the drive's work over these steps is 7e-3 of it; over the full
    period the drift is 1.2e-4 of the peak energy and 1.3e-4 of the drive's peak work)."""
    s, out = summary_of(tmp_path, "wing-flap-dry", "--steps", 5)
    assert s["status"] == "completed" and s["steps"] == 5
    m = s["metrics"]
    assert m["peak_boundary_work_j"] > 0 and m["energy_drift_over_peak_energy"] < 2e-4
    pvd = (out / "solid.pvd").read_text()
    assert pvd.count("<DataSet") == 2
    first, last = (meshio.read(out / "snapshots" / f"solid_000{k}.vtu") for k in (0, 1))
    assert {c.type for c in last.cells} == {"triangle", "line"}
    assert np.abs(last.points - first.points).max() > 1e-3   # the drive has swung the wing
    rows = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert len(rows) == 6 and np.abs(rows["uz_tip"][-1]) > 0
    # the force on the root: the rigid drive's -M a_cm is 0.119 N along y at the start (the centripetal pull of the
    # 1.1 g wing); the flexible wing's step-to-step ringing (0.04 to 0.20 N, the trapezoidal rule) averages near it
    assert 0.09 < np.mean(rows["root_fy"][1:]) < 0.16


def test_wing_flap_dry_reports_the_root_force_over_the_period(tmp_path):
    """A whole period on a coarse mesh (element_size 0.02): the root force's mean over the period is zero but for
    the start (the wing's momentum comes back), measured 0.4 % of its peak (0.19 N) at the case's mesh; asserted
    3 %; its history goes to root_force.png."""
    s, out = summary_of(tmp_path, "wing-flap-dry", "--set", "wing.element_size=0.02", "--set", "run.vtu=false")
    m = s["metrics"]
    assert m["root_force_periods"] == 1 and 0.1 < m["root_force_peak"] < 0.4
    mean = np.array([m[f"root_force_mean_{a}"] for a in "xyz"])
    assert np.linalg.norm(mean) < 0.03 * m["root_force_peak"], mean
    assert (out / "root_force.png").stat().st_size > 10_000


@pytest.mark.parametrize("case, args, message", [
    ("wing-flap-dry", ["--set", "wing.preset='wing-150'"], "wing.preset: 'wing-150' is not a preset"),
    ("wing-flap-dry", ["--set", "wing.preset=''", "--set", "wing.mesh='missing.msh'"],
     "wing.mesh: missing.msh does not exist"),
    ("membrane-square", ["--set", "membrane.elementz=30"], "membrane.elementz: unknown key (did you mean 'elements'?)"),
    ("membrane-square", ["--set", "case.dim=2"], "case.dim: a [membrane] structure is 3D"),
    ("quasi-flexible-static", ["--set", "springs.anchor_stiffness=0"], "springs.anchor_stiffness: must be positive"),
])
def test_bad_3d_structure_input(tmp_path, case, args, message):
    r = psph(case, "--out", tmp_path / "out", *args)
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
