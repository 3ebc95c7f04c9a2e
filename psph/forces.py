"""Forces and moments the fluid exerts on bodies: the reduction a body calls for its loads.

Each owned wall particle of a body carries the force the fluid exerts on it (psph.physics.body_forces: the
pair terms that move the fluid, pressure and viscous parts apart). `BodyForces.reduce` gathers those of
every rank on every rank, orders them by global id, and sums each component with math.fsum: a correctly
rounded sum, so a body's load has the same bits on any number of ranks (a float allreduce adds in an order
that depends on the ranks). The moment about the body's moment_centre x_c is sum_b (x_b - x_c) x F_b (2D:
its z component). Where the body gives references, C_D = 2 F . e_D / (rho U^2 D) and C_L likewise along the
lift axis; in 3D D is replaced by the reference area A (C = 2 F / (rho U^2 A), the usual wing and bluff-body
convention). 2D forces are per metre of span (N/m), 2D moments N m/m.

Only body particles travel, so a reduction costs little; it is collective (every rank calls it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from psph.physics.body_forces import BodyPairForces

AXES = "xyz"


@dataclass(frozen=True)
class BodyLoad:
    """The fluid's load on one body at the time of an evaluation. force = pressure + viscous (to round-off);
    moment: (m_x, m_y, m_z) about the body's moment_centre (2D: (0, 0, m_z)); cd, cl: None without references."""
    name: str
    time: float
    force: tuple
    pressure: tuple
    viscous: tuple
    moment: tuple
    cd: float | None = None
    cl: float | None = None


class BodyForces:
    """The loads of a case's bodies (case.bodies, numbered k + 1 in the particles' `body` field)."""

    def __init__(self, case, decomposition):
        self.dim = case.dim
        self.dec = decomposition
        self.bodies = case.bodies
        self.centres = [np.array(b.moment_centre, float) for b in case.bodies]
        self.scales = [_coefficient_scale(case, b) for b in case.bodies]

    @property
    def names(self) -> tuple:
        return tuple(b.name for b in self.bodies)

    def reduce(self, local: BodyPairForces | None) -> dict[str, BodyLoad] | None:
        """Every body's load from each rank's owned body particles at one evaluation (collective); None if no
        rank has evaluated yet."""
        parts = [p for p in self.dec.allgather(local) if p is not None]
        if not parts:
            return None
        gid = np.concatenate([p.gid for p in parts])
        order = np.argsort(gid, kind="stable")
        body, pos, force, pressure, viscous = (np.concatenate([getattr(p, k) for p in parts])[order]
                                               for k in ("body", "pos", "force", "pressure", "viscous"))
        loads = {}
        for k, b in enumerate(self.bodies):
            mine = body == k + 1
            f = _sums(force[mine])
            moment = _sums(_moments(pos[mine] - self.centres[k], force[mine]))
            cd = cl = None
            if self.scales[k]:
                cd = f[AXES.index(b.drag_axis)] / self.scales[k]
                cl = f[AXES.index(b.lift_axis)] / self.scales[k]
            loads[b.name] = BodyLoad(name=b.name, time=parts[0].time, force=f, pressure=_sums(pressure[mine]),
                                     viscous=_sums(viscous[mine]), moment=moment, cd=cd, cl=cl)
        return loads


def _sums(rows: np.ndarray) -> tuple:
    """Each column's correctly rounded sum (math.fsum): the same whatever the order of the rows."""
    return tuple(math.fsum(rows[:, a]) for a in range(rows.shape[1]))


def _moments(r: np.ndarray, f: np.ndarray) -> np.ndarray:
    """r x f per row, as (m, 3) (2D: only the z column is not zero)."""
    if r.shape[1] == 2:
        out = np.zeros((len(r), 3))
        out[:, 2] = r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]
        return out
    return np.cross(r, f)


def _coefficient_scale(case, body) -> float:
    """rho U^2 D / 2 (3D: rho U^2 A / 2), or 0 without references."""
    if not body.coefficients:
        return 0.0
    rho = body.reference_density or case.fluid.rho0
    size = body.reference_length if case.dim == 2 else body.reference_area
    return 0.5 * rho * body.reference_speed ** 2 * size
