"""Room for a structure in the fluid's starting lattice: lattice points over a structure's surface closer to its
mid-surface than half its thickness and half a spacing are not made fluid.

Each face's wall layers lie beyond the mid-surface from the fluid they serve (psph.coupling.films), the first
half a spacing beyond the face, so that fluid half a spacing off the face stands a spacing from them, as against
any wall. A structure across the lattice at an angle (a wing at its angle of attack) would otherwise start fluid
right against its faces, or inside it; a strip or a film laid between lattice planes (the built-in cases) loses
nothing. Only points over the surface count (their projection on a segment or triangle falls inside it): beyond an
open edge, a strip's tip, the fluid of both faces meets and stays.
"""

from __future__ import annotations

import numpy as np

TOLERANCE = 1e-6   # of dp: a point exactly half a spacing off a face (an aligned lattice) stays fluid


def too_close(points: np.ndarray, shape, half_thickness: float, dp: float) -> np.ndarray:
    """Which points (n, dim) lie over the rest shape (2D: the mid-line's points in order; 3D: (nodes, triangles))
    within half_thickness + dp/2 of its mid-surface."""
    reach = half_thickness + 0.5 * dp * (1.0 - TOLERANCE)
    nodes = shape if isinstance(shape, np.ndarray) else shape[0]
    lo, hi = nodes.min(axis=0) - reach, nodes.max(axis=0) + reach
    near = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
    out = np.zeros(len(points), bool)
    if not len(near):
        return out
    p = points[near]
    hit = np.zeros(len(p), bool)
    if isinstance(shape, np.ndarray):
        for a, b in zip(shape[:-1], shape[1:]):
            e = b - a
            s = (p - a) @ e / (e @ e)
            across = np.abs((p[:, 0] - a[0]) * e[1] - (p[:, 1] - a[1]) * e[0]) / np.linalg.norm(e)
            hit |= (s >= 0.0) & (s <= 1.0) & (across < reach)
    else:
        nodes, triangles = shape
        for tri in triangles:
            a, b, c = nodes[tri]
            e1, e2 = b - a, c - a
            n = np.cross(e1, e2)
            n = n / np.linalg.norm(n)
            d = p - a
            off = d @ n
            # barycentric coordinates of the projection
            g11, g12, g22 = e1 @ e1, e1 @ e2, e2 @ e2
            r1, r2 = d @ e1, d @ e2
            det = g11 * g22 - g12 * g12
            u, v = (g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det
            eps = 1e-9
            hit |= (u >= -eps) & (v >= -eps) & (u + v <= 1.0 + eps) & (np.abs(off) < reach)
    out[near] = hit
    return out
