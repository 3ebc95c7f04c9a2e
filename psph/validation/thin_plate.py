"""A film between two water depths (the cases thin-plate-hydrostatic and its 3D twin, periodic across the width):
the force it holds, the pressure on each face, and whether any particle went through it.

With water H1 deep on the film's -side and H2 on its +side (the tops of the fluid blocks' lattices), the
horizontal force per metre of width is rho g (H1^2 - H2^2) / 2 towards +x for a film along +y (in 3D, times the
film's width along z), and each face's
pressure is rho g (H - y) in its own water. The film's first layer of wall particles on each face carries the
pressure its mDBC ghost node extrapolates from that face's fluid: compared below the surface's kernel
truncation (y < H - 2h), as an rms error relative to rho g H.
"""

from __future__ import annotations

import numpy as np

from psph.coupling.films import Films, film_points, film_walls
from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, BodyLoadObserver, _lattice_box, _tait_pressure, late_part

STEADY_WINDOW = 0.5   # the last half of the run is averaged: the start's acoustic ringing left out


class ThinPlateObserver(BodyLoadObserver):
    """The first film of the case, its first body's loads, the fluid blocks on either face."""

    def __init__(self, case):
        super().__init__(case)
        _, self.wall = film_walls(case)[0]
        pts = film_points(self.wall)
        self.x_film = float(pts[0, 0])
        self.g = float(np.linalg.norm(case.gravity))
        # the force is per metre of width in 2D; a 3D film (its normal along x) holds it over its width along z
        self.width = float(np.ptp(pts[:, 2])) if case.dim == 3 else 1.0
        self.films = Films(case)
        self.films.reach = np.inf   # a side for every particle: the nearest film point's
        dp = case.numerics.dp
        # (side label, depth, gid range) of each block: blocks come first in build order, in case order
        self.blocks, first = [], 0
        for b in case.fluid.blocks:
            lo, hi = _lattice_box([b], dp)
            count = int(np.prod(np.maximum(np.round((np.array(b.max) - np.array(b.min)) / dp), 1)))
            centre = 0.5 * (lo + hi)
            self.blocks.append((self._side(centre[None, :])[0], float(hi[1]), first, first + count))
            first += count
        self.depth = {side: depth for side, depth, _, _ in self.blocks}
        self.floor = float(_lattice_box(case.fluid.blocks, dp)[0][1])   # the film's layers below it are in the floor

    def _side(self, pos):
        side = np.zeros(len(pos))
        self.films.labels(np.asarray(pos, float), np.ones(len(pos), np.bool_), side)
        return side

    def reference_force(self) -> float:
        """rho g (H_-^2 - H_+^2) / 2 per metre of width (times the width in 3D): the -side's water pushes towards +x
        (a film along +y)."""
        rho = self.case.fluid.rho0
        return 0.5 * rho * self.g * (self.depth.get(-1.0, 0.0) ** 2 - self.depth.get(1.0, 0.0) ** 2) * self.width

    def metrics(self, t, fields):
        out = {"particles_crossed": float(self._crossed(fields))}
        times, fx, _ = self.history()
        ref = self.reference_force()
        if len(times) >= 4:
            late = late_part(times, STEADY_WINDOW)
            mean = float(np.mean(fx[late]))
            out.update(reference_fx=ref, mean_fx=mean, force_error=abs(mean - ref) / abs(ref))
        for side, name in ((-1.0, "minus"), (1.0, "plus")):
            out[f"face_pressure_error_{name}"] = self._face_error(fields, side)
        return out

    def _crossed(self, fields) -> int:
        """Fluid particles now on the other face from the block they started in."""
        fluid = fields["kind"] == Kind.FLUID
        gid, side = fields["gid"][fluid], self._side(fields["pos"][fluid])
        crossed = 0
        for start, _, lo, hi in self.blocks:
            mine = (gid >= lo) & (gid < hi)
            crossed += int(np.count_nonzero(mine & (side == -start)))
        return crossed

    def _face(self, fields, side):
        """(height, pressure, reference) of the first layer of wall particles serving the face `side`, below the
        surface's kernel truncation."""
        case, dp = self.case, self.case.numerics.dp
        depth = self.depth.get(side)
        if depth is None:
            return None
        x, y = fields["pos"][:, 0], fields["pos"][:, 1]
        first = ((fields["kind"] == Kind.WALL) & (fields.get("side", np.zeros(len(x))) == side)
                 & (np.abs(np.abs(x - self.x_film) - 0.5 * dp) < 1e-6 * dp) & (y > self.floor)
                 & (y < depth - 2 * case.h))
        num = case.numerics
        p = _tait_pressure(fields["rho"][first], case.fluid.rho0, num.sound_speed, num.gamma)
        return y[first], p, case.fluid.rho0 * self.g * (depth - y[first])

    def _face_error(self, fields, side) -> float:
        face = self._face(fields, side)
        if face is None or not len(face[0]):
            return NAN
        _, p, ref = face
        return float(np.sqrt(np.mean((p - ref) ** 2)) / (self.case.fluid.rho0 * self.g * self.depth[side]))

    def comparison(self, t, fields):
        panels = []
        times, fx, _ = self.history()
        if len(times):
            ends = np.array([times[0], times[-1]])
            panels.append(Panel("force on the film", "t (s)", "fx (N/m)" if self.case.dim == 2 else "fx (N)", (
                Curve("psph", times, fx),
                Curve("rho g (H1^2 - H2^2) / 2", ends, np.full(2, self.reference_force()), reference=True))))
        curves = []
        for side, label in ((-1.0, "deep face"), (1.0, "shallow face")):
            face = self._face(fields, side)
            if face is not None and len(face[0]):
                y, p, ref = face
                order = np.argsort(y)
                curves += [Curve(f"psph, {label}", y[order], p[order]),
                           Curve(f"rho g (H - y), {label}", y[order], ref[order], reference=True)]
        if curves:
            panels.append(Panel("pressure on the film's faces", "y (m)", "p (Pa)", tuple(curves)))
        return panels
