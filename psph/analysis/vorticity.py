"""The vorticity of the fluid at its particles, for the ParaView output: the SPH curl in difference form,
    omega_i = sum_j V_j grad_i W_ij x (v_j - v_i),     V_j = m_j / rho_j,
over the fluid and buffer neighbours j within 2h (walls and bodies left out: a free-slip wall's own velocity is
not the fluid's), with the periodic axes' nearest images. The difference form vanishes for a uniform flow
whatever the neighbourhood, and for a linear field it is the exact curl times the kernel's moment
sum_j V_j (x_i - x_j) grad W^T, the identity up to the lattice's small error in a full support (less near a wall
or the free surface, where the support is cut).

It runs on the gathered particles (the rank writing the snapshot) with its own cell list: a post-processing
step, not the solver's neighbour search.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from psph.kernels import KERNELS, kernel_f, normalisation
from psph.kinds import BUFFERS, Kind


def vorticity(case, pos: np.ndarray, vel: np.ndarray, mass: np.ndarray, rho: np.ndarray,
              kind: np.ndarray) -> np.ndarray:
    """The vorticity (n, 3) at every particle of the gathered set (zero at walls and bodies); in 2D only its
    z component is non-zero."""
    n, dim = pos.shape
    out = np.zeros((n, 3))
    neighbour = np.isin(kind, [int(Kind.FLUID), *map(int, BUFFERS)])
    if not neighbour.any():
        return out
    h = case.h
    lo = np.asarray(case.domain.min, dtype=float)
    hi = np.asarray(case.domain.max, dtype=float)
    periodic = np.zeros(dim, dtype=np.bool_)
    periodic[:len(case.domain.periodic)] = case.domain.periodic
    # cells at least 2h wide, a whole number of them across a periodic length (the wrap stays on the grid)
    ncell = np.maximum(np.floor((hi - lo) / (2.0 * h)).astype(np.int64), 1)
    cell = (hi - lo) / ncell
    idx = np.flatnonzero(neighbour)
    c = _cell_of(pos[idx], lo, cell, ncell)
    order = np.argsort(c, kind="stable")
    sorted_idx = idx[order]
    starts = np.searchsorted(c[order], np.arange(int(np.prod(ncell)) + 1))
    v3 = np.zeros((n, 3))
    v3[:, :dim] = vel
    _curl(pos, v3, mass / rho, np.flatnonzero(kind == Kind.FLUID), sorted_idx, starts, lo, cell, ncell, hi - lo,
          periodic, KERNELS[case.numerics.kernel], normalisation(KERNELS[case.numerics.kernel], dim, h), h, out)
    return out


def _cell_of(x, lo, cell, ncell):
    ijk = np.clip(np.floor((x - lo) / cell).astype(np.int64), 0, ncell - 1)
    flat = np.zeros(len(x), dtype=np.int64)
    for a in range(x.shape[1]):
        flat = flat * ncell[a] + ijk[:, a]
    return flat


@njit(parallel=True, cache=True, error_model="numpy")
def _curl(pos, vel, volume, targets, sorted_idx, starts, lo, cell, ncell, length, periodic, kernel, a_d, h, out):
    dim = pos.shape[1]
    support2 = 4.0 * h * h
    for t in prange(targets.shape[0]):
        i = targets[t]
        home = np.empty(dim, dtype=np.int64)
        for a in range(dim):
            home[a] = min(max(int(math.floor((pos[i, a] - lo[a]) / cell[a])), 0), ncell[a] - 1)
        d = np.zeros(3)
        wx = wy = wz = 0.0
        for off in range(3 ** dim):
            flat = 0
            skip = False
            rest = off
            for a in range(dim):
                step = rest % 3 - 1
                rest //= 3
                k = home[a] + step
                if periodic[a] and ncell[a] < 3 and (step == -1 or (ncell[a] == 1 and step == 1)):
                    skip = True   # one or two cells across: each once (the nearest image decides the rest)
                    break
                if k < 0 or k >= ncell[a]:
                    if not periodic[a]:
                        skip = True
                        break
                    k %= ncell[a]
                flat = flat * ncell[a] + k
            if skip:
                continue
            for s in range(starts[flat], starts[flat + 1]):
                j = sorted_idx[s]
                if j == i:
                    continue
                r2 = 0.0
                for a in range(dim):
                    x = pos[i, a] - pos[j, a]
                    if periodic[a]:   # the nearest image
                        x -= length[a] * round(x / length[a])
                    d[a] = x
                    r2 += x * x
                if r2 >= support2:
                    continue
                f = volume[j] * kernel_f(kernel, math.sqrt(r2 / (h * h)), a_d, h)   # V_j grad_i W = V_j f d
                dvx, dvy, dvz = vel[j, 0] - vel[i, 0], vel[j, 1] - vel[i, 1], vel[j, 2] - vel[i, 2]
                wx += f * (d[1] * dvz - d[2] * dvy)
                wy += f * (d[2] * dvx - d[0] * dvz)
                wz += f * (d[0] * dvy - d[1] * dvx)
        out[i, 0], out[i, 1], out[i, 2] = wx, wy, wz
