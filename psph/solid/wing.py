"""Wing geometry: the clapping-wing planform, its triangle mesh with rods, the study's five presets, and
meshes read from files with meshio.

Wing frame: the leading edge runs from the root corner (the origin) along +y for the span; the root chord runs
along -x; the trailing edge runs parallel to the leading edge from the root (-c, 0) for the trailing-edge span,
and an oblique tip edge closes the planform at the leading-edge tip. The wing lies in z = 0.
The rods (leading edge, root and oblique veins) are rays from the root corner, so the film between two rods is
one fan-shaped panel: the panels of the quasi-flexible model.
"""

from __future__ import annotations

import contextlib
import io

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from psph.solid.trimesh import zip_rows


@dataclass(frozen=True)
class Planform:
    span: float                 # leading-edge length, m
    root_chord: float           # m
    trailing_edge_span: float   # m
    veins: int = 5              # oblique rods between the leading edge and the root

    def corners(self) -> np.ndarray:
        """Root corner, leading-edge tip, trailing-edge tip, root trailing edge (x, y)."""
        b, c, s = self.span, self.root_chord, self.trailing_edge_span
        return np.array([[0.0, 0.0], [0.0, b], [-c, s], [-c, 0.0]])

    def area(self) -> float:
        """Shoelace formula on the corners."""
        x, y = self.corners().T
        return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


# The five wings of the study (docs/reference-problem.md): span, root chord 90 mm, trailing-edge span, m.
WING_PRESETS = {f"wing-{mm}": Planform(mm / 1000, 0.090, te / 1000)
                for mm, te in ((100, 47), (120, 56), (140, 65), (160, 74), (180, 83))}


@dataclass(frozen=True)
class WingMesh:
    X: np.ndarray           # (n, 3) node positions, m
    triangles: np.ndarray   # (m, 3) node numbers, counter-clockwise seen from +z
    rods: dict              # name -> node numbers along the rod, root corner first
    panels: np.ndarray      # (m,) panel of each triangle (between two successive rods); -1 if unknown

    def segments(self) -> np.ndarray:
        """All rod segments (k, 2)."""
        parts = [np.stack([r[:-1], r[1:]], axis=1) for r in self.rods.values() if len(r) > 1]
        return np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)

    def cells(self) -> list:
        """The film triangles and the rod segments as meshio cell blocks."""
        return [("triangle", self.triangles)] + ([("line", self.segments())] if len(self.segments()) else [])


def _rod_angles(planform: Planform) -> np.ndarray:
    """Angles (from +y towards -x) of the rods: the leading edge (0), the root (pi/2), and the veins spread
    evenly on either side of the one that ends at the trailing-edge tip, so that every panel is a triangle
    whose outer side lies on the wing's edge."""
    _, _, te_tip, _ = planform.corners()
    corner = math.atan2(-te_tip[0], te_tip[1])
    panels = planform.veins + 1
    before = min(max(1, round(panels * corner / (math.pi / 2))), panels - 1)
    return np.concatenate([np.linspace(0.0, corner, before + 1)[:-1],
                           np.linspace(corner, math.pi / 2, panels - before + 1)])


def _boundary_point(planform: Planform, angle: float) -> np.ndarray:
    """Where the ray from the root corner at `angle` leaves the planform."""
    d = np.array([-math.sin(angle), math.cos(angle)])
    _, tip, te_tip, te_root = planform.corners()
    for a, b in ((tip, te_tip), (te_tip, te_root)):
        m = np.array([d, a - b]).T          # s d = a + u (b - a)
        if abs(np.linalg.det(m)) < 1e-15:
            continue
        s, u = np.linalg.solve(m, a)
        if s > 0 and -1e-9 <= u <= 1 + 1e-9:
            return s * d
    raise ValueError(f"no boundary point at angle {angle}")


def mesh_planform(planform: Planform, element_size: float) -> WingMesh:
    """Triangles of about `element_size` on the planform, conforming to the rods: each fan panel between two
    rods is cut into rings at even fractions of the rods' lengths, and each ring into chords of about
    element_size, neighbouring rings zipped together."""
    if not element_size > 0:
        raise ValueError("element_size must be positive")
    angles = _rod_angles(planform)
    ends = np.array([_boundary_point(planform, a) for a in angles])
    rings = max(2, math.ceil(np.linalg.norm(ends, axis=1).max() / element_size))
    fractions = np.arange(1, rings + 1) / rings
    points = [np.zeros(2)]
    ray_node = np.zeros((len(angles), rings + 1), dtype=np.int64)   # ring 0 is the root corner, node 0
    for k, end in enumerate(ends):
        for j, s in enumerate(fractions, start=1):
            ray_node[k, j] = len(points)
            points.append(s * end)
    tris, panel = [], []
    for k in range(len(angles) - 1):
        previous = [0]
        for j, s in enumerate(fractions, start=1):
            a, b = s * ends[k], s * ends[k + 1]
            m = max(1, math.ceil(np.linalg.norm(b - a) / element_size))
            inner = []
            for q in range(1, m):
                inner.append(len(points))
                points.append(a + (b - a) * q / m)
            chain = [ray_node[k, j], *inner, ray_node[k + 1, j]]
            new = zip_rows(previous, np.linspace(0, 1, len(previous)), chain, np.linspace(0, 1, len(chain)))
            tris += new
            panel += [k] * len(new)
            previous = chain
    X = np.zeros((len(points), 3))
    X[:, :2] = np.array(points)
    tris = _counter_clockwise(X, np.array(tris, dtype=np.int64))
    names = ["leading_edge"] + [f"vein_{v + 1}" for v in range(planform.veins)] + ["root"]
    rods = {name: ray_node[k].copy() for k, name in enumerate(names)}
    return WingMesh(X, tris, rods, np.array(panel, dtype=np.int64))


def _counter_clockwise(X, tris):
    a, b, c = X[tris[:, 0]], X[tris[:, 1]], X[tris[:, 2]]
    z = np.cross(b - a, c - a)[:, 2]
    out = tris.copy()
    out[z < 0] = out[z < 0][:, [0, 2, 1]]
    return out


def read_wing_mesh(path) -> WingMesh:
    """A wing from a mesh file meshio reads (Gmsh .msh, .vtu, .stl, .obj, ...): its triangles (quads split)
    are the film, and its line cells, if any, the rods (each connected chain one rod; the root and the leading
    edge named as in mesh_planform when they lie on the wing frame's axes)."""
    import meshio

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"wing mesh {path} does not exist")
    said = io.StringIO()
    try:  # meshio raises many kinds, and prints and exits on a file no reader takes: keep it to one message
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            mesh = meshio.read(path)
    except (Exception, SystemExit) as exc:
        why = " ".join(said.getvalue().split()) or (str(exc) if not isinstance(exc, SystemExit) else "")
        raise ValueError(f"wing mesh {path} cannot be read by meshio ({why or 'no reader takes it'})") from None
    tris, lines = [], []
    for block in mesh.cells:
        if block.type == "triangle":
            tris.append(block.data)
        elif block.type == "quad":
            q = block.data
            tris += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
        elif block.type == "line":
            lines.append(block.data)
    if not tris:
        raise ValueError(f"wing mesh {path} has no triangle or quad cells (found: "
                         f"{', '.join(sorted({b.type for b in mesh.cells})) or 'none'})")
    X = np.zeros((len(mesh.points), 3))
    X[:, : mesh.points.shape[1]] = mesh.points
    tris = np.concatenate(tris).astype(np.int64)
    segments = np.concatenate(lines).astype(np.int64) if lines else np.zeros((0, 2), np.int64)
    _check_mesh(path, X, tris, segments)
    rods = _name_rods(X, _chains(segments)) if lines else {}
    return WingMesh(X, tris, rods, np.full(len(tris), -1, dtype=np.int64))


def _check_mesh(path, X, tris, segments) -> None:
    """What the FE wing cannot be built from: coordinates that are not numbers, cells naming nodes that are
    not there, triangles of no area, nodes given twice or belonging to no cell (each would be a free,
    massless node)."""
    if not np.isfinite(X).all():
        raise ValueError(f"wing mesh {path} has node coordinates that are NaN or infinite")
    for name, cells in (("triangle", tris), ("line", segments)):
        if len(cells) and (cells.min() < 0 or cells.max() >= len(X)):
            bad = int(cells.max() if cells.max() >= len(X) else cells.min())
            raise ValueError(f"wing mesh {path} has a {name} naming node {bad}, but the nodes are 0 to {len(X) - 1}")
    a, b, c = X[tris[:, 0]], X[tris[:, 1]], X[tris[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    size = max(float(np.ptp(X, axis=0).max()), 1e-300)
    flat = np.flatnonzero(area <= 1e-12 * size * size)
    if len(flat):
        raise ValueError(f"wing mesh {path} has a triangle of no area (number {int(flat[0])}: its corners are on a line)")
    _, first, counts = np.unique(X, axis=0, return_index=True, return_counts=True)
    if (counts > 1).any():
        raise ValueError(f"wing mesh {path} has a node given twice at the same place (number "
                         f"{int(first[np.flatnonzero(counts > 1)[0]])}; merge duplicate nodes when exporting)")
    used = np.zeros(len(X), bool)
    used[tris.ravel()] = True
    used[segments.ravel()] = True
    if not used.all():
        raise ValueError(f"wing mesh {path} has a node that belongs to no triangle or line (number "
                         f"{int(np.flatnonzero(~used)[0])}; remove unused nodes when exporting)")


def _name_rods(X, rods) -> dict:
    """In the wing frame, the chain along y = 0 from the root corner is the root and the one along x = 0 the
    leading edge (each listed from the corner); the others keep their numbers."""
    size = float(np.ptp(X, axis=0).max())
    corner = int(np.argmin(np.sum(X * X, axis=1)))
    named = {}
    for name, chain in rods.items():
        if corner in (chain[0], chain[-1]):
            chain = chain if chain[0] == corner else chain[::-1]
            for axis, label in ((1, "root"), (0, "leading_edge")):
                if np.abs(X[chain, axis]).max() <= 1e-9 * size and label not in named:
                    name = label
                    break
        named[name] = chain
    return named


def _chains(segments) -> dict:
    """Split line segments into chains (rods) between branch points and ends."""
    from collections import defaultdict

    nbrs = defaultdict(list)
    for a, b in segments:
        nbrs[a].append(b)
        nbrs[b].append(a)
    used, rods = set(), {}
    starts = [n for n, v in nbrs.items() if len(v) != 2] or [segments[0, 0]]
    for start in starts:
        for nxt in nbrs[start]:
            if (start, nxt) in used:
                continue
            chain = [start, nxt]
            used |= {(start, nxt), (nxt, start)}
            while len(nbrs[chain[-1]]) == 2 and chain[-1] != start:
                a = [n for n in nbrs[chain[-1]] if (chain[-1], n) not in used]
                if not a:
                    break
                used |= {(chain[-1], a[0]), (a[0], chain[-1])}
                chain.append(a[0])
            rods[f"rod_{len(rods) + 1}"] = np.array(chain, dtype=np.int64)
    return rods


def write_wing_vtu(path, mesh: WingMesh, positions=None, point_data=None) -> None:
    """The (deformed) wing for ParaView: film triangles and rod segments."""
    from psph.io.mesh_output import write_mesh_vtu

    write_mesh_vtu(path, mesh.X if positions is None else positions, mesh.cells(), point_data or {})
