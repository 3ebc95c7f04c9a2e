"""A 3D structure's wetted surface: its triangles (a film's, the wing's), the wall particles laid on them, their
placing as the triangles move, and the spreading of the fluid's forces on them to the triangles' nodes.

The particles are laid on the surface at rest (flat: a membrane, a wing in its own plane) as a 3D film wall's are
(psph.coupling.triangles.lay_out_flat), each keeping its triangle, barycentric coordinates and depth along the
triangle's normal. Placed: x = sum_k l_k x_k + depth n, with the velocity of that point, sum_k l_k v_k + depth
dn/dt (n = c / |c|, c = (x_1 - x_0) x (x_2 - x_0): dn/dt = (dc/dt - n (n . dc/dt)) / |c|). Spread: each force
to its triangle's three nodes with the weights l_k, which keeps the total; the moment of the particles' offsets
from the surface (depth n x F) has no rotation dof to go to on a film's nodes and is left out: zero for the
pressure (along n), of the order of the shear stress times the walls' depth for the viscous part.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from psph.coupling.triangles import TriangleLayout, lay_out_flat


def surface_layout(nodes, triangles, dp: float, layers: int, faces, half_thickness: float) -> TriangleLayout:
    """The wall particles of a surface at rest (nodes (k, 3), triangles (m, 3), flat)."""
    return lay_out_flat(nodes, triangles, dp, layers, faces, half_thickness)


@njit(cache=True)
def _cross(a, b):
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def place_on_surface(gid, first, points, velocities, triangles, tri, bary, depth, offset, pos, off, vel):
    """The rows of particles first .. first + len(tri) - 1 (by gid): position, mDBC offset (offset along the
    normal) and velocity on the surface of the current node positions and velocities (see the module docstring)."""
    for r in range(len(gid)):
        k = gid[r] - first
        if k < 0 or k >= len(tri):
            continue
        i0, i1, i2 = triangles[tri[k], 0], triangles[tri[k], 1], triangles[tri[k], 2]
        e1 = points[i1] - points[i0]
        e2 = points[i2] - points[i0]
        c = np.array(_cross(e1, e2))
        dc = (np.array(_cross(velocities[i1] - velocities[i0], e2))
              + np.array(_cross(e1, velocities[i2] - velocities[i0])))
        size = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        n = c / size
        along = n[0] * dc[0] + n[1] * dc[1] + n[2] * dc[2]
        dn = (dc - along * n) / size
        for d in range(3):
            pos[r, d] = (bary[k, 0] * points[i0, d] + bary[k, 1] * points[i1, d] + bary[k, 2] * points[i2, d]
                         + depth[k] * n[d])
            off[r, d] = offset[k] * n[d]
            vel[r, d] = (bary[k, 0] * velocities[i0, d] + bary[k, 1] * velocities[i1, d]
                         + bary[k, 2] * velocities[i2, d] + depth[k] * dn[d])


@njit(cache=True)
def spread_on_surface(triangles, tri, bary, force, forces):
    """Each particle's force (count, 3) to its triangle's nodes with its barycentric weights, into forces (nodes,
    3), zero on entry, in the particles' order."""
    for k in range(len(tri)):
        for c in range(3):
            node = triangles[tri[k], c]
            for d in range(3):
                forces[node, d] += bary[k, c] * force[k, d]
