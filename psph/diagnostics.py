"""Counts for benchmarks: pair interactions inside the support and candidates scanned by the cell search."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from psph.kinds import Kind
from psph.neighbours import MAX_ROWS, neighbour_rows


@njit(parallel=True, cache=True, error_model="numpy")
def _count(pos, kind, active, origin, cell, ncell, support, cell_start):
    """pos as (dim, n) rows, as the neighbourhood gives them."""
    dim, n = pos.shape
    s2 = support * support
    pairs = np.zeros(n, np.int64)
    scanned = np.zeros(n, np.int64)
    for i in prange(n):
        if not active[i]:
            continue
        rows = np.empty((MAX_ROWS, 2), np.int64)
        n_rows = neighbour_rows(pos[:, i].copy(), origin, cell, ncell, support, cell_start, rows)
        for k in range(n_rows):
            for j in range(rows[k, 0], rows[k, 1]):
                if kind[i] != Kind.FLUID and kind[j] != Kind.FLUID:
                    continue  # a wall particle interacts with fluid only
                scanned[i] += 1
                r2 = 0.0
                for a in range(dim):
                    d = pos[a, i] - pos[a, j]
                    r2 += d * d
                if r2 < s2 and j != i:
                    pairs[i] += 1
    return pairs, scanned


def pair_counts(rhs, ps) -> tuple[int, int]:
    """(pair interactions inside the support, candidates scanned) for one evaluation of `rhs` on `ps`
    (owned particles only, ghosts as neighbours): the work the interaction kernel does."""
    arr, active, _, cell_start = rhs.neighbourhood(ps, ("pos", "gid", "kind"))
    if not rhs.sw.dbc_walls:
        active = active & (arr["kind"] == Kind.FLUID)  # under mDBC the pair kernel skips wall particles
    grid = rhs.grid
    pairs, scanned = _count(arr["pos"], arr["kind"], active, grid.origin, grid.cell, grid.ncell, grid.support,
                            cell_start)
    return int(pairs.sum()), int(scanned.sum())
