"""Geometry builders: fill a case's fluid blocks and walls with particles on a dp lattice."""

from __future__ import annotations

import functools
import math

import numpy as np

from psph.cases.disk import DiskLattice, disk_covers, disk_lattice, disk_surface
from psph.config import Block, Case, Wall, box_wall_extent, disk_box, wall_layers_for
from psph.coupling.clearance import too_close
from psph.coupling.films import film_particle_count, film_particles, film_walls, initial_sides
from psph.coupling.structure import reference_shape, structure_layout, structure_particles, structure_thickness
from psph.kinds import KIND_DTYPE, Kind
from psph.zones.geometry import build_order, imposed_velocity, zone_geometries
from psph.particles import ParticleSet
from psph.physics.eos import density_from_pressure
from psph.validation.references import LATTICE_PHASE, taylor_green_pressure, taylor_green_velocity

JITTER_SEED = 20261214   # a disordered start is the same on every run and rank


def _points_along(lo: float, hi: float, dp: float) -> int:
    return max(int(round((hi - lo) / dp)), 1)


def lattice(lo, hi, dp) -> np.ndarray:
    """Points lo + (i + 1/2) dp filling [lo, hi) on every axis."""
    axes = [lo[a] + (np.arange(_points_along(lo[a], hi[a], dp)) + 0.5) * dp for a in range(len(lo))]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def lattice_count(lo, hi, dp) -> int:
    """The number of points lattice(lo, hi, dp) makes."""
    return math.prod(_points_along(lo[a], hi[a], dp) for a in range(len(lo)))


def wall_layers(case: Case, wall: Wall) -> int:
    """Enough layers to fill a kernel support (2h), unless the case asks for more."""
    return wall_layers_for(case.h, case.numerics.dp, wall.layers)


def _box_extent(case: Case, wall: Wall):
    """(inner lo, inner hi, lattice box lo, lattice box hi) of a tank shell, as arrays."""
    ext_lo, ext_hi = box_wall_extent(case, wall)
    return (np.array(wall.min, float), np.array(wall.max, float), np.array(ext_lo, float),
            np.array(ext_hi, float))


def count_particles(case: Case) -> int:
    """The number of particles build_particles makes, counted from the lattice without building it (for the
    memory check before a build)."""
    dp = case.numerics.dp
    total = structure_first_gid(case) + sum(lattice_count(g.lo, g.hi, dp) for g in zone_geometries(case))
    return total + (len(structure_layout(case, reference_shape(case))) if case.structure is not None else 0)


def count_wall_particles(case: Case, w: Wall) -> int:
    """The particles box_wall or block_wall makes for the wall, counted from the lattice."""
    dp = case.numerics.dp
    if w.type == "block":
        return lattice_count(w.min, w.max, dp)
    if w.type == "disk":
        return _disk(case, w).count
    if w.type == "film":
        return film_particle_count(case, w)
    lo, hi, ext_lo, ext_hi = _box_extent(case, w)
    outer, inner = 1, 1
    for a in range(case.dim):
        n = _points_along(ext_lo[a], ext_hi[a], dp)
        outer *= n
        # lattice points strictly inside (lo, hi) along this axis, as box_wall's test selects them
        first = math.floor((lo[a] - ext_lo[a]) / dp - 0.5) + 1
        last = math.ceil((hi[a] - ext_lo[a]) / dp - 0.5) - 1
        inner *= max(min(last, n - 1) - max(first, 0) + 1, 0)
    return outer - inner


def box_wall(case: Case, wall: Wall):
    """A tank shell around [min, max]; returns positions and mDBC offsets (mirror across the inner box)."""
    lo, hi, ext_lo, ext_hi = _box_extent(case, wall)
    pts = lattice(ext_lo, ext_hi, case.numerics.dp)
    inside = np.all((pts > lo) & (pts < hi), axis=1)
    pts = pts[~inside]
    closest = np.clip(pts, lo, hi)
    return pts, 2.0 * (closest - pts)


def block_wall(case: Case, wall: Wall):
    """A slab of wall particles whose fluid-facing face has the given normal; without one, a block standing
    free in the fluid, each particle mirrored across its nearest face."""
    lo, hi = np.array(wall.min, float), np.array(wall.max, float)
    pts = lattice(lo, hi, case.numerics.dp)
    if not wall.normal:
        return pts, _mirror(case, wall, *_nearest_face(pts, lo, hi))
    normal = np.array(wall.normal, float)
    face = sum(max(n * lo, n * hi) for n, lo, hi in zip(normal, wall.min, wall.max))
    depth = face - pts @ normal
    return pts, 2.0 * depth[:, None] * normal[None, :]


def _nearest_face(pts: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(depth, outward unit normal) of the box face [lo, hi] nearest each point inside it (ties: the first of
    -x, +x, -y, +y, -z, +z, the depths compared to 1e-9 of the box so that mirrored points choose alike)."""
    depths = np.concatenate([pts - lo, hi - pts], axis=1)[:, np.ravel([[a, a + pts.shape[1]]
                                                                      for a in range(pts.shape[1])])]
    face = np.argmin(np.round(depths / (1e-9 * np.max(hi - lo))), axis=1)
    normal = np.zeros_like(pts)
    normal[np.arange(len(pts)), face // 2] = np.where(face % 2, 1.0, -1.0)
    return depths[np.arange(len(pts)), face], normal


def disk_wall(case: Case, wall: Wall):
    """A filled disk (3D: a cylinder along z); mDBC offsets: the mirror across the circle,
    x + 2 (r - |x - c|) (x - c) / |x - c|."""
    pts = _disk(case, wall).points()
    return pts, _mirror(case, wall, *disk_surface(case, wall, pts))


def _mirror(case: Case, wall: Wall, depth: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """mDBC offsets 2 depth n to the mirror image across the surface. A particle deeper than the wall's layers
    (a support at least) has no fluid in reach: its ghost node is itself, which gives it rho0 and keeps every
    ghost node within the halo's reach."""
    thick = wall_layers(case, wall) * case.numerics.dp
    return np.where((depth <= thick)[:, None], 2.0 * depth[:, None] * normal, 0.0)


def _disk(case: Case, wall: Wall) -> DiskLattice:
    lo, hi = disk_box(case, wall)
    n_z = _points_along(lo[2], hi[2], case.numerics.dp) if case.dim == 3 else 1
    return disk_lattice(case, wall, n_z)


def _shape(lo, hi, dp) -> tuple:
    """Points per axis of the lattice filling [lo, hi)."""
    return tuple(_points_along(lo[a], hi[a], dp) for a in range(len(lo)))


def _disks_covering(case: Case, block: Block) -> list[DiskLattice]:
    return [_disk(case, w) for w in case.walls if w.type == "disk" and disk_covers(case, w, block)]


def fluid_lattice(case: Case, block: Block) -> np.ndarray:
    """A fluid block's lattice points, less those of disk walls it covers (the disks take their places) and those
    a structure's faces leave no room for (psph.coupling.clearance)."""
    dp = case.numerics.dp
    pts = lattice(block.min, block.max, dp)
    keep = np.ones(len(pts), bool)
    for d in _disks_covering(case, block):
        keep &= ~d.covered(block.min, _shape(block.min, block.max, dp))
    if case.structure is not None:
        keep &= ~too_close(pts, reference_shape(case), 0.5 * structure_thickness(case), dp)
    return pts[keep]


WALL_BUILDERS = {"box": box_wall, "block": block_wall, "disk": disk_wall}


def _hydrostatic_pressure(case: Case, pos: np.ndarray, fluid_pos: np.ndarray, block_top=None) -> np.ndarray:
    """p = rho0 |g| (surface - height), the surface fluid.free_surface_height, else the fluid's top edge; with
    films (block_top: each particle's own block's top, nan off the fluid), each block's own (the two faces of a
    film hold water at different depths)."""
    g = np.array(case.gravity, float)
    gmag = float(np.linalg.norm(g))
    up = -g / gmag
    height = pos @ up
    surface = case.fluid.free_surface_height
    if math.isnan(surface):
        surface = float((fluid_pos @ up).max()) + 0.5 * case.numerics.dp
        if block_top is not None:
            surface = np.where(np.isnan(block_top), surface, block_top)
    return np.maximum(case.fluid.rho0 * gmag * (surface - height), 0.0)


def _block_tops(case: Case, counts: list, n: int) -> np.ndarray | None:
    """Per particle of the n (the fluid blocks' first, `counts` each), the top edge of its own block's lattice
    along -gravity; nan past the fluid. None without gravity."""
    g = np.array(case.gravity, float)
    if not g.any():
        return None
    up = -g / np.linalg.norm(g)
    tops = []
    for b, k in zip(case.fluid.blocks, counts):
        pts = fluid_lattice(case, b)
        tops.append(np.full(k, float((pts @ up).max()) + 0.5 * case.numerics.dp))
    tops.append(np.full(n - sum(counts), np.nan))
    return np.concatenate(tops)


def wetted_walls(case: Case, pos: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Which particles are wall particles with fluid in their kernel support (2h) at the start, across periodic
    axes too: the walls the water's weight rests on. The others (a dry wall beside or above the water, the
    deepest layers of a wall) start at rho0: no fluid loads them, and under DBC a wall's density changes only
    through fluid neighbours, so a dry wall given the pressure of its depth would keep it until water arrives."""
    wall = kind == Kind.WALL
    wet = np.zeros(len(pos), bool)
    if not wall.any() or wall.all():
        return wet
    wet[wall] = np.isfinite(_nearest(case, pos[~wall], pos[wall], 2.0 * case.h))
    return wet


def _nearest(case: Case, points: np.ndarray, queries: np.ndarray, upper: float) -> np.ndarray:
    """The distance from each query to the nearest of points (inf beyond upper), across periodic axes too."""
    from scipy.spatial import cKDTree

    lo = np.array(case.domain.min, float)
    span = np.array(case.domain.max, float) - lo
    # periodic axes wrap at the domain's length; the others at three times it, out of any support's reach
    box = np.where(case.periodic, span, 3.0 * span)
    tree = cKDTree(np.clip(points - lo, 0.0, np.nextafter(box, 0.0)), boxsize=box)
    return tree.query(np.clip(queries - lo, 0.0, np.nextafter(box, 0.0)), distance_upper_bound=upper)[0]


def taylor_green_field(case: Case, pos: np.ndarray):
    """The exact Taylor-Green field at t = 0 (U = 1) on the periodic square of the domain."""
    length = case.domain.max[0] - case.domain.min[0]
    re = length / case.fluid.nu
    x, y = pos[:, 0] - case.domain.min[0], pos[:, 1] - case.domain.min[1]
    vel = np.zeros_like(pos)
    vel[:, 0], vel[:, 1] = taylor_green_velocity(x, y, 0.0, re, length, phase=LATTICE_PHASE)
    p = taylor_green_pressure(x, y, 0.0, re, length, rho=case.fluid.rho0, phase=LATTICE_PHASE)
    return vel, p


def build_particles(case: Case) -> ParticleSet:
    """All particles of a case at t = 0, with global ids in build order: fluid blocks, walls, outlet buffers, then
    inlet buffers (the last ids: psph.zones.runtime numbers the particles inlets make after them)."""
    dim, dp, rho0 = case.dim, case.numerics.dp, case.fluid.rho0
    num = case.numerics
    pos, vel, kind, group, offset = [], [], [], [], []
    for b in case.fluid.blocks:
        pts = fluid_lattice(case, b)
        pos.append(pts)
        vel.append(np.tile(np.array(b.velocity or (0.0,) * dim, float), (len(pts), 1)))
        kind.append(np.full(len(pts), Kind.FLUID, KIND_DTYPE))
        group.append(np.zeros(len(pts), np.int16))
        offset.append(np.zeros_like(pts))
    _, group_vel = wall_motion(case, 0.0)
    slide = [np.zeros_like(p) for p in pos]
    wall_side = [np.zeros(len(p)) for p in pos]   # the film face a wall particle serves (psph.coupling.films)
    film_index = {id(w): f for f, w in film_walls(case)}
    wall_rows = []   # each wall's first row and particle count
    for i, w in enumerate(case.walls):
        if w.type == "film":
            pts, off, face = film_particles(case, w, film_index[id(w)])
        else:
            (pts, off), face = WALL_BUILDERS[w.type](case, w), 0.0
        wall_side.append(np.broadcast_to(face, (len(pts),)))
        wall_rows.append((sum(len(q) for q in pos), len(pts)))
        g = i + 1 if w.moving else 0
        pos.append(pts)
        vel.append(np.tile(group_vel[g], (len(pts), 1)))
        slide.append(surface_slide(case, w, pts))
        kind.append(np.full(len(pts), Kind.WALL, KIND_DTYPE))
        group.append(np.full(len(pts), g, np.int16))
        offset.append(off)
    structure_rows = None
    if case.structure is not None:   # after the walls (structure_first_gid counts them)
        pts, off, face = structure_particles(case, len(film_index))
        structure_rows = (sum(len(q) for q in pos), len(pts))
        pos.append(pts)
        vel.append(np.zeros_like(pts))
        slide.append(np.zeros_like(pts))
        kind.append(np.full(len(pts), Kind.WALL, KIND_DTYPE))
        group.append(np.zeros(len(pts), np.int16))
        offset.append(off)
        wall_side.append(face)
    for g in build_order(zone_geometries(case)):   # outlets, then inlets: the inlets' ids come last
        pts = lattice(g.lo, g.hi, dp)
        pos.append(pts)
        vel.append(imposed_velocity(case, g, pts, 0.0) if g.zone.velocity != "extrapolated" else np.zeros_like(pts))
        slide.append(np.zeros_like(pts))
        kind.append(np.full(len(pts), g.kind, KIND_DTYPE))
        group.append(np.zeros(len(pts), np.int16))
        offset.append(np.zeros_like(pts))
        wall_side.append(np.zeros(len(pts)))
    counts = [len(q) for q in pos[:len(case.fluid.blocks)]]
    pos = np.concatenate(pos)
    block_top = _block_tops(case, counts, len(pos)) if film_index or structure_rows else None
    kind = np.concatenate(kind)
    vel = np.concatenate(vel)
    if case.fluid.jitter:   # the same seed on every rank: each builds the same particles
        fl = kind == Kind.FLUID
        rng = np.random.default_rng(JITTER_SEED)
        pos[fl] += rng.uniform(-case.fluid.jitter, case.fluid.jitter, pos[fl].shape) * dp
    p = np.full(len(pos), 0.0)
    if case.fluid.hydrostatic_start:
        p = _hydrostatic_pressure(case, pos, pos[kind == Kind.FLUID], block_top)
        p[(kind == Kind.WALL) & ~wetted_walls(case, pos, kind)] = 0.0
    if case.fluid.initial_flow == "taylor_green":
        fl = kind == Kind.FLUID
        vel[fl], p[fl] = taylor_green_field(case, pos[fl])
    if case.fluid.initial_flow == "inflow":   # the inlet's profile carried down the channel
        fl = kind == Kind.FLUID
        inlet = next(g for g in zone_geometries(case) if g.inlet)
        vel[fl] = imposed_velocity(case, inlet, pos[fl], math.inf)
    rho = density_from_pressure(p, rho0, num.sound_speed, num.gamma)
    n = len(pos)
    fields = {"pos": pos, "vel": vel, "rho": rho, "mass": np.full(n, rho0 * dp ** dim), "kind": kind,
              "gid": np.arange(n, dtype=np.int64)}
    # only what the case uses, to keep memory per particle down
    if any(w.moving for w in case.walls):
        fields.update(group=np.concatenate(group), pos_ref=pos.copy())
    if any(w.sliding for w in case.walls):
        fields["slide"] = np.concatenate(slide)
    if num.boundary == "mdbc" and (case.walls or case.structure is not None):
        fields["offset"] = np.concatenate(offset)
    if case.bodies:
        fields["body"] = body_numbers(case, n, wall_rows, structure_rows)
    if film_index or structure_rows:
        moving = reference_shape(case) if structure_rows else None
        fields["side"] = initial_sides(case, pos, kind, np.concatenate(wall_side), moving)
    return ParticleSet(fields)


def body_numbers(case: Case, n: int, wall_rows, structure_rows=None) -> np.ndarray:
    """Each particle's body: k + 1 on the walls (and the structure) of case.bodies[k], 0 elsewhere."""
    number = {b.name: k + 1 for k, b in enumerate(case.bodies)}
    body = np.zeros(n, np.int16)
    for (first, count), w in zip(wall_rows, case.walls):
        body[first:first + count] = number.get(w.body, 0)
    if structure_rows is not None:
        first, count = structure_rows
        body[first:first + count] = number[case.coupling.body]
    return body


def structure_first_gid(case: Case) -> int:
    """The global id of the structure's first wall particle: the fluid's and the walls' come before it."""
    return _fluid_count(case) + sum(count_wall_particles(case, w) for w in case.walls)


@functools.lru_cache(maxsize=4)
def _fluid_count(case: Case) -> int:
    """The fluid particles the blocks make: counted from the lattices, but where a structure's faces carve room
    out of them (built then: the carving needs the points)."""
    if case.structure is not None:
        return sum(len(fluid_lattice(case, b)) for b in case.fluid.blocks)
    dp = case.numerics.dp
    fluid = sum(lattice_count(b.min, b.max, dp) for b in case.fluid.blocks)
    return fluid - sum(d.covered_count(b.min, _shape(b.min, b.max, dp)) for b in case.fluid.blocks
                       for d in _disks_covering(case, b))


def wall_motion(case: Case, t: float):
    """Displacement and velocity of each wall group at time t (row 0: fixed)."""
    dim = case.dim
    disp = np.zeros((len(case.walls) + 1, dim))
    vel = np.zeros_like(disp)
    for i, w in enumerate(case.walls):
        if w.velocity:
            disp[i + 1] += np.array(w.velocity) * t
            vel[i + 1] += np.array(w.velocity)
        if w.amplitude:
            omega = 2 * math.pi * w.frequency
            disp[i + 1] += np.array(w.amplitude) * math.sin(omega * t)
            vel[i + 1] += np.array(w.amplitude) * omega * math.cos(omega * t)
    return disp, vel


def surface_slide(case: Case, wall: Wall, pts: np.ndarray) -> np.ndarray:
    """The sliding velocity of a wall's surface at its particles pts (n, dim): surface_velocity plus
    omega x (x - centre) for a turning surface; zeros for a wall whose surface does not slide. The particles
    do not move with it: the boundary condition and the viscous terms see it (psph.assemble)."""
    slide = np.tile(np.array(wall.surface_velocity or (0.0,) * case.dim, float), (len(pts), 1))
    if wall.surface_rotation:
        r = pts - np.array(wall.rotation_centre, float)
        omega = wall.surface_rotation
        if case.dim == 2:
            slide += omega * np.stack([-r[:, 1], r[:, 0]], axis=1)
        else:
            axis = np.array(wall.rotation_axis, float)
            slide += omega * np.cross(axis / np.linalg.norm(axis), r)
    return slide
