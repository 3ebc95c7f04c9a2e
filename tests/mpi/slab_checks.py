"""Decomposition checks on 3 ranks, without the physics: `mpiexec -n 3 python slab_checks.py CHECK`.

Every rank builds the same global particle set and keeps its part; a check prints "ok" on each rank
(or the error it expects) and fails with an AssertionError otherwise.
"""

import sys
import traceback

import numpy as np
from mpi4py import MPI

from psph.decomposition.slabs import Decomposition
from psph.errors import SimulationDiverged
from psph.particles import ParticleSet

COMM = MPI.COMM_WORLD
LENGTH, SUPPORT, CELL = 3.0, 0.2, 0.1


def particles(x: np.ndarray) -> ParticleSet:
    """Particles at x along the slab axis, with fields of several widths that are functions of the id."""
    n = len(x)
    gid = np.arange(n, dtype=np.int64)
    y = np.random.default_rng(1).uniform(0.0, 1.0, n)
    return ParticleSet({"pos": np.column_stack([x, y]), "gid": gid, "kind": (gid % 3).astype(np.int8),
                        "group": (gid % 7).astype(np.int16), "tau": np.outer(gid, [1.0, 0.5, 0.25])})


def decomposition(periodic=False) -> Decomposition:
    return Decomposition(COMM, [0.0, 0.0], [LENGTH, 1.0], (periodic, False), SUPPORT, axis=0, cell=CELL)


def all_gids(ps) -> np.ndarray:
    return np.sort(np.concatenate(COMM.allgather(ps["gid"])))


def assert_owned_intact(dec, ps, n):
    assert np.all(dec.owner(ps["pos"]) == dec.rank)
    assert np.array_equal(all_gids(ps), np.arange(n))  # nobody lost or doubled
    g = ps["gid"]
    assert np.array_equal(ps["kind"], g % 3) and np.array_equal(ps["group"], g % 7)
    assert np.array_equal(ps["tau"], np.outer(g, [1.0, 0.5, 0.25]))


def check_relay_after_recut():
    """Mirrored and crowded: the particles of slab 0 now belong to slab 2, two slabs away."""
    n = 3000
    x = np.random.default_rng(0).uniform(0.0, LENGTH, n)
    dec = decomposition()
    ps = dec.select_own(particles(x))
    first = dec.bounds.copy()
    ps["pos"][:, 0] = (LENGTH - ps["pos"][:, 0]) ** 2 / LENGTH
    dec.balance(ps["pos"][:, 0])
    assert dec.rebalances == 1
    dec.migrate(ps)
    assert_owned_intact(dec, ps, n)
    assert np.array_equal(ps["pos"][:, 0], (LENGTH - x[ps["gid"]]) ** 2 / LENGTH)
    came_from = np.searchsorted(first, x[ps["gid"]], side="right") - 1
    assert COMM.allreduce(int(np.abs(came_from - dec.rank).max(initial=0)), op=MPI.MAX) == 2


def check_weighted_balance_evens_the_work():
    """Uniform particles whose right half weighs a quarter: each slab gets a third of the weight, to a cell."""
    n = 30000
    x = (np.arange(n) + 0.5) * LENGTH / n
    weight = np.where(x < LENGTH / 2, 1.0, 0.25)
    dec = decomposition()
    ps = dec.select_own(particles(x), weight)
    mine = np.where(ps["pos"][:, 0] < LENGTH / 2, 1.0, 0.25).sum()
    per_cell = n / (LENGTH / CELL)  # the most weight one cell holds
    assert abs(mine - weight.sum() / 3) <= per_cell, (mine, weight.sum() / 3)
    assert dec.imbalance(mine) <= 3 * per_cell / weight.sum()
    assert_owned_intact(dec, ps, n)


def check_far_move_in_a_step_is_refused():
    dec = decomposition()
    ps = dec.select_own(particles(np.linspace(0.01, LENGTH - 0.01, 300)))
    if dec.rank == 0:
        ps["pos"][0, 0] = 2.5
    try:
        dec.migrate(ps)
    except SimulationDiverged as exc:
        reports = COMM.gather(str(exc))
        if dec.rank == 0:
            print(f"{len(set(reports))} report from {len(reports)} ranks: {reports[0]}", flush=True)
        return
    raise AssertionError("a particle two slabs away was handed over")


def check_crowd_leaves_ranks_empty():
    """All particles in one cell: slabs stay a support and two cells wide, two ranks own nothing, and everything
    still works."""
    n = 200
    dec = decomposition()
    ps = dec.select_own(particles(np.linspace(0.25, 0.29, n)))  # the cell below slab 1's halo edge (0.4 - 0.2)
    width = SUPPORT + 2 * CELL - 1e-12
    assert np.all(np.diff(dec.bounds[1:-1]) >= width) and dec.bounds[1] >= width
    assert len(ps) == (n if dec.rank == 0 else 0)
    ghosts = dec.halo(ps, ("pos", "gid"))
    assert len(ghosts["gid"]) == (n if dec.rank == 1 else 0)  # the face of slab 1 is within a support of all
    ps["pos"][:, 0] += dec.bounds[1]  # the crowd crosses into slab 1
    dec.migrate(ps)
    assert len(ps) == (n if dec.rank == 1 else 0)
    assert_owned_intact(dec, ps, n)


def check_periodic_halo_is_complete():
    """Ghosts are the particles and periodic images within a support of the slab, bit for bit, and then
    the rest of every cell of the grid that holds one of them (whole cells: the float32 kernel's lanes
    depend on the content of a row of cells), and nothing from farther than a support and a cell."""
    n = 4000
    x = np.random.default_rng(2).uniform(0.0, LENGTH, n)
    dec = decomposition(periodic=True)
    full = particles(x)
    ps = dec.select_own(full)
    ghosts = dec.halo(ps, ("pos", "gid", "kind"))
    lo, hi = dec.slab
    near, around, cell_of = set(), {}, {}
    for shift in (-LENGTH, 0.0, LENGTH):
        xs = full["pos"][:, 0] + shift
        key = [(int(g), float(a), float(b)) for g, a, b in zip(full["gid"], xs, full["pos"][:, 1])]
        outside = (xs < lo) | (xs >= hi)
        within = ((xs >= lo - SUPPORT) & (xs < lo)) | ((xs >= hi) & (xs < hi + SUPPORT))
        cells = np.floor((xs - dec.origin[0]) / CELL).astype(int)
        for k in np.flatnonzero(within):
            near.add(key[k])
        for k in np.flatnonzero(outside & (xs > lo - SUPPORT - 2 * CELL) & (xs < hi + SUPPORT + 2 * CELL)):
            around.setdefault(cells[k], set()).add(key[k])
            cell_of[key[k]] = cells[k]
    got = {(int(g), float(a), float(b)) for g, (a, b) in zip(ghosts["gid"], ghosts["pos"])}
    assert near <= got
    assert got <= set(cell_of)  # none from farther than a support and a cell
    for c in {cell_of[k] for k in got}:
        assert around[c] <= got, f"cell {c} came in part"
    assert len(got) > len(near)  # the cells the support cuts came whole
    assert np.array_equal(ghosts["kind"], ghosts["gid"] % 3)


if __name__ == "__main__":
    assert COMM.Get_size() == 3, "run on 3 ranks"
    try:
        globals()[f"check_{sys.argv[1]}"]()
    except BaseException:
        traceback.print_exc()
        COMM.Abort(1)  # the other ranks may be waiting in a collective
    print(f"rank {COMM.Get_rank()}: ok", flush=True)
