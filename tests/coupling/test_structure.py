"""A structure in the fluid (psph.coupling.structure): its wall particles at rest and on a deformed mid-line, the
fluid's force spread to its nodes, the exchange with its Body, the checks of the coupled case's keys, the kept
tangent across the fluid's changing step (psph.solid.integrate.KEPT_DT_CHANGE), and short runs of the case
elastic-plate-hydrostatic: its deflection, a restart bit for bit, and a structure that fails.

Placement: a rigid motion of the mid-line carries the whole layout with it (positions, and offsets turned by the
rotation); measured to 7e-16 m in the positions and 1.5e-15 m in the offsets (round-off of products of O(1)
numbers); asserted 1e-13 m. On a bent and turned mid-line each particle sits on its own segment's interpolated
point, at its depth along that segment's normal: asserted to 1e-14 m, with geometric checks written
independently of the formula (the particle's foot on its segment, its ghost node the mirror image across its
face's line).

Force transfer: spread is linear with weights (1 - frac, frac) that sum to 1, so the total force is kept to
round-off (measured 5e-17 of the sum of magnitudes; asserted 1e-13); the node positions interpolate linearly to
the particle's mid-line point, so the first moment of the nodal forces is that of the particle forces at their
mid-line points (measured 0.0), and with the nodal moments (the offsets' depth n x F) that of the particle forces
at the particles (measured 5e-17 of the sum of the moments' magnitudes); both asserted 1e-13. In a real run the
nodal forces sum to the body load of psph.forces (an fsum of the same rows): measured 2e-16 (plate) and 4e-15
(gate) of |F| over the first 20 steps; asserted 1e-12.
"""

import csv
import dataclasses
import json
import math
import re
import subprocess
import sys

import h5py
import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.cases.build import build_particles, count_particles, structure_first_gid
from psph.config import apply_overrides, load_toml, parse_case
from psph.coupling.films import film_normals
from psph.coupling.structure import CoupledStructure, faces_of, reference_shape, structure_body
from psph.decomposition.slabs import Decomposition
from psph.errors import CaseError, SimulationDiverged
from psph.forces import BodyForces
from psph.kinds import Kind
from psph.particles import ParticleSet
from psph.physics.body_forces import BodyPairForces
from psph.simulation import Simulation
from psph.solid.integrate import KEPT_DT_CHANGE

PLATE = builtin_cases()["elastic-plate-hydrostatic"].read_text()
GATE = builtin_cases()["elastic-gate"].read_text()
QUIET = ("--quiet", "--threads", "1", "--set", "run.vtu=false", "--set", "run.pictures=false")


def case_of(text, *overrides):
    return parse_case(apply_overrides(load_toml(text), list(overrides)))


def decomposition(case):
    return Decomposition(None, case.domain.min, case.domain.max, case.periodic, 2 * case.h)


def coupled(case):
    return CoupledStructure(case, decomposition(case), structure_first_gid(case))


def psph(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "psph", *map(str, args), *QUIET], capture_output=True, text=True,
                          timeout=timeout)


CASES = {"plate": (PLATE, "numerics.dp=0.05"), "gate": (GATE, "numerics.dp=0.005")}


# ---- the wall particles ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_the_built_structure_particles_are_the_layout_on_the_reference_mid_line(name):
    case = case_of(*CASES[name])
    ps = build_particles(case)
    st = coupled(case)
    lay = st.layout
    first = structure_first_gid(case)
    assert len(ps) == count_particles(case) == first + st.count
    rows = np.flatnonzero(ps["gid"] >= first)
    rows = rows[np.argsort(ps["gid"][rows])]
    assert len(rows) == st.count and np.array_equal(ps["gid"][rows], first + np.arange(st.count))
    points = reference_shape(case)
    assert np.array_equal(points, st.points)
    pos, off = lay.place(points)
    np.testing.assert_array_equal(ps["pos"][rows], pos)
    np.testing.assert_array_equal(ps["offset"][rows], off)
    np.testing.assert_array_equal(ps["vel"][rows], 0.0)
    assert (ps["kind"][rows] == Kind.WALL).all()
    number = 1 + [b.name for b in case.bodies].index(case.coupling.body)
    assert (ps["body"][rows] == number).all() and (ps["body"][ps["gid"] < first] != number).all()
    np.testing.assert_array_equal(ps["side"][rows], lay.face)   # film index 0: the faces are labelled +-1
    # the mid-line: the beam's chain, from the clamped end along solid.direction, one node per element end
    s = case.structure.solid
    half = 0.5 * s.thickness   # origin: the corner to the right of the clamped end
    ends = np.array([s.origin[0] - half * s.direction[1], s.origin[1] + half * s.direction[0]])
    direction = np.array(s.direction)
    np.testing.assert_allclose(points, ends + np.outer(np.linspace(0, s.length, s.elements_along + 1), direction),
                               rtol=0, atol=1e-12)
    # each wetted face: `layers` layers, the first half a spacing inside the face, along the whole length
    dp, half = case.numerics.dp, 0.5 * s.thickness
    layers = max(case.coupling.layers, math.ceil(2 * case.h / dp - 1e-9))
    along = round(s.length / dp)
    assert set(np.unique(lay.face)) == set(faces_of(case))
    assert st.count == along * layers * len(faces_of(case))
    for f in faces_of(case):
        for m in range(layers):
            mine = (lay.face == f) & np.isclose(lay.depth, f * (half - (m + 0.5) * dp), rtol=0, atol=1e-15)
            assert mine.sum() == along
            np.testing.assert_allclose(lay.mirror[mine], 2 * (m + 0.5) * dp, rtol=0, atol=1e-15)


def rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def shuffled_copy(ps, seed=3):
    order = np.random.default_rng(seed).permutation(len(ps))
    return ParticleSet({k: v[order].copy() for k, v in ps.fields.items()})


def structure_rows(ps, st):
    """Rows of the structure's particles in gid order, and their layout indices."""
    rows = np.flatnonzero((ps["gid"] >= st.first_gid) & (ps["gid"] < st.first_gid + st.count))
    rows = rows[np.argsort(ps["gid"][rows])]
    return rows, ps["gid"][rows] - st.first_gid


@pytest.mark.parametrize("name", CASES)
def test_a_rigid_motion_of_the_mid_line_carries_the_particles_and_turns_their_offsets(name):
    case = case_of(*CASES[name])
    st = coupled(case)
    rest = build_particles(case)
    ps = shuffled_copy(rest)
    rows, k = structure_rows(ps, st)
    centre, shift, angle = np.array([0.3, 0.1]), np.array([0.02, -0.01]), 0.4
    r = rotation(angle)
    st.points = (st.points - centre) @ r.T + centre + shift
    st.velocities = np.tile([0.3, -0.2], (len(st.points), 1))
    others = {key: v.copy() for key, v in ps.fields.items()}
    st.place(ps)
    rest_rows, _ = structure_rows(rest, st)
    np.testing.assert_allclose(ps["pos"][rows], (rest["pos"][rest_rows] - centre) @ r.T + centre + shift,
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(ps["offset"][rows], rest["offset"][rest_rows] @ r.T, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(ps["vel"][rows], np.broadcast_to([0.3, -0.2], (len(rows), 2)))
    mask = np.ones(len(ps), bool)
    mask[rows] = False
    for key, v in others.items():   # the fluid's and the other walls' particles are left alone
        assert np.array_equal(ps[key][mask], v[mask]), key
        if key not in ("pos", "offset", "vel"):
            assert np.array_equal(ps[key], v), key


@pytest.mark.parametrize("name", CASES)
def test_the_particles_velocity_is_the_rate_of_their_position(name):
    """A spinning mid-line (nodes v = V + omega x (x - c)) moves its particles as a rigid body, v = V + omega x
    (x_p - c), to round-off, the layers off the mid-line included; and for any node velocities the particles'
    velocity is the central difference of their placed positions (to its O(delta^2): measured 6.6e-4, 6.6e-6, 6.6e-8
    m/s at delta = 1e-5, 1e-6, 1e-7 s for the gate's 2 mm segments turning at up to some 500 rad/s under random
    node speeds of 0.5 m/s; asserted 1e-6 of the speeds at 1e-7 s)."""
    case = case_of(*CASES[name])
    st = coupled(case)
    ps = shuffled_copy(build_particles(case))
    rows, _ = structure_rows(ps, st)
    centre, speed, omega = np.array([0.3, 0.1]), np.array([0.3, -0.2]), 2.5
    arm = st.points - centre
    st.velocities = speed + omega * np.column_stack([-arm[:, 1], arm[:, 0]])
    st.place(ps)
    arm_p = ps["pos"][rows] - centre
    np.testing.assert_allclose(ps["vel"][rows], speed + omega * np.column_stack([-arm_p[:, 1], arm_p[:, 0]]),
                               rtol=0, atol=1e-12)
    assert np.abs(ps["pos"][rows] - st.points.mean(axis=0)).max() > 2 * case.numerics.dp   # off the mid-line too

    nodal_v, rate = placement_rate(st, ps, rows, np.random.default_rng(2))
    np.testing.assert_allclose(ps["vel"][rows], rate, rtol=0, atol=1e-6 * np.abs(nodal_v).max())


def placement_rate(st, ps, rows, rng):
    """Random nodal velocities, and the central difference (delta = 1e-7 s) of the rows' placed positions as the
    nodes move with them; leaves the structure at its shape, placed with those velocities."""
    rest, nodal_v = st.points.copy(), rng.normal(0.0, 0.5, st.points.shape)
    delta, placed = 1e-7, []
    for sign in (1.0, -1.0):
        st.points, st.velocities = rest + sign * delta * nodal_v, nodal_v
        st.place(ps)
        placed.append(ps["pos"][rows].copy())
    st.points = rest
    st.place(ps)
    return nodal_v, (placed[0] - placed[1]) / (2 * delta)


@pytest.mark.parametrize("name", CASES)
def test_a_bent_mid_line_puts_each_particle_on_its_segment_with_the_deformed_normal(name):
    case = case_of(*CASES[name])
    st = coupled(case)
    lay = st.layout
    ps = shuffled_copy(build_particles(case))
    ps = ParticleSet(ps.take(np.arange(len(ps)) % 3 != 1))   # a rank's part: some of the structure's particles
    rows, k = structure_rows(ps, st)
    assert 0 < len(rows) < st.count
    # a bend (a parabola across the mid-line, 10 % of the length at the free end), then a rotation
    ref = st.points.copy()
    s = np.linalg.norm(ref - ref[0], axis=1)
    length = s[-1]
    across = film_normals(ref)[0]
    bent = ref + 0.1 * length * (s / length)[:, None] ** 2 * across
    st.points = (bent - ref[0]) @ rotation(-0.3).T + ref[0]
    st.velocities = np.column_stack([np.sin(7 * s), s ** 2]) * 0.5
    before = {key: v.copy() for key, v in ps.fields.items()}
    st.place(ps)
    seg, frac, depth, face, mirror = lay.seg[k], lay.frac[k], lay.depth[k], lay.face[k], lay.mirror[k]
    a, b = st.points[seg], st.points[seg + 1]
    t = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    n = np.column_stack([t[:, 1], -t[:, 0]])   # the right-hand normal of the deformed segment
    mid = a + frac[:, None] * (b - a)
    pos, off, vel = ps["pos"][rows], ps["offset"][rows], ps["vel"][rows]
    np.testing.assert_allclose(pos, mid + depth[:, None] * n, rtol=0, atol=1e-14)
    np.testing.assert_allclose(off, (face * mirror)[:, None] * n, rtol=0, atol=1e-14)
    va, vb = st.velocities[seg], st.velocities[seg + 1]
    chord, dv = b - a, vb - va
    omega = (chord[:, 0] * dv[:, 1] - chord[:, 1] * dv[:, 0]) / (chord ** 2).sum(axis=1)   # the chord's turning
    np.testing.assert_allclose(vel, va + frac[:, None] * (vb - va) + (depth * omega)[:, None] * t, rtol=0,
                               atol=1e-14)
    # the same, seen geometrically: the foot of the particle on its segment is its mid-line point, at |depth|
    u = np.einsum("pd,pd->p", pos - a, t) / np.linalg.norm(b - a, axis=1)
    np.testing.assert_allclose(u, frac, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(t[:, 0] * (pos - a)[:, 1] - t[:, 1] * (pos - a)[:, 0]), np.abs(depth), rtol=0,
                               atol=1e-14)
    # the ghost node is the particle's mirror image across its face's line (half the thickness out)
    half = 0.5 * case.structure.solid.thickness
    centre = pos + 0.5 * off
    np.testing.assert_allclose(np.einsum("pd,pd->p", centre - a, n), face * half, rtol=0, atol=1e-14)
    assert (np.einsum("pd,pd->p", pos + off - a, n) * face > half).all()   # in its face's water
    # the rest is untouched, and the turned segments moved the particles
    mask = np.ones(len(ps), bool)
    mask[rows] = False
    for key, v in before.items():
        assert np.array_equal(ps[key][mask], v[mask]), key
    assert np.abs(pos - before["pos"][rows]).max() > 0.01 * length


# ---- the force transfer ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("shape", ["rest", "bent"])
def test_spread_gives_each_particle_force_to_its_segment_ends_and_keeps_force_and_moment(name, shape):
    case = case_of(*CASES[name])
    st = coupled(case)
    lay = st.layout
    chain = st.chain
    if shape == "bent":   # the moments of the particles' offsets turn with the mid-line
        ref = st.points
        s = np.linalg.norm(ref - ref[0], axis=1)
        st.points = ref + 0.1 * s[-1] * (s / s[-1])[:, None] ** 2 * film_normals(ref)[0]
    nodes = np.zeros((st.body.nodes, 2))
    nodes[chain] = st.points
    n = film_normals(st.points)[lay.seg]
    # particle by particle: a force on one particle lands on its segment's two nodes with (1 - frac, frac), and
    # the moment of its offset from the mid-line, depth n x F, on the same nodes' rotations with the same weights
    for p in range(st.count):
        one = np.zeros((st.count, 2))
        one[p] = [1.0, -2.0]
        forces, moments = st.spread(one)
        expected = np.zeros_like(forces)
        expected[chain[lay.seg[p]]] += (1.0 - lay.frac[p]) * one[p]
        expected[chain[lay.seg[p] + 1]] += lay.frac[p] * one[p]
        assert np.array_equal(forces, expected), p
        arm = lay.depth[p] * n[p]
        m = arm[0] * one[p, 1] - arm[1] * one[p, 0]
        expected_m = np.zeros(st.body.nodes)
        expected_m[chain[lay.seg[p]]] += (1.0 - lay.frac[p]) * m
        expected_m[chain[lay.seg[p] + 1]] += lay.frac[p] * m
        np.testing.assert_allclose(moments, expected_m, rtol=0, atol=1e-15 * max(abs(m), 1e-300))
    force = np.random.default_rng(5).normal(0.0, 10.0, (st.count, 2))
    forces, moments = st.spread(force)
    scale = np.abs(force).sum(axis=0)
    total = np.array([math.fsum(force[:, a]) for a in range(2)])
    assert (np.abs(forces.sum(axis=0) - total) <= 1e-13 * scale).all()
    # the first moment about the origin: of the nodal forces at the nodes, of the particle forces at their
    # mid-line points; with the nodal moments, of the particle forces at the particles themselves
    a, b = st.points[lay.seg], st.points[lay.seg + 1]
    mid = a + lay.frac[:, None] * (b - a)
    pos, _ = lay.place(st.points)
    cross = lambda r, f: r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]
    m_nodes = math.fsum(cross(nodes, forces))
    m_mid = math.fsum(cross(mid, force))
    m_scale = np.abs(cross(mid, force)).sum()
    assert abs(m_nodes - m_mid) <= 1e-13 * m_scale
    assert abs(m_nodes + math.fsum(moments) - math.fsum(cross(pos, force))) <= 1e-13 * m_scale
    assert np.abs(moments).max() > 0   # the offsets' moments are carried (the last check needs them)
    # the node chain is the beam's: every node once, in order along the strip
    assert sorted(chain.tolist()) == list(range(st.body.nodes))
    x0 = st.body.node_positions()[chain]
    assert (np.diff(x0, axis=0) @ np.array(case.structure.solid.direction) > 0).all()


@pytest.mark.parametrize("name", CASES)
def test_exchange_gathers_by_id_advances_the_body_and_reports_its_failure(name):
    case = case_of(*CASES[name])
    st, twin = coupled(case), coupled(case)
    rng = np.random.default_rng(11)
    force = rng.normal(0.0, 1e-3, (st.count, 2))
    extra = 7   # rows of other gids (another body's particles) mixed in
    gid = np.concatenate([st.first_gid + np.arange(st.count), np.arange(extra)])
    f = np.concatenate([force, rng.normal(0.0, 1.0, (extra, 2))])
    order = rng.permutation(len(gid))
    pairs = BodyPairForces(gid=gid[order], body=np.ones(len(gid), np.int64), pos=np.zeros((len(gid), 2)),
                           force=f[order], pressure=f[order], viscous=0 * f[order])
    dt = 1e-4
    forces, moments = st.spread(force)   # on the mid-line at rest, where the exchange spreads them
    st.exchange(pairs, 0.0, dt)
    np.testing.assert_array_equal(st.nodal_forces, forces)
    np.testing.assert_array_equal(st.nodal_moments, moments)
    twin.body.set_nodal_forces(*twin.spread(force))
    twin.body.advance(dt)
    assert st.body.time == dt
    np.testing.assert_array_equal(st.points, twin.body.node_positions()[twin.chain])
    np.testing.assert_array_equal(st.velocities, twin.body.node_velocities()[twin.chain])
    assert st.seconds["structure_step"] > 0

    def fail(dt):
        raise SimulationDiverged("Newton gave up")

    st.body.advance = fail
    points = st.points.copy()
    with pytest.raises(SimulationDiverged, match=r"^the structure failed in its step from t = 0.0001 s .*Newton gave"):
        st.exchange(pairs, 1e-4, dt)
    assert np.array_equal(st.points, points)   # the state it held stays


@pytest.mark.parametrize("name", CASES)
def test_the_nodal_forces_of_a_run_sum_to_the_structure_body_load(tmp_path, name):
    """Steps of the case in a Simulation: each step's nodal forces (those the body was advanced with) sum to the
    body load psph.forces reports for the structure's body from the same evaluation. And the fluid's step,
    changing by 1e-5 to 1e-3 a step (measured on these cases), keeps the structure's factorisation across steps:
    measured 2 (plate) and 3 (gate) factorisations in the first 20 steps, where KEPT_DT_CHANGE = 0 forms one a
    step (the plate's 900 steps to 0.3 s at dp = 0.05: 2 against 900; the gate's 600 at dp = 0.005: 96 against
    600, a step of 5 Newton iterations, past refresh_after = 4, forming one anew); asserted at most 5."""
    case = case_of(*CASES[name])
    sim = Simulation(case, "", tmp_path, log=lambda s: None)
    body_name = case.coupling.body
    t = 0.0
    for k in range(20):
        t += sim.integrator.step(sim.ps, t, k)
        pairs = sim.integrator.last_body_forces
        load = sim.body_forces.reduce(pairs)[body_name]
        nodal = sim.structure.nodal_forces.sum(axis=0)
        f = np.array(load.force)
        assert np.linalg.norm(f) > 0
        assert np.linalg.norm(nodal - f) <= 1e-12 * np.linalg.norm(f), (k, nodal, f)
        applied = sim.structure.body.structure.applied.reshape(sim.structure.body.nodes, 3)
        assert np.array_equal(applied[:, :2], sim.structure.nodal_forces)
        assert np.array_equal(applied[:, 2], sim.structure.nodal_moments)
        assert sim.structure.body.time == pytest.approx(t, rel=1e-12)
    assert sim.structure.body.nm.factorisations <= 5
    # the particles sit on the advanced mid-line
    rows, k = structure_rows(sim.ps, sim.structure)
    pos, _ = sim.structure.layout.place(sim.structure.points)
    np.testing.assert_array_equal(sim.ps["pos"][rows], pos[k])
    assert isinstance(sim.body_forces, BodyForces)


# ---- bad input -------------------------------------------------------------------------------------------------
def without(text, section):
    """The case text less its [section] table (to the next table)."""
    out = re.sub(r"^\[" + re.escape(section) + r"\][^\n]*\n(?:(?!\[).*\n)*", "", text, flags=re.M)
    assert out != text
    return out


BOX_PLATE = 'open_sides = ["-y", "+y"]'
BAD = {
    "solid-without-coupling": (without(PLATE, "coupling"), ["[coupling]:", "missing section"]),
    "coupling-without-solid": (without(without(PLATE, "solid"), "solid_numerics"),
                               ["[coupling]:", "the case has none", "[membrane]"]),
    "solid-numerics-without-solid": (without(PLATE, "solid"), ["[solid_numerics]:", "the case has none"]),
    "coupling-body-not-a-body": (PLATE.replace('body = "plate"', 'body = "plat"').replace(
        BOX_PLATE, BOX_PLATE + '\nbody = "plate"'), ["coupling.body:", "'plat' is not a body", "'plate'"]),
    "coupling-body-a-walls": (PLATE.replace(BOX_PLATE, BOX_PLATE + '\nbody = "plate"'),
                              ["coupling.body:", "also a wall's body"]),
    "continuum": (PLATE.replace('model = "beam"', 'model = "continuum"'), ["solid.model:", "beam"]),
    "dbc": (PLATE.replace('boundary = "mdbc"', 'boundary = "dbc"'), ["numerics.boundary:", "mDBC"]),
    "direction-not-unit": (GATE.replace("direction = [0.0, -1.0]", "direction = [0.0, -0.9]"),
                           ["solid.direction:", "unit vector"]),
    "clamped-length-whole": (GATE.replace("clamped_length = 0.0711", "clamped_length = 0.1501"),
                             ["solid.clamped_length:", "holds the whole strip"]),
    "clamped-both-tip-load": (PLATE.replace("elements_along = 40", "elements_along = 40\ntip_load = [0.0, -1.0]"),
                              ["solid.tip_load:", "clamped at both ends"]),
    "faces": (PLATE.replace('faces = "top"', 'faces = "up"'), ["coupling.faces:", "'up'"]),
    "layers": (PLATE.replace('faces = "top"', 'faces = "top"\nlayers = 0'), ["coupling.layers:", "at least 1"]),
    "coupling-unknown-key": (PLATE.replace('faces = "top"', 'face = "top"'), ["coupling.face:", "unknown key",
                                                                            "faces"]),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_coupled_cases_are_named_in_one_line(name):
    text, fragments = BAD[name]
    assert text not in (PLATE, GATE)
    with pytest.raises(CaseError) as err:
        parse_case(load_toml(text))
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(fragments[0]), message
    for f in fragments:
        assert f in message, (f, message)


def test_a_misspelt_coupling_body_names_coupling_body():
    """Not 'bodies[0]: no wall belongs to body ...': the coupling is checked before the bodies."""
    with pytest.raises(CaseError, match=r"^coupling\.body"):
        parse_case(load_toml(PLATE.replace('body = "plate"', 'body = "plat"')))


# ---- the kept tangent over the fluid's changing step ---------------------------------------------------------------
DT0 = 3.3e-4   # about the fluid's step of the plate at dp = 0.05


def plate_body():
    """The plate's structure as the coupling builds it (modified Newton: reuse_tangent defaults to true in a
    fluid case), under a load like the water's (470 N per node)."""
    body = structure_body(case_of(PLATE))
    assert body.nm.newton.reuse_tangent and KEPT_DT_CHANGE == 0.005
    f = np.zeros((body.nodes, 2))
    f[:, 1] = -470.0
    body.set_nodal_forces(f)
    return body


@pytest.mark.parametrize("ratio, new", [(1.0, 0), (1.002, 0), (0.998, 0), (1.0049, 0), (0.9951, 0), (1.0051, 1),
                                        (1.01, 1), (1.1, 1), (0.9, 1)])
def test_a_kept_factorisation_survives_a_dt_change_within_half_a_percent(ratio, new):
    """After two steps at DT0 (one factorisation), a step at ratio * DT0 forms none within 0.5 % and one beyond.
    Modified Newton converges as fast as at DT0 up to 0.5 % (measured: 4 iterations; 5 at 1 %, 7 at 4.9 %, past
    refresh_after = 4, which then dropped the factorisation anyway: hence KEPT_DT_CHANGE = 0.5 %; the fluid's own
    changes, 1e-5 to 1e-3, keep it: see the run test above). Its result is the full-Newton step's to the Newton
    tolerance: measured 3.5e-12 of the largest displacement with a fresh factorisation; asserted 1e-9."""
    body = plate_body()
    body.advance(DT0)
    body.advance(DT0)
    assert body.nm.factorisations == 1
    state = body.save_state()
    body.advance(ratio * DT0)
    assert body.nm.factorisations == 1 + new
    full = plate_body()
    full.nm.newton = dataclasses.replace(full.nm.newton, reuse_tangent=False, tolerance=1e-13)
    full.restore_state(state)
    full.advance(ratio * DT0)
    du = body.node_positions() - full.node_positions()
    assert np.abs(du).max() <= 1e-9 * np.abs(full.node_positions() - full.structure.X).max()
    if abs(ratio - 1) <= 0.005:   # converging as fast as at DT0: kept for the next step too
        body.advance(ratio * DT0)
        assert body.nm.factorisations == 1 + new


def test_the_change_is_measured_from_the_dt_the_factorisation_was_formed_at():
    body = plate_body()
    body.advance(DT0)
    body.advance(DT0)
    nm = body.nm
    lu = nm._lu
    assert nm.set_dt(1.003 * DT0) and nm._lu is lu   # 0.3 % from DT0
    assert nm.set_dt(1.006 * DT0) and nm._lu is None   # 0.3 % from the last dt, 0.6 % from DT0


def test_a_restore_with_a_tangent_kept_from_another_dt_continues_bit_for_bit():
    """The state holds the dt (1.002 DT0) and the kept tangent's own (DT0): a fresh body restored from it forms
    that factorisation at DT0, once, and continues as the first body does; formed at the current dt instead it
    would differ (measured 2.5e-10 of the displacement: the test can tell)."""
    body = plate_body()
    for r in (1.0, 1.0, 1.002):
        body.advance(r * DT0)
    state = body.save_state()
    assert state["dt"] == 1.002 * DT0 and state["tangent_dt"] == DT0 and body.nm.factorisations == 1

    def run(b):
        out = []
        for r in (1.002, 1.003, 1.001, 1.004):
            b.advance(r * DT0)
            out.append((b.nm.u.copy(), b.nm.v.copy(), b.nm.a.copy(), b.time, b.nm.factorisations))
        return out

    fresh = plate_body()
    fresh.restore_state(state)
    assert fresh.nm.factorisations == 1
    first, again = run(body), run(fresh)
    for x, y in zip(first, again):
        for p, q in zip(x[:3], y[:3]):
            assert np.array_equal(p, q)
        assert x[3] == y[3]
    assert [x[4] for x in first] == [1] * 4 and [y[4] for y in again] == [1] * 4
    wrong = plate_body()
    wrong.restore_state({**state, "tangent_dt": state["dt"]})
    assert not np.array_equal(run(wrong)[-1][0], first[-1][0])


# ---- runs of the elastic plate -------------------------------------------------------------------------------------
def test_elastic_plate_settles_to_the_clamped_plate_deflection(tmp_path):
    """dp = 0.05, 0.3 s (905 steps, about 4 s). The mid-span deflection rings +-3 % about its mean with the
    tank's sloshing (period about 0.15 s); its mean over the run's second half was measured 4.4e-4 from
    q L^4 / (384 E I) (7.2e-3 at 0.2 s and 1.5e-3 at 0.5 s: windows of part of a period; 1.8e-4 at 0.3 s
    before the offsets' moments reached the beam), asserted 2e-3. No fluid particle below the plate, none
    through it, and the coupling's timers all counted. The plate's load was measured 2.9 % below the column's
    weight rho g H (the side walls carry some of it at the corners); asserted within 5 %."""
    out = tmp_path / "out"
    r = psph("elastic-plate-hydrostatic", "--dp", 0.05, "--t-end", 0.3, "--out", out)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    m = summary["metrics"]
    assert m["analytic_deflection"] == pytest.approx(-7.059e-5, rel=1e-3)
    assert m["deflection_error"] < 2e-3, m
    assert m["particles_below_plate"] == 0
    assert summary["films"] == {"side_flips": 0}
    c = summary["coupling"]
    assert set(c["seconds"]) == {"body_forces", "film_labels", "exchange", "structure_step", "placement"}
    assert all(v > 0 for v in c["seconds"].values()) and all(v > 0 for v in c["fraction_of_step"].values())
    assert 0 < c["total_fraction"] < 1 and c["step_seconds"] > 0
    assert c["total_fraction"] == pytest.approx(sum(c["fraction_of_step"].values()), rel=1e-12)
    # the plate's load carries the water's weight and the bodies' rows its history
    assert summary["bodies"]["plate"]["mean"]["fy"] == pytest.approx(-1000 * 9.81 * 2.0, rel=0.05)


def checkpoint(path) -> tuple[dict, dict, dict]:
    """(state fields by id, structure group, attributes) of a checkpoint."""
    with h5py.File(path) as f:
        g = f["state"]
        order = np.argsort(g["id"][()])
        state = {k: g[k][()][order] for k in g}
        structure = {k: f["structure"][k][()] for k in f["structure"]}
        return state, structure, dict(f.attrs)


def assert_same_dicts(a, b, what):
    assert a.keys() == b.keys(), what
    for k in a:
        assert np.array_equal(a[k], b[k]), f"{what}: {k} differs"


STEPS = 200


def test_elastic_plate_restarts_bit_for_bit(tmp_path):
    """STEPS straight, and STEPS / 2 then --restart to STEPS: the checkpoint's particles, its structure group (the
    Body's state with the kept tangent) and the time series agree to the bit."""
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    args = ("elastic-plate-hydrostatic", "--dp", 0.05)
    assert psph(*args, "--steps", STEPS, "--out", straight).returncode == 0
    r = psph(*args, "--steps", STEPS // 2, "--out", resumed)
    assert r.returncode == 0, r.stderr
    half = checkpoint(resumed / "checkpoint.h5")
    assert half[2]["step"] == STEPS // 2 and "tangent_u" in half[1]
    r = psph(*args, "--steps", STEPS, "--out", resumed, "--restart", resumed / "checkpoint.h5")
    assert r.returncode == 0, r.stderr
    a, b = checkpoint(straight / "checkpoint.h5"), checkpoint(resumed / "checkpoint.h5")
    assert a[2]["step"] == b[2]["step"] == STEPS
    assert a[2]["time"] == b[2]["time"]
    assert_same_dicts(a[0], b[0], "state")
    assert_same_dicts(a[1], b[1], "structure")
    assert a[1]["t"] == a[2]["time"]   # the structure is at the fluid's time
    assert not np.array_equal(a[1]["u"], half[1]["u"])   # it moved after the restart
    series = (straight / "timeseries.csv").read_bytes()
    assert series == (resumed / "timeseries.csv").read_bytes()
    rows = list(csv.DictReader(open(straight / "timeseries.csv", newline="")))
    assert float(rows[-1]["mid_deflection"]) < 0
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (straight, resumed))
    assert sa["bodies"]["plate"]["last"] == sb["bodies"]["plate"]["last"]


def test_a_structure_that_cannot_converge_stops_the_run(tmp_path):
    """Newton may take one iteration, to a residual no step reaches: the structure fails in the first step. The
    run stops with exit status 3 (diverged), one line naming the structure, no traceback; the last good state
    (the start) holds the structure's state."""
    out = tmp_path / "out"
    r = psph("elastic-plate-hydrostatic", "--dp", 0.05, "--steps", 20, "--out", out,
             "--set", "solid_numerics.newton_max_iterations=1", "--set", "solid_numerics.newton_tolerance=1e-30",
             "--set", "solid_numerics.newton_step_tolerance=1e-30", timeout=300)
    assert r.returncode == 3, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("psph: diverged: the structure failed in its step"), r.stderr
    assert "Newton iteration did not converge" in lines[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["message"].startswith("the structure failed")
    assert summary["steps"] == 0
    _, structure, attrs = checkpoint(out / "last_good.h5")
    assert attrs["step"] == 0 and structure["t"] == 0.0 and not np.any(structure["u"])


def test_a_both_faced_structure_a_whole_number_of_spacings_thick_restarts(tmp_path):
    """With faces = both and a thickness a whole number of dp, a layer of each face lies on a layer of the other:
    the checkpoint's check for particles sharing a place tells them apart by their side labels."""
    case = case_of(GATE, "numerics.dp=0.005")
    assert case.structure.solid.thickness / case.numerics.dp == 1.0
    sim = Simulation(case, GATE, tmp_path, log=lambda s: None)
    sim.write_checkpoint()
    Simulation(case, GATE, tmp_path / "again", restart=tmp_path / "checkpoint.h5", log=lambda s: None)


def test_set_reaches_the_solid_numerics_of_a_fluid_case_without_the_table():
    assert "[solid_numerics]" not in GATE
    case = case_of(GATE, "solid_numerics.rayleigh_mass=10.0")
    assert case.structure.solid_numerics.rayleigh_mass == 10.0
