"""Parallel passes over the particles for the slab layer: wrapping across a periodic axis, and finding the
particles near a pair of faces. numpy's masks and fancy indexing run these on one thread; after a
2-thread pair kernel has spread the arrays over both cores' caches, those serial passes ran 25-40 %
slower than on 1 thread (3D dam break, 1e5 particles)."""

from __future__ import annotations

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


@njit(parallel=True, cache=True, error_model="numpy")
def near_faces(x, below, above):
    """(indices with x < below, indices with x >= above), each ascending, as np.flatnonzero would give."""
    n = x.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    count = np.zeros((n_blocks + 1, 2), np.int64)
    for b in prange(n_blocks):
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if x[i] < below:
                count[b + 1, 0] += 1
            if x[i] >= above:
                count[b + 1, 1] += 1
    for b in range(n_blocks):
        count[b + 1, 0] += count[b, 0]
        count[b + 1, 1] += count[b, 1]
    low = np.empty(count[n_blocks, 0], np.int64)
    high = np.empty(count[n_blocks, 1], np.int64)
    for b in prange(n_blocks):
        kl, kh = count[b, 0], count[b, 1]
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if x[i] < below:
                low[kl] = i
                kl += 1
            if x[i] >= above:
                high[kh] = i
                kh += 1
    return low, high
