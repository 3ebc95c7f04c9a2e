"""Thin films (psph.coupling.films): the layout of their two faces' wall particles, the fluid's side labels, the
masking of the pairs across a film, the momentum the fluid and a film body exchange, a short run of the case
thin-plate-hydrostatic, and the checks of a film wall's keys.

Masking equals removal: a fluid particle on one face of a film must not feel anything of the other face (its
fluid, and the wall layers that serve it), so evaluating the scene with the other face's fluid and walls
removed gives the same rates. The kernels sum float64 candidates one by one, a masked lane adding an exact 0.0,
and the neighbour order is canonical (cell, gid), so the remaining candidates are summed in the same order:
measured bit for bit (difference 0.0) in acc, drho and the face's wall densities; asserted bit for bit.

Conservation: every fluid-film pair a fluid particle keeps enters the body force with the opposite sign, and
the body kernel leaves out the pairs the pair kernel leaves out. Measured: 0 to 3e-16 of the sum of the terms'
magnitudes (laminar + no-slip and artificial viscosity, a straight and a bent film, with fluid past the film's
open end labelled +-1.5 and meeting both faces' fluid); asserted 1e-12 as in test_body_forces.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from psph.assemble import FluidRHS
from psph.cases import builtin_cases
from psph.cases.build import build_particles, count_particles, count_wall_particles
from psph.config import load_toml, parse_case
from psph.coupling.films import Films, film_layers, film_normals, film_particle_count, film_particles, film_points
from psph.errors import CaseError
from psph.kinds import KIND_DTYPE, Kind
from psph.particles import ParticleSet
from test_body_forces import decomposition, disordered

THIN_PLATE = builtin_cases()["thin-plate-hydrostatic"].read_text()
FILM_LINE = "points = [[0.4, -0.1], [0.4, 0.6]]  # upwards: its +side (the normal's) is the right; on into the floor"
BENT = [[0.4, 0.0], [0.4, 0.3], [0.55, 0.45], [0.7, 0.47]]   # segments 0.3, 0.212, 0.151 m: none a whole dp count


def thin_plate(points=None, dp=None, extra_walls=""):
    """The built-in case thin-plate-hydrostatic, its film along `points` (default its own), other walls added."""
    text = THIN_PLATE
    assert FILM_LINE in text
    if points is not None:
        text = text.replace(FILM_LINE, f"points = {points}")
    if dp is not None:
        text = text.replace("dp = 0.01", f"dp = {dp}")
    return parse_case(load_toml(text + extra_walls))


# ---- the layout of the wall particles --------------------------------------------------------------------------
def polyline_foot(points, x):
    """For each row of x: (segment, distance to it, arc length of the foot) of the nearest segment of the polyline."""
    a, b = points[:-1], points[1:]
    t = b - a
    length = np.linalg.norm(t, axis=1)
    u = np.clip(np.einsum("ksd,sd->ks", x[:, None, :] - a[None], t) / length ** 2, 0.0, 1.0)
    foot = a[None] + u[..., None] * t[None]
    dist = np.linalg.norm(x[:, None, :] - foot, axis=2)
    seg = np.argmin(dist, axis=1)
    ends = np.concatenate([[0.0], np.cumsum(length)])
    rows = np.arange(len(x))
    return seg, dist[rows, seg], ends[seg] + u[rows, seg] * length[seg]


@pytest.mark.parametrize("points", [None, BENT], ids=["straight", "bent"])
@pytest.mark.parametrize("dp", [0.01, 0.02])
def test_film_particles_are_two_faces_of_layers_mirrored_across_the_film(points, dp):
    """Each face s = +-1 has `layers` layers at (m + 1/2) dp on the far side of the mid-surface, at spacings of
    total length / round(total length / dp) along the polyline, centred in them (psph.coupling.films.lay_out);
    each particle's ghost node (pos + offset) is its mirror image across its own segment, on the face its label
    names. Positions to 1e-12 m (round-off of a few products of O(1) numbers, measured below 1e-15)."""
    case = thin_plate(None if points is None else str(points), dp)
    wall = next(w for w in case.walls if w.type == "film")
    pts = film_points(wall)
    normals = film_normals(pts)
    layers = film_layers(case, wall)
    assert layers == int(np.ceil(2 * case.h / dp - 1e-9)) == 4   # a kernel support deep (h = 1.2 sqrt(2) dp)
    total = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    along = int(round(total / dp))
    pos, off, side = film_particles(case, wall, 0)

    # the bookkeeping: the count without building, and the built case
    assert len(pos) == len(off) == len(side) == along * 2 * layers
    assert film_particle_count(case, wall) == count_wall_particles(case, wall) == len(pos)
    ps = build_particles(case)
    assert count_particles(case) == len(ps)
    film_rows = slice(len(ps) - len(pos), None)   # the last wall of the case, built last
    np.testing.assert_array_equal(ps["pos"][film_rows], pos)
    np.testing.assert_array_equal(ps["offset"][film_rows], off)
    np.testing.assert_array_equal(ps["side"][film_rows], side)

    # two faces, labelled +-(index + 1), each of `layers` layers of `along` particles
    assert set(np.unique(side)) == {-1.0, 1.0}
    half = 0.5 * np.linalg.norm(off, axis=1)
    depths = (np.arange(layers) + 0.5) * dp
    layer = np.argmin(np.abs(half[:, None] - depths[None]), axis=1)
    np.testing.assert_allclose(half, depths[layer], rtol=0, atol=1e-12)
    for s in (-1.0, 1.0):
        for m in range(layers):
            assert np.count_nonzero((side == s) & (layer == m)) == along

    # the mirror: the midpoint of particle and ghost node on the film, the offset along its segment's normal
    ghost = pos + off
    seg, dist, arc = polyline_foot(pts, pos + 0.5 * off)
    np.testing.assert_allclose(dist, 0.0, rtol=0, atol=1e-12)
    n = normals[seg]
    np.testing.assert_allclose(off[:, 0] * n[:, 1] - off[:, 1] * n[:, 0], 0.0, rtol=0, atol=1e-12)
    d_ghost = np.einsum("kd,kd->k", ghost - pts[seg], n)
    d_self = np.einsum("kd,kd->k", pos - pts[seg], n)
    assert (np.sign(d_ghost) == side).all()    # the ghost node in the water of the face the label names
    assert (np.sign(d_self) == -side).all()    # the particle itself on the other face's side
    np.testing.assert_allclose(d_ghost, -d_self, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(d_self), depths[layer], rtol=0, atol=1e-12)
    # along the film: the same stations in every layer, centred in spacings of total / along
    stations = (np.arange(along) + 0.5) * total / along
    for s in (-1.0, 1.0):
        for m in range(layers):
            mine = (side == s) & (layer == m)
            np.testing.assert_allclose(np.sort(arc[mine]), stations, rtol=0, atol=1e-12)
    # no two particles in one place
    assert len(np.unique(np.round(pos / (1e-6 * dp)), axis=0)) == len(pos)


def test_the_film_cuts_the_floor_under_its_foot_in_two():
    """The tank's own wall particles within reach of the film take the side of the film's plane, +-1 (not +-1.5,
    though past the film's end): each half of the floor serves its own face's water; farther ones stay 0."""
    case = thin_plate()
    ps = build_particles(case)
    reach = Films(case).reach
    box = np.flatnonzero(ps["kind"] == Kind.WALL)[:count_wall_particles(case, case.walls[0])]
    x, side = ps["pos"][box, 0], ps["side"][box]
    near = np.abs(x - 0.4) < reach - case.numerics.dp
    far = np.abs(x - 0.4) > reach + case.numerics.dp
    assert near.sum() > 40 and far.sum() > 100
    np.testing.assert_array_equal(side[near], np.sign(x[near] - 0.4))
    assert not side[far].any()
    assert set(np.unique(side)) == {-1.0, 0.0, 1.0}


def test_a_second_film_labels_its_walls_two():
    case = thin_plate(extra_walls='\n[[walls]]\ntype = "film"\npoints = [[0.7, 0.6], [0.7, 0.1]]\n')
    films = [w for w in case.walls if w.type == "film"]
    assert len(films) == 2
    _, _, side = film_particles(case, films[1], 1)
    assert set(np.unique(side)) == {-2.0, 2.0}
    ps = build_particles(case)
    assert set(np.unique(ps["side"][ps["kind"] == Kind.WALL])) == {-2.0, -1.0, 0.0, 1.0, 2.0}


# ---- the fluid's side labels -----------------------------------------------------------------------------------
def test_labels_follow_the_nearest_film_point():
    """Film 1 at x = 0.4 upwards from y = 0 to 0.6 (normal +x); film 2 at x = 0.7 downwards from 0.6 to 0.1
    (normal -x). Farther than `reach` the label is 0; past an open end it is +-(f + 1.5), by the side of the end
    segment's line; rows not in the mask are left alone."""
    case = thin_plate(extra_walls='\n[[walls]]\ntype = "film"\npoints = [[0.7, 0.6], [0.7, 0.1]]\n')
    films = Films(case)
    dp, reach = case.numerics.dp, films.reach
    # the far face's walls lie up to `layers` spacings past the film: a particle that can reach them is labelled
    assert reach >= film_layers(case, case.walls[1]) * dp + 2 * case.h
    assert reach < 0.3 / 2   # the films are 0.3 m apart: the test points below are near one film only
    probes = {
        (0.41, 0.3): 1.0, (0.39, 0.3): -1.0,                    # either face of film 1
        (0.4 + 0.99 * reach, 0.3): 1.0, (0.4 - 0.99 * reach, 0.3): -1.0,
        (0.4 + 1.01 * reach, 0.3): 0.0, (0.4 - 1.01 * reach, 0.3): 0.0,   # out of reach
        (0.42, 0.599): 1.0, (0.42, 0.601): 1.5, (0.38, 0.65): -1.5,  # below and beyond the open top end
        (0.4, 0.65): 1.5,                                          # straight above it: on the line, the normal's side
        (0.42, -0.101): 1.5,                                       # below the open bottom end, in the floor
        (0.4, 0.3): 1.0,                                           # on the film: the normal's side
        (0.69, 0.3): 2.0, (0.71, 0.3): -2.0,                       # film 2: its normal is -x
        (0.72, 0.101): -2.0, (0.72, 0.099): -2.5,                  # its open end at the bottom
    }
    pos = np.array(list(probes))
    expected = np.array(list(probes.values()))
    side = np.full(len(pos) + 1, 7.0)
    fluid = np.ones(len(pos) + 1, np.bool_)
    fluid[-1] = False
    films.labels(np.vstack([pos, [[0.41, 0.3]]]), fluid, side)
    np.testing.assert_array_equal(side[:-1], expected)
    assert side[-1] == 7.0


def test_the_search_by_blocks_finds_what_a_search_of_every_segment_finds():
    """psph.coupling.polylines passes over blocks of BLOCK segments no nearer than the nearest point so far: the
    labels of 20,000 random points near two films (a zigzag of 37 segments, not a whole number of blocks, and a
    straight one above it) are those of the same kernel with every block's box infinite (nothing passed over)."""
    from psph.coupling.polylines import BLOCK, _polyline_sides

    x = np.linspace(0.1, 0.7, 38)
    zigzag = str(np.column_stack([x, 0.3 + 0.02 * (-1.0) ** np.arange(38)]).tolist())
    case = thin_plate(zigzag, extra_walls='\n[[walls]]\ntype = "film"\npoints = [[0.4, 0.65], [0.4, 0.5]]\n')
    films = Films(case).facets
    assert len(films.seg_a) == 38 and 37 % BLOCK
    pos = np.random.default_rng(5).uniform([0.0, 0.0], [0.8, 0.7], (20000, 2))
    fluid = np.ones(len(pos), np.bool_)
    reach = Films(case).reach
    boxes, blocks = films._boxes(reach)
    fast, full = np.zeros(len(pos)), np.zeros(len(pos))
    _polyline_sides(pos, fluid, films.seg_a, films.seg_n, films.seg_len, films.seg_film, films.open_start,
                    films.open_end, films.film_segs, boxes, films.block0, blocks, reach, fast)
    everything = np.tile([-np.inf, -np.inf, np.inf, np.inf], (len(blocks), 1))
    _polyline_sides(pos, fluid, films.seg_a, films.seg_n, films.seg_len, films.seg_film, films.open_start,
                    films.open_end, films.film_segs, boxes, films.block0, everything, reach, full)
    np.testing.assert_array_equal(fast, full)
    assert set(np.unique(fast)) == {-2.5, -2.0, -1.5, -1.0, 0.0, 1.0, 1.5, 2.0, 2.5}


def test_update_counts_particles_through_a_film():
    case = thin_plate()
    films = Films(case)
    ps = ParticleSet({"pos": np.array([[0.39, 0.3], [0.41, 0.3], [0.39, 0.65], [0.42, 0.3]]),
                      "kind": np.array([Kind.FLUID, Kind.FLUID, Kind.FLUID, Kind.WALL], dtype=KIND_DTYPE),
                      "side": np.array([-1.0, 1.0, 0.0, 1.0])})
    films.update(ps)
    assert films.side_flips == 0
    # particle 0 goes through the film, 1 stays on its face, 2 comes round the open end (from -1.5: no flip), the
    # wall particle keeps its label wherever it is
    ps["pos"][:] = [[0.41, 0.3], [0.41, 0.31], [0.41, 0.3], [0.38, 0.3]]
    films.update(ps)
    assert films.side_flips == 1
    np.testing.assert_array_equal(ps["side"], [1.0, 1.0, 1.0, 1.0])


# ---- masking equals removal ------------------------------------------------------------------------------------
FULL_FILM = {2: "[[0.4, 0.0], [0.4, 0.6]]",   # across the whole of both waters
             3: "[[0.4, 0.0, -0.1], [0.4, 0.6, -0.1], [0.4, 0.6, 0.2], [0.4, 0.0, 0.2]]"}


def two_waters(points=None, viscosity="laminar", no_slip=True, body=False, dim=2):
    """A film (default FULL_FILM) between two jittered blocks of water moving against each other, no other wall; in
    3D the blocks are 0.1 m (5 spacings) deep along z."""
    def vec(*xyz):
        return str(list(xyz[:dim]))
    owner = f'body = "plate"\n[[bodies]]\nname = "plate"\nmoment_centre = {vec(0.4, 0.0, 0.05)}' if body else ""
    points = points or FULL_FILM[dim]
    text = f"""
[case]
name = "two-waters"
dim = {dim}
[domain]
min = {vec(-0.3, -0.3, -0.3)}
max = {vec(1.1, 0.9, 0.4)}
[fluid]
rho0 = 1000.0
nu = 1e-2
gravity = {vec(0.0, -9.81, 0.0)}
jitter = 0.2
blocks = [{{min = {vec(0.0, 0.1, 0.0)}, max = {vec(0.4, 0.5, 0.1)}, velocity = {vec(0.3, -0.2, 0.1)}}},
          {{min = {vec(0.4, 0.1, 0.0)}, max = {vec(0.8, 0.5, 0.1)}, velocity = {vec(-0.4, 0.1, -0.2)}}}]
[[walls]]
type = "film"
points = {points}
{owner}
[numerics]
dp = 0.02
sound_speed = 20.0
viscosity = "{viscosity}"
alpha = 0.1
boundary = "mdbc"
no_slip = {str(no_slip).lower()}
density_diffusion = "fourtakas"
[run]
t_end = 1.0
"""
    return parse_case(load_toml(text))


def by_gid(ps, mask):
    """Row indices of the particles in `mask`, in gid order."""
    rows = np.flatnonzero(mask)
    return rows[np.argsort(ps["gid"][rows])]


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("face", [-1.0, 1.0])
def test_a_face_feels_nothing_of_the_other(face, dim):
    """The fluid on `face` gets the same bits with the other face's fluid and walls there as without them."""
    case = two_waters(dim=dim)
    full = disordered(case)
    kind, x = full["kind"], full["pos"][:, 0]
    mine = lambda ps: (ps["kind"] == Kind.FLUID) & (np.sign(ps["pos"][:, 0] - 0.4) == face)
    other = ((kind == Kind.FLUID) & ~mine(full)) | ((kind == Kind.WALL) & (full["side"] == -face))
    # the test means something: the other face's fluid and walls lie within a support of this face's fluid
    near = np.abs(x - 0.4) < 2 * case.h
    assert (near & mine(full)).any() and (near & other & (kind == Kind.FLUID)).any()
    assert ((kind == Kind.WALL) & (full["side"] == -face) & (np.sign(x - 0.4) == face)).any()
    part = ParticleSet(full.take(~other))
    unmasked = full.copy()
    unmasked["side"] = np.zeros(len(full))
    a = FluidRHS(case, decomposition(case)).evaluate(full)
    b = FluidRHS(case, decomposition(case)).evaluate(part)
    c = FluidRHS(case, decomposition(case)).evaluate(unmasked)
    ra, rb, rc = by_gid(full, mine(full)), by_gid(part, mine(part)), by_gid(unmasked, mine(unmasked))
    np.testing.assert_array_equal(full["gid"][ra], part["gid"][rb])
    assert len(ra) == 400 * (5 if dim == 3 else 1)
    np.testing.assert_array_equal(a.acc[ra], b.acc[rb])
    np.testing.assert_array_equal(a.drho[ra], b.drho[rb])
    # the walls serving this face: the same densities from their ghost nodes (mDBC), and no-slip velocities
    wa = by_gid(full, (full["kind"] == Kind.WALL) & (full["side"] == face))
    wb = by_gid(part, (part["kind"] == Kind.WALL) & (part["side"] == face))
    np.testing.assert_array_equal(full["rho"][wa], part["rho"][wb])
    np.testing.assert_array_equal(full["velv"][wa], part["velv"][wb])
    # and without the labels the other face is felt (what the comparison would catch)
    assert not np.array_equal(a.acc[ra], c.acc[rc])


# ---- conservation ----------------------------------------------------------------------------------------------
ENDING_FILMS = {
    "straight": "[[0.4, 0.0], [0.4, 0.3]]",
    "bent": "[[0.4, 0.0], [0.4, 0.2], [0.5, 0.3]]",
    # tilted, and ending along z inside the water too (z = 0.05 < 0.1): the fluid goes round two edges and a corner
    "3d-tilted": "[[0.4, 0.0, -0.1], [0.5, 0.3, -0.1], [0.5, 0.3, 0.05], [0.4, 0.0, 0.05]]",
}


@pytest.mark.parametrize("viscosity, no_slip", [("laminar", True), ("artificial", False)])
@pytest.mark.parametrize("points", ENDING_FILMS)
def test_fluid_and_film_exchange_equal_and_opposite_momentum(points, viscosity, no_slip):
    """The film (the only wall) is the body 'plate'; it ends inside the water (y = 0.3 < 0.5), so fluid past its
    open end, labelled +-1.5, meets the fluid of both faces and its own side's walls."""
    case = two_waters(ENDING_FILMS[points], viscosity, no_slip, body=True, dim=3 if points.startswith("3d") else 2)
    ps = disordered(case)
    rates = FluidRHS(case, decomposition(case)).evaluate(ps)
    fluid = ps["kind"] == Kind.FLUID
    wall = ps["kind"] == Kind.WALL
    body = rates.body
    assert len(body.gid) == int(wall.sum()) == count_wall_particles(case, case.walls[0])
    # fluid beyond the film's end within a support of both faces' walls
    zero = ps["pos"][fluid & (np.abs(ps["side"]) == 1.5)]
    for face in (-1.0, 1.0):
        walls = ps["pos"][wall & (ps["side"] == face)]
        r = np.linalg.norm(zero[:, None, :] - walls[None], axis=2)
        assert (r < 2 * case.h).any()
    fluid_gets = ps["mass"][fluid, None] * (rates.acc[fluid] - np.array(case.gravity))
    scale = np.abs(fluid_gets).sum(axis=0) + np.abs(body.force).sum(axis=0)
    residual = np.abs(fluid_gets.sum(axis=0) + body.force.sum(axis=0)) / scale
    assert residual.max() < 1e-12, residual
    assert np.abs(body.force.sum(axis=0)).max() > 1e-3 * np.abs(body.force).sum()   # a net force to conserve
    assert np.abs(body.viscous).sum() > 0.01 * np.abs(body.force).sum()   # the viscous terms are exercised


# ---- a short run of thin-plate-hydrostatic --------------------------------------------------------------------
def thin_plate_run(tmp_path, case, *args, timeout):
    """The metrics of a run of `case` (psph in a subprocess), which must complete with no particle through the film
    and none flipping its label."""
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "psph", case, *args, "--out", str(out), "--quiet", "--threads", "1",
                        "--set", "run.vtu=false", "--set", "run.pictures=false"],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["films"] == {"side_flips": 0}
    assert summary["metrics"]["particles_crossed"] == 0
    return summary["metrics"]


def test_thin_plate_holds_the_water_and_lets_none_through(tmp_path):
    """dp = 0.02, 0.5 s (2098 steps; 4 to 40 s on one thread, by the machine's load): the force, averaged over
    the last half (about four periods of the tank's sloshing, +-4 % around the mean), measured 0.0018 of
    rho g (H1^2 - H2^2) / 2 (0.0037 at 0.3 s, 0.00065 at 1.0 s); asserted 0.005. The face pressures' rms errors,
    measured 0.0099 (deep face) and 0.027 (shallow face: 10 particles below its surface's truncation);
    asserted 0.05. No particle through the film, none flipping its label."""
    m = thin_plate_run(tmp_path, "thin-plate-hydrostatic", "--dp", "0.02", "--t-end", "0.5", timeout=600)
    assert m["reference_fx"] == pytest.approx(0.5 * 1000.0 * 9.81 * (0.4 ** 2 - 0.2 ** 2), rel=1e-12)
    assert m["force_error"] < 0.005, m
    assert m["face_pressure_error_minus"] < 0.05 and m["face_pressure_error_plus"] < 0.05, m


# ---- bad input ---------------------------------------------------------------------------------------------------
FILM_3D = """
[case]
name = "film-3d"
dim = 3
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.9, 0.8, 0.3]
[fluid]
rho0 = 1000.0
gravity = [0.0, -9.81, 0.0]
blocks = [{min = [0.0, 0.0, 0.0], max = [0.4, 0.4, 0.2]}]
[[walls]]
type = "film"
points = [[0.4, 0.0, 0.1], [0.4, 0.6, 0.1]]
[numerics]
dp = 0.02
sound_speed = 28.0
boundary = "mdbc"
[run]
t_end = 1.0
"""
BAD = {
    "3d-two-points": (FILM_3D, ["walls[0].points", "a 3D film needs at least 3 points, got 2"]),
    "3d-not-flat": (FILM_3D.replace("[[0.4, 0.0, 0.1], [0.4, 0.6, 0.1]]",
                                    "[[0.4, 0.0, 0.0], [0.4, 0.6, 0.0], [0.4, 0.6, 0.2], [0.45, 0.0, 0.2]]"),
                    ["walls[0].points", "corner 3 lies 0.0", "off the plane", "flat convex polygon"]),
    "3d-not-convex": (FILM_3D.replace("[[0.4, 0.0, 0.1], [0.4, 0.6, 0.1]]",
                                      "[[0.4, 0.0, 0.0], [0.4, 0.6, 0.2], [0.4, 0.6, 0.0], [0.4, 0.0, 0.2]]"),
                      ["walls[0].points", "not go round a convex polygon"]),
    "3d-on-a-line": (FILM_3D.replace("[[0.4, 0.0, 0.1], [0.4, 0.6, 0.1]]",
                                     "[[0.4, 0.0, 0.0], [0.4, 0.3, 0.0], [0.4, 0.6, 0.0]]"),
                     ["walls[0].points", "first three corners lie on a line"]),
    "3d-short-side": (FILM_3D.replace("[[0.4, 0.0, 0.1], [0.4, 0.6, 0.1]]",
                                      "[[0.4, 0.0, 0.0], [0.4, 0.6, 0.0], [0.4, 0.6, 0.01]]"),
                      ["walls[0].points", "side 1 is 0.01 m long, shorter than dp"]),
    "one-point": (THIN_PLATE.replace(FILM_LINE, "points = [[0.4, 0.0]]"),
                  ["walls[1].points", "at least 2 points, got 1"]),
    "no-points": (THIN_PLATE.replace(FILM_LINE, ""), ["walls[1].points", "at least 2 points, got 0"]),
    "segment-shorter-than-dp": (THIN_PLATE.replace(FILM_LINE, "points = [[0.4, 0.0], [0.4, 0.005], [0.4, 0.6]]"),
                                ["walls[1].points", "segment 0 is 0.005 m long, shorter than dp"]),
    "point-of-3-numbers": (THIN_PLATE.replace(FILM_LINE, "points = [[0.4, 0.0], [0.4, 0.6, 0.0]]"),
                           ["walls[1].points[1]", "expected 2 finite numbers"]),
    "dbc": (THIN_PLATE.replace('boundary = "mdbc"', 'boundary = "dbc"'), ["walls[1]:", "mDBC"]),
    "film-with-velocity": (THIN_PLATE.replace(FILM_LINE, FILM_LINE + "\nvelocity = [0.1, 0.0]"),
                           ["walls[1]:", "stands still", "velocity"]),
    "film-with-corner": (THIN_PLATE.replace(FILM_LINE, FILM_LINE + "\nmin = [0.4, 0.0]"),
                         ["walls[1].min", "no meaning for a film"]),
    "films-too-close": (THIN_PLATE + '\n[[walls]]\ntype = "film"\npoints = [[0.5, 0.1], [0.5, 0.3]]\n',
                        ["walls[2]:", "is a film 0.1 m from the film walls[1], closer than 0.148 m"]),
    "self-crossing": (THIN_PLATE.replace(FILM_LINE, "points = [[0.3, 0.1], [0.5, 0.3], [0.5, 0.1], [0.3, 0.3]]"),
                      ["walls[1].points", "crosses itself (segments 0 and 2)"]),
    "folded-back": (THIN_PLATE.replace(FILM_LINE, "points = [[0.3, 0.1], [0.3, 0.3], [0.35, 0.3], [0.3, 0.3001], "
                                                  "[0.3, 0.2]]"),
                    ["walls[1].points", "crosses itself (segments 0 and 3)"]),
    "points-on-a-box": (THIN_PLATE.replace('open_sides = ["+y"]',
                                           'open_sides = ["+y"]\npoints = [[0.0, 0.0], [0.8, 0.0]]'),
                        ["walls[0].points", "is for a film, not a box"]),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_films_are_named_in_one_line(name):
    text, fragments = BAD[name]
    with pytest.raises(CaseError) as err:
        parse_case(load_toml(text))
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(fragments[0]), message
    for f in fragments:
        assert f in message, (f, message)


def test_snapshots_hold_the_side_labels(tmp_path):
    """Five steps of thin-plate-hydrostatic at dp = 0.02: the snapshots (HDF5 and VTU) carry each particle's side
    label: near the film the deep water's -1 and the shallow water's +1, far from it 0; the film's walls +-1."""
    import h5py
    import meshio

    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "psph", "thin-plate-hydrostatic", "--dp", "0.02", "--steps", "5",
                        "--out", str(out), "--quiet", "--threads", "1", "--set", "run.pictures=false"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with h5py.File(out / "snapshots" / "snap_00001.h5") as f:
        g = f["particles"]
        side, kind, x = g["side"][()], g["kind"][()], g["pos"][()][:, 0]
    fluid = kind == Kind.FLUID
    near = np.abs(x - 0.4) < 0.05   # the film at x = 0.4; far from it the label is 0
    assert set(np.unique(side[fluid & near & (x < 0.4)])) == {-1.0}
    assert set(np.unique(side[fluid & near & (x > 0.4)])) == {1.0} and set(np.unique(side[fluid & (x < 0.1)])) == {0.0}
    assert {-1.0, 1.0} <= set(np.unique(side[kind == Kind.WALL]))
    vtu = meshio.read(out / "snapshots" / "snap_00001.vtu")
    np.testing.assert_array_equal(np.asarray(vtu.point_data["side"]).ravel(), side)
