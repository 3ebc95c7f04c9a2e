"""Time integration: symplectic position Verlet and Verlet (as in DualSPHysics), variable time step.

Symplectic (two right-hand sides per step):
    x^{n+1/2} = x^n + dt/2 v^n,  v^{n+1/2} = v^n + dt/2 a^n,  rho^{n+1/2} = rho^n + dt/2 D^n
    v^{n+1} = v^n + dt a^{n+1/2},  x^{n+1} = x^n + dt/2 (v^n + v^{n+1}),
    rho^{n+1} = rho^n (2 + eps) / (2 - eps),  eps = dt D^{n+1/2} / rho^{n+1/2}
Verlet (one per step): v^{n+1} = v^{n-1} + 2 dt a^n, x^{n+1} = x^n + dt v^n + dt^2/2 a^n, with an
Euler step every N steps to keep the two interleaved solutions together.
Time step (Monaghan & Kos 1999, Morris et al. 1997):
    dt = min(CFL min(min_i sqrt(h / |a_i|), min_i h / (c_i + max_j |mu_ij|)), 0.125 h^2 / nu).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit, prange

from psph.assemble import FluidRHS, Rates
from psph.cases.build import structure_first_gid, wall_motion
from psph.config import expected_max_speed
from psph.coupling.structure import CoupledStructure
from psph.kinds import Kind
from psph.particles import ParticleSet, copy_of


# Element-wise updates and maxima run in parallel (serial, they were a measurable part of a 2-thread
# step: benchmarks/results/implementation-choices-2026-12-15-intel.md). Each element is computed as
# before and a max is exact in any order, so no bit changes.
@njit(parallel=True, cache=True, error_model="numpy")
def _axpy(y, a, x):
    """y += a x for (n, d) arrays, in place (no temporaries the size of the state)."""
    for i in prange(y.shape[0]):  # explicit indices: a reshape in a parallel function may copy
        for k in range(y.shape[1]):
            y[i, k] += a * x[i, k]


@njit(parallel=True, cache=True, error_model="numpy")
def _corrector(vel, pos, vel_n, pos_n, acc, dt):
    """v = v^n + dt a^{n+1/2};  x = x^n + dt/2 (v^n + v), in place."""
    half = 0.5 * dt
    for i in prange(vel.shape[0]):
        for k in range(vel.shape[1]):
            v = vel_n[i, k] + dt * acc[i, k]
            vel[i, k] = v
            pos[i, k] = pos_n[i, k] + half * (vel_n[i, k] + v)


MAX_CHUNK = 4096  # particles per partial maximum


@njit(inline="always", cache=True)
def _nan_max(m, x):
    """max that propagates NaN, as numpy's does: a NaN must reach the time step and the stability guard."""
    return x if (x > m or x != x) else m


@njit(parallel=True, cache=True, error_model="numpy")
def _fluid_maxima(acc, signal, kind):
    """(max |a_i|, max signal_i, fluid count) over the fluid particles; |a| summed in axis order, as numpy does."""
    n, dim = acc.shape
    n_chunks = (n + MAX_CHUNK - 1) // MAX_CHUNK
    a_part = np.zeros(n_chunks)
    s_part = np.full(n_chunks, -np.inf)
    count = np.zeros(n_chunks, np.int64)
    for c in prange(n_chunks):
        for i in range(c * MAX_CHUNK, min(n, (c + 1) * MAX_CHUNK)):
            if kind[i] != Kind.FLUID:
                continue
            a2 = acc[i, 0] * acc[i, 0]
            for k in range(1, dim):
                a2 += acc[i, k] * acc[i, k]
            a_part[c] = _nan_max(a_part[c], np.sqrt(a2))
            s_part[c] = _nan_max(s_part[c], signal[i])
            count[c] += 1
    a_max, s_max = 0.0, -np.inf
    for c in range(n_chunks):
        a_max = _nan_max(a_max, a_part[c])
        s_max = _nan_max(s_max, s_part[c])
    return a_max, s_max, count.sum()


@njit(inline="always", cache=True)
def _store_density(rho, i, v, kind, dbc, rho0):
    """Fluid takes the new density v; DBC walls too, but never below rho0 (a wall does not pull). Buffer particles
    keep theirs: their zone sets it (psph.zones)."""
    if kind[i] == Kind.FLUID:
        rho[i] = v
    elif dbc and kind[i] == Kind.WALL:
        rho[i] = rho0 if v < rho0 else v  # a NaN stays NaN, for the guard


@njit(parallel=True, cache=True, error_model="numpy")
def _density_into(rho, new_rho, kind, dbc, rho0):
    for i in prange(rho.shape[0]):
        _store_density(rho, i, new_rho[i], kind, dbc, rho0)


@njit(parallel=True, cache=True, error_model="numpy")
def _density_predictor(rho, drho, dt, kind, dbc, rho0):
    """rho += dt D, stored as _store_density does."""
    for i in prange(rho.shape[0]):
        _store_density(rho, i, rho[i] + dt * drho[i], kind, dbc, rho0)


@njit(parallel=True, cache=True, error_model="numpy")
def _density_corrector(rho, rho_n, drho, dt, kind, dbc, rho0):
    """rho = rho^n (2 + eps) / (2 - eps), eps = dt D / rho (rho the half-step density it replaces)."""
    for i in prange(rho.shape[0]):
        eps = dt * drho[i] / rho[i]
        _store_density(rho, i, rho_n[i] * (2.0 + eps) / (2.0 - eps), kind, dbc, rho0)


class Integrator:
    def __init__(self, case, rhs: FluidRHS, decomposition):
        self.case = case
        self.rhs = rhs
        self.dec = decomposition
        self.kind = case.numerics.integrator
        self.h = case.h
        self.rho0 = case.fluid.rho0
        self.dbc = case.numerics.boundary == "dbc"
        self.moving = any(w.velocity or w.amplitude for w in case.walls)
        nu = case.fluid.nu if case.numerics.viscosity == "laminar" else 0.0
        self.dt_visc = 0.125 * self.h ** 2 / nu if nu > 0 else math.inf
        self.surface = case.numerics.shifting_surface or (case.dim - 0.5)
        self.mach = expected_max_speed(case) / case.numerics.sound_speed
        self.pairs = 0
        # the fluid's forces on the bodies' particles from the evaluation whose accelerations moved the fluid over
        # the last step (symplectic: the second, at t + dt/2; Verlet: its one); None before a step or without bodies
        self.last_body_forces = None
        # a structure in the fluid (psph.coupling): advanced once a step under the fluid's force
        self.structure = (CoupledStructure(case, decomposition, structure_first_gid(case))
                          if case.structure is not None else None)

    # ---- time step --------------------------------------------------------------------------
    def time_step(self, ps: ParticleSet, rates: Rates) -> float:
        num = self.case.numerics
        if num.dt_fixed > 0:
            return num.dt_fixed
        amax, cv, n_fluid = _fluid_maxima(rates.acc, rates.signal, ps["kind"])
        if n_fluid == 0:
            amax, cv = 0.0, num.sound_speed
        amax, cv = self.dec.max(float(amax)), self.dec.max(float(cv))
        dt_f = math.sqrt(self.h / amax) if amax > 0 else math.inf
        dt_cv = self.h / cv
        return min(num.cfl * min(dt_f, dt_cv), self.dt_visc)

    # ---- walls -------------------------------------------------------------------------------
    def _move_walls(self, ps: ParticleSet, t: float) -> None:
        if not self.moving:
            return
        disp, vel = wall_motion(self.case, t)
        g = ps["group"]
        m = g > 0
        ps["pos"][m] = ps["pos_ref"][m] + disp[g[m]]
        ps["vel"][m] = vel[g[m]]

    def _keep_body_forces(self, rates, t):
        if rates.body is not None:
            self.last_body_forces = rates.body.at(t)

    def _update_tau(self, ps, rates):
        if rates.tau is not None:
            ps["tau"][:] = rates.tau

    # ---- steps -------------------------------------------------------------------------------
    def step(self, ps: ParticleSet, t: float, step_index: int) -> float:
        """Advance one step from t; returns dt. Leaves ps in the canonical order of the step's first evaluation
        (symplectic with ghosts; else of its last), but for the particles migration moved in or out."""
        if self.kind == "symplectic":
            return self._symplectic(ps, t)
        return self._verlet(ps, t, step_index)

    def _symplectic(self, ps: ParticleSet, t: float) -> float:
        rates = self.rhs.evaluate(ps, bodies=False)   # the loads of a step are those of its second evaluation
        self._update_tau(ps, rates)
        dt = self.time_step(ps, rates)
        for k in ("pos", "vel", "rho"):
            ps[f"{k}_n"] = copy_of(ps[k])
        half = 0.5 * dt
        # whole arrays, in place: walls have a = 0, fixed walls v = 0, and moving walls are placed after
        _axpy(ps["pos"], half, ps["vel"])
        _axpy(ps["vel"], half, rates.acc)
        _density_predictor(ps["rho"], rates.drho, half, ps["kind"], self.dbc, self.rho0)
        self._move_walls(ps, t + half)
        del rates  # its arrays are as large as the state: free them before the next evaluation

        # half a step on, the owned particles keep the order of the first evaluation (its locality will
        # do); the kernels see the canonical merged order all the same. Without ghosts this still sorts.
        # may reorder ps, saved fields included. The buffers keep the state extrapolated at t: the corrector
        # moves them with their velocity at t anyway, and a second extrapolation cost a sixth of the step
        rates = self.rhs.evaluate(ps, reorder=False, buffers=False)
        self._keep_body_forces(rates, t + half)
        if self.structure is not None:   # from t to t + dt under the force at t + dt/2
            self.structure.exchange(rates.body, t, dt)
        self._update_tau(ps, rates)
        _density_corrector(ps["rho"], ps["rho_n"], rates.drho, dt, ps["kind"], self.dbc, self.rho0)
        _corrector(ps["vel"], ps["pos"], ps["vel_n"], ps["pos_n"], rates.acc, dt)
        if rates.gradc is not None:
            self._shift(ps, rates, dt, ps["kind"] == Kind.FLUID)
        for k in ("pos_n", "vel_n", "rho_n"):
            del ps.fields[k]
        self._move_walls(ps, t + dt)
        if self.rhs.zones:
            self.rhs.zones.update(ps, t + dt)
        self._after_step(ps)
        self.dec.migrate(ps)
        return dt

    def _verlet(self, ps: ParticleSet, t: float, step_index: int) -> float:
        rates = self.rhs.evaluate(ps)
        self._keep_body_forces(rates, t)
        self._update_tau(ps, rates)
        dt = self.time_step(ps, rates)
        if self.structure is not None:   # from t to t + dt under the force at t
            self.structure.exchange(rates.body, t, dt)
        fl = ps["kind"] == Kind.FLUID
        euler = step_index % self.case.numerics.verlet_euler_every == 0
        v, rho = ps["vel"], ps["rho"]
        v_base = v if euler else ps["vel_prev"]
        rho_base = rho if euler else ps["rho_prev"]
        f = dt if euler else 2.0 * dt
        new_v = v_base[fl] + f * rates.acc[fl]
        new_rho = rho_base + f * rates.drho
        ps["pos"][fl] += dt * v[fl] + 0.5 * dt * dt * rates.acc[fl]
        ps["vel_prev"][:] = v
        ps["rho_prev"][:] = rho
        v[fl] = new_v
        self._set_density(ps, new_rho)
        if rates.gradc is not None:
            self._shift(ps, rates, dt, fl)
        self._move_walls(ps, t + dt)
        self._after_step(ps)
        self.dec.migrate(ps)
        return dt

    # ---- helpers -----------------------------------------------------------------------------
    def _after_step(self, ps):
        """The structure's particles on its new shape, and the fluid's film sides relabelled."""
        if self.structure is not None:
            self.structure.place(ps)
            self.rhs.films.move(self.structure.points)
        if self.rhs.films:
            t0 = time.perf_counter()
            self.rhs.films.update(ps)
            self.rhs.times.film_labels += time.perf_counter() - t0

    def _set_density(self, ps, new_rho):
        """Fluid takes the new density; DBC walls too, but never below rho0 (a wall does not pull)."""
        _density_into(ps["rho"], new_rho, ps["kind"], self.dbc, self.rho0)

    def _shift(self, ps, rates, dt, fl):
        """Particle shifting along -grad C, none near a free surface (div r below the threshold):
        fickian (Lind et al. 2012): dr = -A h |v| dt grad C; delta_plus (Sun et al. 2017): dr = -A CFL Ma (2h)^2 grad C."""
        num = self.case.numerics
        use = fl & (rates.divr >= self.surface)
        if num.shifting == "fickian":
            speed = np.sqrt((ps["vel"][use] ** 2).sum(axis=1))
            coef = (-(num.shifting_coef or 2.0) * self.h * dt) * speed[:, None]
        else:
            coef = -(num.shifting_coef or 4.0) * num.cfl * self.mach * (2 * self.h) ** 2
        ps["pos"][use] += coef * rates.gradc[use]
