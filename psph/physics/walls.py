"""Modified dynamic boundary conditions (mDBC, English et al. 2022, as in DualSPHysics).

Each wall particle b has a ghost node x_g = x_b + offset_b, its mirror image across the wall
surface, inside the fluid. The fluid density there and its gradient come from a first-order
consistent SPH interpolation (Liu & Liu 2006):
    [rho_g, grad rho_g] = A^-1 [sum_j m_j W_gj, sum_j m_j grad W_gj],
    A = [[sum V_j W, sum V_j (x_j - x_g)^T W], [sum V_j grad W, sum V_j grad W (x_j - x_g)^T]],
and the wall particle takes rho_b = rho_g + grad rho_g . (x_b - x_g). Where A is near singular
(few fluid neighbours) a Shepard average is used; with no fluid in reach rho_b = rho0.
For a no-slip wall the viscous terms see v_b = 2 v_wall - v_g, v_g interpolated the same way ("mirror",
as DualSPHysics); v_wall is the wall surface's velocity: its particles' motion plus the sliding velocity of a
surface that slides in place (a lid). That is exact for a velocity linear across the wall; for a curved profile both the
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

from psph.kernels import kernel_w
from psph.kinds import Kind
from psph.physics.fluid import P_AD, P_H, P_RHO0, P_RHO_P0
from psph.physics.interpolation import (add_to_fit, fit_array, fluid_moments, quadratic_basis, quadratic_terms,
                                        small_array, solve_first_order, solve_small)

# the quadratic fit's determinant below which the mirror is used, relative to a full support's (DET_MIN, in
# psph.physics.interpolation, is the linear interpolation's); a flat wall's first layer of ghost nodes has
# 0.011-0.025 (2D and 3D, both kernels, h = 1.7-2.5 dp), a ghost node in a corner of the fluid 6e-4 (2D: a
# quadrant, so a corner is near the bound) and 1.5e-6 (3D: an octant)
QUAD_DET_REL = 1e-3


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
                quadratic_basis(d, 1.0, basis)
                add_to_fit(matq, basis, kernel_w(kern, np.sqrt(r2), a_d))
    return _solve_fit(matq, np.zeros((n_q, 1)))


@njit(cache=True, error_model="numpy")
def _quadratic_wall_velocity(matq, rhsq, offset, b, VW, h, det_min, velv_out):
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
        velv_out[c, b] = 4.0 * VW[c, b] - 3.0 * rhsq[0, c] + dn / h
    return True


@njit(inline="always", cache=True, error_model="numpy")
def _no_deeper_suction(rho_b, rho_g, rho_p0):
    """The wall density rho_b extrapolated from the ghost node's rho_g, limited where it would pull: below the
    density of zero pressure rho_p0 it may not fall below the ghost node's (nor below rho_p0 if rho_g is above
    it). In a suction region (the upstream corner of a lid-driven cavity) the extrapolation over a deep
    layer's distance made the walls pull harder than any fluid, and fluid particles were drawn in between
    the wall particles."""
    if rho_b >= rho_p0 or rho_b >= rho_g:
        return rho_b
    return min(rho_g, rho_p0)


@functools.lru_cache(maxsize=None)
def mdbc_kernel(dim: int, kern: int, no_slip: bool, quadratic: bool = False, buffers: bool = False,
                films: bool = False):
    """The wall-state kernel; `quadratic`: the quadratic no-slip rule (module docstring), else the mirror;
    `buffers`: inlet and outlet buffer particles are fluid to the ghost nodes (a wall beside a zone); `films`: a
    thin film's wall particle, labelled with the side it serves (psph.coupling.films), sees that side's fluid
    only."""
    quadratic = quadratic and no_slip
    n_q = quadratic_terms(dim) if quadratic else 1
    det_q_min = QUAD_DET_REL * _full_support_determinant(dim, n_q, kern, 24) if quadratic else 0.0

    @njit(parallel=True, cache=True, error_model="numpy")
    def wall_state(X, V, VW, rho, mass, kind, side, active, offset, origin, cell, ncell, cell_start, prm,
                   rho_out, velv_out):
        """Positions X, velocities V, the walls' surface velocities VW (V itself where no surface slides) and
        the output velv_out as (dim, n) rows, as the pair kernel reads them; side: the film side labels (with
        `films`)."""
        n = X.shape[1]
        h = prm[P_H]
        a_d = prm[P_AD]
        rho0 = prm[P_RHO0]
        for b in prange(n):
            if kind[b] != Kind.WALL or not active[b]:
                continue
            xg = small_array((dim,))
            for a in range(dim):
                xg[a] = X[a, b] + offset[b, a]
            mat = small_array((dim + 1, dim + 1))
            # column 0: mass (for rho_g, grad rho_g); columns 1..dim: momentum per volume (for v_g)
            rhs = small_array((dim + 1, dim + 1))
            matq = fit_array((n_q, n_q))  # the quadratic fit (unused by the mirror)
            rhsq = fit_array((n_q, dim))
            side_b = side[b] if films else 0.0
            fluid_moments(dim, dim, kern, quadratic, buffers, films, side, side_b, xg, X, V, rho, mass, kind, origin,
                          cell, ncell, cell_start, h, a_d, mat, rhs, matq, rhsq)   # the fields: the velocities
            shepard = mat[0, 0]
            if shepard <= 0.0:
                rho_out[b] = rho0
                for a in range(dim):
                    velv_out[a, b] = VW[a, b]
                continue
            rho_s = rhs[0, 0] / shepard
            v_s = small_array((dim,))
            for a in range(dim):
                v_s[a] = rhs[0, a + 1] / shepard
            # A is dimensionless (about the identity for a full support): its determinant says how
            # well the fluid around the ghost node pins down a gradient
            det_ok = solve_first_order(mat, rhs)
            rb = rho_s
            if det_ok:
                rb = rhs[0, 0]
                for a in range(dim):
                    rb -= rhs[a + 1, 0] * offset[b, a]  # x_b - x_g = -offset
                    v_s[a] = rhs[0, a + 1]
            rho_out[b] = _no_deeper_suction(rb, rhs[0, 0] if det_ok else rho_s, prm[P_RHO_P0])
            if quadratic and _quadratic_wall_velocity(matq, rhsq, offset, b, VW, h, det_q_min, velv_out):
                continue
            for a in range(dim):
                velv_out[a, b] = 2.0 * VW[a, b] - v_s[a] if no_slip else VW[a, b]

    return wall_state
