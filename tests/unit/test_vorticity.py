"""The fluid's vorticity for the ParaView output (psph.analysis.vorticity) against fields whose curl is known:
a solid-body rotation (curl 2 Omega, exact for the difference form up to the lattice's moment error), a periodic
shear layer converging at second order in h, a uniform flow (none), and the walls and bodies left at zero."""

import math
import types

import numpy as np
import pytest

from psph.analysis.vorticity import vorticity
from psph.kinds import Kind


def case_of(h, lo, hi, periodic):
    return types.SimpleNamespace(h=h, domain=types.SimpleNamespace(min=lo, max=hi, periodic=periodic),
                                 numerics=types.SimpleNamespace(kernel="wendland"))


def lattice(n, dim):
    g = (np.arange(n) + 0.5) / n
    return np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)


def run(case, pos, vel, kind=None):
    n, dp = len(pos), 1.0 / round(len(pos) ** (1 / pos.shape[1]))
    kind = np.zeros(n, np.int8) if kind is None else kind
    return vorticity(case, pos, vel, np.full(n, dp ** pos.shape[1]), np.ones(n), kind)


def test_a_solid_body_rotation_has_twice_its_angular_velocity():
    n = 16
    pos = lattice(n, 3)
    omega = np.array([0.3, -0.5, 1.0])
    got = run(case_of(1.2 * math.sqrt(3) / n, [0.0] * 3, [1.0] * 3, [False] * 3), pos, np.cross(omega, pos - 0.5))
    inner = np.all(np.abs(pos - 0.5) < 0.5 - 3.0 / n, axis=1)   # a full support
    np.testing.assert_allclose(got[inner], np.broadcast_to(2 * omega, got[inner].shape), rtol=0, atol=2e-3)


def lattice_moment(n):
    """The curl the difference form gives a unit linear shear u_x = -y (curl 1) inside the lattice: the kernel's
    discrete moment, 1 less a fixed error at a fixed h / dp."""
    pos = lattice(n, 2)
    got = run(case_of(1.2 * math.sqrt(2) / n, [0.0, 0.0], [1.0, 1.0], [False, False]), pos,
              np.column_stack([-pos[:, 1], np.zeros(len(pos))]))
    inner = np.all(np.abs(pos - 0.5) < 0.5 - 4.0 / n, axis=1)
    assert np.ptp(got[inner, 2]) < 1e-12
    return got[inner, 2][0]


def test_a_periodic_shear_layer_converges_and_a_uniform_flow_has_none():
    """u_x = sin(2 pi y): the error is the kernel's smoothing, second order in h, on top of the lattice moment's
    fixed error (0.6 % at h = 1.70 dp)."""
    excess = []
    for n in (20, 40, 80):
        pos = lattice(n, 2)
        case = case_of(1.2 * math.sqrt(2) / n, [0.0, 0.0], [1.0, 1.0], [True, True])
        vel = np.column_stack([np.sin(2 * np.pi * pos[:, 1]), np.zeros(len(pos))])
        got = run(case, pos, vel)
        exact = -2 * np.pi * np.cos(2 * np.pi * pos[:, 1])   # omega_z = -d(u_x)/dy
        assert np.abs(got[:, :2]).max() == 0.0
        floor = abs(1.0 - lattice_moment(n))
        assert floor < 0.01
        excess.append(np.abs(got[:, 2] - exact).max() / (2 * np.pi) - floor)
        np.testing.assert_allclose(run(case, pos, np.tile([1.5, -0.7], (len(pos), 1))), 0.0, atol=1e-12)
    orders = [math.log2(a / b) for a, b in zip(excess, excess[1:])]
    assert min(orders) > 1.8, (excess, orders)


def test_walls_and_bodies_are_neither_targets_nor_neighbours():
    n = 20
    pos = lattice(n, 2)
    case = case_of(1.2 * math.sqrt(2) / n, [0.0, 0.0], [1.0, 1.0], [True, True])
    vel = np.column_stack([np.sin(2 * np.pi * pos[:, 1]), np.zeros(len(pos))])
    kind = np.zeros(len(pos), np.int8)
    wall = pos[:, 1] > 0.9
    kind[wall] = Kind.WALL
    fast = vel.copy()
    fast[wall] = 100.0   # a wall's own velocity: no part of the fluid's curl
    got = run(case, pos, fast, kind)
    assert np.all(got[wall] == 0.0)
    far = (pos[:, 1] > 0.2) & (pos[:, 1] < 0.7)   # beyond a support from the walls: as without them
    np.testing.assert_allclose(got[far], run(case, pos, vel)[far], rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [1, 2])
def test_one_or_two_cells_across_a_periodic_axis_count_each_neighbour_once(n):
    """A periodic length shorter than three cells: the wrapped cell offsets would visit a cell twice."""
    cells = 8
    pos = lattice(cells, 2)
    h = 0.5 / n / 2.0 * 0.999 if n == 2 else 0.3   # cells at least 2h wide: n cells across
    case = case_of(h, [0.0, 0.0], [1.0, 1.0], [True, True])
    vel = np.column_stack([np.sin(2 * np.pi * pos[:, 1]), np.zeros(len(pos))])
    got = run(case, pos, vel)
    # the same field by brute force over the nearest images
    from psph.kernels import WENDLAND, kernel_f, normalisation

    want = np.zeros(len(pos))
    a_d = normalisation(WENDLAND, 2, h)
    for i in range(len(pos)):
        d = pos[i] - pos
        d -= np.round(d)
        r = np.hypot(d[:, 0], d[:, 1])
        for j in np.flatnonzero((r < 2 * h) & (r > 0)):
            f = (1.0 / cells ** 2) * kernel_f(WENDLAND, r[j] / h, a_d, h)
            dv = vel[j] - vel[i]
            want[i] += f * (d[j, 0] * dv[1] - d[j, 1] * dv[0])
    np.testing.assert_allclose(got[:, 2], want, rtol=1e-12, atol=1e-12)
