"""Disk walls: a filled disk on a dp lattice centred on it (points c + (k + 1/2) dp: the disk is symmetric about
both axes through its centre; 3D: a cylinder along z, its layers on the lattice of its length), the surface each
particle mirrors across, and the fluid lattice points it takes the place of.

Which points lie inside is settled once, row by row (`disk_rows`), and building, counting and carving the
fluid all read those rows, so the three agree to the particle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from psph.config import Block, Case, Wall, disk_box


@dataclass(frozen=True)
class DiskLattice:
    """The particles of a disk: lattice points lo + (k + 1/2) dp, in row j (along y) those with k0 <= k < k1
    (along x); in 3D each row repeated on the n_z layers lo_z + (l + 1/2) dp."""
    lo: tuple
    dp: float
    rows: tuple  # (j, k0, k1)
    n_z: int = 1

    @property
    def count(self) -> int:
        return self.n_z * sum(k1 - k0 for _, k0, k1 in self.rows)

    def points(self) -> np.ndarray:
        """(count, dim) positions, layer by layer, row by row."""
        dim, dp = len(self.lo), self.dp
        section = [np.stack([self.lo[0] + (np.arange(k0, k1) + 0.5) * dp,
                             np.full(k1 - k0, self.lo[1] + (j + 0.5) * dp)], axis=1) for j, k0, k1 in self.rows]
        disk = np.concatenate(section) if section else np.zeros((0, 2))
        if dim == 2:
            return disk
        z = self.lo[2] + (np.arange(self.n_z) + 0.5) * dp
        return np.concatenate([np.column_stack([disk, np.full(len(disk), zl)]) for zl in z])

    def covered(self, block_lo, shape) -> np.ndarray:
        """Which points of a fluid block's lattice (lower corner block_lo, `shape` points per axis, on this
        lattice: a whole number of spacings apart) the disk holds, flattened as psph.cases.build.lattice
        orders them."""
        mask = np.zeros(shape, bool)
        for x0, x1, iy, z0, z1 in self._spans(block_lo, shape):
            mask[(slice(x0, x1), iy) + ((slice(z0, z1),) if len(shape) == 3 else ())] = True
        return mask.ravel()

    def covered_count(self, block_lo, shape) -> int:
        return sum((x1 - x0) * (z1 - z0) for x0, x1, _, z0, z1 in self._spans(block_lo, shape))

    def _spans(self, block_lo, shape):
        """(x0, x1, iy, z0, z1): the block's points [x0, x1) x {iy} x [z0, z1) (in its own indices) the disk
        holds; z0, z1 = 0, 1 in 2D."""
        shift = [int(round((block_lo[a] - self.lo[a]) / self.dp)) for a in range(len(self.lo))]
        z0, z1 = (max(-shift[2], 0), min(self.n_z - shift[2], shape[2])) if len(shape) == 3 else (0, 1)
        if z1 <= z0:
            return
        for j, k0, k1 in self.rows:
            iy = j - shift[1]
            x0, x1 = max(k0 - shift[0], 0), min(k1 - shift[0], shape[0])
            if 0 <= iy < shape[1] and x0 < x1:
                yield x0, x1, iy, z0, z1


def disk_rows(case: Case, wall: Wall) -> tuple:
    """(j, k0, k1) for each row of the disk's lattice that holds points within the radius: the points
    x_k = lo_x + (k + 1/2) dp with (x_k - c_x)^2 + (y_j - c_y)^2 < r^2. The chord gives each row's range to a
    point, and the exact test settles its ends (the points inside a row are contiguous)."""
    dp, r = case.numerics.dp, wall.radius
    lo_x, lo_y = lattice_corner(case, wall)[:2]
    cx, cy = wall.centre[0], wall.centre[1]
    r2 = r * r
    n = 2 * _half_width(case, wall)   # points 0 .. n - 1 span c -/+ (half width - 1/2) dp, beyond the radius
    rows = []
    for j in range(n):
        dy = (lo_y + (j + 0.5) * dp) - cy
        rem = r2 - dy * dy
        if rem <= 0.0:
            continue

        def inside(k):
            dx = (lo_x + (k + 0.5) * dp) - cx
            return dx * dx + dy * dy < r2

        mid, half = (cx - lo_x) / dp - 0.5, math.sqrt(rem) / dp
        k0, k1 = max(math.ceil(mid - half), 0), min(math.floor(mid + half), n - 1)
        while k0 > 0 and inside(k0 - 1):
            k0 -= 1
        while k0 <= k1 and not inside(k0):
            k0 += 1
        while k1 < n - 1 and inside(k1 + 1):
            k1 += 1
        while k1 >= k0 and not inside(k1):
            k1 -= 1
        if k0 <= k1:
            rows.append((j, k0, k1 + 1))
    return tuple(rows)


def disk_lattice(case: Case, wall: Wall, n_z: int = 1) -> DiskLattice:
    return DiskLattice(lo=lattice_corner(case, wall), dp=case.numerics.dp, rows=disk_rows(case, wall), n_z=n_z)


def _half_width(case: Case, wall: Wall) -> int:
    """Lattice spacings from the centre to the edge of the disk's lattice: the radius, rounded up."""
    return max(math.ceil(wall.radius / case.numerics.dp - 1e-9), 1)


def lattice_corner(case: Case, wall: Wall) -> tuple:
    """The lower corner of the disk's lattice: centre - (radius rounded up to spacings) in x and y; the lower end
    of the cylinder in z."""
    m = _half_width(case, wall) * case.numerics.dp
    corner = [wall.centre[0] - m, wall.centre[1] - m]
    if case.dim == 3:
        corner.append(disk_box(case, wall)[0][2])
    return tuple(corner)


def disk_surface(case: Case, wall: Wall, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(depth below the rim, outward unit normal) of each point, radially in the x-y plane (a cylinder's ends
    are taken as open: it is meant to span the fluid along z); the centre itself points along +x."""
    d = pts.copy()
    d[:, :2] -= np.asarray(wall.centre[:2], float)
    if case.dim == 3:
        d[:, 2] = 0.0
    dist = np.sqrt((d * d).sum(axis=1))
    normal = np.zeros_like(d)
    normal[:, 0] = 1.0
    off = dist > 0
    normal[off] = d[off] / dist[off, None]
    return wall.radius - dist, normal


def disk_covers(case: Case, wall: Wall, block: Block) -> bool:
    """Does the fluid block reach into the disk's box by more than a quarter spacing on every axis?"""
    lo, hi = disk_box(case, wall)
    return all(min(hi[a], block.max[a]) - max(lo[a], block.min[a]) > 0.25 * case.numerics.dp for a in range(case.dim))
