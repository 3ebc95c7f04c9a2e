"""Assembly of element matrices into one sparse matrix over the free degrees of freedom, and a banded LU.

The sparsity pattern is fixed by the mesh, so the scatter map from element entries to CSR slots is built
once; each Newton iteration then only sums values into the slots.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.sparse as sp


class FreeDofAssembler:
    def __init__(self, element_dofs: np.ndarray, free: np.ndarray):
        """element_dofs (nel, k): global dof numbers of each element; free (ndof,) bool mask."""
        self.free_index = np.full(len(free), -1, dtype=np.int64)
        self.free_index[free] = np.arange(int(free.sum()))
        self.n = int(free.sum())
        k = element_dofs.shape[1]
        rows = np.repeat(self.free_index[element_dofs], k, axis=1).ravel()
        cols = np.tile(self.free_index[element_dofs], (1, k)).ravel()
        self.keep = (rows >= 0) & (cols >= 0)
        keys = rows[self.keep] * self.n + cols[self.keep]
        unique, self.slot = np.unique(keys, return_inverse=True)
        self.indices = (unique % self.n).astype(np.int32)
        self.indptr = np.searchsorted(unique // self.n, np.arange(self.n + 1)).astype(np.int32)

    def matrix(self, element_matrices: np.ndarray) -> sp.csr_matrix:
        """The free-free block of the sum of element matrices (nel, k, k)."""
        data = np.bincount(self.slot, weights=element_matrices.reshape(-1)[self.keep], minlength=len(self.indices))
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))


class BandedLU:
    """LU factors, without pivoting, of a sparse matrix whose entries lie within b of the diagonal, kept as a
    dense band (row i holds columns i - b .. i + b): for a chain of beam elements numbered node by node (b = 5)
    the solve is a few thousand flops, and band_solve can be called from other numba kernels (SuperLU's through
    scipy took 3-4 times as long for a 76-element beam). Meant for matrices with a dominant diagonal (the Newmark
    Jacobian: M / (beta dt^2) + K); `ok` is False if a pivot vanished, and the caller then factorises with
    pivoting."""

    def __init__(self, a: sp.spmatrix):
        a = sp.csr_matrix(a)
        self.b = half_bandwidth(a)
        self.band = _band_of(a.indptr, a.indices, a.data, self.b)
        self.ok = _band_factorise(self.band, self.b)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x = np.array(rhs, dtype=float)
        band_solve(self.band, self.b, x)
        return x


def half_bandwidth(a: sp.csr_matrix) -> int:
    """The largest |i - j| of a stored entry (i, j)."""
    rows = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr))
    return int(np.max(np.abs(rows - a.indices), initial=0))


@numba.njit(cache=True)
def _band_of(indptr, indices, data, b):
    n = indptr.shape[0] - 1
    band = np.zeros((n, 2 * b + 1))
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            band[i, indices[p] - i + b] += data[p]
    return band


@numba.njit(cache=True)
def _band_factorise(band, b):
    """In place: L (unit diagonal) below the diagonal, U on and above it; False if a pivot is zero or not finite."""
    n = band.shape[0]
    for k in range(n):
        pivot = band[k, b]
        if pivot == 0.0 or not math.isfinite(pivot):
            return False
        for i in range(k + 1, min(n, k + b + 1)):
            l = band[i, k - i + b] / pivot
            band[i, k - i + b] = l
            for j in range(k + 1, min(n, k + b + 1)):
                band[i, j - i + b] -= l * band[k, j - k + b]
    return True


@numba.njit(cache=True)
def band_solve(band, b, x):
    """x <- (LU)^-1 x: forward with L, backward with U."""
    n = band.shape[0]
    for i in range(n):
        acc = x[i]   # in a local: x[i] in the loop would be stored and loaded at each term
        for j in range(max(0, i - b), i):
            acc -= band[i, j - i + b] * x[j]
        x[i] = acc
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, min(n, i + b + 1)):
            acc -= band[i, j - i + b] * x[j]
        x[i] = acc / band[i, b]
