"""Cell-linked neighbour search (psph.neighbours): the pairs it yields are exactly the brute-force pairs."""

import math

import numpy as np
import pytest
from numba import njit

from psph.assemble import FluidRHS
from psph.cases.build import build_particles
from psph.config import load_toml, parse_case
from psph.decomposition.slabs import Decomposition
from psph.neighbours import MAX_ROWS, Grid, neighbour_rows, sort_by_cell
from psph.particles import ParticleSet


@njit(cache=True)
def pairs_by_rows(pos, query, origin, cell, ncell, support, cell_start):
    """(query index, sorted index) of every sorted particle strictly within `support` of each query
    point, visiting only the index ranges neighbour_rows returns."""
    rows = np.empty((MAX_ROWS, 2), np.int64)
    s2 = support * support
    out_i = []
    out_j = []
    visited = 0
    for i in range(query.shape[0]):
        n_rows = neighbour_rows(query[i], origin, cell, ncell, support, cell_start, rows)
        for k in range(n_rows):
            for j in range(rows[k, 0], rows[k, 1]):
                visited += 1
                r2 = 0.0
                for a in range(pos.shape[1]):
                    d = query[i, a] - pos[j, a]
                    r2 += d * d
                if r2 < s2:
                    out_i.append(i)
                    out_j.append(j)
    return np.array(out_i, np.int64), np.array(out_j, np.int64), visited


def brute_pairs(a, b, support, box=None, periodic=()):
    """Set of (i, j) with |a_i - b_j| < support, minimum image along the periodic axes of a box."""
    d = a[:, None, :] - b[None, :, :]
    for axis, per in enumerate(periodic):
        if per:
            d[..., axis] -= box[axis] * np.round(d[..., axis] / box[axis])
    i, j = np.nonzero((d * d).sum(axis=-1) < support * support)
    return set(zip(i.tolist(), j.tolist()))


def cell_of(pos, grid):
    c = np.clip(np.floor((pos - grid.origin) / grid.cell).astype(np.int64), 0, grid.ncell - 1)
    lin = np.zeros(len(pos), np.int64)
    for a in range(pos.shape[1] - 1, -1, -1):
        lin = lin * grid.ncell[a] + c[:, a]
    return lin


@pytest.mark.parametrize("split", [1, 2, 3])
@pytest.mark.parametrize("dim", [2, 3])
def test_sort_is_by_cell_then_gid(dim, split):
    rng = np.random.default_rng(dim * 10 + split)
    n = 400
    lo, hi = np.zeros(dim), np.array([1.0, 0.7, 0.5][:dim])
    pos = rng.uniform(lo, hi, (n, dim))
    pos[: n // 4] = pos[n // 4: n // 2]  # coincident points: the gid must break ties
    gid = rng.permutation(n).astype(np.int64)
    grid = Grid.covering(lo, hi, 0.2, split)
    order, start = sort_by_cell(pos, gid, grid)
    cells = cell_of(pos[order], grid)
    key = cells * n + gid[order]
    assert np.all(np.diff(key) > 0)
    np.testing.assert_array_equal(start, np.searchsorted(cells, np.arange(grid.n_cells + 1), side="left"))
    assert sorted(order.tolist()) == list(range(n))


@pytest.mark.parametrize("split", [1, 2, 3])
@pytest.mark.parametrize("dim", [2, 3])
def test_pairs_equal_brute_force(dim, split):
    rng = np.random.default_rng(100 + dim * 10 + split)
    n = 600 if dim == 2 else 900
    lo, hi = np.zeros(dim), np.array([1.0, 0.8, 0.6][:dim])
    support = 0.17
    pos = rng.uniform(lo, hi, (n, dim))
    gid = np.arange(n, dtype=np.int64)
    grid = Grid.covering(lo, hi, support, split)
    order, start = sort_by_cell(pos, gid, grid)
    spos = pos[order]
    # query points: the particles, plus points near and beyond the domain faces (clamped to edge cells)
    query = np.concatenate([spos, rng.uniform(lo - 0.6 * support, hi + 0.6 * support, (200, dim))])
    qi, qj, visited = pairs_by_rows(spos, query, grid.origin, grid.cell, grid.ncell, support, start)
    found = list(zip(qi.tolist(), qj.tolist()))
    assert len(found) == len(set(found))  # no pair visited twice
    assert set(found) == brute_pairs(query, spos, support)
    # the culling works: far fewer candidates than all particles per query, and (for split >= 2) not many
    # more than the sphere of the support holds (volume ratio of the scanned cells to the sphere)
    assert visited < 0.5 * len(query) * n
    if split >= 2:
        assert visited < 3.0 * len(found)


@pytest.mark.parametrize("split", [1, 2, 3])
@pytest.mark.parametrize("dim", [2, 3])
def test_periodic_pairs_through_halo_equal_minimum_image(dim, split):
    """Owned particles + Decomposition ghosts, searched in the same grid, give the minimum-image pairs."""
    rng = np.random.default_rng(200 + dim * 10 + split)
    n = 500 if dim == 2 else 800
    lo, hi = np.zeros(dim), np.array([1.0, 0.8, 0.6][:dim])
    support = 0.19
    periodic = (True, False, True)[:dim] if dim == 3 else (True, True)
    pos = rng.uniform(lo, hi, (n, dim))
    gid = np.arange(n, dtype=np.int64)
    ps = ParticleSet({"pos": pos, "gid": gid})
    dec = Decomposition(None, lo, hi, periodic, support)
    ghosts = dec.halo(ps, ("pos", "gid"))
    all_pos = np.concatenate([pos, ghosts["pos"]])
    all_gid = np.concatenate([gid, ghosts["gid"]])
    grid = Grid.covering(lo, hi, support, split)
    order, start = sort_by_cell(all_pos, all_gid, grid)
    spos, sgid = all_pos[order], all_gid[order]
    qi, qj, _ = pairs_by_rows(spos, pos, grid.origin, grid.cell, grid.ncell, support, start)
    found = list(zip(qi.tolist(), sgid[qj].tolist()))
    # box edges >= 2 supports: one image at most per pair, so (i, gid j) is unique
    assert len(found) == len(set(found))
    assert set(found) == brute_pairs(pos, pos, support, box=hi - lo, periodic=periodic)


@pytest.mark.parametrize("dim", [2, 3])
def test_periodic_images_equal_batch_by_batch_concatenation(dim):
    """The halo gathers images (images of images at the corners) straight into one array per field: the
    same rows as appending each batch of the plan to the owned particles and the ghosts so far."""
    rng = np.random.default_rng(17 + dim)
    n = 400
    lo, hi = np.zeros(dim), np.array([1.0, 0.8, 0.6][:dim])
    fields = {"pos": rng.uniform(lo, hi, (n, dim)), "gid": np.arange(n, dtype=np.int64),
              "kind": rng.integers(0, 2, n).astype(np.int8), "rho": rng.uniform(990, 1010, n),
              "tau": rng.normal(size=(n, 6))}
    ps = ParticleSet(fields)
    dec = Decomposition(None, lo, hi, (True,) * dim, 0.19)
    names = tuple(fields)
    ghosts = dec.halo(ps, names)
    expected = {k: v[:0] for k, v in fields.items()}
    for idx, a, shift in dec._image_plan(fields["pos"], None):
        for k in names:
            rows = np.concatenate([fields[k], expected[k]])[idx].copy()
            if k == "pos":
                rows[:, a] += shift
            expected[k] = np.concatenate([expected[k], rows])
    assert len(expected["pos"]) > n // 2  # corners and edges: several batches
    for k in names:
        assert ghosts[k].dtype == fields[k].dtype and np.array_equal(ghosts[k], expected[k]), k
    fields["rho"] += 1.0
    assert np.array_equal(dec.refresh(ps, ("rho",))["rho"], expected["rho"] + 1.0)  # the same plan, no pos


CASE = """
[case]
name = "t"
dim = 2
[domain]
min = [0.0, 0.0]
max = [0.5, 0.5]
periodic = [true, true]
[fluid]
rho0 = 1.0
blocks = [{min = [0.0, 0.0], max = [0.5, 0.5]}]
[numerics]
dp = 0.025
sound_speed = 10.0
[run]
t_end = 1.0
"""


def test_fluid_rhs_sorts_by_cell_as_built():
    """FluidRHS.evaluate leaves the particles in the canonical (cell, gid) order, whoever calls it."""
    case = parse_case(load_toml(CASE))
    ps = build_particles(case)
    rng = np.random.default_rng(3)
    ps["pos"][:] = rng.uniform(0.0, 0.5, ps["pos"].shape)
    rhs = FluidRHS(case, Decomposition(None, case.domain.min, case.domain.max, case.periodic, 2 * case.h))
    rhs.evaluate(ps)
    assert np.all(np.diff(cell_of(ps["pos"], rhs.grid)) >= 0)


def test_grid_rejects_too_many_rows():
    # 3D rows per particle (2 split + 1)^2 must fit MAX_ROWS (128): split 5 gives 121, split 6 gives 169
    Grid.covering(np.zeros(3), np.ones(3), 0.1, 5)
    with pytest.raises(ValueError, match="cell_split"):
        Grid.covering(np.zeros(3), np.ones(3), 0.1, 6)
    assert math.isclose(Grid.covering(np.zeros(2), np.ones(2), 0.3, 3).cell, 0.1)


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_keys_equal_numpy_on_and_off_cell_faces(dim):
    """The blocked, vectorised cell keys give numpy's floor((x - origin) / cell), clamped, x fastest."""
    from psph.neighbours import KEY_BLOCK, cell_keys

    rng = np.random.default_rng(3)
    grid = Grid(-0.5 * np.ones(dim), 0.0481, np.array([125, 95, 12][:dim], np.int64), 0.0962)
    for n in (0, 1, KEY_BLOCK - 1, KEY_BLOCK + 1, 3 * KEY_BLOCK + 17):
        pos = rng.uniform(-1.0, 6.5, (n, dim))  # some beyond the grid: clamped
        pos[: n // 5] = np.round(pos[: n // 5] / grid.cell) * grid.cell + grid.origin  # on cell faces
        gid = rng.permutation(n).astype(np.int64)
        lin = np.zeros(n, np.int64)
        for a in range(dim - 1, -1, -1):
            lin = lin * grid.ncell[a] + np.clip(np.floor((pos[:, a] - grid.origin[a]) / grid.cell).astype(np.int64),
                                                0, grid.ncell[a] - 1)
        cells, keys = cell_keys(grid, n + 1, (pos, gid))
        assert np.array_equal(cells, lin) and np.array_equal(keys, lin * (n + 1) + gid)
        k = n // 3  # two parts, as owned and ghost particles: the same keys, nothing concatenated
        two = cell_keys(grid, n + 1, (pos[:k], gid[:k]), (pos[k:], gid[k:]))
        assert np.array_equal(two[0], lin) and np.array_equal(two[1], keys)


@pytest.mark.parametrize("n_ghost", [0, 1, 500])
def test_canonical_sort_equals_argsort_of_cell_and_id(n_ghost):
    """The canonical sort of owned particles with ghosts past them gives the argsort of cell * span + id
    over both, for shuffled, nearly sorted and crowded input; and its cell starts."""
    rng = np.random.default_rng(11)
    grid = Grid.covering(np.zeros(3), np.array([1.0, 0.6, 0.3]), 0.1, 2)
    n = 3000
    pos = rng.uniform(0, 1, (n + n_ghost, 3)) * [1.0, 0.6, 0.3]
    pos[:200] = pos[0]  # one crowded cell
    gid = rng.permutation(n + n_ghost).astype(np.int64)
    from psph.neighbours import cell_keys

    for _ in ("random input", "nearly sorted input"):
        cells = cell_keys(grid, 1, (pos, gid))[0]
        want = np.argsort(cells * (n + n_ghost) + gid)
        order, start = sort_by_cell(pos[:n], gid[:n], grid, pos[n:], gid[n:]) if n_ghost else sort_by_cell(pos, gid, grid)
        assert np.array_equal(order, want)
        assert np.array_equal(start, np.searchsorted(cells[want], np.arange(grid.n_cells + 1)))
        # next: the owned particles in canonical order, then jostled (a time step's nearly sorted input)
        idx = np.concatenate([want[want < n], np.arange(n, n + n_ghost)])
        pos, gid = pos[idx] + rng.normal(0, 0.01, pos.shape), gid[idx]
