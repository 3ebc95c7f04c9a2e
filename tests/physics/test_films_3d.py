"""3D films (psph.coupling.triangles): the closest point of a triangle, a mesh's open boundary, the wall particles
of a polygon film, the fluid's side labels, and a short run of thin-plate-hydrostatic-3d.

The masking of pairs across a 3D film and the momentum it exchanges with the fluid are tested with the 2D ones in
test_films (parametrised over the dimension).
"""

import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.cases.build import build_particles, count_particles, count_wall_particles
from psph.config import load_toml, parse_case
from psph.coupling.films import Films, film_layers, film_particle_count, film_particles, film_points
from psph.coupling.triangles import closest_on_triangle, fan, open_edges, triangle_normals
from psph.errors import CaseError
from test_films import thin_plate_run, two_waters

THIN_PLATE_3D = builtin_cases()["thin-plate-hydrostatic-3d"].read_text()


def closest_by_parts(p, a, b, c):
    """The nearest point of the triangle by another route: the projection on its plane if that falls inside it,
    else the nearest of its three edges' nearest points."""
    n = np.cross(b - a, c - a)
    q = p - (p - a) @ n / (n @ n) * n
    lam = np.linalg.solve(np.column_stack([b - a, c - a, n]), q - a)[:2]
    if lam.min() >= 0 and lam.sum() <= 1:
        return q
    best = None
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip((p - u) @ (v - u) / ((v - u) @ (v - u)), 0.0, 1.0)
        e = u + t * (v - u)
        if best is None or np.linalg.norm(p - e) < np.linalg.norm(p - best):
            best = e
    return best


def test_closest_point_of_a_triangle_agrees_with_projection_and_edges():
    """2000 random triangles and points: the same nearest point to 1e-12 (round-off of O(1) numbers), and the region
    FACE exactly when the projection falls inside."""
    rng = np.random.default_rng(3)
    regions = set()
    for _ in range(2000):
        a, b, c, p = rng.normal(size=(4, 3))
        qx, qy, qz, region = closest_on_triangle(*p, a, b, c)
        np.testing.assert_allclose([qx, qy, qz], closest_by_parts(p, a, b, c), rtol=0, atol=1e-12)
        regions.add(region)
    assert regions == set(range(7))   # every face, edge and corner region was met


def test_the_open_boundary_of_a_mesh_is_its_edges_of_one_triangle():
    """A square fanned from a corner: four open sides, the diagonal shared. A square round a centre node: the
    centre's corners are not on the boundary."""
    edge_open, corner_open = open_edges(fan(4))   # (0 1 2), (0 2 3)
    np.testing.assert_array_equal(edge_open, [[True, True, False], [False, True, True]])
    assert corner_open.all()
    star = np.array([[4, 0, 1], [4, 1, 2], [4, 2, 3], [4, 3, 0]])
    edge_open, corner_open = open_edges(star)
    np.testing.assert_array_equal(edge_open, [[False, True, False]] * 4)
    np.testing.assert_array_equal(corner_open, [[False, True, True]] * 4)


def thin_plate_3d(points=None, dp=None):
    text = THIN_PLATE_3D
    line = "points = [[0.4, -0.1, 0.0], [0.4, 0.6, 0.0], [0.4, 0.6, 0.08], [0.4, -0.1, 0.08]]"
    assert line in text
    if points is not None:
        text = text.replace(line, f"points = {points}")
    if dp is not None:
        text = text.replace("dp = 0.02", f"dp = {dp}")
    return parse_case(load_toml(text))


def pentagon(centre=(0.4, 0.3, 0.05), radius=0.25):
    """A regular pentagon in a tilted plane (spanned by y and (0.6, 0, 0.8)), its corners as a case string."""
    u, v = np.array([0.0, 1.0, 0.0]), np.array([0.6, 0.0, 0.8])
    angles = np.pi / 2 + 2 * np.pi * np.arange(5) / 5
    corners = np.array(centre) + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    return str(corners.tolist())   # each float in full (its shortest round-trip repr)


@pytest.mark.parametrize("shape", ["rectangle", "pentagon"])
def test_film_particles_are_two_faces_of_layers_mirrored_across_the_plane(shape):
    """Each face s = +-1 has `layers` layers at (m + 1/2) dp on the far side of the plane; each particle's ghost node
    (pos + offset) is its mirror image across the plane, on the face its label names; in the plane the particles
    are one lattice for every layer, inside the polygon: for the rectangle its cells tile it exactly, for the tilted
    pentagon (three triangles) as many as its area holds."""
    case = thin_plate_3d() if shape == "rectangle" else two_waters(pentagon(), dim=3)
    wall = next(w for w in case.walls if w.type == "film")
    nodes = film_points(wall)
    normal = triangle_normals(nodes, fan(len(nodes)))[0]
    np.testing.assert_allclose(triangle_normals(nodes, fan(len(nodes))), normal[None].repeat(len(nodes) - 2, 0),
                               atol=1e-12)
    layers = film_layers(case, wall)
    assert layers == 5   # a kernel support deep: 2h = 2.4 sqrt(3) dp
    pos, off, side = film_particles(case, wall, 0)
    assert film_particle_count(case, wall) == count_wall_particles(case, wall) == len(pos)
    ps = build_particles(case)
    assert count_particles(case) == len(ps)
    film_rows = slice(len(ps) - len(pos), None)   # the last wall of the case, built last
    np.testing.assert_array_equal(ps["pos"][film_rows], pos)
    np.testing.assert_array_equal(ps["side"][film_rows], side)

    dp = case.numerics.dp
    height = (pos - nodes[0]) @ normal            # signed distance from the plane
    ghost = (pos + off - nodes[0]) @ normal
    depths = (np.arange(layers) + 0.5) * dp
    layer = np.argmin(np.abs(np.abs(height)[:, None] - depths[None]), axis=1)
    np.testing.assert_allclose(np.abs(height), depths[layer], rtol=0, atol=1e-12)
    assert (np.sign(height) == -side).all() and (np.sign(ghost) == side).all()
    np.testing.assert_allclose(ghost, -height, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.cross(off, normal), 0.0, atol=1e-12)   # the offsets along the normal
    # in the plane: each layer the same stations
    flat = pos - height[:, None] * normal
    stations = None
    for s in (-1.0, 1.0):
        for m in range(layers):
            mine = flat[(side == s) & (layer == m)]
            key = mine[np.lexsort(np.round(mine, 9).T)]   # rounded: the layers differ in the last bits
            if stations is None:
                stations = key
            np.testing.assert_allclose(key, stations, rtol=0, atol=1e-12)
    if shape == "rectangle":   # 0.7 x 0.08: 35 x 4 cells of dp, a particle in each centre
        assert len(stations) == 35 * 4
        np.testing.assert_allclose(np.sort(np.unique(np.round(stations[:, 1], 9))), (np.arange(35) + 0.5) * dp - 0.1)
        np.testing.assert_allclose(np.sort(np.unique(np.round(stations[:, 2], 9))), (np.arange(4) + 0.5) * dp)
    else:   # the area 5/2 r^2 sin 72 deg = 0.1486 m^2 holds 371.5 cells of dp^2
        assert abs(len(stations) - 2.5 * 0.25 ** 2 * np.sin(0.4 * np.pi) / dp ** 2) < 0.05 * len(stations)
        inside = [np.cross(b - a, stations - a) @ normal >= 0 for a, b in zip(nodes, np.roll(nodes, -1, axis=0))]
        assert np.all(inside)
    assert len(np.unique(np.round(pos / (1e-6 * dp)), axis=0)) == len(pos)


def test_labels_follow_the_nearest_film_point_in_3d():
    """The upright film x = 0.4, y -0.1..0.6, z 0..0.08 (normal +x), and a second one, a horizontal square at y = 0.65,
    x = 1.0..1.1 (normal -y), in a domain not periodic. Past an open edge or corner the label is +-(f + 1.5);
    farther than `reach`, 0."""
    second = ('\n[[walls]]\ntype = "film"\n'   # out of the tank, far enough from the first (check_films_apart)
              'points = [[1.0, 0.65, 0.0], [1.1, 0.65, 0.0], [1.1, 0.65, 0.08], [1.0, 0.65, 0.08]]\n')
    closed = (THIN_PLATE_3D.replace("periodic = [false, false, true]", "")   # its z edges open: not periodic
              .replace("min = [-0.1, -0.1, 0.0]", "min = [-0.1, -0.1, -0.3]").replace("max = [0.9, 0.8, 0.08]",
                                                                                   "max = [1.4, 0.8, 0.4]"))
    case = parse_case(load_toml(closed + second))
    assert not any(case.periodic)
    films = Films(case)
    reach = films.reach
    assert 0.1 < reach < 0.25   # the probes are each within reach of one film only
    probes = {
        (0.41, 0.3, 0.04): 1.0, (0.39, 0.3, 0.04): -1.0,
        (0.4 + 0.99 * reach, 0.3, 0.04): 1.0, (0.4 - 1.01 * reach, 0.3, 0.04): 0.0,
        (0.42, 0.599, 0.04): 1.0, (0.42, 0.601, 0.04): 1.5, (0.38, 0.62, 0.04): -1.5,   # the open top edge
        (0.42, 0.3, 0.081): 1.5, (0.38, 0.3, -0.001): -1.5,                            # the z edges
        (0.41, 0.62, 0.09): 1.5,                                                       # a corner
        (0.4, 0.3, 0.04): 1.0,                                                         # on it: the normal's side
        (1.05, 0.64, 0.04): 2.0, (1.05, 0.66, 0.04): -2.0, (1.15, 0.64, 0.04): 2.5,   # the second film: normal -y
    }
    pos = np.array(list(probes))
    side = np.full(len(pos) + 1, 7.0)
    fluid = np.ones(len(pos) + 1, np.bool_)
    fluid[-1] = False
    films.labels(np.vstack([pos, [[0.41, 0.3, 0.04]]]), fluid, side)
    np.testing.assert_array_equal(side[:-1], list(probes.values()))
    assert side[-1] == 7.0


def test_a_3d_thin_plate_holds_the_water_and_lets_none_through(tmp_path):
    """thin-plate-hydrostatic-3d at dp = 0.02 for 0.3 s: the force within 2 % of rho g (H1^2 - H2^2) W / 2 (the
    averaging window, the last half, holds only two of the tank's sloshing periods), no particle through the film
    and none flipping its label."""
    m = thin_plate_run(tmp_path, "thin-plate-hydrostatic-3d", "--t-end", "0.3", timeout=900)
    assert m["reference_fx"] == pytest.approx(0.5 * 1000.0 * 9.81 * (0.4 ** 2 - 0.2 ** 2) * 0.08, rel=1e-12)
    assert m["force_error"] < 0.02, m


def test_a_film_across_a_periodic_axis_has_no_edge_there():
    """thin-plate-hydrostatic-3d's film spans the periodic z: its edges on z = 0 and 0.08 are closed (the film goes
    on through the boundary), and a particle a step took just past the boundary is labelled as wrapped, by its face
    (the step wraps it after relabelling). The top edge (y = 0.6) and the bottom (y = -0.1) stay open."""
    films = Films(thin_plate_3d())
    np.testing.assert_array_equal(films.facets.edge_open, [[False, True, False], [False, False, True]])
    pos = np.array([[0.41, 0.3, -0.001], [0.39, 0.3, 0.0805], [0.41, 0.61, 0.04], [0.41, 0.61, -0.001]])
    side = np.zeros(len(pos))
    films.labels(pos, np.ones(len(pos), np.bool_), side)
    np.testing.assert_array_equal(side, [1.0, -1.0, 1.5, 1.5])
    assert pos[0, 2] == -0.001   # the caller's positions are not wrapped


def test_a_film_near_a_periodic_boundary_must_span_the_period():
    """The labels look at the film, not its periodic images: a film reaching within its walls' depth and a support
    of a periodic boundary, but not across the period, is refused in one line naming the fix."""
    case_text = THIN_PLATE_3D.replace("[0.4, 0.6, 0.08], [0.4, -0.1, 0.08]", "[0.4, 0.6, 0.04], [0.4, -0.1, 0.04]")
    with pytest.raises(CaseError) as err:
        parse_case(load_toml(case_text))
    message = str(err.value)
    assert "\n" not in message and message.startswith("walls[1].points")
    assert "periodic boundary along z without spanning it" in message and "from 0 to 0.08" in message


def test_3d_films_too_close_are_refused():
    """Two films nearer than twice their walls' depth and a support (0.366 m at dp = 0.02; these are 0.206 m apart,
    corner to edge): one line, both named."""
    second = ('\n[[walls]]\ntype = "film"\n'
              'points = [[0.6, 0.65, 0.0], [0.7, 0.65, 0.0], [0.7, 0.65, 0.08], [0.6, 0.65, 0.08]]\n')
    with pytest.raises(CaseError) as err:
        parse_case(load_toml(THIN_PLATE_3D + second))
    message = str(err.value)
    assert "\n" not in message and message.startswith("walls[2]:")
    assert "from the film walls[1], closer than 0.366 m" in message
    gap = float(message.split("is a film ")[1].split(" m")[0])   # from stations dp apart: within dp/2 of 0.206
    assert 0.206 <= gap <= 0.206 + 0.01, gap
