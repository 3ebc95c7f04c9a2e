"""The body interface (psph.solid.body) every structure offers the fluid coupling: checkpoints continue bit for
bit (also in a freshly built body), a changing dt equals fresh integrators at those dts with the state carried
over and refactorises only when dt changes, the quasi-flexible wing sub-cycles to its stable step, held nodal
forces give the static deflection and the impulse F dt, and the surface is the film's or the solid's boundary
with outward normals."""

import math

import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.config import load_toml, parse_case
from psph.solid.beam2d import CorotationalBeam2D
from psph.solid.body import Body, NewmarkBody, QuasiFlexibleBody, build_body
from psph.solid.fe_wing import FEWing
from psph.solid.integrate import Newmark, NewtonSettings, solve_static
from psph.solid.kinematics import Flapping
from psph.solid.mesh import nodes_on_left, quad9_strip
from psph.solid.multibody import QuasiFlexibleWing
from psph.solid.structure import Quad9Continuum, Structure
from psph.solid.wing import WING_PRESETS, mesh_planform

DRIVE = Flapping(frequency=12.0, amplitude=math.radians(75), angle_of_attack=math.radians(15))
KEPT = NewtonSettings(tolerance=1e-8, step_tolerance=1e-10, reuse_tangent=True)
FULL = NewtonSettings(tolerance=1e-12, step_tolerance=1e-14)


def quad9_cantilever(nx=8, ny=1, clamped=True, gravity=(0.0, -2.0)):
    X, conn = quad9_strip(0.0, 1.0, 0.0, 0.1, nx, ny)
    clamp = nodes_on_left(X, nx)
    fixed = np.sort(np.concatenate([2 * clamp, 2 * clamp + 1])) if clamped else []
    return Structure(X, Quad9Continuum(X, conn, 1.0e6, 0.3, 1000.0), fixed, gravity=gravity)


def beam_cantilever(n=10, gravity=()):
    X = np.stack([np.linspace(0.0, 1.0, n + 1), np.zeros(n + 1)], axis=1)
    conn = np.stack([np.arange(n), np.arange(1, n + 1)], axis=1)
    beam = CorotationalBeam2D(X, conn, 1.0e7, 1e-2, 1e-2 ** 3 / 12 * 10, 1000.0)
    return Structure(X, beam, [0, 1, 2], gravity=gravity, dofs_per_node=3)


def fe_wing_body():
    wing = FEWing(mesh_planform(WING_PRESETS["wing-100"], 0.02), DRIVE)
    return NewmarkBody(wing.integrator(2e-4))


def quasi_flexible_body():
    wing = QuasiFlexibleWing(mesh_planform(WING_PRESETS["wing-140"], 0.02), 0.05, 50.0, 0.08, 30.0, 0.08,
                             drive=DRIVE)
    return QuasiFlexibleBody(wing)


MAKERS = {
    "quad9": lambda: NewmarkBody(Newmark(quad9_cantilever(), 0.01, alpha=-0.1, rayleigh=(0.5, 1e-3), newton=KEPT)),
    "beam2d": lambda: NewmarkBody(Newmark(beam_cantilever(gravity=(0.0, -9.81)), 0.01, newton=FULL)),
    "fe_wing": fe_wing_body,
    "quasi_flexible": quasi_flexible_body,
}
DT = {"quad9": 0.01, "beam2d": 0.01, "fe_wing": 2e-4, "quasi_flexible": 1e-4}


@pytest.mark.parametrize("kind", MAKERS)
def test_restore_continues_bit_for_bit_also_in_a_fresh_body(kind):
    body = MAKERS[kind]()
    assert isinstance(body, Body)
    dt = DT[kind]
    body.set_nodal_forces(np.full((body.nodes, body.dim), 1e-4))
    for _ in range(3):
        body.advance(dt)
    state = body.save_state()
    saved = body.node_positions()
    assert all(isinstance(v, (np.ndarray, float, int)) for v in state.values())
    if kind in ("quad9", "fe_wing"):
        assert "tangent_u" in state   # the kept tangent is part of the checkpoint

    def run(b):
        for k in range(4):
            b.advance(dt * (1.0 + 0.25 * k))   # a changing dt too
        return b.node_positions(), b.node_velocities(), b.time

    first = run(body)
    assert np.abs(first[0] - saved).max() > 0
    body.restore_state(state)
    assert np.array_equal(body.node_positions(), saved)
    again = run(body)
    fresh = MAKERS[kind]()          # a restart: a new body of the same case
    fresh.restore_state(state)
    restarted = run(fresh)
    for other in (again, restarted):
        assert np.array_equal(first[0], other[0]) and np.array_equal(first[1], other[1]) and first[2] == other[2]


@pytest.mark.parametrize("newton", [KEPT, FULL], ids=["kept_tangent", "full_newton"])
def test_changing_dt_equals_fresh_integrators_and_refactorises_only_on_change(newton):
    s = quad9_cantilever()
    dts = [0.01, 0.01, 0.015, 0.015, 0.015, 0.007, 0.01]
    body = NewmarkBody(Newmark(s, dts[0], alpha=-0.05, rayleigh=(0.2, 0.0), newton=newton))
    before = body.nm.factorisations
    counts = []
    for dt in dts:
        body.advance(dt)
        counts.append(body.nm.factorisations)
    assert body.rebuilds == 3
    if newton.reuse_tangent:   # modified Newton: one factorisation per run of equal steps
        assert np.diff([before] + counts).tolist() == [1, 0, 1, 0, 0, 1, 1]
    twin = quad9_cantilever()
    nm = Newmark(twin, dts[0], alpha=-0.05, rayleigh=(0.2, 0.0), newton=newton)
    for dt in dts:
        fresh = Newmark(twin, dt, alpha=-0.05, rayleigh=(0.2, 0.0), newton=newton)
        fresh.set_state(nm.state())
        fresh.step()
        nm = fresh
    assert nm.t == body.time
    assert np.array_equal(nm.u, body.nm.u) and np.array_equal(nm.v, body.nm.v) and np.array_equal(nm.a, body.nm.a)


def test_quasi_flexible_wing_sub_cycles_to_its_stable_step():
    body, manual = quasi_flexible_body(), quasi_flexible_body().wing
    f = np.zeros((body.nodes, 3))
    f[7] = [0.0, 0.0, 2e-3]
    body.set_nodal_forces(f)
    manual.applied = f.copy()
    stable = body.wing.stable_dt
    dt = 3.5 * stable
    assert body.advance(dt) == 4
    for _ in range(4):
        manual._rk4(dt / 4)
    assert np.array_equal(body.node_positions(), manual.positions())
    assert np.array_equal(body.node_velocities(), manual.velocities())
    assert body.advance(0.5 * stable) == 1


def test_newmark_body_sub_cycles_to_max_dt():
    body = NewmarkBody(Newmark(beam_cantilever(gravity=(0.0, -9.81)), 0.01, newton=FULL), max_dt=0.004)
    nm = Newmark(beam_cantilever(gravity=(0.0, -9.81)), 0.01 / 3, newton=FULL)
    assert body.advance(0.01) == 3
    for _ in range(3):
        nm.step()
    assert np.array_equal(body.nm.u, nm.u) and body.time == nm.t


@pytest.mark.parametrize("kind", ["beam2d", "quad9"])
def test_held_nodal_forces_settle_to_the_static_deflection(kind):
    """A tip load held by set_nodal_forces, advanced by HHT (alpha = -1/3: the high frequencies damped) with
    mass damping, comes to rest at solve_static's equilibrium of the same load put in the dead load of a twin
    structure: the nonlinear deflection (15 % of the length) to 1e-9."""
    make = beam_cantilever if kind == "beam2d" else (lambda: quad9_cantilever(gravity=()))
    s, twin = make(), make()
    tip = s.node_of((1.0, 0.0 if kind == "beam2d" else 0.05))
    f = np.zeros((len(s.X), 2))
    f[tip] = [0.0, -4.0] if kind == "beam2d" else [0.0, -20.0]
    twin.dead_load.reshape(-1, twin.dofs_per_node)[tip, :2] += f[tip]
    u_static, _ = solve_static(twin, load_steps=5, newton=FULL)
    deflection = twin.displacements(u_static)[tip, 1]
    assert deflection < -0.05   # large enough to be nonlinear
    body = NewmarkBody(Newmark(s, 0.2, alpha=-1.0 / 3.0, rayleigh=(3.0, 0.0), newton=FULL))
    body.set_nodal_forces(f)
    for _ in range(120):   # 24 s, about 12 periods of the first mode at half its critical damping
        body.advance(0.2)
    d = body.node_positions() - s.X
    assert d[tip, 1] == pytest.approx(deflection, rel=1e-9)
    assert np.abs(d - twin.displacements(u_static)).max() < 1e-9 * abs(deflection)


def test_held_force_on_a_free_body_gives_the_impulse():
    """An unconstrained quad9 block: forces held over k steps change its momentum by F k dt, also when they
    change between steps (the start state is re-balanced under the new load), to the Newton tolerance."""
    s = quad9_cantilever(nx=4, clamped=False, gravity=())
    body = NewmarkBody(Newmark(s, 1e-3, newton=FULL))
    corner, other = s.node_of((1.0, 0.1)), s.node_of((0.0, 0.0))
    f1 = np.zeros((body.nodes, 2))
    f1[corner] = [3.0, -1.0]
    f2 = np.zeros((body.nodes, 2))
    f2[other] = [-1.0, 4.0]
    f2[corner] = [0.5, 0.0]
    m = s.mass.reshape(-1, 2)
    for f, k in ((f1, 5), (f2, 3), (f1 * 0.0, 2)):
        p0 = np.sum(m * body.node_velocities(), axis=0)
        body.set_nodal_forces(f)
        dt = 1e-3 * (1 + 0.3 * k)
        for _ in range(k):
            body.advance(dt)
        dp = np.sum(m * body.node_velocities(), axis=0) - p0
        assert np.allclose(dp, f.sum(axis=0) * k * dt, rtol=0, atol=1e-12 * 5 * k * dt)
    assert np.abs(body.node_positions() - s.X).max() > 1e-6


def test_quad9_surface_is_the_boundary_with_outward_normals():
    s = quad9_cantilever(nx=4, ny=2)
    body = NewmarkBody(Newmark(s, 0.01))
    surf = body.surface()
    assert surf.kind == "line3" and not surf.two_sided
    assert len(surf.facets) == 2 * (4 + 2)                      # sides around a 4 x 2 element strip
    x = surf.interpolate(surf.points, np.arange(len(surf.facets)), np.zeros(len(surf.facets)))
    n = surf.normals()
    centre = s.X.mean(axis=0)
    assert np.all(np.einsum("pd,pd->p", x - centre, n) > 0)    # outward on a convex body
    assert np.allclose(np.abs(n).sum(axis=1), 1.0)              # axis-aligned unit normals
    loads = np.array([[1.0, 2.0], [-0.5, 0.25]])
    spread = surf.spread(loads, [0, 3], [0.3, -0.7], body.nodes)
    assert np.allclose(spread.sum(axis=0), loads.sum(axis=0))   # consistent: the same total force


def test_surfaces_of_the_wings_are_their_films():
    fe = fe_wing_body()
    tris, normals = FEWing(mesh_planform(WING_PRESETS["wing-100"], 0.02), DRIVE).surface(fe.nm.u)
    surf = fe.surface()
    assert surf.kind == "triangle" and surf.two_sided
    assert np.array_equal(surf.facets, tris) and np.allclose(surf.normals(), normals, rtol=0, atol=1e-15)
    qf = quasi_flexible_body()
    assert np.array_equal(qf.surface().normals(), qf.wing.surface()[1])


def doc_of(name, **sections):
    doc = load_toml(builtin_cases()[name].read_text(), name)
    for section, keys in sections.items():
        doc.setdefault(section, {}).update(keys)
    return doc


@pytest.mark.parametrize("name, edits, kind, facet", [
    ("turek-hron-csm3", {"solid": {"elements_along": 4, "elements_across": 1}}, NewmarkBody, "line3"),
    ("cantilever-elastica", {"solid": {"elements_along": 6}}, NewmarkBody, "line2"),
    ("membrane-square", {"membrane": {"elements": 4}}, NewmarkBody, "triangle"),
    ("wing-flap-dry", {"wing": {"element_size": 0.02}}, NewmarkBody, "triangle"),
    ("quasi-flexible-static", {}, QuasiFlexibleBody, "triangle"),
])
def test_build_body_of_each_structure_case(name, edits, kind, facet):
    case = parse_case(doc_of(name, **edits))
    body = build_body(case)
    assert isinstance(body, kind) and isinstance(body, Body)
    assert body.node_positions().shape == body.node_velocities().shape == (body.nodes, case.dim)
    surf = body.surface()
    assert surf.kind == facet and surf.facets.max() < body.nodes
    assert np.allclose(np.linalg.norm(surf.normals(), axis=1), 1.0)
    x0 = body.node_positions()
    body.advance(1e-4)
    assert body.time == pytest.approx(1e-4)
    assert np.all(np.isfinite(body.node_positions()))
    if name == "wing-flap-dry":
        assert np.abs(body.node_positions() - x0).max() > 0      # the drive moves it
    if name == "quasi-flexible-static":   # the case's point load stays under the coupling's forces
        body.set_nodal_forces(np.ones((body.nodes, 3)))
        assert body.wing.applied.sum(axis=0) == pytest.approx(np.array(case.wing.point_load) + body.nodes)
    if name == "cantilever-elastica":
        assert body.surface().half_thickness == pytest.approx(0.01)
