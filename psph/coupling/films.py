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

2D films are polylines (psph.coupling.polylines), 3D films triangle meshes (psph.coupling.triangles): the same
labels, layers and masks on either.
"""

from __future__ import annotations

import numpy as np

from psph.coupling.polylines import Layout, PolylineFilms, film_normals, lay_out
from psph.coupling.triangles import TriangleFilms, closest_on_triangle, fan, lay_out_flat, polygon_problem
from psph.errors import CaseError
from psph.kinds import Kind
from psph.schema import check_vector

__all__ = ["Films", "Layout", "film_normals", "lay_out", "film_points", "film_mesh", "film_walls", "film_layers",
           "film_particles", "film_particle_count", "film_extent", "validate_film", "initial_sides"]


def film_points(wall) -> np.ndarray:
    """The points of a film wall, (k, dim): a 2D polyline, or a 3D film's polygon corners."""
    return np.array(wall.points, dtype=float)


def film_mesh(wall) -> tuple[np.ndarray, np.ndarray]:
    """(nodes, triangles) of a 3D film wall: its polygon's corners, fanned from the first."""
    nodes = film_points(wall)
    return nodes, fan(len(nodes))


def film_walls(case):
    """(index, wall) of the case's film walls; the index f labels the film's faces +-(f + 1)."""
    return list(enumerate(w for w in case.walls if w.type == "film"))


def film_layers(case, wall) -> int:
    from psph.config import wall_layers_for

    return wall_layers_for(case.h, case.numerics.dp, wall.layers)


def _film_placed(case, wall):
    """(layout, positions, mDBC offsets) of a film wall's particles."""
    dp, layers = case.numerics.dp, film_layers(case, wall)
    if case.dim == 2:
        layout = lay_out(film_points(wall), dp, layers)
        return (layout, *layout.place(film_points(wall)))
    nodes, triangles = film_mesh(wall)
    layout = lay_out_flat(nodes, triangles, dp, layers)
    return (layout, *layout.place(nodes, triangles))


def film_particles(case, wall, index: int):
    """The wall particles of film `index` (a wall of type film): (positions, mDBC offsets, side labels), each face's
    layers labelled with the face they serve, s (index + 1)."""
    layout, pos, off = _film_placed(case, wall)
    return pos, off, layout.face * (index + 1)


def film_particle_count(case, wall) -> int:
    return len(_film_placed(case, wall)[0])


def film_extent(case, wall) -> tuple[tuple, tuple]:
    """The box a film's wall particles fill: their lattice cells' (along its faces; not past its edges)."""
    pos = _film_placed(case, wall)[1]
    half = 0.5 * case.numerics.dp
    return tuple(pos.min(axis=0) - half), tuple(pos.max(axis=0) + half)


def validate_film(case, path: str, w) -> None:
    """A film is a polyline of at least two points in 2D, a flat convex polygon in 3D, under mDBC walls, not moving
    (yet)."""
    dp = case.numerics.dp
    example = ("[[0.4, 0.0], [0.4, 0.6]]" if case.dim == 2
               else "[[0.4, 0, 0], [0.4, 0.1, 0], [0.4, 0.1, 0.6], [0.4, 0, 0.6]]")
    if len(w.points) < case.dim:
        raise CaseError(f"{path}.points", f"a {case.dim}D film needs at least {case.dim} points, got {len(w.points)}",
                        f"give its {'polyline' if case.dim == 2 else 'corners'}, e.g. points = {example}")
    for k, p in enumerate(w.points):
        check_vector(f"{path}.points[{k}]", p, case.dim)
    if case.dim == 2:
        seg = np.linalg.norm(np.diff(film_points(w), axis=0), axis=1)
        if np.any(seg < dp * (1 - 1e-9)):
            k = int(np.argmin(seg))
            raise CaseError(f"{path}.points", f"segment {k} is {seg[k]:.3g} m long, shorter than dp ({dp:g} m)",
                            "merge its points or refine dp")
    else:
        problem = polygon_problem(film_points(w), dp)
        if problem:
            raise CaseError(f"{path}.points", problem, "give the corners of a flat convex polygon in order, e.g. "
                                                        f"points = {example}")
    _check_periodic_reach(case, path, w)
    for key in ("min", "max", "centre", "normal"):
        if getattr(w, key):
            raise CaseError(f"{path}.{key}", "has no meaning for a film: its points place it", "remove it")
    if case.numerics.boundary != "mdbc":
        raise CaseError(path, "a film's faces are mDBC walls", "set numerics.boundary = 'mdbc'")
    if w.moving or w.sliding:
        raise CaseError(path, "a film wall stands still (a moving film is a coupled structure)",
                        "remove velocity, amplitude, surface_velocity and surface_rotation")


def check_films_apart(case) -> None:
    """One label per particle: water within reach of two films takes the nearer one's side, and would still meet
    the farther one's walls on its side (laid up to their depth beyond it) within a support. Two film walls must
    be at least 2 (their walls' depth + 2h) apart, and a polyline must not cross itself."""
    films = film_walls(case)
    for f, w in films:
        if case.dim == 2:
            k = _self_crossing(film_points(w))
            if k is not None:
                raise CaseError(f"{_path(case, w)}.points", f"the polyline crosses itself (segments {k[0]} and "
                                                            f"{k[1]})", "give a polyline that does not")
    for f, w in films:
        for g, other in films[:f]:
            apart = 2.0 * max(_walls_and_support(case, w), _walls_and_support(case, other))
            gap = min(_distance_to(case, w, other), _distance_to(case, other, w))
            if gap < apart:
                raise CaseError(_path(case, w), f"is a film {gap:.3g} m from the film {_path(case, other)}, closer "
                                                f"than {apart:.3g} m (twice its walls' depth and a kernel support): "
                                                "water between them would feel the farther one's walls",
                                "move the films apart, or refine numerics.dp")


def _walls_and_support(case, w) -> float:
    """How far beyond film w a fluid particle can feel it: its walls' depth and a kernel support."""
    return film_layers(case, w) * case.numerics.dp + 2.0 * case.h


def _path(case, w) -> str:
    return f"walls[{next(i for i, x in enumerate(case.walls) if x is w)}]"


def _stations(case, w) -> np.ndarray:
    """Points on a film's mid-surface about dp apart: its wall particles' feet."""
    layout = _film_placed(case, w)[0]
    if case.dim == 2:
        pts = film_points(w)
        return pts[layout.seg] + layout.frac[:, None] * (pts[layout.seg + 1] - pts[layout.seg])
    nodes, triangles = film_mesh(w)
    return np.einsum("nk,nkd->nd", layout.bary, nodes[triangles[layout.tri]])


def _distance_to(case, w, other) -> float:
    """The distance from film w's stations to film `other` (within dp/2 of the films' distance)."""
    x = _stations(case, w)
    if case.dim == 2:
        pts = film_points(other)
        a, t = pts[:-1], np.diff(pts, axis=0)
        u = np.clip(np.einsum("psd,sd->ps", x[:, None, :] - a[None], t) / (t ** 2).sum(axis=1), 0.0, 1.0)
        return float(np.linalg.norm(x[:, None, :] - (a[None] + u[..., None] * t[None]), axis=2).min())
    nodes, triangles = film_mesh(other)
    best = np.inf
    for p in x:
        for tri in nodes[triangles]:
            q = np.array(closest_on_triangle(p[0], p[1], p[2], tri[0], tri[1], tri[2])[:3])
            best = min(best, float(np.linalg.norm(p - q)))
    return best


def _self_crossing(points: np.ndarray):
    """(i, j) of the first two segments of the polyline that are not neighbours and meet, or None."""
    def side(o, a, b):
        return np.sign((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    for i in range(len(points) - 1):
        for j in range(i + 2, len(points) - 1):
            p, q, r, t = points[i], points[i + 1], points[j], points[j + 1]
            turns = side(p, q, r), side(p, q, t), side(r, t, p), side(r, t, q)
            if not any(turns):   # on one line: they meet if their extents overlap
                meet = np.all(np.maximum(p, q) >= np.minimum(r, t)) and np.all(np.maximum(r, t) >= np.minimum(p, q))
            else:
                meet = turns[0] * turns[1] <= 0 and turns[2] * turns[3] <= 0
            if meet:
                return i, j
    return None


def _check_periodic_reach(case, path: str, w) -> None:
    """The labels look at a film, not at its periodic images: a film within reach of a periodic boundary must go
    through it, spanning the period (a 3D film: its edges on both boundaries, where it has none)."""
    pts = film_points(w)
    reach = _walls_and_support(case, w)
    for a in range(case.dim):
        if not case.periodic[a]:
            continue
        lo, hi = case.domain.min[a], case.domain.max[a]
        tol = 1e-9 * (hi - lo)
        spans = pts[:, a].min() <= lo + tol and pts[:, a].max() >= hi - tol
        near = pts[:, a].min() < lo + reach or pts[:, a].max() > hi - reach
        if near and not (spans and case.dim == 3):
            axis = "xyz"[a]
            raise CaseError(f"{path}.points", f"the film comes within {reach:.3g} m (its walls' depth and a kernel "
                                              f"support) of the periodic boundary along {axis} without spanning it",
                            f"in 3D let it span the period from {lo:g} to {hi:g}, or move it away from the boundary")


class Films:
    """The films of a case at run time: the fluid's side labels, and the count of particles through a film. The
    film walls come first (film f for the f-th), then `moving`, a structure's shape (2D its mid-line's points, 3D
    (nodes, triangles) of its surface), whose nodes `move` moves."""

    def __init__(self, case, moving=None):
        walls = [w for _, w in film_walls(case)]
        extra = [moving] if moving is not None else []
        if case.dim == 2:
            self.facets = PolylineFilms([film_points(w) for w in walls] + extra)
        else:
            # a film across a periodic axis goes on through its boundaries: no edge there
            lo, hi = case.domain.min, case.domain.max
            planes = [(a, x) for a in range(3) if case.periodic[a] for x in (lo[a], hi[a])]
            self.facets = TriangleFilms([film_mesh(w) for w in walls] + extra, planes)
        self.period = [(a, case.domain.min[a], case.domain.max[a] - case.domain.min[a])
                       for a in range(case.dim) if case.periodic[a]]
        # a fluid particle must be labelled wherever it can reach the far face's walls, which lie up to their layers'
        # depth beyond the film: a support beyond that, and a spacing more for the step's motion
        dp = case.numerics.dp
        depth = [film_layers(case, w) * dp for w in walls]
        if moving is not None:   # a structure's layers start at its faces, half its thickness out
            from psph.coupling.structure import structure_layout

            depth.append(float(np.max(np.abs(structure_layout(case, moving).depth))) + 0.5 * dp)
        self.reach = max(depth) + 2.0 * case.h + dp
        self.side_flips = 0

    def move(self, points: np.ndarray) -> None:
        """The moving film's current node positions."""
        self.facets.move_last(points)

    def labels(self, pos: np.ndarray, fluid: np.ndarray, side: np.ndarray) -> int:
        """side[fluid] from the positions (in place); other rows are left as they are. A position a step took past a
        periodic boundary is taken wrapped (the step wraps it after the relabelling). Returns how many labels went
        from a face to the other (not from or to beyond an edge, where the faces meet)."""
        if self.period:
            pos = pos.copy()
            for a, lo, length in self.period:
                pos[:, a] = lo + np.mod(pos[:, a] - lo, length)
        return self.facets.labels(pos, fluid, self.reach, side)

    def update(self, ps) -> None:
        """Relabel the owned fluid particles after a step, counting those whose label went to the other face."""
        self.side_flips += self.labels(ps["pos"], ps["kind"] == Kind.FLUID, ps["side"])


def initial_sides(case, pos: np.ndarray, kind: np.ndarray, wall_side: np.ndarray, moving=None) -> np.ndarray:
    """The side labels at the start: the film walls' own (wall_side), the fluid's from the geometry, and those of
    the other walls within reach of a film from the geometry too, as +-(f + 1) even past an edge: a floor under a
    film's foot is cut in two by the film's plane, each half serving its own face's water (its mDBC density
    extrapolated from that water alone, and the other face's fluid not pushed by it), as if the film went on
    into the wall; the film's own layers, continued into the wall, fill the other half for each face. (Only film
    walls cut other walls: a structure's strip is clamped or ends at a wall without its layers going on into it,
    so that a wall there serves both its faces.)"""
    side = wall_side.astype(float).copy()
    films = Films(case, moving)
    films.labels(pos, kind == Kind.FLUID, side)
    if film_walls(case):
        other_walls = (kind == Kind.WALL) & (wall_side == 0.0)
        (films if moving is None else Films(case)).labels(pos, other_walls, side)
        side[other_walls] = np.trunc(side[other_walls])
    return side
