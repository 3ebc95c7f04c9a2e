"""Open boundaries at run time: the buffer particles' imposed velocity, and what crosses a zone's plane.

After each step (before migration), on each rank for the particles it owns:
  inlet buffer particle past the plane   -> fluid, and a new inlet buffer particle one zone thickness L behind it
  fluid particle back inside an inlet    -> deleted (backflow, counted)
  fluid particle past an outlet's plane  -> outlet buffer
  outlet buffer particle back upstream   -> fluid
  outlet buffer particle past the far side of its box -> deleted
  outlet buffer particle out of every outlet's box across the flow -> deleted (a stray, counted): it moves by the
      fluid's velocity, not by wall forces, and one drifting into a wall beside the outlet would leave the domain
Global ids: a build numbers the S inlet buffer particles last, base + k (psph.cases.build). Each is a slot that
always holds one buffer particle: when particle gid leaves it, the new one is gid + S. So slot k's particles are
base + g S + k for generations g = 0, 1, ...: unique for the run, made by whichever rank owns the particle that
left, the same on any number of ranks and across a restart. Every inlet particle of a column moves at the same
speed, so the new particle lands on the lattice site the column left free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from psph.cases.build import lattice_count
from psph.kinds import Kind
from psph.particles import ParticleSet
from psph.physics import buffers
from psph.zones.geometry import imposed_velocity, zone_geometries


@dataclass
class ZoneCounts:
    """Particles this rank made and deleted at the zones, over a run."""
    created: int = 0
    deleted: int = 0
    backflow: int = 0   # fluid that ran back into an inlet (deleted too, and counted in `deleted`)
    strays: int = 0     # outlet buffer that drifted out of its box across the flow (in `deleted` too)


class OpenBoundaries:
    def __init__(self, case, n_built: int):
        self.case = case
        self.zones = zone_geometries(case)
        dp = case.numerics.dp
        self.slots = sum(lattice_count(g.lo, g.hi, dp) for g in self.zones if g.inlet)
        self.base = n_built - self.slots   # the first inlet slot's id
        self.table = self._kernel_table()
        self.counts = ZoneCounts()
        self.seconds = 0.0   # wall seconds in `update` over a run (for the phase profile)

    def __bool__(self) -> bool:
        return bool(self.zones)

    def _kernel_table(self) -> np.ndarray:
        t = np.zeros((len(self.zones), buffers.N_Z))
        for g in self.zones:
            row = t[g.index]
            row[buffers.Z_AXIS] = g.axis
            row[buffers.Z_PLANE] = g.plane
            row[buffers.Z_RHO] = g.zone.density == "extrapolated"
            row[buffers.Z_VEL] = g.zone.velocity == "extrapolated"
            row[buffers.Z_LO:buffers.Z_LO + self.case.dim] = g.lo
            row[buffers.Z_HI:buffers.Z_HI + self.case.dim] = g.hi
        return t

    def prescribe(self, ps: ParticleSet, t: float) -> None:
        """Buffer particles of zones with an imposed velocity take it at time t."""
        for g in self.zones:
            if g.zone.velocity == "extrapolated":
                continue
            m = (ps["kind"] == g.kind) & g.in_buffer(ps["pos"])
            if m.any():
                ps["vel"][m] = imposed_velocity(self.case, g, ps["pos"][m], t)

    def update(self, ps: ParticleSet, t: float) -> None:
        """The crossings of the step that ended at t (module docstring), then the imposed velocities at t."""
        t0 = time.perf_counter()
        kind, pos = ps["kind"], ps["pos"]
        delete = np.zeros(len(ps), bool)
        new_kind = kind.copy()
        born = []
        in_an_outlet = np.zeros(len(ps), bool)
        for g in self.zones:
            xi = g.flow_coordinate(pos)
            across = g.across(pos)
            if g.inlet:
                entered = (kind == Kind.INLET) & across & (xi >= 0.0)
                back = (kind == Kind.FLUID) & across & (xi < 0.0) & (xi >= -g.thickness)
                new_kind[entered] = Kind.FLUID
                delete |= back
                self.counts.backflow += int(back.sum())
                if entered.any():
                    born.append(self._successors(ps, np.flatnonzero(entered), g))
            else:
                out = (kind == Kind.FLUID) & across & (xi >= 0.0)
                returned = (kind == Kind.OUTLET) & across & (xi < 0.0)
                gone = ((kind == Kind.OUTLET) | out) & across & (xi >= g.thickness)
                new_kind[out] = Kind.OUTLET
                new_kind[returned] = Kind.FLUID
                delete |= gone
                in_an_outlet |= across
        strays = (kind == Kind.OUTLET) & ~in_an_outlet
        delete |= strays
        self.counts.strays += int(strays.sum())
        ps["kind"][:] = new_kind
        n_deleted = int(delete.sum())
        if n_deleted:
            ps.fields = ps.take(~delete)
            self.counts.deleted += n_deleted
        for rows in born:
            ps.extend(rows)
            self.counts.created += len(rows["gid"])
        self.prescribe(ps, t)
        self.seconds += time.perf_counter() - t0

    def _successors(self, ps: ParticleSet, left: np.ndarray, g) -> dict:
        """The new inlet buffer particles behind those that left the inlet (`left`, indices into ps)."""
        rows = ps.take(left)   # copies
        rows["pos"][:, g.axis] -= g.direction * g.thickness
        rows["gid"] = rows["gid"] + self.slots
        rows["kind"] = np.full(len(left), Kind.INLET, rows["kind"].dtype)
        return rows
