"""A structure in the fluid: its wall particles, the exchange with the rank that owns it, and its step.

The structure (a psph.solid Body: today a strip's beam model) is a film with a thickness (psph.coupling.films): its
mid-line is the beam's chain of nodes, each wetted face carries layers of mDBC wall particles placed by their
segment, fraction along it and depth, so that they follow the deformed mid-line; their velocity is that of their
place (the mid-line's there, and the turning of the segment's normal at their depth). The fluid's force on each
of them is summed on the rank that owns the particle, and the structure's owner rank (rank 0) gathers them in
global-id order, spreads each to its segment's two nodes by the segment's linear shape functions, with the moment
of its offset from the mid-line to the nodes' rotations (force and moment are kept), advances the structure by the
fluid's step and broadcasts the new node positions and velocities, or the structure's failure, which every rank
then raises.

In the symplectic step the structure advances once, from t to t + dt, under the fluid's force at t + dt/2 (the
force whose pair terms move the fluid over the step): the impulse it receives, F dt, is the one the fluid gives
up. Its wall particles move with their velocity at t over the first half step, and are placed from the
structure's state at t + dt at the end of it.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
from numba import njit

from psph.coupling.films import lay_out
from psph.coupling.surface import place_on_surface, spread_on_surface, surface_layout
from psph.coupling.triangles import triangle_normals
from psph.errors import SimulationDiverged

OWNER = 0   # the rank that advances the structure


def strip_chain(body) -> np.ndarray:
    """The structure's mid-line as node indices in order (its line facets form one chain)."""
    facets = body.surface().facets
    return np.concatenate([facets[:, 0], facets[-1:, 1]])


def structure_body(case):
    from psph.solid.body import build_body

    return build_body(case.structure)


def faces_of(case, shape=None) -> tuple:
    """The faces the fluid wets, as signs of the surface's normal: a strip along +x has its right-hand normal along
    -y, so its top is the -1 face; a 3D surface's top is the side its normal (of the rest shape) points up (+z)."""
    faces = case.coupling.faces
    if faces == "both":
        return (-1.0, 1.0)
    if case.dim == 2:
        return {"top": (-1.0,), "bottom": (1.0,)}[faces]
    nodes, triangles = shape if shape is not None else reference_shape(case)
    up = 1.0 if triangle_normals(nodes, triangles)[:, 2].sum() >= 0.0 else -1.0
    return (up,) if faces == "top" else (-up,)


def structure_layout(case, shape):
    """The structure's particles on its rest shape (2D: the mid-line's points; 3D: (nodes, triangles)):
    coupling.layers on each wetted face, at least a kernel support's."""
    from psph.config import wall_layers_for

    layers = wall_layers_for(case.h, case.numerics.dp, case.coupling.layers)
    half = 0.5 * structure_thickness(case)
    if case.dim == 2:
        return lay_out(shape, case.numerics.dp, layers, faces_of(case), half)
    return surface_layout(*shape, case.numerics.dp, layers, faces_of(case, shape), half)


def structure_thickness(case) -> float:
    """The thickness of the structure's film or strip, m."""
    st = case.structure
    if st.solid is not None:
        return st.solid.thickness
    return st.membrane.thickness if st.membrane is not None else st.wing.film_thickness


def reference_shape(case):
    """The wetted surface at rest (read-only: shared by the builders, the films and the counts at start-up): 2D,
    the mid-line's nodes in order; 3D, (nodes, triangles) of the surface."""
    return _rest_shape(case.structure)


@functools.lru_cache(maxsize=4)
def _rest_shape(structure):
    from psph.solid.body import build_body

    body = build_body(structure)
    if structure.dim == 2:
        points = body.node_positions()[strip_chain(body)]
        points.flags.writeable = False
        return points
    nodes, triangles = body.node_positions(), np.ascontiguousarray(body.surface().facets, dtype=np.int64)
    nodes.flags.writeable = triangles.flags.writeable = False
    return nodes, triangles


def place_layout(layout, shape):
    """(positions, mDBC offsets) of a layout on a shape (2D points; 3D (nodes, triangles))."""
    return layout.place(shape) if isinstance(shape, np.ndarray) else layout.place(*shape)


def structure_particles(case, film_index: int):
    """(positions, mDBC offsets, side labels) of the structure's wall particles at rest, labelled as film
    `film_index`."""
    shape = reference_shape(case)
    layout = structure_layout(case, shape)
    pos, off = place_layout(layout, shape)
    return pos, off, layout.face * (film_index + 1)


class Strip:
    """A 2D structure's wetted shape: the beam's chain of nodes, a polyline film with a thickness."""

    def __init__(self, case, body):
        self.nodes = strip_chain(body)
        self.layout = lay = structure_layout(case, body.node_positions()[self.nodes])
        self._ends = (self.nodes[lay.seg], self.nodes[lay.seg + 1])   # each particle's segment's nodes
        self._offset = lay.face * lay.mirror   # each particle's mDBC offset along its segment's normal

    def spread(self, points, force, n_nodes: int):
        """See CoupledStructure.spread: forces and the offsets' moments to the segments' nodes."""
        lay = self.layout
        forces, moments = np.zeros((n_nodes, 2)), np.zeros(n_nodes)
        _spread(points, lay.seg, lay.frac, lay.depth, *self._ends, force, forces, moments)
        return forces, moments

    def cells(self, n_points: int) -> list:
        """The mid-line as line cells over the chain's points (for ParaView)."""
        return [("line", np.column_stack([np.arange(n_points - 1), np.arange(1, n_points)]))]

    def place(self, ps, first: int, points, velocities) -> None:
        lay = self.layout
        _place(ps["gid"], first, points, velocities, lay.seg, lay.frac, lay.depth, self._offset, ps["pos"],
               ps["offset"], ps["vel"])


class Surface:
    """A 3D structure's wetted shape: its surface's triangles over the body's nodes (psph.coupling.surface)."""

    def __init__(self, case, body):
        self.nodes = np.arange(body.nodes)
        self.triangles = np.ascontiguousarray(body.surface().facets, dtype=np.int64)
        self.layout = lay = structure_layout(case, (body.node_positions(), self.triangles))
        self._offset = lay.face * lay.mirror

    def spread(self, points, force, n_nodes: int):
        """See CoupledStructure.spread: the forces to the triangles' nodes; no moments (a film's nodes have no
        rotation to take them)."""
        forces = np.zeros((n_nodes, 3))
        spread_on_surface(self.triangles, self.layout.tri, self.layout.bary, force, forces)
        return forces, None

    def cells(self, n_points: int) -> list:
        """The surface's triangles over the body's nodes (for ParaView)."""
        return [("triangle", self.triangles)]

    def place(self, ps, first: int, points, velocities) -> None:
        lay = self.layout
        place_on_surface(ps["gid"], first, points, velocities, self.triangles, lay.tri, lay.bary, lay.depth,
                         self._offset, ps["pos"], ps["offset"], ps["vel"])


class CoupledStructure:
    """The structure at run time, on every rank: the owner advances it, the others hold its broadcast state."""

    def __init__(self, case, decomposition, first_gid: int):
        self.dec = decomposition
        self.body = structure_body(case)
        self.shape = (Strip if case.dim == 2 else Surface)(case, self.body)
        self.chain = self.shape.nodes   # the body's nodes the shape is made of, in its order
        self.layout = self.shape.layout
        self.first_gid = first_gid
        self.count = len(self.layout)
        self.dim = case.dim
        self.points = self.body.node_positions()[self.chain]
        self.rest = self.points.copy()   # the shape at rest, which a restore leaves as it is
        self.velocities = self.body.node_velocities()[self.chain]
        self.nodal_forces = np.zeros((self.body.nodes, self.dim))
        self.nodal_moments = np.zeros(self.body.nodes) if case.dim == 2 else None
        self.support_force = np.zeros(self.dim)   # on the supports (a driven wing's root), at the last step
        # wall seconds of the coupling's parts (this rank): the gather and broadcast (with, off the owner, the wait
        # for its step), the owner's structure step, and the placing of the particles after it
        self.seconds = {"exchange": 0.0, "structure_step": 0.0, "placement": 0.0}

    def _mine(self, gid: np.ndarray) -> np.ndarray:
        return (gid >= self.first_gid) & (gid < self.first_gid + self.count)

    def spread(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The particles' forces (count, dim), in global-id order, as nodal forces and moments: each force to its
        segment's two nodes with the linear shape functions' weights (which keeps the total and its moment about any
        point, as applied at the mid-line), and the moment of its offset from the mid-line, depth n x F, to the
        same nodes' rotations with the same weights (so the total moment is the particles')."""
        return self.shape.spread(self.points, np.ascontiguousarray(force, dtype=float), self.body.nodes)

    def exchange(self, forces, t: float, dt: float) -> None:
        """Collective: gather the fluid's forces on the structure's particles (a BodyPairForces of this rank's
        owned body particles), advance the structure by dt on the owner rank and broadcast its state."""
        rows = self._mine(forces.gid) if forces is not None else np.zeros(0, bool)
        local = {"gid": forces.gid[rows] if forces is not None else np.zeros(0, np.int64),
                 "force": forces.force[rows] if forces is not None else np.zeros((0, self.dim))}
        t0 = time.perf_counter()
        got = self.dec.gather(local)
        state = None
        step = 0.0
        if self.dec.rank == OWNER:
            t1 = time.perf_counter()
            force = np.zeros((self.count, self.dim))
            force[got["gid"] - self.first_gid] = got["force"]   # in global-id order (each gid is owned once)
            self.nodal_forces, self.nodal_moments = self.spread(force)
            state = self._advance(t, dt)
            step = time.perf_counter() - t1
        failure, points, velocities, support = self.dec.broadcast(state)
        self.seconds["structure_step"] += step
        self.seconds["exchange"] += time.perf_counter() - t0 - step
        if failure:
            raise SimulationDiverged(failure)
        self.points, self.velocities, self.support_force = points, velocities, support

    def _advance(self, t, dt):
        """(failure message or '', chain positions, chain velocities, force on the supports) after a step of the
        owner's body under the nodal forces and moments."""
        try:
            self.body.set_nodal_forces(self.nodal_forces, self.nodal_moments)
            self.body.advance(dt)
        except Exception as exc:   # a structure that fails must stop every rank, not leave them waiting
            # in a fluid case the structure takes the fluid's step: its own advice (solid_numerics.dt) does not apply
            reason = str(exc).replace("solid_numerics.dt", "numerics.cfl (the structure takes the fluid's step)")
            return f"the structure failed in its step from t = {t:.6g} s (dt = {dt:.3g} s): {reason}", None, None, None
        support = self.body.support_force() if hasattr(self.body, "support_force") else np.zeros(self.dim)
        return "", self.body.node_positions()[self.chain], self.body.node_velocities()[self.chain], support

    def place(self, ps) -> None:
        """Put this rank's structure particles on the current mid-line: positions, velocities, mDBC offsets."""
        t0 = time.perf_counter()
        self.shape.place(ps, self.first_gid, self.points, self.velocities)
        self.seconds["placement"] += time.perf_counter() - t0

    def write_vtu(self, path) -> None:
        """The deformed structure now (its wetted mid-line or surface, with the nodes' velocities) as a .vtu."""
        from psph.io.mesh_output import write_mesh_vtu

        write_mesh_vtu(path, self.points, self.shape.cells(len(self.points)), {"velocity": self.velocities})

    # ---- checkpoints ----
    def save_state(self) -> dict:
        """The structure's state (its Body's), for a checkpoint."""
        return self.body.save_state()

    def restore_state(self, state: dict) -> None:
        self.body.restore_state(state)
        if hasattr(self.body, "support_force"):
            self.support_force = self.body.support_force()
        self.points = self.body.node_positions()[self.chain]
        self.velocities = self.body.node_velocities()[self.chain]


# The spreading and the placing in numba: in numpy (np.add.at above all, and the placing of every particle on each
# rank) they cost half as much as the structure's step itself. Both keep numpy's order of operations
# (psph.coupling.films: film_normals, Layout.place), so the bits are the same; a segment's unit normal is
# (t_y, -t_x) of its direction t.

@njit(cache=True)
def _normal(points, s):
    tx, ty = points[s + 1, 0] - points[s, 0], points[s + 1, 1] - points[s, 1]
    length = math.sqrt(tx * tx + ty * ty)
    return ty / length, -(tx / length)


@njit(cache=True)
def _spread(points, seg, frac, depth, start, end, force, forces, moments):
    """CoupledStructure.spread into forces (nodes, 2) and moments (nodes,), zero on entry, in the particles'
    order: first every particle's start-node share, then the end-node shares."""
    m = np.empty(len(seg))
    for i in range(len(seg)):
        nx, ny = _normal(points, seg[i])
        m[i] = depth[i] * nx * force[i, 1] - depth[i] * ny * force[i, 0]   # depth n x F
    for i in range(len(seg)):
        for d in range(2):
            forces[start[i], d] += (1.0 - frac[i]) * force[i, d]
    for i in range(len(seg)):
        for d in range(2):
            forces[end[i], d] += frac[i] * force[i, d]
    for i in range(len(seg)):
        moments[start[i]] += (1.0 - frac[i]) * m[i]
    for i in range(len(seg)):
        moments[end[i]] += frac[i] * m[i]


@njit(cache=True)
def _place(gid, first, points, velocities, seg, frac, depth, offset, pos, off, vel):
    """The rows of particles first .. first + len(seg) - 1 (by gid): position on the mid-line `points` at their
    segment, fraction and depth, mDBC offset along the segment's normal, and the velocity of that point: the
    mid-line's, interpolated along the segment, plus depth dn/dt, the normal turning with the segment's chord at
    omega = (t x dt/dt) / |t|^2 (dn/dt = omega t / |t|), so that the velocity is the time derivative of the
    position."""
    for r in range(len(gid)):
        k = gid[r] - first
        if k < 0 or k >= len(seg):
            continue
        s, f = seg[k], frac[k]
        nx, ny = _normal(points, s)
        tx, ty = points[s + 1, 0] - points[s, 0], points[s + 1, 1] - points[s, 1]
        dvx, dvy = velocities[s + 1, 0] - velocities[s, 0], velocities[s + 1, 1] - velocities[s, 1]
        turn = depth[k] * (tx * dvy - ty * dvx) / (tx * tx + ty * ty)   # depth omega
        for d, n, dn in ((0, nx, -ny), (1, ny, nx)):
            a = points[s, d]
            pos[r, d] = a + f * (points[s + 1, d] - a) + depth[k] * n
            off[r, d] = offset[k] * n
            va = velocities[s, d]
            vel[r, d] = va + f * (velocities[s + 1, d] - va) + turn * dn
