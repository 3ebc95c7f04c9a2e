"""The force the fluid exerts on each wall particle of a body, from the pair terms that move the fluid.

The pair kernel (psph.physics.fluid) gives fluid particle j, from a wall particle b, with x_jb = x_j - x_b,
v_jb = v_j - v_b, grad_j W_jb = f x_jb and r^2 = |x_jb|^2:
    a_j<-b = s x_jb f + [laminar]  lam (VV_j - VV_b)
    s   = -m_b (p_j + p_b) / (rho_j rho_b) + [artificial, v_jb . x_jb < 0]  Pi,
    Pi  = m_b alpha (c_j + c_b)/2 mu / ((rho_j + rho_b)/2),  mu = h v_jb . x_jb / (r^2 + eta^2)
    lam = m_b 4 nu f r^2 / (r^2 + eta^2) / (rho_j + rho_b)
where VV is the viscous velocity: a no-slip mDBC wall's velv, else the surface velocity (motion plus a
sliding surface's slide). The SPS stress acts between fluid particles only. The fluid's momentum changes by
m_j a_j<-b over the pair, so the wall particle receives
    F_b = -sum_j m_j a_j<-b      (j: fluid and inlet/outlet buffer particles within 2h of b),
split into a pressure part (the p term) and a viscous part (Pi, or lam); summed over a body's particles, F is
equal and opposite to the momentum the fluid gets from the body. Each pair's terms are computed by the same
expressions in the same order as in the pair kernel, so in a float64 scene -F_b / m_j is, pair by pair, the
very bits the fluid got; a float32 scene's pair kernel rounds its terms to float32, while this runs in
float64 (from the float64 state), so there the two agree to float32 round-off. The neighbours of b are summed
in the canonical merged order (psph.assemble), so F_b has the same bits on any number of ranks.

Only the wall particles of bodies are visited, and only in scenes with bodies: the pair kernel is untouched
and a scene without bodies compiles and runs none of this.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np
from numba import njit, prange

from psph.kernels import kernel_f
from psph.kinds import Kind
from psph.neighbours import MAX_ROWS, neighbour_rows
from psph.physics.fluid import P_AD, P_ALPHA, P_ETA2, P_H, P_NU, VISC_ARTIFICIAL, VISC_LAMINAR, same_side


@dataclass(frozen=True)
class BodyPairForces:
    """The owned wall particles of bodies at one evaluation, one row each: global id, body number (k + 1 for
    case.bodies[k]), position (m), and the force the fluid exerts on each: total, pressure and viscous parts
    ((m, dim) arrays, N; per metre of span in 2D). `time`: the time of the evaluation, s (its integrator sets it)."""
    gid: np.ndarray
    body: np.ndarray
    pos: np.ndarray
    force: np.ndarray
    pressure: np.ndarray
    viscous: np.ndarray
    time: float = float("nan")

    def at(self, time: float) -> "BodyPairForces":
        return replace(self, time=time)


@functools.lru_cache(maxsize=None)
def body_force_kernel(dim: int, kern: int, visc: int, films: bool = False):
    """forces(rows, X, V, VV, rho, mass, p, c, kind, side, origin, cell, ncell, cell_start, prm, force, pressure,
    viscous): for the merged particle b = rows[k], row k of the outputs ((m, dim)); the module docstring gives
    the terms. X, V, VV as the pair kernel reads them, (dim, n) rows; with `films`, the pairs across a film are
    left out as the pair kernel leaves them out (side: the film side labels)."""
    three = dim == 3

    @njit(parallel=True, cache=True, error_model="numpy")
    def forces(rows, X, V, VV, rho, mass, p, c, kind, side, origin, cell, ncell, cell_start, prm, force, pressure,
               viscous):
        h = prm[P_H]
        inv_h = 1.0 / h
        a_d = prm[P_AD]
        support = 2.0 * h
        s2 = support * support
        eta2 = prm[P_ETA2]
        nu4 = 4.0 * prm[P_NU]
        alpha = prm[P_ALPHA]
        for k in prange(rows.shape[0]):
            b = rows[k]
            cells = np.empty((MAX_ROWS, 2), np.int64)
            xb = np.empty(dim)
            for a in range(dim):
                xb[a] = X[a, b]
            n_rows = neighbour_rows(xb, origin, cell, ncell, support, cell_start, cells)
            m_b, rho_b, p_b, c_b = mass[b], rho[b], p[b], c[b]
            fpx = fpy = fpz = 0.0
            fvx = fvy = fvz = 0.0
            ftx = fty = ftz = 0.0
            for q in range(n_rows):
                for j in range(cells[q, 0], cells[q, 1]):
                    kj = kind[j]
                    if not (kj == Kind.FLUID or kj == Kind.INLET or kj == Kind.OUTLET):
                        continue
                    if films and not same_side(side[j], side[b], True):
                        continue
                    # the pair as the fluid particle j sees it: x_jb, v_jb
                    dx = X[0, j] - X[0, b]
                    dy = X[1, j] - X[1, b]
                    dz = X[2, j] - X[2, b] if three else 0.0
                    r2 = dx * dx + dy * dy + dz * dz
                    if not (r2 < s2) or r2 == 0.0:
                        continue
                    f = kernel_f(kern, np.sqrt(r2) * inv_h, a_d, h)
                    fx, fy, fz = f * dx, f * dy, f * dz
                    m_j, rho_j = mass[j], rho[j]
                    s_p = -m_b * (p[j] + p_b) / (rho_j * rho_b)
                    s = s_p
                    vx = vy = vz = 0.0  # the viscous part of j's acceleration from b
                    if visc == VISC_ARTIFICIAL:
                        dvx = V[0, j] - V[0, b]
                        dvy = V[1, j] - V[1, b]
                        dvz = V[2, j] - V[2, b] if three else 0.0
                        vdx = dvx * dx + dvy * dy + dvz * dz
                        if vdx < 0.0:
                            mu = h * vdx * (1.0 / (r2 + eta2))
                            pi = m_b * alpha * 0.5 * (c[j] + c_b) * mu / (0.5 * (rho_j + rho_b))
                            s += pi
                            vx, vy, vz = pi * fx, pi * fy, pi * fz
                    ax, ay, az = s * fx, s * fy, s * fz
                    if visc == VISC_LAMINAR:
                        lam = m_b * nu4 * f * r2 * (1.0 / (r2 + eta2)) / (rho_j + rho_b)
                        vx = lam * (VV[0, j] - VV[0, b])
                        vy = lam * (VV[1, j] - VV[1, b])
                        vz = lam * (VV[2, j] - VV[2, b]) if three else 0.0
                        ax += vx
                        ay += vy
                        az += vz
                    ftx -= m_j * ax
                    fty -= m_j * ay
                    fpx -= m_j * (s_p * fx)
                    fpy -= m_j * (s_p * fy)
                    fvx -= m_j * vx
                    fvy -= m_j * vy
                    if three:
                        ftz -= m_j * az
                        fpz -= m_j * (s_p * fz)
                        fvz -= m_j * vz
            force[k, 0], force[k, 1] = ftx, fty
            pressure[k, 0], pressure[k, 1] = fpx, fpy
            viscous[k, 0], viscous[k, 1] = fvx, fvy
            if three:
                force[k, 2], pressure[k, 2], viscous[k, 2] = ftz, fpz, fvz

    return forces


def body_pair_forces(kernel, body_own: np.ndarray, arr: dict, VV: np.ndarray, p: np.ndarray, c: np.ndarray,
                     side: np.ndarray, active: np.ndarray, dest: np.ndarray, grid, cell_start: np.ndarray,
                     prm: np.ndarray) -> BodyPairForces:
    """The forces on the owned body particles at one evaluation. `body_own`: the owned particles' body numbers
    (0: none); arr, VV, p, c, active, dest, cell_start: the merged neighbourhood as the pair kernel got it."""
    merged = np.flatnonzero(active)
    rows = merged[body_own[dest[merged]] > 0]  # canonical order: each row's bits are rank-independent anyway
    dim = arr["pos"].shape[0]
    force, pressure, viscous = (np.zeros((len(rows), dim)) for _ in range(3))
    if len(rows):
        kernel(rows, arr["pos"], arr["vel"], VV, arr["rho"], arr["mass"], p, c, arr["kind"], side, grid.origin,
               grid.cell, grid.ncell, cell_start, prm, force, pressure, viscous)
    return BodyPairForces(gid=arr["gid"][rows], body=body_own[dest[rows]], pos=arr["pos"][:, rows].T.copy(),
                          force=force, pressure=pressure, viscous=viscous)
