"""Parallel passes over the particles for the slab layer: wrapping across a periodic axis, and finding the
particles near a pair of faces. numpy's masks and fancy indexing run these on one thread, and after a
2-thread pair kernel has spread the arrays over both cores' caches such serial passes were measured slower
than on 1 thread (the README's Benchmarks section)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

BLOCK = 8192  # particles per parallel block of near_faces


@njit(parallel=True, cache=True, error_model="numpy")
def wrap_axis(pos, ref, a, lo, hi, length):
    """Along axis a, in place: x < lo moves up a period, x >= hi down one; `ref` (pos_ref, or empty) moves along."""
    with_ref = ref.shape[0] == pos.shape[0]
    for i in prange(pos.shape[0]):
        x = pos[i, a]
        if x < lo:
            pos[i, a] = x + length
            if with_ref:
                ref[i, a] += length
        elif x >= hi:
            pos[i, a] = x - length
            if with_ref:
                ref[i, a] -= length


@njit(inline="always", cache=True, error_model="numpy")
def cell_index(x, origin, cell):
    """The neighbour grid's cell index along one axis, computed as the sort computes it."""
    return math.floor((x - origin) / cell)


@njit(cache=True, error_model="numpy")
def face_cell(face, offset, shift, origin, cell):
    """The cell, in the frame a copy lands in (shifted by `shift`), of the point `offset` from `face`."""
    return cell_index(face + offset + shift, origin, cell)


@njit(parallel=True, cache=True, error_model="numpy")
def near_faces(x, origin, cell, low_shift, low_last, high_shift, high_first):
    """(indices whose cell, shifted by low_shift, is at most low_last; indices whose cell, shifted by high_shift,
    is at least high_first), each ascending. Whole cells: a halo or image set that cut a cell would hold
    only part of it, and the lanes of the pair kernel's rows would then depend on the decomposition."""
    n = x.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    count = np.zeros((n_blocks + 1, 2), np.int64)
    for b in prange(n_blocks):
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if cell_index(x[i] + low_shift, origin, cell) <= low_last:
                count[b + 1, 0] += 1
            if cell_index(x[i] + high_shift, origin, cell) >= high_first:
                count[b + 1, 1] += 1
    for b in range(n_blocks):
        count[b + 1, 0] += count[b, 0]
        count[b + 1, 1] += count[b, 1]
    low = np.empty(count[n_blocks, 0], np.int64)
    high = np.empty(count[n_blocks, 1], np.int64)
    for b in prange(n_blocks):
        kl, kh = count[b, 0], count[b, 1]
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if cell_index(x[i] + low_shift, origin, cell) <= low_last:
                low[kl] = i
                kl += 1
            if cell_index(x[i] + high_shift, origin, cell) >= high_first:
                high[kh] = i
                kh += 1
    return low, high
