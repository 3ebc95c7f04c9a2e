"""Forces on bodies (psph.physics.body_forces, psph.forces), the disk wall and free-standing blocks, and the checks
of [[bodies]].

Conservation: every pair term between a fluid particle and a body particle enters the fluid's acceleration and,
with the opposite sign, the body's force, so with all walls one body the fluid's momentum change and the body
force cancel; fluid-fluid pairs cancel too, each to round-off. Measured: 1e-17 to 1e-15 of the sum of the
terms' magnitudes in 2D and 3D, for DBC and mDBC no-slip, artificial and laminar viscosity (float32 pair terms:
1e-7); asserted 1e-12.

Buoyancy: a body at rest fully submerged gets rho0 |g| V, V the volume its particles stand for (each dp^dim: the
fluid lattice less the disk's points, or a block's box). The SPH pressure force on it is the kernel sum over
the fluid-body pairs, which equals minus the sum over the body's particles of their SPH pressure gradients
(body-body pairs cancel); on the hydrostatic start that gradient is about 1.6 % short of rho0 g (the lattice's
kernel moment, 0.994 for Wendland at h = 1.2 sqrt(2) dp, and the compression of the deeper particles), until
the fluid settles into the discrete balance. The force then rings with the tank's acoustic and sloshing modes
(+-3 %); its mean over the first 400 steps is measured within 0.2 % of rho0 |g| V (DBC and mDBC, disk and
block: +0.09 % to +0.19 %); asserted 1 %. The tank and the body are symmetric about x = 0.4: the horizontal
force and the moment about the body's centre come out at round-off (1e-15 of the weight).
"""

import numpy as np
import pytest

from psph.assemble import FluidRHS
from psph.cases.build import build_particles, count_particles, count_wall_particles, lattice, wall_layers
from psph.config import load_toml, parse_case, toml_value
from psph.decomposition.slabs import Decomposition
from psph.errors import CaseError
from psph.forces import BodyForces, BodyLoad
from psph.kinds import Kind
from psph.simulation import Simulation

RHO0, G = 1000.0, 9.81


def decomposition(case):
    return Decomposition(None, case.domain.min, case.domain.max, case.periodic, 2 * case.h)


# ---- conservation -------------------------------------------------------------------------------------------
def closed_tank(dim, boundary="dbc", viscosity="artificial", no_slip=False, precision="float64", body=True,
                references=""):
    """A closed tank, all its walls the body 'tank' (unless not `body`), around a jittered block of fluid in
    motion."""
    fluid_hi = [0.6, 0.4] + [0.4] * (dim - 2)
    tank_hi = [0.6, 0.5] + [0.4] * (dim - 2)
    velocity = [0.3, -0.2] + [0.1] * (dim - 2)
    text = f"""
[case]
name = "tank"
dim = {dim}
[domain]
min = {toml_value([-0.35] * dim)}
max = {toml_value([x + 0.35 for x in tank_hi])}
[fluid]
rho0 = {RHO0}
nu = 1e-2
gravity = {toml_value([0.0, -G] + [0.0] * (dim - 2))}
jitter = 0.2
blocks = [{{min = {toml_value([0.0] * dim)}, max = {toml_value(fluid_hi)}, velocity = {toml_value(velocity)}}}]
[[walls]]
type = "box"
min = {toml_value([0.0] * dim)}
max = {toml_value(tank_hi)}
"""
    if body:
        text += f"""body = "tank"
[[bodies]]
name = "tank"
moment_centre = {toml_value([0.3] * dim)}
{references}
"""
    text += f"""
[numerics]
dp = 0.05
sound_speed = 20.0
viscosity = "{viscosity}"
alpha = 0.1
boundary = "{boundary}"
no_slip = {toml_value(no_slip)}
precision = "{precision}"
[run]
t_end = 1.0
"""
    return parse_case(load_toml(text))


def disordered(case):
    """The case's particles with random velocities and densities (no sum cancels by symmetry)."""
    ps = build_particles(case)
    rng = np.random.default_rng(7)
    fluid = ps["kind"] == Kind.FLUID
    ps["vel"][fluid] += rng.normal(0.0, 0.3, ps["vel"][fluid].shape)
    ps["rho"][fluid] *= 1.0 + rng.uniform(0.0, 0.01, fluid.sum())
    if case.numerics.no_slip:
        ps["velv"] = ps["vel"].copy()
    return ps


def disordered_rates(case):
    """One evaluation on random velocities and densities."""
    ps = disordered(case)
    return ps, FluidRHS(case, decomposition(case)).evaluate(ps)


def momentum_residual(case, ps, rates) -> np.ndarray:
    """|sum_fluid m (a - g) + F_body| per axis, relative to the sum of the magnitudes of those terms."""
    fluid = ps["kind"] == Kind.FLUID
    fluid_gets = ps["mass"][fluid, None] * (rates.acc[fluid] - np.array(case.gravity))
    scale = np.abs(fluid_gets).sum(axis=0) + np.abs(rates.body.force).sum(axis=0)
    return np.abs(fluid_gets.sum(axis=0) + rates.body.force.sum(axis=0)) / scale


SCHEMES = [("dbc", "artificial", False), ("dbc", "laminar", False), ("mdbc", "laminar", True),
           ("mdbc", "artificial", False)]


@pytest.mark.parametrize("boundary, viscosity, no_slip", SCHEMES)
@pytest.mark.parametrize("dim", [2, 3])
def test_fluid_and_body_exchange_equal_and_opposite_momentum(dim, boundary, viscosity, no_slip):
    case = closed_tank(dim, boundary, viscosity, no_slip)
    ps, rates = disordered_rates(case)
    body = rates.body
    assert len(body.gid) == int((ps["kind"] == Kind.WALL).sum())
    assert momentum_residual(case, ps, rates).max() < 1e-12
    np.testing.assert_allclose(body.pressure + body.viscous, body.force, rtol=0, atol=1e-12 * np.abs(body.force).max())
    assert np.abs(body.viscous).sum() > 0.01 * np.abs(body.force).sum()  # the viscous terms are exercised


def test_float32_pair_terms_conserve_to_their_precision():
    """The body kernel runs in float64; a float32 scene's fluid got its terms rounded to float32."""
    case = closed_tank(2, precision="float32")
    ps, rates = disordered_rates(case)
    assert momentum_residual(case, ps, rates).max() < 1e-6


def test_loads_by_name_with_moment_and_coefficients():
    """The API: loads['tank'] sums the particles' forces, takes r x F about the moment centre, and
    C = 2 F / (rho U^2 A) along the drag and lift axes."""
    references = ('reference_speed = 2.0\nreference_area = 0.24\nreference_density = 998.0\n'
                  'drag_axis = "z"\nlift_axis = "x"')
    case = closed_tank(3, references=references)
    _, rates = disordered_rates(case)
    forces = BodyForces(case, decomposition(case))
    assert forces.reduce(None) is None   # before any evaluation
    load = forces.reduce(rates.body)["tank"]
    assert isinstance(load, BodyLoad) and load.name == "tank"
    f = rates.body.force
    np.testing.assert_allclose(load.force, f.sum(axis=0), rtol=1e-12)
    arms = np.cross(rates.body.pos - 0.3, f)
    np.testing.assert_allclose(load.moment, arms.sum(axis=0), rtol=0, atol=1e-12 * np.abs(arms).sum())
    scale = 0.5 * 998.0 * 2.0 ** 2 * 0.24
    assert load.cd == pytest.approx(load.force[2] / scale, rel=1e-15)
    assert load.cl == pytest.approx(load.force[0] / scale, rel=1e-15)


def test_scenes_without_bodies_carry_no_body_state():
    case = closed_tank(2, body=False)
    ps = build_particles(case)
    assert "body" not in ps
    assert FluidRHS(case, decomposition(case)).evaluate(ps).body is None


# ---- buoyancy -----------------------------------------------------------------------------------------------
DISK_IN_WATER = """
blocks = [{min = [0.0, 0.0], max = [0.8, 0.6]}]
[[walls]]
type = "disk"
centre = [0.4, 0.3]
radius = 0.1
body = "solid"
"""
# the block's surroundings as four fluid blocks (fluid may cover a disk, not a block)
BLOCK_IN_WATER = """
blocks = [{min = [0.0, 0.0], max = [0.3, 0.6]}, {min = [0.5, 0.0], max = [0.8, 0.6]},
                {min = [0.3, 0.0], max = [0.5, 0.2]}, {min = [0.3, 0.4], max = [0.5, 0.6]}]
[[walls]]
type = "block"
min = [0.3, 0.2]
max = [0.5, 0.4]
body = "solid"
"""


def submerged(body: str, boundary: str = "dbc", extra: str = "") -> str:
    """A tank of still water 0.6 m deep (30 dp) with a body around (0.4, 0.3) submerged in it."""
    blocks, walls = body.split("[[walls]]")
    return f"""
[case]
name = "buoyancy"
dim = 2
[domain]
min = [-0.2, -0.2]
max = [1.0, 0.9]
slab_axis = 0
[fluid]
rho0 = {RHO0}
gravity = [0.0, -{G}]
hydrostatic_start = true
{blocks}
[[walls]]
{walls}
[[walls]]
type = "box"
min = [0.0, 0.0]
max = [0.8, 0.7]
open_sides = ["+y"]
[[bodies]]
name = "solid"
moment_centre = [0.3, 0.3]
{extra}
[numerics]
dp = 0.02
sound_speed = 35.0
boundary = "{boundary}"
[run]
t_end = 10.0
pictures = false
vtu = false
"""


@pytest.mark.parametrize("boundary", ["dbc", "mdbc"])
@pytest.mark.parametrize("shape", ["disk", "block"])
def test_a_submerged_body_feels_its_buoyancy(tmp_path, shape, boundary):
    case = parse_case(load_toml(submerged(DISK_IN_WATER if shape == "disk" else BLOCK_IN_WATER, boundary)))
    sim = Simulation(case, "", tmp_path, log=lambda s: None)
    n_body = int((sim.ps["body"] == 1).sum())
    weight = RHO0 * G * n_body * case.numerics.dp ** 2   # rho0 |g| V, V = n dp^2
    if shape == "block":
        assert n_body * case.numerics.dp ** 2 == pytest.approx(0.2 * 0.2)
    t, loads = 0.0, []
    for k in range(400):
        t += sim.integrator.step(sim.ps, t, k)
        loads.append(sim.body_forces.reduce(sim.integrator.last_body_forces)["solid"])
    fx, fy, mz = (np.array([getattr(ld, name)[a] for ld in loads]) for name, a in (("force", 0), ("force", 1),
                                                                                   ("moment", 2)))
    assert abs(fy.mean() / weight - 1) < 0.01
    assert abs(fx.mean()) < 1e-9 * weight
    # buoyancy acts through the centre (0.4, 0.3) of the displaced water: 0.1 m right of the moment centre
    assert abs(mz.mean() / (0.1 * fy.mean()) - 1) < 1e-9
    assert abs(np.mean([ld.viscous[1] for ld in loads])) < 0.01 * weight   # at rest: pressure, not viscosity


# ---- the disk wall and free-standing blocks -------------------------------------------------------------------
def disk_case(dim, centre, radius, length=0.0, boundary="mdbc", fluid=True):
    hi = [1.0, 1.0] + [0.6] * (dim - 2)
    disk = f'type = "disk"\ncentre = {toml_value(list(centre))}\nradius = {radius}'
    if dim == 3:
        disk += f"\nlength = {length}"
    blocks = f"blocks = [{{min = {toml_value([0.0] * dim)}, max = {toml_value(hi)}}}]" if fluid else (
        f"blocks = [{{min = {toml_value([0.0] * dim)}, max = {toml_value([0.1] * dim)}}}]")
    text = f"""
[case]
name = "disk"
dim = {dim}
[domain]
min = {toml_value([0.0] * dim)}
max = {toml_value(hi)}
periodic = {toml_value([True] * dim)}
[fluid]
rho0 = {RHO0}
{blocks}
[[walls]]
{disk}
[numerics]
dp = 0.025
sound_speed = 10.0
boundary = "{boundary}"
[run]
t_end = 1.0
"""
    return parse_case(load_toml(text))


DISKS = [(2, (0.5, 0.5), 0.1, 0.0), (2, (0.5, 0.5), 0.137, 0.0), (2, (0.475, 0.525), 0.2, 0.0),
         (2, (0.5, 0.5), 0.025, 0.0), (3, (0.5, 0.5, 0.3), 0.1, 0.6), (3, (0.5, 0.5, 0.3), 0.15, 0.3)]


@pytest.mark.parametrize("dim, centre, radius, length", DISKS)
def test_disk_count_is_the_built_one_and_it_takes_the_fluids_place(dim, centre, radius, length):
    case = disk_case(dim, centre, radius, length)
    ps = build_particles(case)
    wall = ps["kind"] == Kind.WALL
    assert count_wall_particles(case, case.walls[0]) == int(wall.sum()) > 0
    assert count_particles(case) == len(ps)
    # the fluid lattice less the disk's points: every lattice point once
    full = lattice(case.fluid.blocks[0].min, case.fluid.blocks[0].max, case.numerics.dp)
    cells = np.unique(np.round(ps["pos"] / case.numerics.dp - 0.5).astype(int), axis=0)
    assert len(ps) == len(full) == len(cells)
    r = np.hypot(ps["pos"][:, 0] - centre[0], ps["pos"][:, 1] - centre[1])
    along = np.abs(ps["pos"][:, 2] - centre[2]) < length / 2 if dim == 3 else np.ones(len(ps), bool)
    assert (r[wall] < radius).all() and along[wall].all()
    assert (r[~wall & along] >= radius - 1e-12).all()   # no fluid inside the disk or the cylinder


@pytest.mark.parametrize("dim, centre, radius, length", DISKS)
def test_disk_offsets_land_on_the_mirror_point(dim, centre, radius, length):
    """Ghost node = x + 2 (r - |x - c|) (x - c)/|x - c| (radially, in the x-y plane), for every particle within the
    wall's layers of the rim; the deeper ones see no fluid, and their ghost node is themselves."""
    case = disk_case(dim, centre, radius, length)
    ps = build_particles(case)
    wall = ps["kind"] == Kind.WALL
    x, off = ps["pos"][wall], ps["offset"][wall]
    d = x[:, :2] - np.array(centre[:2])
    dist = np.hypot(d[:, 0], d[:, 1])
    depth = radius - dist
    near = depth <= wall_layers(case, case.walls[0]) * case.numerics.dp
    mirror = x[near, :2] + 2 * depth[near, None] * d[near] / dist[near, None]
    np.testing.assert_allclose(x[near, :2] + off[near, :2], mirror, rtol=0, atol=1e-12)
    ghost = x[near, :2] + off[near, :2] - np.array(centre[:2])
    np.testing.assert_allclose(np.hypot(ghost[:, 0], ghost[:, 1]), radius + depth[near], rtol=0, atol=1e-12)
    assert (off[~near] == 0).all()
    if dim == 3:
        assert (off[:, 2] == 0).all()


def test_a_free_block_mirrors_across_its_nearest_face():
    case = parse_case(load_toml(submerged(BLOCK_IN_WATER, "mdbc")))
    ps = build_particles(case)
    block = ps["body"] == 1
    x, off = ps["pos"][block], ps["offset"][block]
    lo, hi = np.array([0.3, 0.2]), np.array([0.5, 0.4])
    depth = np.minimum(x - lo, hi - x).min(axis=1)
    ghost = x + off
    outside = np.maximum(lo - ghost, ghost - hi).max(axis=1)   # how far the ghost node lies outside the block
    near = depth <= wall_layers(case, case.walls[0]) * case.numerics.dp   # 4 layers of the 5 to the centre
    assert near.any() and not near.all()
    np.testing.assert_allclose(outside[near], depth[near], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(off[near], axis=1), 2 * depth[near], rtol=0, atol=1e-12)
    assert (off[~near] == 0).all()


# ---- bad input ------------------------------------------------------------------------------------------------
BASE = submerged(DISK_IN_WATER)
BAD = {
    "body-no-wall-names": (BASE.replace('body = "solid"', ""), ["bodies[0]", "no wall belongs to body 'solid'"]),
    "wall-names-unknown-body": (BASE.replace('body = "solid"', 'body = "solidd"'),
                                ["walls[0].body", "'solidd' is not a body", "did you mean 'solid'?"]),
    "duplicate-body": (BASE + '[[bodies]]\nname = "solid"\nmoment_centre = [0.1, 0.1]\n',
                       ["bodies[1].name", "is the name of bodies[0] too"]),
    "body-name-not-plain": (BASE.replace('name = "solid"', 'name = "my body"').replace('body = "solid"',
                                                                                       'body = "my body"'),
                            ["bodies[0].name", "not a plain name"]),
    "moment-centre-outside": (BASE.replace("moment_centre = [0.3, 0.3]", "moment_centre = [5.0, 0.3]"),
                              ["bodies[0].moment_centre", "outside the domain along x"]),
    "moment-centre-length": (BASE.replace("moment_centre = [0.3, 0.3]", "moment_centre = [0.3]"),
                             ["bodies[0].moment_centre", "expected 2 finite numbers"]),
    "speed-without-length": (submerged(DISK_IN_WATER, extra="reference_speed = 1.0"),
                             ["bodies[0].reference_length", "missing", "reference_speed"]),
    "length-without-speed": (submerged(DISK_IN_WATER, extra="reference_length = 0.2"),
                             ["bodies[0].reference_speed", "missing", "reference_length"]),
    "area-in-2d": (submerged(DISK_IN_WATER, extra="reference_speed = 1.0\nreference_area = 0.2"),
                   ["bodies[0].reference_area", "2D", "reference_length"]),
    "lift-along-drag": (submerged(DISK_IN_WATER, extra='lift_axis = "x"'), ["bodies[0].lift_axis", "drag axis"]),
    "axis-z-in-2d": (submerged(DISK_IN_WATER, extra='drag_axis = "z"'), ["bodies[0].drag_axis", "not an axis"]),
    "disk-off-the-fluid-lattice": (BASE.replace("centre = [0.4, 0.3]", "centre = [0.41, 0.3]"),
                                   ["walls[0]", "spacings off that of fluid.blocks[0] along x", "the disk's centre a whole number"]),
    "disk-without-radius": (BASE.replace("radius = 0.1", ""), ["walls[0].radius", "less than one particle spacing"]),
    "disk-with-corners": (BASE.replace("radius = 0.1", "radius = 0.1\nmin = [0.3, 0.2]"),
                          ["walls[0].min", "no meaning for a disk"]),
    "block-without-corner": (submerged(BLOCK_IN_WATER).replace("max = [0.5, 0.4]\n", ""),
                             ["walls[0].max", "missing"]),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_bodies_are_named_in_one_line(name):
    text, fragments = BAD[name]
    with pytest.raises(CaseError) as err:
        parse_case(load_toml(text))
    message = str(err.value)
    assert "\n" not in message
    for f in fragments:
        assert f in message, (f, message)
