"""Every validation case, run from `psph CASE` at its default resolution, meets its bar against the reference.

The bars are the issue's acceptance figures.
The 3D cases take minutes and are marked slow (`pytest -m slow`).
"""

import json
import subprocess
import sys

import h5py
import pytest


def run_case(tmp_path, name, *extra):
    out = tmp_path / name
    r = subprocess.run([sys.executable, "-m", "psph", name, "--out", str(out), "--quiet", "--set", "run.vtu=false",
                        *extra], capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    return summary["metrics"]


# of the peak velocity, 40 particles across: the bar is 1 %, PySPH's figure 0.1 %. Measured: the case's
# quadratic no-slip walls 0.0056 % (against the steady profile 0.0012 %); the mirror rule 0.32 % (eta = 0.01
# or 0.001 alike), the profile a uniform 0.22 % fast: the mirror's and the linear fit's error for a curve
@pytest.mark.parametrize("rule,bound", [("quadratic", 2e-4), ("mirror", 5e-3)])
def test_poiseuille_profile(tmp_path, rule, bound):
    m = run_case(tmp_path, "poiseuille-2d", "--set", f'numerics.no_slip_rule="{rule}"')
    assert m["velocity_linf_error_steady"] < bound
    assert m["velocity_linf_error"] < bound


def test_taylor_green_decay(tmp_path):
    m = run_case(tmp_path, "taylor-green-2d")
    assert m["decay_rate_error"] < 0.05  # Re = 100, nx = 50
    assert m["decay_rate_error_energy"] < 0.05
    assert m["velocity_l1_error"] < 0.05


@pytest.mark.parametrize("name", ["hydrostatic-2d", pytest.param("hydrostatic-3d", marks=pytest.mark.slow)])
def test_hydrostatic_tank(tmp_path, name):
    m = run_case(tmp_path, name)
    assert m["pressure_max_rel_error"] < 0.03  # of rho g H, 20 particles deep
    assert m["drift_max_speed_over_sqrt_gH"] < 0.05
    assert m["kinetic_energy_per_mass_max_over_gH"] < 1e-4


@pytest.fixture(scope="module")
def dam_break_2d(tmp_path_factory):
    return run_case(tmp_path_factory.mktemp("db"), "dam-break-2d")


def test_dam_break_front_within_ten_percent(dam_break_2d):
    """The issue's bar, on Martin & Moyce's own time normalisation (Z = 1.44)."""
    assert dam_break_2d["surge_front_max_rel_error"] < 0.10
    assert dam_break_2d["surge_front_max_rel_error_a1125"] < 0.10


def test_dam_break_release_delay_is_physical(dam_break_2d):
    """The simulated column starts moving at once; the experiment's time origin is a convention. The shift
    between them is a release delay of order 10 ms at a = 2.25 in (Martin & Moyce: motion began up to
    t sqrt(g/a) = 0.16 after the trigger), so a shift far outside 0..0.5 in T would mean a wrong front."""
    assert 0.0 < dam_break_2d["time_origin_shift_T"] < 0.5


@pytest.mark.slow
def test_dam_break_3d_front(tmp_path):
    m = run_case(tmp_path, "dam-break-3d")
    assert 0.0 < m["surge_front_signed_mean"] < 0.25  # coarse: 20 particles across the column


def fluid_outside_the_cavity(out, dp):
    """The most fluid particles found at any snapshot more than dp/2 beyond the cavity's faces (inside a wall),
    and the deepest such excursion in dp."""
    import h5py
    import numpy as np

    worst_count, worst_depth = 0, 0.0
    for snap in sorted((out / "snapshots").glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["particles"]
            pos = g["pos"][()][g["kind"][()] == 0]
        beyond = np.max(np.stack([-pos[:, 0], pos[:, 0] - 1.0, -pos[:, 1], pos[:, 1] - 1.0]), axis=0) / dp
        worst_count = max(worst_count, int(np.sum(beyond > 0.5)))
        worst_depth = max(worst_depth, float(beyond.max()))
    return worst_count, worst_depth


def test_the_cavity_keeps_its_fluid_out_of_the_walls(tmp_path):
    """Without a background pressure the corner upstream of the lid is under suction. The walls' extrapolated
    densities there once pulled harder than any fluid: a particle was inside the side wall by t = 1 s, two by
    t = 2 s and eleven by t = 15 s (0.44 % of the fluid), 4 dp deep. Now none goes past the first wall layer
    (dp/2 beyond the cavity's faces)."""
    run_case(tmp_path, "cavity-2d", "--t-end", "3", "--set", "run.output_interval=0.1")
    count, depth = fluid_outside_the_cavity(tmp_path / "cavity-2d", 0.02)
    # a particle pressed against a wall may pass its face (measured: 0.27 dp at most), not its first layer
    assert count == 0, f"{count} fluid particles inside the walls (deepest {depth:.2f} dp past the face)"


@pytest.mark.slow
def test_cavity_centre_lines_against_ghia(tmp_path):
    m = run_case(tmp_path, "cavity-2d")   # Re = 100, 50 x 50, t = 15 s
    assert m["u_centre_line_max_error"] < 0.03 and m["v_centre_line_max_error"] < 0.03
    count, _ = fluid_outside_the_cavity(tmp_path / "cavity-2d", 0.02)
    assert count == 0


@pytest.mark.slow
def test_channel_develops_the_poiseuille_profile(tmp_path):
    """A uniform inflow at Re = 10 develops into plane Poiseuille flow: the bar is 2 % of the peak; measured 0.21 %
    (particle by particle at x = 0.4 m, t = 10 s)."""
    m = run_case(tmp_path, "channel-2d")
    assert m["profile_error"] < 0.02 and abs(m["flow_rate_ratio"] - 1) < 0.02


def test_coarse_channel_keeps_its_fluid_in(tmp_path):
    """20 particles across, to t = 2 s: particles are made and deleted, and no fluid is pressed into the walls at
    the inlet corner, where the uniform inflow meets walls at rest (without shifting, fluid was inside the wall by
    t = 1 s at 40 across)."""
    m = run_case(tmp_path, "channel-2d", "--dp", "0.005", "--t-end", "2", "--set", "run.output_interval=0.25")
    summary = json.loads((tmp_path / "channel-2d" / "summary.json").read_text())
    zones = summary["open_boundaries"]
    assert zones["particles_created"] > 500 and zones["particles_deleted"] > 500
    for snap in sorted((tmp_path / "channel-2d" / "snapshots").glob("snap_*.h5")):
        with h5py.File(snap) as f:
            g = f["particles"]
            y = g["pos"][()][g["kind"][()] == 0, 1]
        assert ((y > -0.0025) & (y < 0.1025)).all(), f"fluid inside a wall in {snap.name}"
    assert m["flow_rate_ratio"] > 0.8


@pytest.mark.slow
def test_wind_tunnel_stays_uniform(tmp_path):
    m = run_case(tmp_path, "wind-tunnel")
    assert m["mean_speed_error"] < 0.01 and m["velocity_deviation"] < 0.02 and m["density_deviation"] < 0.005
    assert m["particle_count_change"] < 0.01 and m["inlet_neighbours_over_bulk"] > 0.8
