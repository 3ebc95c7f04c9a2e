"""The empty wind tunnel: a uniform stream through an inlet and an outlet must stay uniform."""

from __future__ import annotations

import math

import numpy as np

from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, Observer

MIDDLE = 0.8   # the share of the tunnel's length, centred, whose flow is judged


class WindTunnelObserver(Observer):
    """Wind of speed U along the inlet's axis through an empty box, periodic across. At the end of the run, over
    the fluid in the middle 80 % of the length: the mean speed's error and the largest velocity deviation, both
    over U; over all the fluid, the largest density deviation from rho0; the change of the particle count from
    the start; and against holes, the fewest neighbours (all kinds, within 2h) of a fluid particle within 2h of the
    inlet's plane over the bulk's median (1: as dense as the bulk). A column records the count."""

    columns = ("fluid_particles",)

    def __init__(self, case):
        super().__init__(case)
        inlet = case.inlets[0]
        self.U, self.axis = inlet.speed, inlet.axis
        self.direction = 1 if inlet.face[0] == "-" else -1
        self.plane = inlet.max[self.axis] if self.direction > 0 else inlet.min[self.axis]
        blocks = case.fluid.blocks
        self.lo = min(b.min[self.axis] for b in blocks)
        self.hi = max(b.max[self.axis] for b in blocks)
        self.n_start = None

    def _row(self, t, fields, reduce):
        n = reduce.sum(float(np.sum(fields["kind"] == Kind.FLUID)))
        if self.n_start is None:
            self.n_start = n
        return {"fluid_particles": n}

    def _middle(self, fields):
        x = fields["pos"][:, self.axis]
        margin = 0.5 * (1 - MIDDLE) * (self.hi - self.lo)
        return (fields["kind"] == Kind.FLUID) & (x > self.lo + margin) & (x < self.hi - margin)

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        fluid = fields["kind"] == Kind.FLUID
        middle = self._middle(fields)
        if not middle.any():
            return {}
        wind = np.zeros(self.case.dim)
        wind[self.axis] = self.direction * self.U
        v = fields["vel"][middle]
        rho0 = self.case.fluid.rho0
        counts = self.series("fluid_particles")
        return {"mean_speed_error": float(abs(np.mean(v[:, self.axis]) * self.direction - self.U) / self.U),
                "velocity_deviation": float(np.max(np.linalg.norm(v - wind, axis=1)) / self.U),
                "density_deviation": float(np.max(np.abs(fields["rho"][fluid] / rho0 - 1.0))),
                "particle_count_change": float(abs(counts[-1] - counts[0]) / counts[0]) if len(counts) else NAN,
                "inlet_neighbours_over_bulk": self._inlet_neighbours(fields)}

    def _inlet_neighbours(self, fields) -> float:
        from scipy.spatial import cKDTree

        case = self.case
        pos = fields["pos"]
        lo = np.array(case.domain.min, float)
        span = np.array(case.domain.max, float) - lo
        box = np.where(case.periodic, span, 3.0 * span)
        inside = np.clip(pos - lo, 0.0, np.nextafter(box, 0.0))
        tree = cKDTree(inside, boxsize=box)
        fluid = fields["kind"] == Kind.FLUID
        xi = self.direction * (pos[:, self.axis] - self.plane)
        near = fluid & (xi >= 0) & (xi < 2 * case.h)
        bulk = self._middle(fields)
        if not near.any() or not bulk.any():
            return NAN
        count = tree.query_ball_point(inside[near | bulk], 2 * case.h, return_length=True)
        at_inlet = count[near[near | bulk]]
        in_bulk = count[bulk[near | bulk]]
        return float(at_inlet.min() / np.median(in_bulk))

    def comparison(self, t, fields):
        fluid = fields["kind"] == Kind.FLUID
        if not fluid.any():
            return []
        x = fields["pos"][fluid, self.axis]
        u = fields["vel"][fluid, self.axis] * self.direction / self.U
        edges = np.linspace(self.lo, self.hi, 41)
        which = np.clip(np.digitize(x, edges) - 1, 0, 39)
        mean = np.array([u[which == k].mean() if (which == k).any() else math.nan for k in range(40)])
        centres = 0.5 * (edges[1:] + edges[:-1])
        axis = "xyz"[self.axis]
        return [Panel(f"wind speed along the tunnel, t = {t:.3g} s", f"{axis} (m)", "u / U", (
                    Curve("psph, one dot per particle", x, u, points=True),
                    Curve("psph, mean over slices", centres, mean),
                    Curve("the wind", np.array([self.lo, self.hi]), np.ones(2), reference=True)))]
