"""Modified dynamic boundary conditions (mDBC, English et al. 2022, as in DualSPHysics).

Each wall particle b has a ghost node x_g = x_b + offset_b, its mirror image across the wall
surface, inside the fluid. The fluid density there and its gradient come from a first-order
consistent SPH interpolation (Liu & Liu 2006):
    [rho_g, grad rho_g] = A^-1 [sum_j m_j W_gj, sum_j m_j grad W_gj],
    A = [[sum V_j W, sum V_j (x_j - x_g)^T W], [sum V_j grad W, sum V_j grad W (x_j - x_g)^T]],
and the wall particle takes rho_b = rho_g + grad rho_g . (x_b - x_g). Where A is near singular
(few fluid neighbours) a Shepard average is used; with no fluid in reach rho_b = rho0.
For a no-slip wall the viscous terms see v_b = 2 v_wall - v_g, v_g interpolated the same way.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit, prange

from psph.kernels import kernel_f, kernel_w
from psph.neighbours import MAX_ROWS, neighbour_rows
from psph.physics.fluid import BOUNDARY, FLUID, P_AD, P_H, P_RHO0

DET_MIN = 1e-3  # relative determinant below which the corrected interpolation is not trusted


@njit(cache=True, error_model="numpy")
def solve_small(a, b):
    """Gaussian elimination with partial pivoting, a (n, n) and right-hand sides b (n, k), both overwritten
    (a by its triangular factor, b by the solutions); returns False if a is singular."""
    n = b.shape[0]
    nrhs = b.shape[1]
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if abs(a[piv, col]) < 1e-300:
            return False
        if piv != col:
            for k in range(n):
                a[col, k], a[piv, k] = a[piv, k], a[col, k]
            for k in range(nrhs):
                b[col, k], b[piv, k] = b[piv, k], b[col, k]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            for k in range(col, n):
                a[r, k] -= f * a[col, k]
            for k in range(nrhs):
                b[r, k] -= f * b[col, k]
    for r in range(n - 1, -1, -1):
        for c in range(nrhs):
            s = b[r, c]
            for k in range(r + 1, n):
                s -= a[r, k] * b[k, c]
            b[r, c] = s / a[r, r]
    return True


@functools.lru_cache(maxsize=None)
def mdbc_kernel(dim: int, kern: int, no_slip: bool):

    @njit(parallel=True, cache=True, error_model="numpy")
    def wall_state(X, V, rho, mass, kind, active, offset, origin, cell, ncell, cell_start, prm,
                   rho_out, velv_out):
        """Positions X, velocities V and the output velv_out as (dim, n) rows, as the pair kernel reads them."""
        n = X.shape[1]
        h = prm[P_H]
        a_d = prm[P_AD]
        rho0 = prm[P_RHO0]
        support = 2.0 * h
        s2 = support * support
        for b in prange(n):
            if kind[b] != BOUNDARY or not active[b]:
                continue
            rows = np.empty((MAX_ROWS, 2), np.int64)
            xg = np.empty(dim)
            for a in range(dim):
                xg[a] = X[a, b] + offset[b, a]
            n_rows = neighbour_rows(xg, origin, cell, ncell, support, cell_start, rows)
            mat = np.zeros((dim + 1, dim + 1))
            # column 0: mass (for rho_g, grad rho_g); columns 1..dim: momentum per volume (for v_g)
            rhs = np.zeros((dim + 1, dim + 1))
            d = np.empty(dim)
            for k in range(n_rows):
                for j in range(rows[k, 0], rows[k, 1]):
                    if kind[j] != FLUID:
                        continue
                    r2 = 0.0
                    for a in range(dim):
                        d[a] = X[a, j] - xg[a]
                        r2 += d[a] * d[a]
                    if r2 >= s2:
                        continue
                    q = np.sqrt(r2) / h
                    w = kernel_w(kern, q, a_d)
                    f = -kernel_f(kern, q, a_d, h)  # grad_g W(x_g - x_j) = f * (x_j - x_g)
                    vol = mass[j] / rho[j]
                    mat[0, 0] += vol * w
                    rhs[0, 0] += mass[j] * w
                    for c in range(dim):
                        rhs[0, c + 1] += vol * w * V[c, j]
                    for a in range(dim):
                        mat[0, a + 1] += vol * d[a] * w
                        mat[a + 1, 0] += vol * f * d[a]
                        rhs[a + 1, 0] += mass[j] * f * d[a]
                        for c in range(dim):
                            rhs[a + 1, c + 1] += vol * f * d[a] * V[c, j]
                        for c in range(dim):
                            mat[a + 1, c + 1] += vol * f * d[a] * d[c]
            shepard = mat[0, 0]
            if shepard <= 0.0:
                rho_out[b] = rho0
                for a in range(dim):
                    velv_out[a, b] = V[a, b]
                continue
            rho_s = rhs[0, 0] / shepard
            v_s = np.empty(dim)
            for a in range(dim):
                v_s[a] = rhs[0, a + 1] / shepard
            # A is dimensionless (about the identity for a full support): its determinant says how
            # well the fluid around the ghost node pins down a gradient
            det_ok = solve_small(mat, rhs)
            if det_ok:
                det = 1.0
                for a in range(dim + 1):
                    det *= mat[a, a]
                det_ok = abs(det) > DET_MIN
            rb = rho_s
            if det_ok:
                rb = rhs[0, 0]
                for a in range(dim):
                    rb -= rhs[a + 1, 0] * offset[b, a]  # x_b - x_g = -offset
                    v_s[a] = rhs[0, a + 1]
            rho_out[b] = rb
            for a in range(dim):
                velv_out[a, b] = 2.0 * V[a, b] - v_s[a] if no_slip else V[a, b]

    return wall_state
