"""The state of inlet and outlet buffer particles, extrapolated from the fluid (Tafuni et al. 2018, as the
DualSPHysics inlet/outlet zones).

A buffer particle b at x_b has a ghost node x_g, its mirror across the zone's plane (the side of the buffer box
facing the fluid): x_g = x_b but x_g[axis] = 2 plane - x_b[axis], inside the fluid. There the fluid's density and
velocity come from the first-order consistent interpolation of psph.physics.interpolation, over fluid
particles only (buffers excluded: a buffer must not feed on itself), and the buffer particle takes them as they
are, rho_b = rho_g and v_b = v_g: no gradient along the flow, so the outflow neither speeds up nor slows down in
the buffer. (Continuing the density with its gradient, rho_g + grad rho_g . (x_b - x_g), over the up to 4h
between them doubled channel-2d's profile error at H/20.) Where the interpolation's matrix is near singular
the Shepard averages are used; with no fluid in reach the particle keeps its state. A fixed density is rho0;
an imposed velocity is set by psph.zones.runtime from the zone's profile.
"""

from __future__ import annotations

import functools

from numba import njit, prange

from psph.physics.fluid import P_AD, P_H, P_RHO0, is_buffer
from psph.physics.interpolation import fluid_moments, small_array, solve_first_order

# the zone table's columns (one row per zone): axis, plane, density extrapolated (1) or fixed, velocity
# extrapolated (1) or imposed, then the buffer box lo (3) and hi (3)
Z_AXIS, Z_PLANE, Z_RHO, Z_VEL, Z_LO, Z_HI = 0, 1, 2, 3, 4, 7
N_Z = 10
SLACK = 1e-9  # m: a particle this near its box still belongs to it


@njit(inline="always", cache=True)
def _zone_of(x, zones, dim):
    """The row of the zone whose box holds x (-1 if none)."""
    for z in range(zones.shape[0]):
        inside = True
        for a in range(dim):
            if x[a] < zones[z, Z_LO + a] - SLACK or x[a] > zones[z, Z_HI + a] + SLACK:
                inside = False
        if inside:
            return z
    return -1


@functools.lru_cache(maxsize=None)
def buffer_kernel(dim: int, kern: int):
    @njit(parallel=True, cache=True, error_model="numpy")
    def buffer_state(X, V, rho, mass, kind, active, zones, origin, cell, ncell, cell_start, prm, rho_out, vel_out):
        """rho_out, vel_out ((dim, n) rows): the active buffer particles' extrapolated state; untouched elsewhere."""
        n = X.shape[1]
        h = prm[P_H]
        a_d = prm[P_AD]
        for b in prange(n):
            if not active[b] or not is_buffer(kind[b]):
                continue
            xb = small_array((dim,))
            for a in range(dim):
                xb[a] = X[a, b]
            z = _zone_of(xb, zones, dim)
            if z < 0:
                continue
            axis = int(zones[z, Z_AXIS])
            xg = small_array((dim,))
            xg[:] = xb
            xg[axis] = 2.0 * zones[z, Z_PLANE] - xb[axis]
            velocity = zones[z, Z_VEL] > 0.5  # extrapolated; else imposed, and the density alone is needed
            mat = small_array((dim + 1, dim + 1))
            rhs = small_array((dim + 1, dim + 1 if velocity else 1))  # column 0: mass (density), 1..dim: velocity
            no_fit = small_array((1, 1))
            if velocity:
                fluid_moments(dim, dim, kern, False, False, False, rho, 0.0, xg, X, V, rho, mass, kind, origin, cell,
                              ncell, cell_start, h, a_d, mat, rhs, no_fit, no_fit)
            else:
                fluid_moments(dim, 0, kern, False, False, False, rho, 0.0, xg, X, V, rho, mass, kind, origin, cell,
                              ncell, cell_start, h, a_d, mat, rhs, no_fit, no_fit)
            shepard = mat[0, 0]
            if shepard <= 0.0:
                continue
            rho_b = rhs[0, 0] / shepard
            v_g = small_array((dim,))
            for a in range(rhs.shape[1] - 1):
                v_g[a] = rhs[0, a + 1] / shepard
            if solve_first_order(mat, rhs):  # (each column solved alone: the density's the same without the velocity)
                rho_b = rhs[0, 0]
                for a in range(rhs.shape[1] - 1):
                    v_g[a] = rhs[0, a + 1]
            rho_out[b] = rho_b if zones[z, Z_RHO] > 0.5 else prm[P_RHO0]
            if velocity:
                for a in range(dim):
                    vel_out[a, b] = v_g[a]

    return buffer_state
