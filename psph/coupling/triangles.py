"""3D films: triangle meshes, the wall particles laid on them, and the fluid's side labels.

A 3D film is a triangle mesh (a flat convex polygon fanned from its first corner for a film wall; the wing's film
for a structure). Its normal per triangle is the right-hand rule of the corner order, (b - a) x (c - a): the
+side is the one it points to. Its open edges are the edges of one triangle only; a fluid particle whose nearest
film point lies on an open edge (or a corner of one) is beyond the film's edge (psph.coupling.films).

The wall particles are laid on the film's plane at rest, on a lattice of about dp along two in-plane axes (the
global x axis projected on the plane, or y; and the normal's cross product with it), centred in the polygon's
bounding rectangle so that a rectangle's outermost particles sit half a spacing inside its edges, as the 2D films'
do at their ends. Each keeps its triangle and barycentric coordinates, so that it follows the mesh when the mesh
moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from psph.coupling.polylines import flipped

# the closest-point regions of a triangle (a, b, c): its face, an edge, a corner
FACE, EDGE_AB, EDGE_BC, EDGE_CA, CORNER_A, CORNER_B, CORNER_C = range(7)
PLANAR_TOLERANCE = 1e-6   # of the polygon's size: corners farther from its plane are refused


def triangle_normals(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Each triangle's unit normal (b - a) x (c - a) / |...|, (m, 3)."""
    a, b, c = (nodes[triangles[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def fan(count: int) -> np.ndarray:
    """The triangles of a convex polygon of `count` corners fanned from its first: (count - 2, 3)."""
    return np.array([[0, k, k + 1] for k in range(1, count - 1)], dtype=np.int64)


def polygon_problem(points: np.ndarray, dp: float) -> str:
    """Why the corners `points` (k, 3) are not a flat convex polygon with sides of at least dp ('' if they are)."""
    if len(points) < 3:
        return f"a 3D film needs at least three corners, got {len(points)}"
    sides = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
    if np.any(sides < dp * (1 - 1e-9)):
        k = int(np.argmin(sides))
        return f"side {k} is {sides[k]:.3g} m long, shorter than dp ({dp:g} m)"
    normal = np.cross(points[1] - points[0], points[2] - points[0])
    if np.linalg.norm(normal) <= 1e-12 * sides.max() ** 2:
        return "its first three corners lie on a line"
    normal /= np.linalg.norm(normal)
    off = np.abs((points - points[0]) @ normal)
    if np.any(off > PLANAR_TOLERANCE * sides.max()):
        k = int(np.argmax(off))
        return f"corner {k} lies {off[k]:.3g} m off the plane of the first three: a film wall is flat"
    turns = np.cross(np.roll(points, -1, axis=0) - points, np.roll(points, -2, axis=0) - np.roll(points, -1, axis=0))
    if np.any(turns @ normal <= 0.0):
        return "the corners do not go round a convex polygon in one sense"
    return ""


def open_edges(triangles: np.ndarray, nodes=None, closed_planes=()) -> tuple[np.ndarray, np.ndarray]:
    """(edge_open (m, 3), corner_open (m, 3)): whether each triangle's edges ab, bc, ca belong to it alone, and whether
    each of its corners lies on such an edge. An edge in one of the closed_planes ((axis, value): a periodic
    boundary, through which the film goes on) is not open."""
    edges = np.sort(np.stack([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]], axis=1), axis=2)
    flat = edges.reshape(-1, 2)
    _, inverse, counts = np.unique(flat, axis=0, return_inverse=True, return_counts=True)
    edge_open = (counts[inverse.ravel()] == 1).reshape(-1, 3)
    for axis, value in closed_planes:
        on = np.abs(nodes[:, axis] - value) <= PLANAR_TOLERANCE * np.ptp(nodes, axis=0).max()
        edge_open &= ~(on[edges[..., 0]] & on[edges[..., 1]])
    boundary_nodes = np.unique(flat[edge_open.ravel()])
    corner_open = np.isin(triangles, boundary_nodes)
    return edge_open, corner_open


@dataclass(frozen=True)
class TriangleLayout:
    """Wall particles laid on a triangle mesh, each by its place on it: triangle, barycentric coordinates (n, 3),
    signed distance from the mid-surface along the triangle's normal, the face it serves (+-1) and the distance from
    it to its ghost node (its mirror image across that face)."""
    tri: np.ndarray
    bary: np.ndarray
    depth: np.ndarray
    face: np.ndarray
    mirror: np.ndarray

    def __len__(self):
        return len(self.tri)

    def place(self, nodes: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(positions, mDBC offsets) on the mesh (nodes (k, 3), its current shape; triangles (m, 3))."""
        corners = nodes[triangles[self.tri]]                    # (n, 3 corners, 3)
        n = triangle_normals(nodes, triangles)[self.tri]
        pos = np.einsum("nk,nkd->nd", self.bary, corners) + self.depth[:, None] * n
        return pos, (self.face * self.mirror)[:, None] * n


def lay_out_flat(nodes, triangles, dp: float, layers: int, faces=(-1.0, 1.0),
                 half_thickness: float = 0.0) -> TriangleLayout:
    """The layers of wall particles of a flat film (nodes (k, 3) in one plane, triangles (m, 3)): a lattice of about
    dp over its plane (see the module docstring), and for each face s in `faces`, `layers` layers at
    s (half_thickness - (j + 1/2) dp) along the normal, as psph.coupling.polylines.lay_out does in 2D."""
    nodes = np.asarray(nodes, float)
    normal = triangle_normals(nodes, triangles[:1])[0]
    e1 = in_plane_axis(normal)
    e2 = np.cross(normal, e1)
    plane = (nodes - nodes[0]) @ np.column_stack([e1, e2])       # (k, 2) in-plane coordinates
    lo, hi = plane.min(axis=0), plane.max(axis=0)
    counts = np.maximum(np.round((hi - lo) / dp).astype(int), 1)
    axes = [lo[a] + (np.arange(counts[a]) + 0.5) * (hi[a] - lo[a]) / counts[a] for a in range(2)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    tri, bary = _locate(plane, triangles, grid)
    keep = tri >= 0
    tri, bary = tri[keep], bary[keep]
    rows = [(s, j) for s in faces for j in range(layers)]
    face = np.repeat([s for s, _ in rows], len(tri)).astype(float)
    inward = np.repeat([(j + 0.5) * dp for _, j in rows], len(tri))
    return TriangleLayout(tri=np.tile(tri, len(rows)), bary=np.tile(bary, (len(rows), 1)),
                          depth=face * (half_thickness - inward), face=face, mirror=2.0 * inward)


def in_plane_axis(normal: np.ndarray) -> np.ndarray:
    """The lattice's first axis in a plane: the global x axis projected on it, or y where x is its normal (so that
    a film's lattice lines up with the fluid's wherever the plane allows)."""
    for axis in np.eye(3)[:2]:
        e = axis - (axis @ normal) * normal
        if np.linalg.norm(e) > 0.1:
            return e / np.linalg.norm(e)
    raise AssertionError("unreachable: x and y cannot both be normal to a plane")


def _locate(plane: np.ndarray, triangles: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(triangle, barycentric coordinates) of each 2D point in the flat mesh (plane: its nodes' 2D coordinates): the
    first triangle holding it, to 1e-9 of its size; -1 for a point outside every triangle."""
    tri = np.full(len(points), -1, np.int64)
    bary = np.zeros((len(points), 3))
    for t, (i, j, k) in enumerate(triangles):
        a, b, c = plane[i], plane[j], plane[k]
        m = np.column_stack([b - a, c - a])
        vw = np.linalg.solve(m, (points - a).T).T
        lam = np.column_stack([1.0 - vw.sum(axis=1), vw])
        inside = (tri < 0) & np.all(lam >= -1e-9, axis=1)
        tri[inside], bary[inside] = t, lam[inside]
    return tri, bary


@njit(cache=True, error_model="numpy")
def closest_on_triangle(px, py, pz, a, b, c):
    """The point of triangle (a, b, c) nearest p, as (qx, qy, qz, region): Ericson, Real-Time Collision Detection
    (2005) 5.1.5, by the Voronoi regions of its corners, edges and face."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    apx, apy, apz = px - a[0], py - a[1], pz - a[2]
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return a[0], a[1], a[2], CORNER_A
    bpx, bpy, bpz = px - b[0], py - b[1], pz - b[2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return b[0], b[1], b[2], CORNER_B
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return a[0] + v * abx, a[1] + v * aby, a[2] + v * abz, EDGE_AB
    cpx, cpy, cpz = px - c[0], py - c[1], pz - c[2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return c[0], c[1], c[2], CORNER_C
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return a[0] + w * acx, a[1] + w * acy, a[2] + w * acz, EDGE_CA
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2]), EDGE_BC
    denom = 1.0 / (va + vb + vc)
    v, w = vb * denom, vc * denom
    return a[0] + abx * v + acx * w, a[1] + aby * v + acy * w, a[2] + abz * v + acz * w, FACE


@njit(cache=True)
def _region_open(region, edge_open, corner_open):
    """Whether a closest point in `region` of a triangle lies on the film's open boundary."""
    if region == EDGE_AB:
        return edge_open[0]
    if region == EDGE_BC:
        return edge_open[1]
    if region == EDGE_CA:
        return edge_open[2]
    if region >= CORNER_A:
        return corner_open[region - CORNER_A]
    return False


@njit(cache=True, error_model="numpy")
def _triangle_sides(pos, fluid, corners, normals, edge_open, corner_open, tri_film, film_tris, film_box, reach,
                    side):
    """side[i] for the particles with fluid[i]: the label of the nearest film point within reach (0 where there is
    none), +-(f + 1.5) where that point is on film f's open boundary. Film f's triangles are film_tris[f, 0] ..
    film_tris[f, 1] - 1 (corners (m, 3, 3)), and only particles inside its box film_box[f] (lo xyz, hi xyz) look at
    them. Returns how many labels went from one face to the other."""
    flips = 0
    for i in range(pos.shape[0]):
        if not fluid[i]:
            continue
        best, label = reach * reach, 0.0
        px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
        for f in range(film_tris.shape[0]):
            if (px < film_box[f, 0] or py < film_box[f, 1] or pz < film_box[f, 2] or px > film_box[f, 3]
                    or py > film_box[f, 4] or pz > film_box[f, 5]):
                continue
            for t in range(film_tris[f, 0], film_tris[f, 1]):
                qx, qy, qz, region = closest_on_triangle(px, py, pz, corners[t, 0], corners[t, 1], corners[t, 2])
                dx, dy, dz = px - qx, py - qy, pz - qz
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < best:
                    best = d2
                    film = tri_film[t] + 0.5 if _region_open(region, edge_open[t], corner_open[t]) else tri_film[t]
                    up = (px - corners[t, 0, 0]) * normals[t, 0] + (py - corners[t, 0, 1]) * normals[t, 1] \
                        + (pz - corners[t, 0, 2]) * normals[t, 2]
                    label = film if up >= 0.0 else -film
        flips += flipped(side[i], label)
        side[i] = label
    return flips


class TriangleFilms:
    """Triangle meshes (nodes, triangles) of several films, film f labelled f + 1: their corners, normals, open
    boundaries (not those in closed_planes: see open_edges) and boxes, and the fluid's labels from them."""

    def __init__(self, meshes, closed_planes=()):
        corners, normals, edge, corner, film = [], [], [], [], []
        for f, (nodes, tris) in enumerate(meshes):
            corners.append(nodes[tris])
            normals.append(triangle_normals(nodes, tris))
            e, c = open_edges(tris, nodes, closed_planes)
            edge.append(e)
            corner.append(c)
            film.append(np.full(len(tris), f + 1.0))
        self.corners, self.normals = np.concatenate(corners), np.concatenate(normals)
        self.edge_open, self.corner_open = np.concatenate(edge), np.concatenate(corner)
        self.tri_film = np.concatenate(film)
        counts = np.cumsum([0] + [len(t) for _, t in meshes])
        self.film_tris = np.column_stack([counts[:-1], counts[1:]]).astype(np.int64)
        self.last, self.last_triangles = slice(int(counts[-2]), None), meshes[-1][1]

    def move_last(self, nodes: np.ndarray) -> None:
        """The last film's current node positions (its triangles stay)."""
        self.corners[self.last] = nodes[self.last_triangles]
        self.normals[self.last] = triangle_normals(nodes, self.last_triangles)

    def labels(self, pos, fluid, reach: float, side) -> int:
        return _triangle_sides(pos, fluid, self.corners, self.normals, self.edge_open, self.corner_open, self.tri_film,
                        self.film_tris, self._boxes(reach), reach, side)

    def _boxes(self, reach: float) -> np.ndarray:
        """Each film's box (lo xyz, hi xyz) round its corners, grown by the reach."""
        boxes = np.empty((len(self.film_tris), 6))
        for f, (lo, hi) in enumerate(self.film_tris):
            c = self.corners[lo:hi].reshape(-1, 3)
            boxes[f, :3] = c.min(axis=0) - reach
            boxes[f, 3:] = c.max(axis=0) + reach
        return boxes
