"""The stability guard: after each step, stop a run that has left the physical regime.

It names the step, time, the worst particle (by global id) and the likely cause, so the user
knows which setting to change instead of reading garbage from the output.
"""

from __future__ import annotations

import numpy as np

from psph.errors import SimulationDiverged
from psph.kinds import Kind


class StabilityGuard:
    def __init__(self, case, decomposition):
        self.case = case
        self.dec = decomposition
        self.rho0 = case.fluid.rho0
        self.band = case.numerics.density_band
        self.lo = np.asarray(case.domain.min, float)
        self.hi = np.asarray(case.domain.max, float)
        self.periodic = np.array(case.periodic, bool)
        self.dt_first = None

    def check(self, ps, step: int, t: float, dt: float) -> None:
        problem = self._local_problem(ps, dt)
        problems = self.dec.allgather(problem)
        problems = [p for p in problems if p]
        if problems:
            raise SimulationDiverged(f"step {step}, t = {t:.6g} s: {problems[0]}")

    def state_problem(self, ps) -> str:
        """The first thing wrong with a state on any rank ('' if nothing is): the same on every rank."""
        return next((p for p in self.dec.allgather(self._state_problem(ps)) if p), "")

    def _local_problem(self, ps, dt: float) -> str:
        num = self.case.numerics
        if not np.isfinite(dt) or dt <= 0:
            return f"time step is {dt!r}: accelerations are not finite (likely cause: a blown-up particle pair)"
        if self.dt_first is None:
            self.dt_first = dt
        elif dt < num.dt_floor * self.dt_first:
            return (f"time step collapsed to {dt:.3g} s ({dt / self.dt_first:.2e} of the first step; "
                    f"likely cause: particles crushed together or a sound speed too low; "
                    f"try a smaller numerics.cfl or a larger numerics.sound_speed)")
        return self._state_problem(ps)

    def _state_problem(self, ps) -> str:
        gid = ps["gid"]
        for name in ("pos", "vel", "rho"):
            v = ps[name]
            bad = ~np.isfinite(v if v.ndim == 1 else v.sum(axis=1))
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                return (f"{name} of particle {int(gid[i])} is not finite (NaN or infinite; likely cause: "
                        f"an unstable time step, try a smaller numerics.cfl)")
        fl = ps["kind"] == Kind.FLUID
        ratio = ps["rho"][fl] / self.rho0
        lo, hi = self.band
        out = (ratio < lo) | (ratio > hi)
        if out.any():
            k = int(np.flatnonzero(out)[0])
            i = int(np.flatnonzero(fl)[k])
            return (f"density of particle {int(gid[i])} is {ratio[k]:.4f} rho0, outside numerics.density_band "
                    f"{list(self.band)} (likely cause: a sound speed too low for the flow, or a particle "
                    f"pushed through a wall; raise numerics.sound_speed or lower numerics.cfl)")
        pos = ps["pos"]
        outside = np.any(((pos < self.lo) | (pos > self.hi)) & ~self.periodic, axis=1)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            return (f"particle {int(gid[i])} ({Kind(int(ps['kind'][i])).name.lower()}) left the domain at "
                    f"{np.round(pos[i], 6).tolist()} (likely cause: a leaking or missing wall, or a domain too "
                    f"small; check [[walls]] and [domain])")
        return ""
