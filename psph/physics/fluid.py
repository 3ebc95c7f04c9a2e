"""The fluid right-hand side: continuity with delta-SPH, momentum with pressure, viscosity and SPS.

`rates_kernel(switches)` returns a jitted gather-form kernel specialised for one scene: the
switches are captured as compile-time constants, so a term a scene switches off is not compiled
at all. Numbers (h, c0, nu, ...) travel in a float array, so one compiled kernel serves every
resolution of a case.

For particle i, with x_ij = x_i - x_j, v_ij = v_i - v_j, grad_i W_ij = F_ij x_ij:
  continuity  drho_i = sum_j m_j v_ij . grad W + delta h c0 sum_j V_j psi_ij . grad W
              psi_ij = 2 (rho_j - rho_i - rho^H_ji) x_ji / (r^2 + eta^2)   (Molteni & Colagrossi 2009;
              rho^H = 0 there, the hydrostatic part in Fourtakas et al. 2019), fluid pairs only
  momentum    dv_i = -sum_j m_j (p_i + p_j)/(rho_i rho_j) grad W + g
              + sum_j m_j 4 nu (x_ij . grad W) / ((rho_i + rho_j)(r^2 + eta^2)) v_ij     (Lo & Shao 2002)
              - sum_j m_j Pi_ij grad W, Pi_ij = -alpha cbar mu_ij / rhobar if v_ij . x_ij < 0 (Monaghan 1992)
              + sum_j m_j (tau_i / rho_i^2 + tau_j / rho_j^2) . grad W     (SPS, Dalrymple & Rogers 2006)
Boundary particles (DBC) get only the continuity term from fluid neighbours.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from llvmlite import ir as llir
from numba import carray, njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from psph.kernels import kernel_f
from psph.neighbours import MAX_ROWS, neighbour_rows

# switches
VISC_NONE, VISC_ARTIFICIAL, VISC_LAMINAR = 0, 1, 2
DIFF_NONE, DIFF_MOLTENI, DIFF_FOURTAKAS = 0, 1, 2
FLUID, BOUNDARY = 0, 1

# layout of the parameter array
(P_H, P_AD, P_C0, P_RHO0, P_GAMMA, P_NU, P_ALPHA, P_DELTA, P_ETA2, P_GX, P_GY, P_GZ,
 P_SMAG, P_BLIN, P_B) = range(15)
N_PARAMS = 15

CHUNK = 64  # particles per parallel work item (one row buffer each)
# Candidates go through the kernel N_LANES at a time: a vectorised loop computes each lane's contributions,
# then a serial loop adds them in candidate order. Out-of-support lanes add an exact 0.0, so the sums are
# the same whatever extra out-of-support candidates a rank's halo holds. The kernel is compiled without
# fastmath: no reassociation of the serial sums, and no contraction or reciprocal rewrites that could
# round a candidate differently in the vector body and a scalar remainder.
N_LANES = 8  # float64: one AVX-512 register, two AVX2 ones
LANES = np.uint64(N_LANES)  # unsigned: array indices without negative-index wrap-around
U = np.uint64
# rows of the per-lane buffer
(Q_AX, Q_AY, Q_AZ, Q_DR, Q_MU, Q_GXX, Q_GXY, Q_GXZ, Q_GYX, Q_GYY, Q_GYZ, Q_GZX, Q_GZY, Q_GZZ,
 Q_CGX, Q_CGY, Q_CGZ, Q_DV) = range(18)
N_Q = 18


@dataclass(frozen=True)
class Switches:
    """What a scene computes; each combination compiles to its own kernel."""
    dim: int
    kernel: int
    viscosity: int
    sps: bool
    diffusion: int
    shifting: bool
    dbc_walls: bool = True  # wall densities from continuity (DBC); False under mDBC, which sets them itself

    @property
    def n_tau(self) -> int:
        return 3 if self.dim == 2 else 6


@njit(inline="always", cache=True, error_model="numpy")
def pair_offset(X, j, x0, y0, z0, three):
    """x_i - x_j and its squared length, with X a (dim, n) array of positions."""
    dx = x0 - X[0, j]
    dy = y0 - X[1, j]
    dz = z0 - X[2, j] if three else 0.0
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@intrinsic
def _stack_doubles(typingctx):
    """N_Q * N_LANES float64 on the stack: unlike a heap array, the optimiser knows it aliases no input,
    needs no run-time overlap checks in the lane loop, and keeps it in vector registers."""
    def codegen(context, builder, sig, args):
        buf = cgutils.alloca_once(builder, llir.ArrayType(llir.DoubleType(), N_Q * N_LANES))
        return builder.bitcast(buf, llir.DoubleType().as_pointer())
    return types.CPointer(types.float64)(), codegen


@njit(inline="always", cache=True, error_model="numpy")
def lane_buffer():
    return carray(_stack_doubles(), (N_Q, N_LANES))


@njit(inline="always", cache=True, error_model="numpy")
def lane_start(b0, n):
    """First index of the N_LANES candidates that hold b0: b0 itself, or n - N_LANES near the end of the
    arrays (the lanes before b0 are masked), so every lane reads a particle and the loads stay contiguous."""
    return b0 if b0 + LANES <= n else n - LANES


def _pad_to_lanes(kernel):
    """Calls `kernel`, first padding a set of fewer than N_LANES particles with inactive copies (no row
    reaches them), so every lane reads inside the arrays."""
    def rates(X, V, VV, rho, mass, p, c, kind, active, dest, tau, *rest):
        n = X.shape[1]
        if 0 < n < N_LANES:
            def pad(a, axis=0):
                width = [(0, 0)] * a.ndim
                width[axis] = (0, N_LANES - n)
                return np.pad(a, width, mode="edge")
            X, V, VV = pad(X, 1), pad(V, 1), pad(VV, 1)
            rho, mass, p, c, kind, dest = map(pad, (rho, mass, p, c, kind, dest))
            active = np.concatenate([active, np.zeros(N_LANES - n, np.bool_)])
            if tau.shape[0] == n:
                tau = pad(tau)
        kernel(X, V, VV, rho, mass, p, c, kind, active, dest, tau, *rest)
    rates.kernel = kernel
    return rates


@functools.lru_cache(maxsize=None)
def rates_kernel(sw: Switches):
    dim, kern, visc, sps, diff, shift = sw.dim, sw.kernel, sw.viscosity, sw.sps, sw.diffusion, sw.shifting
    dbc = sw.dbc_walls
    three = dim == 3

    @njit(parallel=True, cache=True, error_model="numpy")
    def rates(X, V, VV, rho, mass, p, c, kind, active, dest, tau, origin, cell, ncell, cell_start, prm,
              acc, drho, signal, tau_new, gradc, divr):
        """X, V, VV: positions, velocities, viscous velocities as (dim, n) arrays (structure of arrays);
        tau the SPS stress over rho^2 as (n_tau, n), so that lanes load neighbours' components contiguously.
        Results for sorted particle i go to row dest[i] of the outputs (the owned particles' order);
        signal = c_i + max_j |mu_ij|, the speed that limits the time step."""
        n = X.shape[1]
        n_u = U(n)
        h = prm[P_H]
        inv_h = 1.0 / h
        a_d = prm[P_AD]
        support = 2.0 * h
        s2 = support * support
        eta2 = prm[P_ETA2]
        nu4 = 4.0 * prm[P_NU]
        alpha = prm[P_ALPHA]
        dhc = prm[P_DELTA] * h * prm[P_C0]
        rho0 = prm[P_RHO0]
        inv_gamma = 1.0 / prm[P_GAMMA]
        b_inv = 1.0 / prm[P_B]
        hyd2 = 0.5 * (inv_gamma - 1.0)
        gx, gy, gz = prm[P_GX], prm[P_GY], prm[P_GZ]
        n_chunks = (n + CHUNK - 1) // CHUNK
        for chunk in prange(n_chunks):
            rows = np.empty((MAX_ROWS, 2), np.int64)
            xi = np.empty(dim)
            lane = lane_buffer()
            for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
                if not active[i] or (not dbc and kind[i] != FLUID):
                    continue
                o = dest[i]
                for a in range(dim):
                    xi[a] = X[a, i]
                n_rows = neighbour_rows(xi, origin, cell, ncell, support, cell_start, rows)
                x0, y0 = xi[0], xi[1]
                z0 = xi[2] if three else 0.0
                u0, v0 = V[0, i], V[1, i]
                w0 = V[2, i] if three else 0.0
                rho_i = rho[i]
                if kind[i] != FLUID:
                    # DBC wall particle: its density follows the fluid that compresses it
                    dr = 0.0
                    for k in range(n_rows):
                        lo, hi = U(rows[k, 0]), U(rows[k, 1])
                        for b0 in range(lo, hi, LANES):
                            j0 = lane_start(b0, n_u)
                            n_keep = 0
                            for l in range(LANES):
                                j = j0 + l
                                dx, dy, dz, r2 = pair_offset(X, j, x0, y0, z0, three)
                                keep = (j >= b0) & (j < hi) & (r2 < s2) & (kind[j] == FLUID)
                                n_keep += 1 if keep else 0
                                f = kernel_f(kern, np.sqrt(r2) * inv_h, a_d, h)
                                dvx = u0 - V[0, j]
                                dvy = v0 - V[1, j]
                                dvz = w0 - V[2, j] if three else 0.0
                                cdr = mass[j] * f * (dvx * dx + dvy * dy + dvz * dz)
                                lane[Q_DR, l] = cdr if keep else 0.0
                            if n_keep == 0:
                                continue
                            for l in range(LANES):
                                dr += lane[Q_DR, l]
                    drho[o] = dr
                    acc[o, :] = 0.0
                    signal[o] = 0.0
                    continue
                uv0, vv0 = VV[0, i], VV[1, i]
                wv0 = VV[2, i] if three else 0.0
                p_i = p[i]
                c_i = c[i]
                ax = 0.0
                ay = 0.0
                az = 0.0
                dr = 0.0
                mu_max = 0.0
                # SPS: tau_i (stored as tau / rho^2) and the velocity gradient for the next tau
                t0 = tau[0, i] if sps else 0.0
                t1 = tau[1, i] if sps else 0.0
                t2 = tau[2, i] if sps else 0.0
                t3 = tau[3, i] if sps and three else 0.0
                t4 = tau[4, i] if sps and three else 0.0
                t5 = tau[5, i] if sps and three else 0.0
                gxx = 0.0
                gxy = 0.0
                gxz = 0.0
                gyx = 0.0
                gyy = 0.0
                gyz = 0.0
                gzx = 0.0
                gzy = 0.0
                gzz = 0.0
                cgx = 0.0
                cgy = 0.0
                cgz = 0.0
                dv = 0.0
                for l in range(LANES):
                    lane[Q_MU, l] = 0.0
                for k in range(n_rows):
                    lo, hi = U(rows[k, 0]), U(rows[k, 1])
                    for b0 in range(lo, hi, LANES):
                        j0 = lane_start(b0, n_u)
                        n_keep = 0
                        # every lane computes; a lane outside [b0, hi), outside the support or on i itself
                        # contributes an exact 0.0 to the serial sums below
                        for l in range(LANES):
                            j = j0 + l
                            dx, dy, dz, r2 = pair_offset(X, j, x0, y0, z0, three)
                            keep = (j >= b0) & (j < hi) & (r2 < s2) & (r2 != 0.0)
                            f = kernel_f(kern, np.sqrt(r2) * inv_h, a_d, h)
                            fx = f * dx
                            fy = f * dy
                            fz = f * dz
                            m_j = mass[j]
                            rho_j = rho[j]
                            dvx = u0 - V[0, j]
                            dvy = v0 - V[1, j]
                            dvz = w0 - V[2, j] if three else 0.0
                            vdx = dvx * dx + dvy * dy + dvz * dz
                            cdr = m_j * f * vdx
                            inv_r2e = 1.0 / (r2 + eta2)
                            mu = h * vdx * inv_r2e
                            fluid_j = kind[j] == FLUID
                            if diff != DIFF_NONE:
                                drho_ji = rho_j - rho_i
                                if diff == DIFF_FOURTAKAS:
                                    # rho^H_ji = rho0 ((1 + s)^(1/gamma) - 1), s = rho0 g . x_ji / B, to second
                                    # order in s (|s| ~ 1e-3 for c0 >= 10 sqrt(g H): the cubic term is below 1e-9 rho0)
                                    hs = -(gx * dx + gy * dy + gz * dz) * rho0 * b_inv
                                    drho_ji -= rho0 * inv_gamma * hs * (1.0 + hyd2 * hs)
                                ddr = dhc * (m_j / rho_j) * 2.0 * drho_ji * f * r2 * inv_r2e
                                cdr -= ddr if fluid_j else 0.0
                            s = -m_j * (p_i + p[j]) / (rho_i * rho_j)
                            if visc == VISC_ARTIFICIAL:
                                pi = m_j * alpha * 0.5 * (c_i + c[j]) * mu / (0.5 * (rho_i + rho_j))
                                s += pi if vdx < 0.0 else 0.0
                            cax = s * fx
                            cay = s * fy
                            caz = s * fz
                            if visc == VISC_LAMINAR:
                                lam = m_j * nu4 * f * r2 * inv_r2e / (rho_i + rho_j)
                                cax += lam * (uv0 - VV[0, j])
                                cay += lam * (vv0 - VV[1, j])
                                if three:
                                    caz += lam * (wv0 - VV[2, j])
                            if sps:
                                keep_sps = keep & fluid_j
                                if three:
                                    sxx = t0 + tau[0, j]
                                    sxy = t1 + tau[1, j]
                                    sxz = t2 + tau[2, j]
                                    syy = t3 + tau[3, j]
                                    syz = t4 + tau[4, j]
                                    szz = t5 + tau[5, j]
                                    tx = m_j * (sxx * fx + sxy * fy + sxz * fz)
                                    ty = m_j * (sxy * fx + syy * fy + syz * fz)
                                    tz = m_j * (sxz * fx + syz * fy + szz * fz)
                                else:
                                    sxx = t0 + tau[0, j]
                                    sxy = t1 + tau[1, j]
                                    syy = t2 + tau[2, j]
                                    tx = m_j * (sxx * fx + sxy * fy)
                                    ty = m_j * (sxy * fx + syy * fy)
                                    tz = 0.0
                                cax += tx if fluid_j else 0.0
                                cay += ty if fluid_j else 0.0
                                caz += tz if fluid_j else 0.0
                                vol = -m_j / rho_j  # (v_j - v_i) = -dv
                                lane[Q_GXX, l] = vol * dvx * fx if keep_sps else 0.0
                                lane[Q_GXY, l] = vol * dvx * fy if keep_sps else 0.0
                                lane[Q_GYX, l] = vol * dvy * fx if keep_sps else 0.0
                                lane[Q_GYY, l] = vol * dvy * fy if keep_sps else 0.0
                                if three:
                                    lane[Q_GXZ, l] = vol * dvx * fz if keep_sps else 0.0
                                    lane[Q_GYZ, l] = vol * dvy * fz if keep_sps else 0.0
                                    lane[Q_GZX, l] = vol * dvz * fx if keep_sps else 0.0
                                    lane[Q_GZY, l] = vol * dvz * fy if keep_sps else 0.0
                                    lane[Q_GZZ, l] = vol * dvz * fz if keep_sps else 0.0
                            if shift:
                                vol = m_j / rho_j
                                lane[Q_CGX, l] = vol * fx if keep else 0.0
                                lane[Q_CGY, l] = vol * fy if keep else 0.0
                                lane[Q_CGZ, l] = vol * fz if keep else 0.0
                                lane[Q_DV, l] = vol * f * r2 if keep else 0.0
                            lane[Q_AX, l] = cax if keep else 0.0
                            lane[Q_AY, l] = cay if keep else 0.0
                            if three:
                                lane[Q_AZ, l] = caz if keep else 0.0
                            lane[Q_DR, l] = cdr if keep else 0.0
                            # the max is exact in any order: kept per lane, reduced once per particle
                            lane[Q_MU, l] = max(lane[Q_MU, l], abs(mu) if keep else 0.0)
                            n_keep += 1 if keep else 0
                        if n_keep == 0:
                            continue  # adding only zeros is a no-op
                        # serial, in candidate order: the sums do not depend on which lane a candidate took
                        for l in range(LANES):
                            ax += lane[Q_AX, l]
                            ay += lane[Q_AY, l]
                            if three:
                                az += lane[Q_AZ, l]
                            dr += lane[Q_DR, l]
                            if sps:
                                gxx += lane[Q_GXX, l]
                                gxy += lane[Q_GXY, l]
                                gyx += lane[Q_GYX, l]
                                gyy += lane[Q_GYY, l]
                                if three:
                                    gxz += lane[Q_GXZ, l]
                                    gyz += lane[Q_GYZ, l]
                                    gzx += lane[Q_GZX, l]
                                    gzy += lane[Q_GZY, l]
                                    gzz += lane[Q_GZZ, l]
                            if shift:
                                cgx += lane[Q_CGX, l]
                                cgy += lane[Q_CGY, l]
                                cgz += lane[Q_CGZ, l]
                                dv -= lane[Q_DV, l]
                for l in range(LANES):
                    mu_max = max(mu_max, lane[Q_MU, l])
                drho[o] = dr
                signal[o] = c_i + mu_max
                acc[o, 0] = ax + gx
                acc[o, 1] = ay + gy
                if three:
                    acc[o, 2] = az + gz
                if shift:
                    gradc[o, 0] = cgx
                    gradc[o, 1] = cgy
                    if three:
                        gradc[o, 2] = cgz
                    divr[o] = dv
                if sps:
                    # S = (G + G^T) / 2, nu_t = (Cs dp)^2 |S|, |S| = sqrt(2 S:S)
                    sxy = 0.5 * (gxy + gyx)
                    sxz = 0.5 * (gxz + gzx)
                    syz = 0.5 * (gyz + gzy)
                    ss = gxx * gxx + gyy * gyy + gzz * gzz + 2.0 * (sxy * sxy + sxz * sxz + syz * syz)
                    s_norm2 = 2.0 * ss
                    nu_t = prm[P_SMAG] * np.sqrt(s_norm2)
                    iso = -(2.0 / 3.0) * nu_t * (gxx + gyy + gzz) - prm[P_BLIN] * s_norm2
                    inv_rho = 1.0 / rho_i
                    if three:
                        tau_new[o, 0] = inv_rho * (2.0 * nu_t * gxx + iso)
                        tau_new[o, 1] = inv_rho * (2.0 * nu_t * sxy)
                        tau_new[o, 2] = inv_rho * (2.0 * nu_t * sxz)
                        tau_new[o, 3] = inv_rho * (2.0 * nu_t * gyy + iso)
                        tau_new[o, 4] = inv_rho * (2.0 * nu_t * syz)
                        tau_new[o, 5] = inv_rho * (2.0 * nu_t * gzz + iso)
                    else:
                        tau_new[o, 0] = inv_rho * (2.0 * nu_t * gxx + iso)
                        tau_new[o, 1] = inv_rho * (2.0 * nu_t * sxy)
                        tau_new[o, 2] = inv_rho * (2.0 * nu_t * gyy + iso)

    return _pad_to_lanes(rates)
