"""Thin films: a surface far thinner than dp with fluid on both faces (a wing's membrane, a thin plate).

How the fluid sees a film (the method, and why): each face gets its own mDBC wall, as thick as a kernel support,
laid out on the far side of the film's mid-surface, so that the two walls overlap in space with the other face's
fluid. Every particle near a film carries a side label (the field `side`): +(f + 1) on the side of film f's
normal, -(f + 1) on the other, 0 away from films; a wall particle's label is the face it serves. A pair whose
labels are opposite faces of one film is left out everywhere the fluid sums over neighbours (the pair kernel,
the wall state at the ghost nodes, the body forces), so a fluid particle feels its own face's fluid and wall
only, each face's pressure is its own fluid's, and the jump across the film (the lift of a wing) is resolved
in a single particle spacing. The walls are ordinary mDBC walls (their density from their ghost node, the
mirror image across the film into their face's fluid), so a film is as accurate as any psph wall, costs one
comparison per pair, and nothing of the film's thickness enters the fluid.

The alternative a DualSPHysics user takes, a body several dp thick, thickens a 0.1 mm wing film to the 30 mm
of a kernel support at dp = 8 mm: the wrong shape, the wrong stiffness unless E is rescaled, and no flow
through the gap of a clap. SPHinXsys' shells use one layer of particles and imaginary particles along the
normal per pair (the same one-sidedness, paid for in every pair term); the layered walls here reuse psph's
validated mDBC unchanged.

The labels of fluid particles follow the geometry: a particle within reach of a film (the depth of its walls and a
kernel support: wherever it could meet the far face's walls) takes the side of its nearest film point's normal,
+-(f + 1). Where that point is an open end of the film, the particle is beyond its edge: labelled +-(f + 1.5) by
the side of the edge's line, it meets the fluid of both faces (the flow round a wing's leading edge) but only
its own side's wall, so that the other face's walls, laid out on its side, do not pull or push it round the edge.
A label that flips from one face to the other between two steps (not beyond an edge) is a particle through the
film: `Films.update` counts them (`side_flips`).

2D films are polylines (line2 facets); 3D films come with the coupled wing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from psph.errors import CaseError
from psph.kinds import Kind
from psph.schema import check_vector


def film_points(wall) -> np.ndarray:
    """The polyline of a film wall, (k, dim) points."""
    return np.array(wall.points, dtype=float)


def film_normals(points: np.ndarray) -> np.ndarray:
    """Each segment's unit normal (t_y, -t_x), the right-hand normal of its direction t (as psph.solid.body's
    line facets): +side is the side it points to."""
    t = np.diff(points, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return np.column_stack([t[:, 1], -t[:, 0]])


def film_walls(case):
    """(index, wall) of the case's film walls; the index f labels the film's faces +-(f + 1)."""
    return list(enumerate(w for w in case.walls if w.type == "film"))


def film_layers(case, wall) -> int:
    from psph.config import wall_layers_for

    return wall_layers_for(case.h, case.numerics.dp, wall.layers)


@dataclass(frozen=True)
class Layout:
    """Wall particles laid along a polyline, each by its place on it (so that they follow it when it moves):
    segment index, fraction along the segment, signed distance from the mid-surface along the segment's normal,
    the face it serves (+-1) and the distance from it to its ghost node (its mirror image across that face)."""
    seg: np.ndarray
    frac: np.ndarray
    depth: np.ndarray
    face: np.ndarray
    mirror: np.ndarray

    def __len__(self):
        return len(self.seg)

    def place(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(positions, mDBC offsets) on the polyline `points` ((k, 2), its current shape)."""
        n = film_normals(points)[self.seg]
        a, b = points[self.seg], points[self.seg + 1]
        pos = a + self.frac[:, None] * (b - a) + self.depth[:, None] * n
        return pos, (self.face * self.mirror)[:, None] * n


def lay_out(points, dp: float, layers: int, faces=(-1.0, 1.0), half_thickness: float = 0.0) -> Layout:
    """The layers of wall particles of a film along the polyline `points`: at spacings of about dp along its whole
    length (centred in them), and for each face s in `faces`, `layers` layers from that face inwards, at
    s (half_thickness - (m + 1/2) dp) along the normal: the first half a spacing inside the face, the deeper ones
    past the mid-surface into the other face's water. Each mirrors into its own face's water."""
    points = np.asarray(points, float)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    count = max(int(round(ends[-1] / dp)), 1)
    arc = (np.arange(count) + 0.5) * (ends[-1] / count)
    seg = np.clip(np.searchsorted(ends, arc, side="right") - 1, 0, len(lengths) - 1)
    frac = (arc - ends[seg]) / lengths[seg]
    rows = [(s, m) for s in faces for m in range(layers)]
    face = np.repeat([s for s, _ in rows], count).astype(float)
    inward = np.repeat([(m + 0.5) * dp for _, m in rows], count)
    return Layout(seg=np.tile(seg, len(rows)), frac=np.tile(frac, len(rows)),
                  depth=face * (half_thickness - inward), face=face, mirror=2.0 * inward)


def film_particles(case, wall, index: int):
    """The wall particles of film `index` (a wall of type film): (positions, mDBC offsets, side labels), each face's
    layers labelled with the face they serve, s (index + 1)."""
    layout = lay_out(film_points(wall), case.numerics.dp, film_layers(case, wall))
    pos, off = layout.place(film_points(wall))
    return pos, off, layout.face * (index + 1)


def film_particle_count(case, wall) -> int:
    return len(lay_out(film_points(wall), case.numerics.dp, film_layers(case, wall)))


def film_extent(case, wall) -> tuple[tuple, tuple]:
    """The box a film's wall particles fill: their lattice cells' (along its faces; not past its ends)."""
    pos, _, _ = film_particles(case, wall, 0)
    half = 0.5 * case.numerics.dp
    return tuple(pos.min(axis=0) - half), tuple(pos.max(axis=0) + half)


def validate_film(case, path: str, w) -> None:
    """A film is a polyline of at least two points in 2D, under mDBC walls, not moving (yet)."""
    if case.dim != 2:
        raise CaseError(path, "a film wall is a 2D polyline; 3D films come with the coupled wing",
                        "use a block wall for a thick plate in 3D")
    if len(w.points) < 2:
        raise CaseError(f"{path}.points", f"a film needs at least two points, got {len(w.points)}",
                        "give the polyline's points, e.g. points = [[0.4, 0.0], [0.4, 0.6]]")
    for k, p in enumerate(w.points):
        check_vector(f"{path}.points[{k}]", p, case.dim)
    seg = np.linalg.norm(np.diff(film_points(w), axis=0), axis=1)
    if np.any(seg < case.numerics.dp * (1 - 1e-9)):
        k = int(np.argmin(seg))
        raise CaseError(f"{path}.points", f"segment {k} is {seg[k]:.3g} m long, shorter than dp "
                                          f"({case.numerics.dp:g} m)", "merge its points or refine dp")
    for key in ("min", "max", "centre", "normal"):
        if getattr(w, key):
            raise CaseError(f"{path}.{key}", "has no meaning for a film: its points place it", "remove it")
    if case.numerics.boundary != "mdbc":
        raise CaseError(path, "a film's faces are mDBC walls", "set numerics.boundary = 'mdbc'")
    if w.moving or w.sliding:
        raise CaseError(path, "a film wall stands still (a moving film is a coupled structure)",
                        "remove velocity, amplitude, surface_velocity and surface_rotation")


@njit(cache=True, error_model="numpy")
def _polyline_sides(pos, fluid, seg_a, seg_n, seg_len, seg_film, open_start, open_end, film_segs, film_box, reach,
                    side):
    """side[i] for the particles with fluid[i]: the label of the nearest film point within reach (0 where there is
    none), +-(f + 1.5) where that point is an open end of film f's polyline. Film f's segments are film_segs[f, 0] .. film_segs[f, 1] - 1, and
    only particles inside its box film_box[f] (x_lo, y_lo, x_hi, y_hi: the segments' within reach) look at them."""
    for i in range(pos.shape[0]):
        if not fluid[i]:
            continue
        best, label = reach * reach, 0.0
        px, py = pos[i, 0], pos[i, 1]
        for f in range(film_segs.shape[0]):
            if px < film_box[f, 0] or py < film_box[f, 1] or px > film_box[f, 2] or py > film_box[f, 3]:
                continue
            for s in range(film_segs[f, 0], film_segs[f, 1]):
                # the segment's direction t = (-n_y, n_x): n = (t_y, -t_x)
                tx, ty = -seg_n[s, 1], seg_n[s, 0]
                rx, ry = px - seg_a[s, 0], py - seg_a[s, 1]
                u = rx * tx + ry * ty
                at_edge = (u <= 0.0 and open_start[s]) or (u >= seg_len[s] and open_end[s])
                u = min(max(u, 0.0), seg_len[s])
                dx, dy = rx - u * tx, ry - u * ty
                d2 = dx * dx + dy * dy
                if d2 < best:
                    best = d2
                    film = seg_film[s] + 0.5 if at_edge else seg_film[s]
                    label = film if rx * seg_n[s, 0] + ry * seg_n[s, 1] >= 0.0 else -film
        side[i] = label


class Films:
    """The films of a case at run time: the fluid's side labels, and the count of particles through a film. The
    film walls come first (film f for the f-th), then the polyline `moving` (a structure's mid-line), whose shape
    `move` changes."""

    def __init__(self, case, moving: np.ndarray | None = None):
        a, n, length, film, first, last = [], [], [], [], [], []
        lines = [film_points(w) for _, w in film_walls(case)] + ([moving] if moving is not None else [])
        self.moving = slice(sum(len(p) - 1 for p in lines[:-1]), None) if moving is not None else None
        for f, pts in enumerate(lines):
            k = len(pts) - 1
            a.append(pts[:-1])
            n.append(film_normals(pts))
            length.append(np.linalg.norm(np.diff(pts, axis=0), axis=1))
            film.append(np.full(k, f + 1.0))
            first.append(np.arange(k) == 0)
            last.append(np.arange(k) == k - 1)
        self.seg_a, self.seg_n, self.seg_len = np.concatenate(a), np.concatenate(n), np.concatenate(length)
        self.seg_film = np.concatenate(film)
        self.open_start, self.open_end = np.concatenate(first), np.concatenate(last)
        counts = np.cumsum([0] + [len(p) - 1 for p in lines])
        self.film_segs = np.column_stack([counts[:-1], counts[1:]]).astype(np.int64)
        # a fluid particle must be labelled wherever it can reach the far face's walls, which lie up to their layers'
        # depth beyond the film: a support beyond that, and a spacing more for the step's motion
        dp = case.numerics.dp
        depth = [film_layers(case, w) * dp for _, w in film_walls(case)]
        if moving is not None:   # a structure's layers start at its faces, half its thickness out
            from psph.coupling.structure import structure_layout

            depth.append(float(np.max(np.abs(structure_layout(case, moving).depth))) + 0.5 * dp)
        self.reach = max(depth) + 2.0 * case.h + dp
        self.side_flips = 0

    def move(self, points: np.ndarray) -> None:
        """The moving film's current polyline."""
        seg = self.moving
        self.seg_a[seg] = points[:-1]
        self.seg_n[seg] = film_normals(points)
        self.seg_len[seg] = np.linalg.norm(np.diff(points, axis=0), axis=1)

    def labels(self, pos: np.ndarray, fluid: np.ndarray, side: np.ndarray) -> None:
        """side[fluid] from the positions (in place); other rows are left as they are."""
        _polyline_sides(pos, fluid, self.seg_a, self.seg_n, self.seg_len, self.seg_film, self.open_start,
                        self.open_end, self.film_segs, self._boxes(), self.reach, side)

    def _boxes(self) -> np.ndarray:
        """Each film's box (x_lo, y_lo, x_hi, y_hi) around its segments, grown by the reach."""
        boxes = np.empty((len(self.film_segs), 4))
        tip = self.seg_a + self.seg_len[:, None] * np.column_stack([-self.seg_n[:, 1], self.seg_n[:, 0]])
        for f, (lo, hi) in enumerate(self.film_segs):
            ends = np.concatenate([self.seg_a[lo:hi], tip[lo:hi]])
            boxes[f, :2] = ends.min(axis=0) - self.reach
            boxes[f, 2:] = ends.max(axis=0) + self.reach
        return boxes

    def update(self, ps) -> None:
        """Relabel the owned fluid particles after a step, counting those whose label went to the other face."""
        side = ps["side"]
        before = side.copy()
        self.labels(ps["pos"], ps["kind"] == Kind.FLUID, side)
        within = (before != 0.0) & (np.abs(before) % 1.0 == 0.0)   # not beyond an edge, where sides meet
        self.side_flips += int(np.count_nonzero(within & (side == -before)))


def initial_sides(case, pos: np.ndarray, kind: np.ndarray, wall_side: np.ndarray, moving=None) -> np.ndarray:
    """The side labels at the start: the film walls' own (wall_side), the fluid's from the geometry. Other walls
    stay 0: every face's fluid sees them (a floor under a film's foot; its mDBC density then mixes the two faces'
    water near the foot)."""
    side = wall_side.astype(float).copy()
    Films(case, moving).labels(pos, kind == Kind.FLUID, side)
    return side
