"""A 3D structure's wetted surface (psph.coupling.surface): its wall particles follow the triangles, move at the
rate of their place, and the fluid's forces on them reach the nodes with their total kept."""

import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.cases.build import build_particles, count_particles
from psph.config import load_toml, parse_case
from psph.coupling.structure import CoupledStructure, reference_shape
from psph.coupling.triangles import triangle_normals
from psph.decomposition import Decomposition
from test_structure import placement_rate

CASE = builtin_cases()["membrane-hydrostatic-3d"].read_text()


def coupled():
    case = parse_case(load_toml(CASE))
    dec = Decomposition(None, case.domain.min, case.domain.max, case.periodic, 2 * case.h)
    from psph.cases.build import structure_first_gid

    return case, CoupledStructure(case, dec, structure_first_gid(case))


def rows_of(ps, st):
    rows = np.flatnonzero((ps["gid"] >= st.first_gid) & (ps["gid"] < st.first_gid + st.count))
    return rows[np.argsort(ps["gid"][rows])]


def test_the_built_particles_are_the_layout_on_the_rest_surface():
    case, st = coupled()
    ps = build_particles(case)
    assert count_particles(case) == len(ps)
    rows = rows_of(ps, st)
    assert len(rows) == st.count > 0
    nodes, triangles = reference_shape(case)
    pos, off = st.layout.place(nodes, triangles)
    np.testing.assert_array_equal(ps["pos"][rows], pos)
    np.testing.assert_array_equal(ps["offset"][rows], off)
    # the wetted face is the top one: the particles below the film, their ghost nodes above it, in the water
    assert (ps["pos"][rows, 2] < 0).all() and ((ps["pos"] + ps["offset"])[rows, 2] > 0).all()


def test_the_particles_velocity_is_the_rate_of_their_position():
    """A spinning surface moves its particles as a rigid body; for random node speeds the particles' velocity is
    the central difference of their placed positions (O(delta^2))."""
    case, st = coupled()
    ps = build_particles(case)
    rows = rows_of(ps, st)
    centre, speed, omega = np.array([0.01, -0.02, 0.0]), np.array([0.1, -0.2, 0.3]), np.array([1.0, -2.0, 0.5])
    st.velocities = speed + np.cross(omega, st.points - centre)
    st.place(ps)
    np.testing.assert_allclose(ps["vel"][rows], speed + np.cross(omega, ps["pos"][rows] - centre), rtol=0, atol=1e-12)

    _, rate = placement_rate(st, ps, rows, np.random.default_rng(4))
    np.testing.assert_allclose(ps["vel"][rows], rate, rtol=0, atol=1e-6)


def test_spread_keeps_the_total_force():
    case, st = coupled()
    force = np.random.default_rng(1).normal(size=(st.count, 3))
    nodal, moments = st.spread(force)
    assert moments is None
    np.testing.assert_allclose(nodal.sum(axis=0), force.sum(axis=0), rtol=1e-13, atol=1e-12)
    # a uniform pressure on the film gives the clamped-edge-free interior nodes the same load per area
    normals = triangle_normals(st.points, st.shape.triangles)[st.layout.tri]
    nodal, _ = st.spread(-normals)
    assert nodal[:, 2].sum() == pytest.approx(-st.count, rel=1e-12)


def test_no_fluid_starts_within_half_a_spacing_of_the_films_face():
    """The case's block starts at the film's top face (t/2 = 0.2 dp above its mid-surface): its first row, half a
    spacing off the face, stays fluid. A block from the mid-surface would put that row 0.3 dp off the face, 0.8 dp
    from the film's first layer, where it crept through the walls as the film sagged: those points are left out
    (one row of 20 x 20), the rest a spacing and more from the walls."""
    from scipy.spatial import cKDTree

    from psph.kinds import Kind

    case = parse_case(load_toml(CASE))
    full = build_particles(case)
    assert np.count_nonzero(full["kind"] == Kind.FLUID) == 20 * 20 * 20 == case_fluid_points(case)
    doc = load_toml(CASE)
    doc["fluid"]["blocks"][0]["min"][2] = 0.0
    doc["fluid"]["blocks"][0]["max"][2] = 0.2
    from_mid = parse_case(doc)
    ps = build_particles(from_mid)
    fluid = ps["kind"] == Kind.FLUID
    assert np.count_nonzero(fluid) == 20 * 20 * 19 and len(ps) == count_particles(from_mid)
    assert ps["pos"][fluid, 2].min() == pytest.approx(0.015)
    _, st = coupled()
    walls = (ps["gid"] >= st.first_gid) & (ps["gid"] < st.first_gid + st.count)
    assert cKDTree(ps["pos"][walls]).query(ps["pos"][fluid])[0].min() >= 0.0179


def case_fluid_points(case) -> int:
    from psph.cases.build import lattice_count

    return sum(lattice_count(b.min, b.max, case.numerics.dp) for b in case.fluid.blocks)


@pytest.mark.slow
def test_membrane_under_a_water_column_sags_as_the_film_alone(tmp_path):
    """The case as it ships (dp = 0.01, 0.4 s, 4 to 8 minutes on one thread): the centre's sag over the second half
    within 2 % of the film alone under rho g H (measured 1.2 %: the coupled film carries rho g (H + w - w_mean),
    about 1 % more at the centre), no fluid on the film's under side, none through it."""
    import json
    import subprocess
    import sys

    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "psph", "membrane-hydrostatic-3d", "--out", str(out), "--quiet",
                        "--threads", "1", "--set", "run.vtu=false", "--set", "run.pictures=false"],
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    m = summary["metrics"]
    assert summary["films"] == {"side_flips": 0}
    assert m["particles_below_film"] == 0
    assert m["dry_centre_sag"] == pytest.approx(-0.01094, abs=5e-5)
    assert m["sag_error"] < 0.02, m
