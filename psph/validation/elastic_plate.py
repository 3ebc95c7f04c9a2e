"""A water column on an elastic plate clamped at both ends (the case elastic-plate-hydrostatic): the plate's
mid-span deflection against the static deflection of a clamped-clamped beam under a uniform load,
    w = q L^4 / (384 E I),  q = rho_f g H + rho_s t g  (per metre of width),
with H the water's depth (the fluid lattice's top above the plate's top face), t the plate's thickness and E I its
beam stiffness per metre (the case gives the plane-strain modulus E / (1 - nu^2), so E I is the plate's D). The
deflection is averaged over the run's second half (the plate rings about its static shape at first), and every
fluid particle must stay above the plate.
"""

from __future__ import annotations

import numpy as np

from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, Observer, _lattice_box, late_part

STEADY_WINDOW = 0.5


class ElasticPlateObserver(Observer):
    columns = ("mid_deflection",)

    def __init__(self, case):
        super().__init__(case)
        self.structure = None
        s = case.structure.solid
        self.top = s.origin[1] + s.thickness
        self.mid_x = s.origin[0] + 0.5 * s.length
        self.reference = None

    def attach(self, structure):
        """The coupled structure (psph.coupling.structure.CoupledStructure), on every rank."""
        self.structure = structure
        ref = structure.rest
        self.mid = int(np.argmin(np.abs(ref[:, 0] - self.mid_x)))
        self.reference = ref[self.mid]

    def _row(self, t, fields, reduce):
        if self.structure is None:
            return {"mid_deflection": NAN}
        return {"mid_deflection": float(self.structure.points[self.mid, 1] - self.reference[1])}

    def analytic_deflection(self) -> float:
        case = self.case
        s = case.structure.solid
        g = float(np.linalg.norm(case.gravity))
        _, hi = _lattice_box(case.fluid.blocks, case.numerics.dp)
        depth = float(hi[1]) - self.top
        q = case.fluid.rho0 * g * depth + s.density * s.thickness * g
        ei = s.youngs_modulus * s.width * s.thickness ** 3 / 12.0
        return -q * s.length ** 4 / (384.0 * ei)

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        fluid = fields["kind"] == Kind.FLUID
        below = int(np.count_nonzero(fields["pos"][fluid, 1] < self.top))
        out = {"particles_below_plate": float(below)}
        times, w = self.series("t"), self.series("mid_deflection")
        if len(times) >= 4:
            late = late_part(times, STEADY_WINDOW)
            mean, ref = float(np.mean(w[late])), self.analytic_deflection()
            out.update(mid_deflection=mean, analytic_deflection=ref, deflection_error=abs(mean - ref) / abs(ref))
        return out

    def comparison(self, t, fields):
        times, w = self.series("t"), self.series("mid_deflection")
        if not len(times):
            return []
        ends = np.array([times[0], times[-1]])
        return [Panel("plate mid-span deflection", "t (s)", "w (um)", (
            Curve("psph", times, 1e6 * w),
            Curve("q L^4 / (384 E I)", ends, np.full(2, 1e6 * self.analytic_deflection()), reference=True)))]
