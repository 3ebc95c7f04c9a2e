"""Cell-linked neighbour search on a global grid, particles sorted by (cell, global id).

The grid is fixed for a run and is the same on every rank, so the canonical order (global cell,
then global id) and with it every summation order is independent of the decomposition.
Cells are `support / split` wide on every axis; a particle scans only the rows of cells its
support can reach, and in each row only the x-window it can reach: culling candidates outside
the support is what makes a gather-form kernel fast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

MAX_ROWS = 128  # rows of cells a support can touch: (2 * split + 1)^(dim - 1), split <= 5 in 3D


def max_cell_split(dim: int) -> int:
    """The largest numerics.cell_split whose (2 split + 1)^(dim - 1) rows fit the kernels' row buffer."""
    split = 1
    while (2 * (split + 1) + 1) ** (dim - 1) <= MAX_ROWS:
        split += 1
    return split


@dataclass(frozen=True)
class Grid:
    origin: np.ndarray  # (dim,) lower corner of cell (0, 0, 0)
    cell: float  # cell edge, m
    ncell: np.ndarray  # (dim,) int64 cells per axis
    support: float  # 2h

    @classmethod
    def covering(cls, lo, hi, support: float, split: int) -> "Grid":
        """A grid over [lo, hi] padded by a support plus one cell, so ghosts and strays have cells."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        cell = support / split
        origin = lo - support - cell
        ncell = np.ceil((hi - origin + support + cell) / cell).astype(np.int64)
        if split > max_cell_split(len(lo)):
            raise ValueError(f"cell_split {split} is above {max_cell_split(len(lo))} in {len(lo)}D")
        return cls(origin, cell, ncell, support)

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.ncell))


KEY_BLOCK = 8192  # particles per parallel block of _cell_keys_into


@njit(cache=True, error_model="numpy")
def _cell_keys_3d(pos, gid, origin, cell, ncell, gid_span, cells, keys, lo, hi):
    """Cells and keys of particles lo..hi-1, with the grid in locals. A plain loop in a function of its
    own, which the compiler vectorises: the same loop as the body of a prange did not vectorise."""
    ox, oy, oz = origin[0], origin[1], origin[2]
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    for i in range(lo, hi):
        cx = min(max(int(math.floor((pos[i, 0] - ox) / cell)), 0), nx - 1)
        cy = min(max(int(math.floor((pos[i, 1] - oy) / cell)), 0), ny - 1)
        cz = min(max(int(math.floor((pos[i, 2] - oz) / cell)), 0), nz - 1)
        lin = (cz * ny + cy) * nx + cx
        cells[i] = lin
        keys[i] = lin * gid_span + gid[i]


@njit(cache=True, error_model="numpy")
def _cell_keys_2d(pos, gid, origin, cell, ncell, gid_span, cells, keys, lo, hi):
    ox, oy = origin[0], origin[1]
    nx, ny = ncell[0], ncell[1]
    for i in range(lo, hi):
        cx = min(max(int(math.floor((pos[i, 0] - ox) / cell)), 0), nx - 1)
        cy = min(max(int(math.floor((pos[i, 1] - oy) / cell)), 0), ny - 1)
        lin = cy * nx + cx
        cells[i] = lin
        keys[i] = lin * gid_span + gid[i]


@njit(parallel=True, cache=True, error_model="numpy")
def _cell_keys_into(pos, gid, origin, cell, ncell, gid_span, cells, keys):
    """Linear cell index (x fastest) of each particle, clamped to the grid, and its sort key cell * span + gid."""
    n = pos.shape[0]
    three = pos.shape[1] == 3
    for b in prange((n + KEY_BLOCK - 1) // KEY_BLOCK):
        lo, hi = b * KEY_BLOCK, min(n, (b + 1) * KEY_BLOCK)
        if three:
            _cell_keys_3d(pos, gid, origin, cell, ncell, gid_span, cells, keys, lo, hi)
        else:
            _cell_keys_2d(pos, gid, origin, cell, ncell, gid_span, cells, keys, lo, hi)


def cell_keys(grid: Grid, gid_span: int, *parts) -> tuple[np.ndarray, np.ndarray]:
    """(cells, keys) of the particles of each (pos, gid) part in turn, in one array each: the parts
    (owned and ghost particles) are not concatenated."""
    n = sum(len(gid) for _, gid in parts)
    cells, keys = np.empty(n, np.int64), np.empty(n, np.int64)
    at = 0
    for pos, gid in parts:
        _cell_keys_into(pos, gid, grid.origin, grid.cell, grid.ncell, gid_span, cells[at:at + len(gid)],
                        keys[at:at + len(gid)])
        at += len(gid)
    return cells, keys


@njit(cache=True, error_model="numpy")
def _cell_starts(cells, n_cells):
    """start[c]: the index in cell order of the first particle of cell c (start[n_cells] = n). A count
    per cell and a prefix sum, so the particles' cells may come in any order."""
    start = np.zeros(n_cells + 1, np.int64)
    for c in cells:
        start[c + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    return start


def sort_by_cell(pos: np.ndarray, gid: np.ndarray, grid: Grid, ghost_pos: np.ndarray | None = None,
                 ghost_gid: np.ndarray | None = None, starts: bool = True):
    """Canonical order of the particles `pos` (followed by `ghost_pos`, if given): (order, cell_start) with
    the particles order[k] sorted by (cell, gid) and cell_start[c] the first k in cell c (None unless
    `starts`). The key cell * span + gid with span > every id orders the same whatever span a rank uses."""
    parts = [(pos, gid)] + ([] if ghost_pos is None else [(ghost_pos, ghost_gid)])
    span = max((int(g.max()) + 1 for _, g in parts if len(g)), default=1)
    cells, keys = cell_keys(grid, span, *parts)
    # timsort: near-linear on the nearly sorted input of a step (a counting sort by cell, the ids then ordered
    # within each cell, was measured slower)
    order = np.argsort(keys, kind="stable")
    return order, _cell_starts(cells, grid.n_cells) if starts else None


@njit(inline="always", cache=True, error_model="numpy")
def neighbour_rows(x, origin, cell, ncell, support, cell_start, rows):
    """Fill rows[k] = (first, end) index ranges of the sorted particles that may lie within `support`
    of point x; returns the number of rows. Rows and x-windows out of reach are culled."""
    dim = x.shape[0]
    s2 = support * support
    n_rows = 0
    if dim == 3:
        cz0 = max(int(math.floor((x[2] - support - origin[2]) / cell)), 0)
        cz1 = min(int(math.floor((x[2] + support - origin[2]) / cell)), ncell[2] - 1)
    else:
        cz0 = 0
        cz1 = 0
    cy0 = max(int(math.floor((x[1] - support - origin[1]) / cell)), 0)
    cy1 = min(int(math.floor((x[1] + support - origin[1]) / cell)), ncell[1] - 1)
    for cz in range(cz0, cz1 + 1):
        dz = 0.0
        if dim == 3:
            zlo = origin[2] + cz * cell
            dz = max(0.0, max(zlo - x[2], x[2] - zlo - cell))
        for cy in range(cy0, cy1 + 1):
            ylo = origin[1] + cy * cell
            dy = max(0.0, max(ylo - x[1], x[1] - ylo - cell))
            r2 = s2 - dy * dy - dz * dz
            if r2 < 0.0:
                continue
            w = math.sqrt(r2)
            cx0 = max(int(math.floor((x[0] - w - origin[0]) / cell)), 0)
            cx1 = min(int(math.floor((x[0] + w - origin[0]) / cell)), ncell[0] - 1)
            if cx1 < cx0:
                continue
            base = (cz * ncell[1] + cy) * ncell[0]
            rows[n_rows, 0] = cell_start[base + cx0]
            rows[n_rows, 1] = cell_start[base + cx1 + 1]
            n_rows += 1
    return n_rows
