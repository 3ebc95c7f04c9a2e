"""First-order consistent SPH interpolation at a point from the fluid around it (Liu & Liu 2006).

At a point x_0, over the fluid particles j within the support 2h, with d_j = x_j - x_0, V_j = m_j / rho_j
and grad_0 W_0j = f_j d_j:
    [phi_0, grad phi_0] = A^-1 [sum_j V_j phi_j W_0j, sum_j V_j phi_j grad_0 W_0j],
    A = [[sum V_j W, sum V_j d_j^T W], [sum V_j grad W, sum V_j grad W d_j^T]].
It reproduces a field linear in space exactly, also where the support is cut by a wall or the free
surface, which a plain kernel sum does not. A is dimensionless, about the identity for a full support;
where its determinant is below DET_MIN (few fluid neighbours, e.g. a corner) the Shepard average
sum V phi W / sum V W is used instead. The density comes from the masses (phi_j V_j = m_j).

The mDBC walls use it at their ghost nodes (psph.physics.walls), the probes at their points
(`point_sampler`). Sums run over the merged canonical order of the neighbourhood (psph.assemble), so a
point evaluated on any rank gives the same bits.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit, prange

from psph.kernels import kernel_f, kernel_w
from psph.neighbours import MAX_ROWS, neighbour_rows
from psph.physics.fluid import P_AD, P_H, fluid_like

DET_MIN = 1e-3  # relative determinant below which the corrected interpolation is not trusted
# the columns a point_sampler writes per point, in this order, before the interpolated rows of its `fields`
COLOUR, DENSITY = 0, 1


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


def quadratic_terms(dim: int) -> int:
    """Coefficients of a quadratic in dim variables: value, gradient, the upper triangle of the Hessian."""
    return 1 + dim + dim * (dim + 1) // 2


@njit(inline="always", cache=True, error_model="numpy")
def quadratic_basis(d, inv_h, basis):
    """[1, d/h, (d_a d_c / h^2) for a <= c]: scaled by h so the fit's matrix is of order one."""
    dim = d.shape[0]
    basis[0] = 1.0
    for a in range(dim):
        basis[1 + a] = d[a] * inv_h
    m = 1 + dim
    for a in range(dim):
        for c in range(a, dim):
            basis[m] = d[a] * d[c] * inv_h * inv_h
            m += 1


@njit(inline="always", cache=True, error_model="numpy")
def add_to_fit(matq, basis, weight):
    """matq += weight basis basis^T, upper triangle (the fit's normal matrix)."""
    for p in range(basis.shape[0]):
        for q in range(p, basis.shape[0]):
            matq[p, q] += weight * basis[p] * basis[q]


@njit(inline="always", cache=True, error_model="numpy")
def fluid_moments(dim, n_fields, kern, quadratic, buffers, x0, X, fields, rho, mass, kind, origin, cell, ncell,
                  cell_start, h, a_d, mat, rhs, matq, rhsq):
    """Add the fluid particles within 2h of x0 to A (mat, (dim + 1)^2) and the right-hand sides rhs: column 0 the
    masses (for the density), column 1 + c the volume-weighted row fields[c] (of n_fields rows (k, n) of the
    merged arrays; X (dim, n)); with `buffers`, inlet and outlet buffer particles count as fluid. With
    `quadratic`, also the weighted least-squares quadratic fit (weights V_j W_0j) of the first rhsq.shape[1] rows
    of `fields` to matq (quadratic_terms(dim) square) and rhsq.

    dim, n_fields, kern (the kernel), quadratic and buffers are meant to be constants of the calling kernel (a
    closure's variables): inlined, this function's branches then fold and its loops unroll. (Returning a closure of them
    instead would keep numba from caching the kernels that call it.)"""
    n_q = matq.shape[0]
    support = 2.0 * h
    s2 = support * support
    rows = np.empty((MAX_ROWS, 2), np.int64)
    d = np.empty(dim)
    basis = np.empty(n_q)
    n_rows = neighbour_rows(x0, origin, cell, ncell, support, cell_start, rows)
    for k in range(n_rows):
        for j in range(rows[k, 0], rows[k, 1]):
            if not fluid_like(kind[j], buffers):
                continue
            r2 = 0.0
            for a in range(dim):
                d[a] = X[a, j] - x0[a]
                r2 += d[a] * d[a]
            if r2 >= s2:
                continue
            q = np.sqrt(r2) / h
            w = kernel_w(kern, q, a_d)
            f = -kernel_f(kern, q, a_d, h)  # grad_0 W(x_0 - x_j) = f * (x_j - x_0)
            vol = mass[j] / rho[j]
            if quadratic:
                quadratic_basis(d, 1.0 / h, basis)
                add_to_fit(matq, basis, vol * w)
                for p in range(n_q):
                    for c in range(rhsq.shape[1]):
                        rhsq[p, c] += vol * w * basis[p] * fields[c, j]
            mat[0, 0] += vol * w
            rhs[0, 0] += mass[j] * w
            for c in range(n_fields):
                rhs[0, c + 1] += vol * w * fields[c, j]
            for a in range(dim):
                mat[0, a + 1] += vol * d[a] * w
                mat[a + 1, 0] += vol * f * d[a]
                rhs[a + 1, 0] += mass[j] * f * d[a]
                for c in range(n_fields):
                    rhs[a + 1, c + 1] += vol * f * d[a] * fields[c, j]
                for c in range(dim):
                    mat[a + 1, c + 1] += vol * f * d[a] * d[c]


@njit(inline="always", cache=True, error_model="numpy")
def solve_first_order(mat, rhs):
    """Solve A [phi, grad phi] = rhs in place; False (rhs then unusable) where A's determinant is below
    DET_MIN: the fluid around the point does not pin down a gradient, and the Shepard average is to be used."""
    ok = solve_small(mat, rhs)
    if ok:
        det = 1.0
        for a in range(mat.shape[0]):
            det *= mat[a, a]
        ok = abs(det) > DET_MIN
    return ok


@functools.lru_cache(maxsize=None)
def point_sampler(dim: int, n_fields: int, kern: int):
    """sample(points, X, fields, rho, mass, kind, origin, cell, ncell, cell_start, prm, out), for kernel `kern`:
    at each point (rows of points, (m, dim)) out[i] = [colour, density, the n_fields rows of `fields`], the
    colour sum_j V_j W (the Shepard sum: about 1 inside the fluid, 1/2 on a flat free surface or wall face)
    and the rest interpolated to first order (the module docstring), all over fluid particles only; NaN but
    the colour (0) where no fluid is in reach."""
    @njit(parallel=True, cache=True, error_model="numpy")
    def sample(points, X, fields, rho, mass, kind, origin, cell, ncell, cell_start, prm, out):
        h = prm[P_H]
        a_d = prm[P_AD]
        for i in prange(points.shape[0]):
            x0 = np.empty(dim)
            for a in range(dim):
                x0[a] = points[i, a]
            mat = np.zeros((dim + 1, dim + 1))
            rhs = np.zeros((dim + 1, n_fields + 1))
            no_fit = np.zeros((1, 1))
            fluid_moments(dim, n_fields, kern, False, False, x0, X, fields, rho, mass, kind, origin, cell, ncell,
                          cell_start, h, a_d, mat, rhs, no_fit, no_fit)
            shepard = mat[0, 0]
            out[i, COLOUR] = shepard
            if shepard <= 0.0:
                for c in range(n_fields + 1):
                    out[i, DENSITY + c] = np.nan
                continue
            for c in range(n_fields + 1):
                out[i, DENSITY + c] = rhs[0, c] / shepard
            if solve_first_order(mat, rhs):
                for c in range(n_fields + 1):
                    out[i, DENSITY + c] = rhs[0, c]

    return sample
