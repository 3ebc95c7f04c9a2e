"""Where a zone's particles are and how fast they go: planes, the flow coordinate, the imposed profiles.

Along a zone's axis its flow coordinate is xi = direction (x_axis - plane), the plane being the box's side
that faces the fluid and `direction` the sign of the flow along the axis (into the fluid at an inlet, out at an
outlet). Inlet buffer particles have -L <= xi < 0 (L the box's thickness) and the fluid xi >= 0; outlet buffer
particles 0 <= xi < L and the fluid xi < 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from psph.kinds import Kind
from psph.zones.checks import buffer_layers, profile_axes, zone_tables


@dataclass(frozen=True)
class ZoneGeometry:
    index: int        # in the case's inlets followed by its outlets
    inlet: bool
    axis: int
    direction: int    # +1: the flow runs along +axis
    plane: float      # the box's side facing the fluid
    thickness: float  # L
    lo: np.ndarray
    hi: np.ndarray
    zone: object      # the config table

    @property
    def kind(self) -> int:
        return Kind.INLET if self.inlet else Kind.OUTLET

    def flow_coordinate(self, pos: np.ndarray) -> np.ndarray:
        return self.direction * (pos[:, self.axis] - self.plane)

    def across(self, pos: np.ndarray) -> np.ndarray:
        """Particles within the box's extent across the flow (on every axis but the zone's)."""
        inside = np.ones(len(pos), bool)
        for k in range(pos.shape[1]):
            if k != self.axis:
                inside &= (pos[:, k] >= self.lo[k]) & (pos[:, k] <= self.hi[k])
        return inside

    def in_buffer(self, pos: np.ndarray) -> np.ndarray:
        """Particles inside the buffer box (the fluid side of the plane excluded)."""
        xi = self.flow_coordinate(pos)
        lo, hi = (-self.thickness, 0.0) if self.inlet else (0.0, self.thickness)
        return self.across(pos) & (xi >= lo) & (xi < hi)


def zone_geometries(case) -> list[ZoneGeometry]:
    """The zones of a case: each the buffer_layers next to its plane, the rest of its box unused (a box thick
    enough for the coarsest spacing serves every finer one)."""
    out = []
    thickness = buffer_layers(case) * case.numerics.dp
    for index, (_, z, inlet) in enumerate(zone_tables(case)):
        a = z.axis
        direction = -z.side if inlet else z.side   # an inlet below the fluid feeds +axis, an outlet above takes it
        plane = z.max[a] if z.side < 0 else z.min[a]
        lo, hi = np.array(z.min, float), np.array(z.max, float)
        if z.side < 0:
            lo[a] = plane - thickness
        else:
            hi[a] = plane + thickness
        out.append(ZoneGeometry(index, inlet, a, direction, plane, thickness, lo, hi, z))
    return out


def ramp(zone, t: float) -> float:
    """(1 - cos(pi t / T)) / 2 up to the ramp time T, then 1."""
    if zone.ramp_time <= 0 or t >= zone.ramp_time:
        return 1.0
    return 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / zone.ramp_time))


def imposed_velocity(case, g: ZoneGeometry, pos: np.ndarray, t: float) -> np.ndarray:
    """The zone's velocity at pos (n, dim) and time t: its speed along the flow, uniform or parabolic
    (u = speed prod_k 6 s_k (1 - s_k) over the axes across the flow that do not wrap, s_k the position across
    the box: its mean over the box is the speed), times the ramp."""
    z = g.zone
    shape = np.ones(len(pos))
    if z.velocity == "parabolic":
        for k in profile_axes(case, z):
            s = (pos[:, k] - g.lo[k]) / (g.hi[k] - g.lo[k])
            shape *= 6.0 * s * (1.0 - s)
    vel = np.zeros_like(pos)
    vel[:, g.axis] = g.direction * z.speed * ramp(z, t) * shape
    return vel


def build_order(geometries: list[ZoneGeometry]) -> list[ZoneGeometry]:
    """Outlets, then inlets: the inlet buffer particles take the last ids of a build."""
    return [g for g in geometries if not g.inlet] + [g for g in geometries if g.inlet]
