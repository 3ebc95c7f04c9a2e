"""Builds one scene's right-hand side: the switches pick a specialised kernel, and `evaluate`
runs the sequence  sort -> halo -> wall state (mDBC) -> equation of state -> pair forces."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np

from psph.cases.build import count_particles
from psph.config import Case
from psph.coupling.films import Films
from psph.coupling.structure import reference_shape
from psph.kernels import KERNELS, normalisation
from psph.kinds import Kind
from psph.neighbours import Grid, sort_by_cell
from psph.particles import ParticleSet, gather, is_identity, rows_of
from psph.physics import fluid
from psph.physics.body_forces import BodyPairForces, body_force_kernel, body_pair_forces
from psph.physics.eos import pressure_and_sound_speed
from psph.physics.buffers import buffer_kernel
from psph.physics.walls import mdbc_kernel
from psph.zones.runtime import OpenBoundaries

VISCOSITY = {"none": fluid.VISC_NONE, "artificial": fluid.VISC_ARTIFICIAL, "laminar": fluid.VISC_LAMINAR}
DIFFUSION = {"none": fluid.DIFF_NONE, "molteni": fluid.DIFF_MOLTENI, "fourtakas": fluid.DIFF_FOURTAKAS}
# The pair kernel's threads take work items of this many chunks (of fluid.CHUNK particles) at a time,
# dynamically: wall and surface chunks do less work. 16 was the best size measured on 2 threads: smaller
# and larger items and a static split were slower (figures: the README's Benchmarks section and
# benchmarks/results/implementation-choices-2026-12-15-intel.md), likely because a thread's longer run
# of neighbouring particles reuses more of the neighbours' cache lines. A small scene gets smaller items,
# so that each thread still has several.
CHUNKS_PER_ITEM = 16
MIN_ITEMS_PER_THREAD = 8
# what the pair kernels read of a neighbour, and so what a halo carries
HALO_FIELDS = ("pos", "vel", "rho", "mass", "kind", "gid")
# fields the pair and wall kernels read as (d, n) rows, so that a lane's loads are contiguous; the
# neighbourhood gathers them into that layout in the same pass that merges owned and ghost particles
ROW_FIELDS = ("pos", "vel", "velv", "tau", "slide")


def switches_for(case: Case) -> fluid.Switches:
    n = case.numerics
    return fluid.Switches(dim=case.dim, kernel=KERNELS[n.kernel], viscosity=VISCOSITY[n.viscosity],
                          sps=n.sps, diffusion=DIFFUSION[n.density_diffusion], shifting=n.shifting != "none",
                          dbc_walls=n.boundary == "dbc", float32=n.precision == "float32",
                          open_boundaries=bool(case.inlets or case.outlets), films=has_films(case))


def has_films(case: Case) -> bool:
    """Film walls, or a structure in the fluid (a film with a thickness)."""
    return any(w.type == "film" for w in case.walls) or case.structure is not None


def neighbour_grid(case: Case) -> Grid:
    """The cell grid of a run: the same on every rank, and the halos carry whole cells of it."""
    return Grid.covering(case.domain.min, case.domain.max, 2 * case.h, case.numerics.cell_split)


def params_for(case: Case) -> np.ndarray:
    n, h = case.numerics, case.h
    prm = np.zeros(fluid.N_PARAMS)
    g = list(case.gravity) + [0.0] * (3 - case.dim)
    prm[fluid.P_H] = h
    prm[fluid.P_AD] = normalisation(KERNELS[n.kernel], case.dim, h)
    prm[fluid.P_C0] = n.sound_speed
    prm[fluid.P_RHO0] = case.fluid.rho0
    prm[fluid.P_GAMMA] = n.gamma
    prm[fluid.P_NU] = case.fluid.nu
    prm[fluid.P_ALPHA] = n.alpha
    prm[fluid.P_DELTA] = n.delta
    prm[fluid.P_ETA2] = (n.eta * h) ** 2
    prm[fluid.P_GX], prm[fluid.P_GY], prm[fluid.P_GZ] = g
    prm[fluid.P_SMAG] = (n.sps_cs * n.dp) ** 2
    prm[fluid.P_BLIN] = (2.0 / 3.0) * n.sps_ci * n.dp ** 2
    prm[fluid.P_B] = n.sound_speed ** 2 * case.fluid.rho0 / n.gamma
    # the Tait pressure B ((rho / rho0)^gamma - 1) + p_back is zero here: below it a particle pulls
    prm[fluid.P_RHO_P0] = (case.fluid.rho0
                           * max(1.0 - n.background_pressure / prm[fluid.P_B], 0.0) ** (1.0 / n.gamma))
    return prm


@dataclass
class Rates:
    """Time derivatives for the owned particles, in their (current) order."""
    acc: np.ndarray
    drho: np.ndarray
    signal: np.ndarray  # c_i + max_j |mu_ij|: the acoustic-viscous time-step limit is h / signal
    tau: np.ndarray | None = None
    gradc: np.ndarray | None = None
    divr: np.ndarray | None = None
    pairs: int = 0
    body: BodyPairForces | None = None  # the fluid's force on each owned wall particle of a body (cases with bodies)


@dataclass
class PhaseTimes:
    """Wall seconds spent in each phase of the right-hand side, accumulated over a run."""
    neighbours: float = 0.0
    halo: float = 0.0
    interaction: float = 0.0
    evaluations: int = 0
    # open boundaries, parts of `interaction`: the buffers' extrapolated state, then its writing back and the
    # refresh of the ghosts' copies
    buffer_state: float = 0.0
    buffer_halo: float = 0.0
    # bodies and films, parts of `interaction`: the fluid's forces on the body particles; and the relabelling of the
    # fluid's film sides after each step (outside the right-hand side)
    body_forces: float = 0.0
    film_labels: float = 0.0


class FluidRHS:
    def __init__(self, case: Case, decomposition):
        self.case = case
        self.sw = switches_for(case)
        self.prm = params_for(case)
        self.dec = decomposition
        self.grid = neighbour_grid(case)
        self.kernel = fluid.rates_kernel(self.sw)
        self.mdbc = case.numerics.boundary == "mdbc" and (bool(case.walls) or case.structure is not None)
        self.no_slip = self.mdbc and case.numerics.no_slip
        quadratic = case.numerics.no_slip_rule == "quadratic"
        self.wall_kernel = (mdbc_kernel(case.dim, self.sw.kernel, self.no_slip, quadratic, self.sw.open_boundaries,
                                        self.sw.films) if self.mdbc else None)
        # open boundaries: the buffers' state once a step (evaluate), the crossings after it (the integrator)
        self.zones = OpenBoundaries(case, count_particles(case)) if self.sw.open_boundaries else None
        self.buffer_kernel = buffer_kernel(case.dim, self.sw.kernel) if self.zones else None
        self.sliding = any(w.sliding for w in case.walls)
        self.body_kernel = (body_force_kernel(case.dim, self.sw.kernel, self.sw.viscosity, self.sw.films)
                            if case.bodies else None)
        # thin films: the fluid's side labels, relabelled after each step (the integrator)
        moving = reference_shape(case) if case.structure is not None else None
        self.films = Films(case, moving) if self.sw.films else None
        self.times = PhaseTimes()

    @property
    def halo_fields(self) -> tuple:
        # not velv: the wall state computes it from the velocities, and refreshes the ghosts' copies after
        return (HALO_FIELDS + (("offset",) if self.mdbc else ()) + (("tau",) if self.sw.sps else ())
                + (("slide",) if self.sliding else ()) + (("side",) if self.films else ()))

    def neighbourhood(self, ps: ParticleSet, names, reorder: bool = True
                      ) -> tuple[dict, np.ndarray, np.ndarray | None, np.ndarray]:
        """Sort `ps` into canonical order (in place), fetch its ghosts, and return the fields `names` of
        owned + ghost particles merged in canonical order: (arrays, active = owned, perm or None, cell_start),
        the ROW_FIELDS among them as (d, n) rows. perm[i] is the owned index of merged particle i (ghosts past
        the owned count); None without ghosts.

        With ghosts, `reorder=False` leaves `ps` in its order: the merged order, in which the kernels sum, is
        canonical whatever the owned order, which only keeps memory access local (once a step is enough)."""
        t0 = time.perf_counter()
        grid = self.grid
        cell_start = None
        if reorder or not self.dec.has_ghosts:
            cell_start = self._sort_owned(ps, starts=not self.dec.has_ghosts)  # with ghosts: the merged sort's
        t1 = time.perf_counter()
        ghosts = self.dec.halo(ps, names)
        t2 = time.perf_counter()
        n_own = len(ps)
        perm = None
        if ghosts is None:
            if cell_start is None:  # the decomposition said there would be ghosts
                cell_start = self._sort_owned(ps)
            arr = {k: rows_of(ps[k]) if k in ROW_FIELDS else ps[k] for k in names}
            active = np.ones(n_own, np.bool_)
        else:
            perm, cell_start = sort_by_cell(ps["pos"], ps["gid"], grid, ghosts["pos"], ghosts["gid"])
            arr = _merged(ps, ghosts, names, perm)
            active = perm < n_own
        tm = self.times
        tm.neighbours += (t1 - t0) + (time.perf_counter() - t2)
        tm.halo += t2 - t1
        return arr, active, perm, cell_start

    def _sort_owned(self, ps: ParticleSet, starts: bool = True) -> np.ndarray | None:
        """Put `ps` in canonical order; returns its cell starts (if `starts`)."""
        order, cell_start = sort_by_cell(ps["pos"], ps["gid"], self.grid, starts=starts)
        if not is_identity(order):
            ps.permute(order)
        return cell_start

    def evaluate(self, ps: ParticleSet, reorder: bool = True, buffers: bool = True, bodies: bool = True) -> Rates:
        """Rates for the owned particles of `ps`, which this first sorts into canonical order (in place;
        see `neighbourhood` for `reorder`). `buffers`: extrapolate the open boundaries' buffer state (once a step
        is enough: the step's second evaluation keeps the first's). `bodies`: the fluid's forces on the body
        particles (rates.body), where the case has bodies."""
        case, grid = self.case, self.grid
        arr, active, perm, cell_start = self.neighbourhood(ps, self.halo_fields, reorder)
        n_own = len(ps)
        t3 = time.perf_counter()
        # the no-slip rule and the viscous terms see a sliding surface's velocity, the continuity and pressure
        # terms only the particles' motion: a surface sliding along itself pushes no fluid
        surface = self._surface_velocity(arr)
        if self.zones and buffers:   # before the walls: a wall beside a zone sees the buffers as fluid
            self._buffer_state(ps, arr, active, perm, cell_start)
        if self.mdbc:
            self._wall_state(ps, arr, surface, active, perm, cell_start)
        sw = self.sw
        X, V = arr["pos"], arr["vel"]
        VV = arr["velv"] if self.no_slip else surface
        n = X.shape[1]
        p, c = np.empty(n), np.empty(n)
        nm = case.numerics
        pressure_and_sound_speed(arr["rho"], case.fluid.rho0, nm.sound_speed, nm.gamma, nm.background_pressure, p, c)
        # outputs in the owned particles' order: the kernel writes row dest[i] for sorted particle i
        dest = np.arange(n_own) if perm is None else perm
        acc = np.zeros((n_own, case.dim))
        drho = np.zeros(n_own)
        signal = np.zeros(n_own)
        tau_new = np.zeros((n_own, sw.n_tau)) if sw.sps else _DUMMY2
        gradc = np.zeros((n_own, case.dim)) if sw.shifting else _DUMMY2
        divr = np.zeros(n_own) if sw.shifting else _DUMMY1
        with numba.parallel_chunksize(work_item_chunks(n, numba.get_num_threads())):
            # (a float32 kernel gets its copies of what its lanes read from the kernel's wrapper)
            self.kernel(X, V, VV, arr["rho"], arr["mass"], p, c, arr["kind"], self._sides(arr), active, dest,
                        arr["tau"] if sw.sps else _DUMMY2, X,
                        grid.origin, grid.cell, grid.ncell, cell_start, self.prm,
                        acc, drho, signal, tau_new, gradc, divr)
        rates = Rates(acc, drho, signal, tau_new if sw.sps else None,
                      gradc if sw.shifting else None, divr if sw.shifting else None)
        if self.body_kernel is not None and bodies:
            t4 = time.perf_counter()
            rates.body = body_pair_forces(self.body_kernel, ps["body"], arr, VV, p, c, self._sides(arr), active, dest,
                                          grid, cell_start, self.prm)
            self.times.body_forces += time.perf_counter() - t4
        tm = self.times
        tm.interaction += time.perf_counter() - t3
        tm.evaluations += 1
        return rates

    def _wall_state(self, ps, arr, surface, active, perm, cell_start):
        """mDBC: wall densities (and no-slip velocities, with the walls' surface velocities `surface`) from the
        fluid at their ghost nodes."""
        grid = self.grid
        rho_w = arr["rho"].copy()
        velv = arr["vel"].copy() if self.no_slip else arr["vel"]  # fluid: its own velocity
        self.wall_kernel(arr["pos"], arr["vel"], surface, arr["rho"], arr["mass"], arr["kind"], self._sides(arr),
                         active, arr["offset"], grid.origin, grid.cell, grid.ncell, cell_start, self.prm, rho_w, velv)
        self._keep_own(ps, arr, {"rho": rho_w, "velv": velv} if self.no_slip else {"rho": rho_w}, active, perm)

    def _buffer_state(self, ps, arr, active, perm, cell_start):
        """Inlet and outlet buffers: the density and velocity their zones extrapolate from the fluid."""
        t0 = time.perf_counter()
        grid, tm = self.grid, self.times
        rho_b, vel_b = arr["rho"].copy(), arr["vel"].copy()
        self.buffer_kernel(arr["pos"], arr["vel"], arr["rho"], arr["mass"], arr["kind"], active, self.zones.table,
                           grid.origin, grid.cell, grid.ncell, cell_start, self.prm, rho_b, vel_b)
        t1 = time.perf_counter()
        self._keep_own(ps, arr, {"rho": rho_b, "vel": vel_b}, active, perm)
        tm.buffer_state += t1 - t0
        tm.buffer_halo += time.perf_counter() - t1

    def _keep_own(self, ps, arr, new, active, perm):
        """Write the owned particles' rows of `new` (merged arrays by field, the ROW_FIELDS as (d, n) rows) into
        `ps`, and bring the merged arrays up to date with them, the ghosts' copies refreshed from their owners."""
        if perm is None:
            for k, v in new.items():
                ps[k][:] = v.T if k in ROW_FIELDS else v
            arr.update(new)
            return
        own = perm[active]
        for k, v in new.items():
            ps[k][own] = v[:, active].T if k in ROW_FIELDS else v[active]
        names = tuple(new)
        arr.update(_merged(ps, self.dec.refresh(ps, names), names, perm))

    def _sides(self, arr):
        """The film side labels of the merged particles (a placeholder without films)."""
        return arr["side"] if self.films else _DUMMY1

    def _surface_velocity(self, arr):
        """The velocity of every particle's surface as (dim, n) rows: the motion, plus a sliding wall's slide."""
        if not self.sliding:
            return arr["vel"]
        return arr["vel"] + arr["slide"]


_DUMMY1 = np.zeros(1)
_DUMMY2 = np.zeros((1, 1))


# A boundary particle's step time relative to a fluid particle's: it scans the same candidates but sums
# only the continuity term from its fluid neighbours (its kernel time against a fluid particle's:
# python -m benchmarks.boundary_cost, recorded in the README), plus the sorting and integration every
# particle costs.
BOUNDARY_COST = 0.25


def pair_cost_weights(kind: np.ndarray) -> np.ndarray:
    """Each particle's share of the pair-kernel work, for balancing slabs by work rather than by count."""
    return np.where(kind == Kind.FLUID, 1.0, BOUNDARY_COST)


def work_item_chunks(n: int, threads: int) -> int:
    """Chunks per dynamically scheduled work item of the pair kernel for n particles on `threads` threads."""
    n_chunks = -(-n // fluid.CHUNK)
    return max(1, min(CHUNKS_PER_ITEM, n_chunks // (MIN_ITEMS_PER_THREAD * max(threads, 1))))


def _merged(ps, ghosts, names, perm):
    """Owned and ghost rows in the merged canonical order perm (indices past the owned ones are ghosts),
    the ROW_FIELDS transposed."""
    return {k: gather(ps[k], perm, ghosts[k], transposed=k in ROW_FIELDS) for k in names}

