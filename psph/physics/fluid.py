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
Boundary particles (DBC) get only the continuity term from fluid neighbours. Inlet and outlet buffer particles
are fluid to their neighbours; their own rates are not computed (psph.zones sets their state).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from llvmlite import ir as llir
from numba import carray, njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from psph.kernels import kernel_f, kernel_f32
from psph.kinds import Kind
from psph.neighbours import MAX_ROWS, neighbour_rows

# switches
VISC_NONE, VISC_ARTIFICIAL, VISC_LAMINAR = 0, 1, 2
DIFF_NONE, DIFF_MOLTENI, DIFF_FOURTAKAS = 0, 1, 2

# layout of the parameter array
(P_H, P_AD, P_C0, P_RHO0, P_GAMMA, P_NU, P_ALPHA, P_DELTA, P_ETA2, P_GX, P_GY, P_GZ,
 P_SMAG, P_BLIN, P_B, P_RHO_P0) = range(16)  # P_RHO_P0: the density of zero pressure (background included)
N_PARAMS = 16

CHUNK = 64  # particles per parallel work item (one row buffer each)
# Candidates go through the kernel N_LANES at a time: a vectorised loop computes each lane's contributions.
# float64 then adds them serially in candidate order: out-of-support lanes add an exact 0.0, so the sums do
# not depend on which lane a candidate took. float32 adds them to per-lane float32 partial sums in the same
# vectorised loop (the serial adds held it to float64's speed), and those 8 into float64 sums in lane
# order: a candidate's lane is its place in its row of cells, the same on any number of ranks because
# halos and images carry whole cells. The kernel is compiled without fastmath: no reassociation, and no
# contraction or reciprocal rewrites that could round a candidate differently in the vector body and a
# scalar remainder.
N_LANES = 8  # float64: two 256-bit registers (LLVM's preferred width here), float32: one
LANES = np.uint64(N_LANES)  # unsigned: array indices without negative-index wrap-around
U = np.uint64
# rows of the per-lane buffer
(Q_AX, Q_AY, Q_AZ, Q_DR, Q_MU, Q_GXX, Q_GXY, Q_GXZ, Q_GYX, Q_GYY, Q_GYZ, Q_GZX, Q_GZY, Q_GZZ,
 Q_CGX, Q_CGY, Q_CGZ, Q_DV, Q_ID) = range(19)
N_Q = 19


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
    float32: bool = False  # each pair's terms, and each lane's partial sums, in float32
    open_boundaries: bool = False  # inlet/outlet buffer particles: fluid neighbours, their own rates not computed
    films: bool = False  # thin films (psph.coupling.films): pairs across a film are left out

    @property
    def float_type(self):
        return np.float32 if self.float32 else np.float64

    @property
    def n_tau(self) -> int:
        return 3 if self.dim == 2 else 6


@njit(inline="always", cache=True, error_model="numpy")
def pair_offset(X, j, x0, y0, z0, three):
    """x_i - x_j and its squared length, with X a (dim, n) array of positions; in 2D z0 is a zero of the
    kernel's float type (a float64 literal would promote a float32 kernel's arithmetic)."""
    dx = x0 - X[0, j]
    dy = y0 - X[1, j]
    dz = z0 - X[2, j] if three else z0
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(inline="always", cache=True)
def is_buffer(k):
    return (k == Kind.INLET) | (k == Kind.OUTLET)


@njit(inline="always", cache=True)
def same_side(side_i, side_j, wall_j):
    """False for a pair a thin film separates (psph.coupling.films). Side labels, as floats (they vectorise with the
    lanes' other terms): +-(f + 1) on the faces of film f, +-(f + 1.5) beyond an open edge of it (the sign: the side
    of the edge's line), 0 away from films. Two particles on opposite sides of one film are apart if both lie
    within its extent, or if j is a wall (`wall_j`): a face's walls lie on the other face's side, where the fluid
    going round the edge must not feel them; fluid beyond the edge meets the fluid of both faces."""
    a, b = abs(side_i), abs(side_j)
    film_a, film_b = np.floor(a), np.floor(b)
    within = (a == film_a) & (b == film_b)
    return ~((side_i * side_j < 0.0) & (film_a == film_b) & (wall_j | within))


@njit(inline="always", cache=True)
def fluid_like(k, buffers):
    """Fluid to a neighbour: fluid particles, and buffer particles where the scene has open boundaries
    (`buffers` a compile-time constant: without them the test is the fluid test alone)."""
    if buffers:
        return (k == Kind.FLUID) | is_buffer(k)
    return k == Kind.FLUID


def stack_values(size: int):
    """An intrinsic f(zero): a pointer to `size` values of zero's type on the stack (in the function's entry
    block: one buffer per call site, reused by every iteration and private to each thread). Unlike a heap
    array, the optimiser knows it aliases no input, needs no run-time overlap checks in the lane loop, and
    keeps it in vector registers; nor does it cost an allocation per particle or point."""
    @intrinsic
    def stack(typingctx, zero):
        def codegen(context, builder, sig, args):
            value = context.get_value_type(zero)
            buf = cgutils.alloca_once(builder, llir.ArrayType(value, size))
            return builder.bitcast(buf, value.as_pointer())
        return types.CPointer(zero)(zero), codegen
    return stack


_stack_lanes = stack_values(N_Q * N_LANES)


@njit(inline="always", cache=True, error_model="numpy")
def lane_buffer(zero):
    """The (N_Q, N_LANES) lane buffer, of the float type of `zero`."""
    return carray(_stack_lanes(zero), (N_Q, N_LANES))


@njit(inline="always", cache=True, error_model="numpy")
def lane_start(b0, n):
    """First index of the N_LANES candidates that hold b0: b0 itself, or n - N_LANES near the end of the
    arrays (the lanes before b0 are masked), so every lane reads a particle and the loads stay contiguous."""
    return b0 if b0 + LANES <= n else n - LANES


@njit(inline="always", cache=True, error_model="numpy")
def lane_window(b0, hi, j0, float_type):
    """(first, last): the lanes l of the block at j0 with b0 <= j0 + l < hi, as floats. The masks compare
    lane numbers as floats: integer masks and counts would be int64 vectors in numba, and those cap a
    float32 loop at 4 lanes per 256-bit register."""
    return float_type(b0 - j0), float_type(min(hi - j0, LANES))


@njit(inline="always", cache=True, error_model="numpy")
def fold_lane(dst, m, src, l, three, sps, shift):
    """dst[q, m] += src[q, l] for every row q of the lane buffer that a scene sums."""
    dst[Q_AX, m] += src[Q_AX, l]
    dst[Q_AY, m] += src[Q_AY, l]
    if three:
        dst[Q_AZ, m] += src[Q_AZ, l]
    dst[Q_DR, m] += src[Q_DR, l]
    if sps:
        dst[Q_GXX, m] += src[Q_GXX, l]
        dst[Q_GXY, m] += src[Q_GXY, l]
        dst[Q_GYX, m] += src[Q_GYX, l]
        dst[Q_GYY, m] += src[Q_GYY, l]
        if three:
            dst[Q_GXZ, m] += src[Q_GXZ, l]
            dst[Q_GYZ, m] += src[Q_GYZ, l]
            dst[Q_GZX, m] += src[Q_GZX, l]
            dst[Q_GZY, m] += src[Q_GZY, l]
            dst[Q_GZZ, m] += src[Q_GZZ, l]
    if shift:
        dst[Q_CGX, m] += src[Q_CGX, l]
        dst[Q_CGY, m] += src[Q_CGY, l]
        dst[Q_CGZ, m] += src[Q_CGZ, l]
        dst[Q_DV, m] += src[Q_DV, l]


PAD_BLOCK = 8192  # particles per parallel block of _copy_padded


@njit(parallel=True, cache=True, error_model="numpy")
def _copy_padded(src, out):
    """out[:, :n] = src (in out's type), and each further column of out a copy of src's last one."""
    d, n = src.shape
    for b in prange((n + PAD_BLOCK - 1) // PAD_BLOCK):
        for a in range(d):
            for k in range(b * PAD_BLOCK, min(n, (b + 1) * PAD_BLOCK)):
                out[a, k] = src[a, k]
    for a in range(d):
        for k in range(n, out.shape[1]):
            out[a, k] = src[a, n - 1]


def lane_array(a: np.ndarray, float_type, extra: int) -> np.ndarray:
    """`a` ((n,) or (d, n)) in `float_type` (floats only) with `extra` padding particles: `a` itself if
    nothing changes, else one parallel copy."""
    dtype = float_type if a.dtype.kind == "f" else a.dtype
    if extra == 0 and a.dtype == dtype:
        return a
    rows = a if a.ndim == 2 else a.reshape(1, -1)
    out = np.empty((rows.shape[0], rows.shape[1] + extra), dtype)
    _copy_padded(rows, out)
    return out if a.ndim == 2 else out[0]


def _pad_to_lanes(kernel, float_type, always: bool):
    """Calls `kernel` with the arrays its lanes read in `float_type`, padded with inactive copies (no row
    reaches them) so that every lane reads inside the arrays: N_LANES of them if `always` (every block of
    lanes then starts at its row's candidate b0), else only a set of fewer than N_LANES up to that many.
    dest and XR are read for active particles only."""
    def rates(X, V, VV, rho, mass, p, c, kind, side, active, dest, tau, XR, *rest):
        n = X.shape[1]
        extra = N_LANES if always and n else (N_LANES - n if 0 < n < N_LANES else 0)
        if extra or X.dtype != float_type:
            def lanes(a):
                return lane_array(a, float_type, extra)
            same = VV is V  # without no-slip walls: one array, converted once
            X, V, rho, mass, p, c, kind = map(lanes, (X, V, rho, mass, p, c, kind))
            VV = V if same else lanes(VV)
            if side.shape[0] == n:  # film side labels, with films
                side = lanes(side)
            if tau.shape[-1] == n:  # (n_tau, n) with SPS
                tau = lanes(tau)
            active = np.concatenate([active, np.zeros(extra, np.bool_)])
        kernel(X, V, VV, rho, mass, p, c, kind, side, active, dest, tau, XR, *rest)
    rates.kernel = kernel
    return rates


@functools.lru_cache(maxsize=None)
def rates_kernel(sw: Switches):
    dim, kern, visc, sps, diff, shift = sw.dim, sw.kernel, sw.viscosity, sw.sps, sw.diffusion, sw.shifting
    dbc = sw.dbc_walls
    buffers = sw.open_boundaries
    films = sw.films
    three = dim == 3
    F = sw.float_type  # every constant of a pair term takes the kernel's float type
    # float32 sums each lane's candidates in that lane (vectorised) and then the lanes in order; float64
    # sums the candidates one by one, which is faster there: its 8 lanes of partial sums take 2 registers each
    per_lane = sw.float32
    # the kernel gradient of that float type is a module global, never a captured variable: numba keys its disk
    # cache on the pickled captures, and a captured dispatcher pickles differently in every process (so the
    # kernel was compiled anew on every run)

    @njit(parallel=True, cache=True, error_model="numpy")
    def rates(X, V, VV, rho, mass, p, c, kind, side, active, dest, tau, XR, origin, cell, ncell, cell_start, prm,
              acc, drho, signal, tau_new, gradc, divr):
        """X, V, VV: positions, velocities, viscous velocities as (dim, n) arrays (structure of arrays);
        tau the SPS stress over rho^2 as (n_tau, n), so that lanes load neighbours' components contiguously.
        side: the film side labels (films only; psph.coupling.films): a pair across a film is left out.
        XR: the float64 positions (X itself in a float64 kernel), from which particle i finds its rows of
        cells as the sort and the halo placed them: a rounded position could reach a cell the halo holds
        only part of, and shift the lanes a candidate takes.
        Results for sorted particle i go to row dest[i] of the outputs (the owned particles' order);
        signal = c_i + max_j |mu_ij|, the speed that limits the time step."""
        n = X.shape[1]
        n_u = U(n)
        zero, half, one, two = F(0.0), F(0.5), F(1.0), F(2.0)
        h = F(prm[P_H])
        inv_h = one / h
        a_d = F(prm[P_AD])
        support = two * h
        s2 = support * support
        eta2 = F(prm[P_ETA2])
        nu4 = F(4.0) * F(prm[P_NU])
        alpha = F(prm[P_ALPHA])
        dhc = F(prm[P_DELTA]) * h * F(prm[P_C0])
        rho0 = F(prm[P_RHO0])
        inv_gamma = one / F(prm[P_GAMMA])
        b_inv = one / F(prm[P_B])
        hyd2 = half * (inv_gamma - one)
        gx, gy, gz = F(prm[P_GX]), F(prm[P_GY]), F(prm[P_GZ])
        support_rows = 2.0 * prm[P_H]  # the float64 reach of the cell rows the sort used
        n_chunks = (n + CHUNK - 1) // CHUNK
        for chunk in prange(n_chunks):
            rows = np.empty((MAX_ROWS, 2), np.int64)
            xi = np.empty(dim)
            lane = lane_buffer(zero)
            tot = lane_buffer(0.0)  # column 0: particle i's float64 sums, by lane-buffer row
            part = lane_buffer(zero)  # per_lane: each lane's partial sums
            for l in range(LANES):
                lane[Q_ID, l] = F(l)  # lane numbers as floats: the lane masks compare floats (see lane_window)
            for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
                if not active[i] or (not dbc and kind[i] != Kind.FLUID) or (buffers and is_buffer(kind[i])):
                    continue
                o = dest[i]
                for a in range(dim):
                    xi[a] = XR[a, i]
                n_rows = neighbour_rows(xi, origin, cell, ncell, support_rows, cell_start, rows)
                x0, y0 = X[0, i], X[1, i]
                z0 = X[2, i] if three else zero
                u0, v0 = V[0, i], V[1, i]
                w0 = V[2, i] if three else zero
                rho_i = rho[i]
                if kind[i] != Kind.FLUID:
                    # DBC wall particle: its density follows the fluid that compresses it
                    dr = 0.0
                    for k in range(n_rows):
                        lo, hi = U(rows[k, 0]), U(rows[k, 1])
                        for b0 in range(lo, hi, LANES):
                            j0 = lane_start(b0, n_u)
                            first, last = lane_window(b0, hi, j0, F)
                            any_keep = False
                            for l in range(LANES):
                                j = j0 + l
                                dx, dy, dz, r2 = pair_offset(X, j, x0, y0, z0, three)
                                in_row = (lane[Q_ID, l] >= first) & (lane[Q_ID, l] < last)
                                keep = in_row & (r2 < s2) & fluid_like(kind[j], buffers)
                                any_keep |= keep
                                f = (kernel_f32(kern, np.sqrt(r2) * inv_h, a_d, h) if per_lane
                                     else kernel_f(kern, np.sqrt(r2) * inv_h, a_d, h))
                                dvx = u0 - V[0, j]
                                dvy = v0 - V[1, j]
                                dvz = w0 - V[2, j] if three else zero
                                cdr = mass[j] * f * (dvx * dx + dvy * dy + dvz * dz)
                                lane[Q_DR, l] = cdr if keep else zero
                            if not any_keep:
                                continue
                            for l in range(LANES):
                                dr += lane[Q_DR, l]
                    drho[o] = dr
                    acc[o, :] = 0.0
                    signal[o] = 0.0
                    continue
                uv0, vv0 = VV[0, i], VV[1, i]
                wv0 = VV[2, i] if three else zero
                p_i = p[i]
                c_i = c[i]
                side_i = F(side[i]) if films else zero
                mu_max = 0.0
                # SPS: tau_i (stored as tau / rho^2) and the velocity gradient for the next tau
                t0 = tau[0, i] if sps else zero
                t1 = tau[1, i] if sps else zero
                t2 = tau[2, i] if sps else zero
                t3 = tau[3, i] if sps and three else zero
                t4 = tau[4, i] if sps and three else zero
                t5 = tau[5, i] if sps and three else zero
                for q in range(N_Q):
                    tot[q, 0] = 0.0
                for l in range(LANES):
                    lane[Q_MU, l] = zero
                    if per_lane:
                        for q in range(N_Q):
                            part[q, l] = zero
                for k in range(n_rows):
                    lo, hi = U(rows[k, 0]), U(rows[k, 1])
                    for b0 in range(lo, hi, LANES):
                        j0 = lane_start(b0, n_u)  # b0 itself in per_lane mode: its arrays are padded
                        first, last = lane_window(b0, hi, j0, F)
                        any_keep = False
                        # every lane computes; a lane outside [b0, hi), outside the support or on i itself
                        # contributes an exact 0.0 to the sums
                        for l in range(LANES):
                            j = j0 + l
                            dx, dy, dz, r2 = pair_offset(X, j, x0, y0, z0, three)
                            in_row = (lane[Q_ID, l] >= first) & (lane[Q_ID, l] < last)
                            keep = in_row & (r2 < s2) & (r2 != zero)
                            if films:
                                keep = keep & same_side(side_i, side[j], kind[j] == Kind.WALL)
                            f = (kernel_f32(kern, np.sqrt(r2) * inv_h, a_d, h) if per_lane
                                 else kernel_f(kern, np.sqrt(r2) * inv_h, a_d, h))
                            fx = f * dx
                            fy = f * dy
                            fz = f * dz
                            m_j = mass[j]
                            rho_j = rho[j]
                            dvx = u0 - V[0, j]
                            dvy = v0 - V[1, j]
                            dvz = w0 - V[2, j] if three else zero
                            vdx = dvx * dx + dvy * dy + dvz * dz
                            cdr = m_j * f * vdx
                            inv_r2e = one / (r2 + eta2)
                            mu = h * vdx * inv_r2e
                            fluid_j = fluid_like(kind[j], buffers)
                            if diff != DIFF_NONE:
                                drho_ji = rho_j - rho_i
                                if diff == DIFF_FOURTAKAS:
                                    # rho^H_ji = rho0 ((1 + s)^(1/gamma) - 1), s = rho0 g . x_ji / B, to second
                                    # order in s (|s| ~ 1e-3 for c0 >= 10 sqrt(g H): the cubic term is below 1e-9 rho0)
                                    hs = -(gx * dx + gy * dy + gz * dz) * rho0 * b_inv
                                    drho_ji -= rho0 * inv_gamma * hs * (one + hyd2 * hs)
                                ddr = dhc * (m_j / rho_j) * two * drho_ji * f * r2 * inv_r2e
                                cdr -= ddr if fluid_j else zero
                            s = -m_j * (p_i + p[j]) / (rho_i * rho_j)
                            if visc == VISC_ARTIFICIAL:
                                pi = m_j * alpha * half * (c_i + c[j]) * mu / (half * (rho_i + rho_j))
                                s += pi if vdx < zero else zero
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
                                    tz = zero
                                cax += tx if fluid_j else zero
                                cay += ty if fluid_j else zero
                                caz += tz if fluid_j else zero
                                vol = -m_j / rho_j  # (v_j - v_i) = -dv
                                lane[Q_GXX, l] = vol * dvx * fx if keep_sps else zero
                                lane[Q_GXY, l] = vol * dvx * fy if keep_sps else zero
                                lane[Q_GYX, l] = vol * dvy * fx if keep_sps else zero
                                lane[Q_GYY, l] = vol * dvy * fy if keep_sps else zero
                                if three:
                                    lane[Q_GXZ, l] = vol * dvx * fz if keep_sps else zero
                                    lane[Q_GYZ, l] = vol * dvy * fz if keep_sps else zero
                                    lane[Q_GZX, l] = vol * dvz * fx if keep_sps else zero
                                    lane[Q_GZY, l] = vol * dvz * fy if keep_sps else zero
                                    lane[Q_GZZ, l] = vol * dvz * fz if keep_sps else zero
                            if shift:
                                vol = m_j / rho_j
                                lane[Q_CGX, l] = vol * fx if keep else zero
                                lane[Q_CGY, l] = vol * fy if keep else zero
                                lane[Q_CGZ, l] = vol * fz if keep else zero
                                lane[Q_DV, l] = -(vol * f * r2) if keep else zero  # div r: minus the sum
                            lane[Q_AX, l] = cax if keep else zero
                            lane[Q_AY, l] = cay if keep else zero
                            if three:
                                lane[Q_AZ, l] = caz if keep else zero
                            lane[Q_DR, l] = cdr if keep else zero
                            # the max is exact in any order: kept per lane, reduced once per particle
                            lane[Q_MU, l] = max(lane[Q_MU, l], abs(mu) if keep else zero)
                            any_keep |= keep
                            if per_lane:  # in this loop, to be vectorised with it
                                fold_lane(part, l, lane, l, three, sps, shift)
                        if not per_lane and any_keep:  # (adding only zeros is a no-op)
                            # serial, in candidate order: the sums do not depend on which lane a candidate took
                            for l in range(LANES):
                                fold_lane(tot, U(0), lane, l, three, sps, shift)
                if per_lane:
                    for l in range(LANES):
                        fold_lane(tot, U(0), part, l, three, sps, shift)
                for l in range(LANES):
                    mu_max = max(mu_max, lane[Q_MU, l])
                ax, ay, az, dr = tot[Q_AX, 0], tot[Q_AY, 0], tot[Q_AZ, 0], tot[Q_DR, 0]
                gxx, gxy, gxz = tot[Q_GXX, 0], tot[Q_GXY, 0], tot[Q_GXZ, 0]
                gyx, gyy, gyz = tot[Q_GYX, 0], tot[Q_GYY, 0], tot[Q_GYZ, 0]
                gzx, gzy, gzz = tot[Q_GZX, 0], tot[Q_GZY, 0], tot[Q_GZZ, 0]
                drho[o] = dr
                signal[o] = c_i + mu_max
                acc[o, 0] = ax + prm[P_GX]
                acc[o, 1] = ay + prm[P_GY]
                if three:
                    acc[o, 2] = az + prm[P_GZ]
                if shift:
                    gradc[o, 0] = tot[Q_CGX, 0]
                    gradc[o, 1] = tot[Q_CGY, 0]
                    if three:
                        gradc[o, 2] = tot[Q_CGZ, 0]
                    divr[o] = tot[Q_DV, 0]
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

    return _pad_to_lanes(rates, F, always=per_lane)
