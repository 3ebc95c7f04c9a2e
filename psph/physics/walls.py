"""Modified dynamic boundary conditions (mDBC, English et al. 2022, as in DualSPHysics).

Each wall particle b has a ghost node x_g = x_b + offset_b, its mirror image across the wall
surface, inside the fluid. The fluid density there and its gradient come from a first-order
consistent SPH interpolation (Liu & Liu 2006):
    [rho_g, grad rho_g] = A^-1 [sum_j m_j W_gj, sum_j m_j grad W_gj],
    A = [[sum V_j W, sum V_j (x_j - x_g)^T W], [sum V_j grad W, sum V_j grad W (x_j - x_g)^T]],
and the wall particle takes rho_b = rho_g + grad rho_g . (x_b - x_g). Where A is near singular
(few fluid neighbours) a Shepard average is used; with no fluid in reach rho_b = rho0.
For a no-slip wall the viscous terms see v_b = 2 v_wall - v_g, v_g interpolated the same way ("mirror",
as DualSPHysics). That is exact for a velocity linear across the wall; for a curved profile both the
mirror and the linear interpolation's one-sided error show: Poiseuille's profile runs uniformly fast
(the README gives the measured errors). The "quadratic" rule fits v = c + G (x - x_g) + quadratic terms at the ghost
node (weighted least squares, weights V_j W_gj) and takes, per component along the wall normal n, the
quadratic through the wall velocity on the wall surface (halfway between b and g, at distance d from
each) and the fit's value and normal derivative at g, continued to b:
    v_b = 4 v_wall - 3 v_g + 2 d (n . grad) v_g,
exact for any quadratic profile (as Poiseuille's) and equal to the mirror for a linear
one. A slip it cannot resolve (uniform v over a wall at rest) it answers with -3 v, the mirror with -v.
Where the fit is poorly conditioned (its determinant below QUAD_DET_REL of a full support's), the
mirror is used.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit, prange

from psph.kernels import kernel_f, kernel_w
from psph.neighbours import MAX_ROWS, neighbour_rows
from psph.physics.fluid import BOUNDARY, FLUID, P_AD, P_H, P_RHO0

DET_MIN = 1e-3  # relative determinant below which the corrected interpolation is not trusted
# relative to a full support's; a flat wall's first layer of ghost nodes has 0.011-0.025 (2D and 3D, both
# kernels, h = 1.7-2.5 dp), a ghost node in a corner of the fluid 6e-4 (2D: a quadrant, so a corner is near
# the bound) and 1.5e-6 (3D: an octant)
QUAD_DET_REL = 1e-3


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
def _quadratic_basis(d, inv_h, basis):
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
def _add_to_fit(matq, basis, weight):
    """matq += weight basis basis^T, upper triangle (the fit's normal matrix)."""
    for p in range(basis.shape[0]):
        for q in range(p, basis.shape[0]):
            matq[p, q] += weight * basis[p] * basis[q]


@njit(cache=True, error_model="numpy")
def _solve_fit(matq, rhsq):
    """Solves the fit in place (matq: normal matrix, upper triangle; rhsq: right-hand sides, overwritten by
    the coefficients). Returns the product of the pivots, each relative to matq[0, 0] (the Shepard sum):
    the fit's conditioning, 0 if singular."""
    n_q = matq.shape[0]
    for p in range(n_q):
        for q in range(p):
            matq[p, q] = matq[q, p]
    scale = matq[0, 0]
    if not scale > 0.0 or not solve_small(matq, rhsq):
        return 0.0
    det = 1.0
    for p in range(n_q):
        det *= matq[p, p] / scale
    return abs(det)


@njit(cache=True, error_model="numpy")
def _full_support_determinant(dim, n_q, kern, n_side):
    """The quadratic fit's (n_q terms) relative determinant over a full support, by a lattice quadrature
    (spacing 2h / n_side, h = 1): the scale QUAD_DET_REL refers to."""
    matq = np.zeros((n_q, n_q))
    basis = np.empty(n_q)
    d = np.zeros(dim)
    a_d = 1.0  # the scale cancels in the relative determinant
    step = 2.0 / n_side
    n_z = 2 * n_side + 1 if dim == 3 else 1
    for i in range(2 * n_side + 1):
        for j in range(2 * n_side + 1):
            for k in range(n_z):
                d[0] = (i - n_side) * step
                d[1] = (j - n_side) * step
                r2 = d[0] * d[0] + d[1] * d[1]
                if dim == 3:
                    d[2] = (k - n_side) * step
                    r2 += d[2] * d[2]
                if r2 >= 4.0:
                    continue
                _quadratic_basis(d, 1.0, basis)
                _add_to_fit(matq, basis, kernel_w(kern, np.sqrt(r2), a_d))
    return _solve_fit(matq, np.zeros((n_q, 1)))


@njit(cache=True, error_model="numpy")
def _quadratic_wall_velocity(matq, rhsq, offset, b, V, h, det_min, velv_out):
    """v_b = 4 v_wall - 3 v_g + 2 d (n . grad) v_g from the quadratic fit (matq, rhsq); False (nothing
    written) where the fit is poorly conditioned."""
    dim = offset.shape[1]
    if not _solve_fit(matq, rhsq) > det_min:
        return False
    for c in range(dim):
        # 2 d n = offset (wall particle to ghost node); the fit's gradient terms are scaled by h
        dn = 0.0
        for a in range(dim):
            dn += offset[b, a] * rhsq[1 + a, c]
        velv_out[c, b] = 4.0 * V[c, b] - 3.0 * rhsq[0, c] + dn / h
    return True


@functools.lru_cache(maxsize=None)
def mdbc_kernel(dim: int, kern: int, no_slip: bool, quadratic: bool = False):
    """The wall-state kernel; `quadratic`: the quadratic no-slip rule (module docstring), else the mirror."""
    quadratic = quadratic and no_slip
    n_q = quadratic_terms(dim) if quadratic else 1
    det_q_min = QUAD_DET_REL * _full_support_determinant(dim, n_q, kern, 24) if quadratic else 0.0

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
            matq = np.zeros((n_q, n_q))  # the quadratic fit (unused by the mirror)
            rhsq = np.zeros((n_q, dim))
            basis = np.empty(n_q)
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
                    if quadratic:
                        _quadratic_basis(d, 1.0 / h, basis)
                        _add_to_fit(matq, basis, vol * w)
                        for p in range(n_q):
                            for c in range(dim):
                                rhsq[p, c] += vol * w * basis[p] * V[c, j]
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
            if quadratic and _quadratic_wall_velocity(matq, rhsq, offset, b, V, h, det_q_min, velv_out):
                continue
            for a in range(dim):
                velv_out[a, b] = 2.0 * V[a, b] - v_s[a] if no_slip else V[a, b]

    return wall_state
