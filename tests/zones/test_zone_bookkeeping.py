"""Inlet and outlet bookkeeping: what crosses a plane changes kind, new inlet particles take the slot's next id
one zone thickness behind, buffers past the outlet and backflow into the inlet are deleted."""

import numpy as np
import pytest

from psph.cases.build import build_particles, count_particles
from psph.config import load_toml, parse_case
from psph.kinds import Kind
from psph.zones.runtime import OpenBoundaries
from psph.zones.geometry import ramp, zone_geometries
from tunnel import ACROSS, LENGTH, OUTLET_PLANE, tunnel_toml

L = 0.04   # 4 layers of 0.01


@pytest.fixture
def tunnel():
    case = parse_case(load_toml(tunnel_toml()))
    return case, build_particles(case), OpenBoundaries(case, count_particles(case))


def test_build_numbers_inlet_slots_last(tunnel):
    case, ps, zones = tunnel
    kind, gid = ps["kind"], ps["gid"]
    assert np.bincount(kind).tolist() == [LENGTH * ACROSS, 0, 4 * ACROSS, 4 * ACROSS]
    assert zones.slots == 4 * ACROSS and zones.base == len(ps) - 4 * ACROSS
    assert (gid[kind == Kind.INLET] >= zones.base).all() and (gid[kind != Kind.INLET] < zones.base).all()
    assert len(ps) == count_particles(case)
    inlet = zone_geometries(case)[0]
    assert inlet.thickness == pytest.approx(L) and inlet.plane == 0.0 and inlet.direction == 1


def test_crossing_the_inlet_plane_makes_fluid_and_a_successor(tunnel):
    case, ps, zones = tunnel
    inlet = ps["kind"] == Kind.INLET
    ps["pos"][inlet, 0] += 0.5 * L          # the two downstream layers cross the plane
    before = {int(g): ps["pos"][i].copy() for i, g in enumerate(ps["gid"]) if inlet[i]}
    zones.update(ps, 0.0)
    kind, gid, pos = ps["kind"], ps["gid"], ps["pos"]
    assert len(np.unique(gid)) == len(gid)
    assert zones.counts.created == 2 * ACROSS and zones.counts.deleted == 0
    for g, x in before.items():
        i = int(np.flatnonzero(gid == g)[0])
        if x[0] >= 0.0:   # crossed: fluid, and its successor gid + S one thickness behind, in the buffer
            assert kind[i] == Kind.FLUID
            j = int(np.flatnonzero(gid == g + zones.slots)[0])
            assert kind[j] == Kind.INLET
            assert pos[j, 0] == pytest.approx(x[0] - L) and pos[j, 1] == x[1]
        else:
            assert kind[i] == Kind.INLET and g + zones.slots not in gid
    assert (kind == Kind.INLET).sum() == 4 * ACROSS   # every slot holds one buffer particle
    # the successors sit on the lattice sites the column left: no two particles closer than dp
    p = pos[kind == Kind.INLET]
    d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(len(p))
    assert d.min() == pytest.approx(0.01)


def test_outlet_takes_fluid_in_and_deletes_past_its_far_side(tunnel):
    case, ps, zones = tunnel
    fluid, outlet = ps["kind"] == Kind.FLUID, ps["kind"] == Kind.OUTLET
    last_column = fluid & (ps["pos"][:, 0] > OUTLET_PLANE - 0.01)
    ps["pos"][last_column, 0] += 0.01              # into the outlet: buffer now
    ps["pos"][outlet & (ps["pos"][:, 0] > OUTLET_PLANE + 0.03), 0] += 0.01   # the last outlet layer past the far side
    n = len(ps)
    zones.update(ps, 0.0)
    assert zones.counts.deleted == ACROSS and len(ps) == n - ACROSS
    assert (ps["kind"] == Kind.OUTLET).sum() == 4 * ACROSS
    assert (ps["pos"][ps["kind"] == Kind.OUTLET, 0] < OUTLET_PLANE + L).all()


def test_outlet_buffer_that_drifts_out_of_its_box_across_the_flow_is_deleted_and_counted(tunnel):
    """Buffer moves with the fluid's extrapolated velocity, not by wall forces: one that drifted beside the box
    (into a wall's layers, in a channel) would otherwise leave the domain and stop the run."""
    case, ps, zones = tunnel
    outlet = ps["kind"] == Kind.OUTLET
    bottom = outlet & (ps["pos"][:, 1] < 0.01)
    ps["pos"][bottom, 1] = -0.002                    # below the box, still short of its far side
    fluid_below = (ps["kind"] == Kind.FLUID) & (ps["pos"][:, 1] < 0.01) & (ps["pos"][:, 0] < 0.1)
    ps["pos"][fluid_below, 1] = -0.002               # fluid there is no outlet's business
    n = len(ps)
    zones.update(ps, 0.0)
    assert zones.counts.strays == 4 and zones.counts.deleted == 4 and len(ps) == n - 4
    assert (ps["kind"][ps["pos"][:, 1] < 0] == Kind.FLUID).all()


def test_backflow_into_the_inlet_is_deleted_and_counted(tunnel):
    case, ps, zones = tunnel
    first_column = (ps["kind"] == Kind.FLUID) & (ps["pos"][:, 0] < 0.01)
    ps["pos"][first_column, 0] -= 0.006
    zones.update(ps, 0.0)
    assert zones.counts.backflow == ACROSS and zones.counts.deleted == ACROSS
    assert not ((ps["kind"] == Kind.FLUID) & (ps["pos"][:, 0] < 0)).any()


def test_outlet_buffer_that_flows_back_is_fluid_again(tunnel):
    case, ps, zones = tunnel
    first = (ps["kind"] == Kind.OUTLET) & (ps["pos"][:, 0] < OUTLET_PLANE + 0.01)
    ps["pos"][first, 0] -= 0.006
    zones.update(ps, 0.0)
    back = ps["pos"][:, 0] < OUTLET_PLANE
    assert (ps["kind"][back] != Kind.OUTLET).all() and zones.counts.deleted == 0


def test_imposed_velocity_ramps_and_profiles():
    case = parse_case(load_toml(tunnel_toml().replace('speed = 1.0', 'speed = 1.0\nramp_time = 2.0\n'
                                                      'velocity = "uniform"')))
    z = case.inlets[0]
    assert ramp(z, 0.0) == 0.0 and ramp(z, 1.0) == pytest.approx(0.5) and ramp(z, 2.0) == ramp(z, 5.0) == 1.0


def test_parabolic_profile_has_the_mean_speed():
    from psph.zones.geometry import imposed_velocity

    text = tunnel_toml().replace('periodic = [false, true]', 'periodic = [false, false]').replace(
        'speed = 1.0', 'speed = 2.0\nvelocity = "parabolic"')
    doc = load_toml(text)
    case = parse_case(doc)
    g = zone_geometries(case)[0]
    y = (np.arange(1000) + 0.5) / 1000 * 0.4
    pos = np.stack([np.full_like(y, -0.01), y], axis=1)
    u = imposed_velocity(case, g, pos, 10.0)[:, 0]
    assert u.mean() == pytest.approx(2.0, rel=1e-5) and u.max() == pytest.approx(3.0, rel=1e-5)
