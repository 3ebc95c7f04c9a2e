"""A water column on a clamped membrane (the case membrane-hydrostatic-3d): the film's centre sag against the same
film, alone, in static equilibrium under the column's pressure rho g H (psph.solid's membrane, itself within 0.3 %
of Foppl's equations at this load: the case membrane-square). The coupled film carries the water's weight where
the water stands, rho g (H + w - w_mean) (the column deepens where the film sags, its volume kept): about 1 % more
sag at the centre than under the uniform rho g H, which the comparison leaves in. H is the column's depth above
the film's top face. The sag is averaged over the run's second half (the column rings about its static state at
first), and every fluid particle must stay above the film (its side label that of the top face).
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, Observer, _lattice_box, late_part

STEADY_WINDOW = 0.5


class MembraneColumnObserver(Observer):
    columns = ("centre_sag",)

    def __init__(self, case):
        super().__init__(case)
        self.structure = None

    def attach(self, structure):
        """The coupled structure (psph.coupling.structure.CoupledStructure), on every rank."""
        self.structure = structure
        self.centre = int(np.argmin(np.linalg.norm(structure.rest[:, :2], axis=1)))   # the film's centre node

    def _row(self, t, fields, reduce):
        if self.structure is None:
            return {"centre_sag": NAN}
        return {"centre_sag": float(self.structure.points[self.centre, 2] - self.structure.rest[self.centre, 2])}

    def depth(self) -> float:
        """The column's depth above the film's top face (half its thickness above the mid-surface, z = 0)."""
        top = _lattice_box(self.case.fluid.blocks, self.case.numerics.dp)[1][2]
        return float(top - 0.5 * self.case.structure.membrane.thickness)

    def dry_sag(self) -> float:
        """The film's centre sag alone under rho g H, static (negative: downwards)."""
        return _dry_sag(self.case.structure, self.case.fluid.rho0 * float(np.linalg.norm(self.case.gravity))
                        * self.depth())

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        fluid = fields["kind"] == Kind.FLUID
        side = fields.get("side", np.ones(len(fluid)))
        out = {"particles_below_film": float(np.count_nonzero(side[fluid] < 0.0))}
        times, w = self.series("t"), self.series("centre_sag")
        if len(times) >= 4:
            late = late_part(times, STEADY_WINDOW)
            mean, ref = float(np.mean(w[late])), self.dry_sag()
            out.update(centre_sag=mean, dry_centre_sag=ref, sag_error=abs(mean - ref) / abs(ref))
        return out

    def comparison(self, t, fields):
        times, w = self.series("t"), self.series("centre_sag")
        if not len(times):
            return []
        ends = np.array([times[0], times[-1]])
        return [Panel("membrane centre sag", "t (s)", "w (mm)", (
            Curve("psph", times, 1e3 * w),
            Curve("the film alone under rho g H", ends, np.full(2, 1e3 * self.dry_sag()), reference=True)))]


@functools.lru_cache(maxsize=4)
def _dry_sag(structure, pressure: float) -> float:
    from psph.solid.build import build_model
    from psph.solid.integrate import solve_static

    alone = replace(structure, membrane=replace(structure.membrane, pressure=pressure))
    model = build_model(alone)
    u, _ = solve_static(model.structure, load_steps=6)
    centre = int(np.argmin(np.linalg.norm(model.structure.X[:, :2], axis=1)))
    return -float(u.reshape(-1, 3)[centre, 2])   # the pressure pushes along +z; the water's weight along -z
