"""The checks of a case's [[inlets]] and [[outlets]] that need more than one key: geometry, flow direction,
and what the rest of the case must be for buffers to work."""

from __future__ import annotations

import math

from psph.errors import CaseError


def zone_tables(case):
    """(path, zone, is_inlet) for every zone of the case, inlets first."""
    return ([(f"inlets[{i}]", z, True) for i, z in enumerate(case.inlets)]
            + [(f"outlets[{i}]", z, False) for i, z in enumerate(case.outlets)])


def thickness(case, zone) -> float:
    return zone.max[zone.axis] - zone.min[zone.axis]


def check_zones(case) -> None:
    from psph.config import _check_box, _overlap, _regions_meet, _wall_boxes

    zones = zone_tables(case)
    if not zones:
        return
    dim, num = case.dim, case.numerics
    if num.integrator != "symplectic":
        raise CaseError("numerics.integrator", "must be 'symplectic' with [[inlets]] or [[outlets]]",
                        "the Verlet integrator keeps a previous state that particles made or deleted in a step "
                        "do not have: use integrator = 'symplectic'")
    for path, z, inlet in zones:
        _check_box(path, z.min, z.max, dim)
        _check_zone(case, path, z, inlet)
    for i, (path, z, _) in enumerate(zones):
        box = ((tuple(z.min), tuple(z.max)), None)
        for j, w in enumerate(case.walls):
            if _regions_meet(box, _wall_boxes(case, w), dim, 0.25 * num.dp):
                raise CaseError(path, f"overlaps the particles of walls[{j}]",
                                "a zone holds fluid only: let the walls run beside it, not through it")
        for other_path, other, _ in zones[:i]:
            if _overlap(z, other, dim):
                raise CaseError(path, f"overlaps {other_path}", "make the zones' boxes disjoint")
        for j, b in enumerate(case.fluid.blocks):
            if _overlap(z, b, dim):
                raise CaseError(path, f"overlaps fluid.blocks[{j}]",
                                "the zone makes its own particles: end the fluid block at the zone's plane")


def _check_zone(case, path, z, inlet):
    dim, num = case.dim, case.numerics
    kind = "inlet" if inlet else "outlet"
    a = z.axis
    if a >= dim:
        raise CaseError(f"{path}.face", f"{z.face!r} is not a side of a {dim}D case", "use an x or y side")
    if case.periodic[a]:
        raise CaseError(f"{path}.face", f"an {kind} on {'xyz'[a]}, a periodic axis", f"an {kind} needs an axis "
                        f"that does not wrap: make domain.periodic false along {'xyz'[a]}, or put it on another side")
    for k in range(dim):
        if z.min[k] < case.domain.min[k] - 1e-12 or z.max[k] > case.domain.max[k] + 1e-12:
            raise CaseError(path, f"lies outside the domain along axis {k}", "enlarge [domain] or move the zone")
    depth, need = z.max[a] - z.min[a], buffer_layers(case) * num.dp
    if depth < need * (1 - 1e-9):
        raise CaseError(path, f"is {depth:.4g} m thick along {'xyz'[a]}, thinner than the kernel support: its "
                              f"buffer takes {buffer_layers(case)} particle layers ({need:.4g} m) next to the fluid",
                        f"make it at least {need:.4g} m thick (or more, for coarser --dp)")
    if inlet and z.velocity == "extrapolated":
        raise CaseError(f"{path}.velocity", "an inlet imposes its velocity", "use 'uniform' or 'parabolic'")
    if z.velocity != "extrapolated" and not z.speed > 0:
        where = "out of the inlet" if inlet else "into the outlet"
        raise CaseError(f"{path}.speed", f"is {z.speed:g} m/s: that flow runs {where}",
                        f"give a positive speed along the flow (the {kind}'s face {z.face!r} says the direction)")
    if z.velocity == "parabolic" and not profile_axes(case, z):
        raise CaseError(f"{path}.velocity", "'parabolic' needs a side across the flow that does not wrap",
                        "every axis across the flow is periodic: use 'uniform'")


def buffer_layers(case) -> int:
    """Particle layers of a buffer: enough to fill a kernel support 2h (as a wall's)."""
    return math.ceil(2 * case.h / case.numerics.dp - 1e-9)


def profile_axes(case, zone) -> tuple:
    """The axes across a zone's flow along which a parabolic profile varies: those that do not wrap."""
    return tuple(k for k in range(case.dim) if k != zone.axis and not case.periodic[k])


def profile_peak(case, zone) -> float:
    """The largest speed of a zone's profile over its mean speed: 1.5 per parabolic axis."""
    return 1.5 ** len(profile_axes(case, zone)) if zone.velocity == "parabolic" else 1.0
