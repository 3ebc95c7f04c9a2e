"""The slab layer's parallel passes (psph.decomposition.faces) against the numpy they replace."""

import numpy as np
import pytest

from psph.decomposition.faces import BLOCK, near_faces, wrap_axis
from psph.neighbours import Grid, cell_keys

RNG = np.random.default_rng(5)
SIZES = (0, 1, BLOCK - 1, BLOCK + 1, 3 * BLOCK + 17)


@pytest.mark.parametrize("n", SIZES)
def test_near_faces_select_whole_cells_as_the_sort_computes_them(n):
    origin, cell, length = -1.3, 0.07, 1.0
    pos = RNG.uniform(-0.1, 1.1, (n, 3))
    pos[: n // 7, 2] = origin + 25 * cell  # on a cell's lower edge
    x = pos[:, 2]  # a column of an (n, 3) array, as the image plan passes it
    low, high = near_faces(x, origin, cell, length, 40, -length, 15)
    # the cells the neighbour sort gives the shifted copies (a grid of one row along x)
    grid = Grid(np.array([origin, origin]), cell, np.array([100, 1]), 2 * cell)

    def sort_cells(shift):
        return cell_keys(grid, 1, (np.column_stack([x + shift, np.zeros(n)]), np.zeros(n, np.int64)))[0]

    assert np.array_equal(low, np.flatnonzero(sort_cells(length) <= 40))
    assert np.array_equal(high, np.flatnonzero(sort_cells(-length) >= 15))
    assert n < 100 or 0 < len(low) < n and 0 < len(high) < n


def test_halo_and_images_take_every_particle_of_a_cell_they_reach():
    """A cell cut by the halo's reach comes whole: its lanes in the pair kernel do not depend on the ranks."""
    from psph.decomposition import Decomposition

    cell, reach = 0.1, 0.27
    dec = Decomposition(None, [0.0], [1.0], (True,), reach, cell=cell, origin=[-0.35])
    x = np.linspace(0.0, 1.0, 1001)[:-1]
    low, high = dec._near(x, 0, 0.0, 1.0, 1.0, -1.0)
    # images of the low face land above 1.0: every particle of the cells up to the one holding 1.0 + reach
    last = np.floor((1.0 + reach + 0.35) / cell)
    assert np.array_equal(low, np.flatnonzero(np.floor((x + 1.0 + 0.35) / cell) <= last))
    assert x[low].max() > 0.34  # past the reach (0.27), to the end of its cell at 0.35
    first = np.floor((0.0 - reach + 0.35) / cell)
    assert np.array_equal(high, np.flatnonzero(np.floor((x - 1.0 + 0.35) / cell) >= first))
    assert x[high].min() < 0.66  # below 1 - reach, from the start of its cell at 0.65


@pytest.mark.parametrize("n", SIZES)
def test_wrap_axis_equals_numpy_masked_updates(n):
    lo, hi = -0.2, 0.4
    length = hi - lo
    pos = RNG.uniform(lo - 0.05, hi + 0.05, (n, 3))
    pos[: n // 9, 1] = hi  # on the upper face: outside the half-open period, moves down
    ref = RNG.normal(size=(n, 3))
    want_pos, want_ref, alone = pos.copy(), ref.copy(), pos.copy()
    below, above = want_pos[:, 1] < lo, want_pos[:, 1] >= hi
    for mask, shift in ((below, length), (above, -length)):
        want_pos[mask, 1] += shift
        want_ref[mask, 1] += shift
    wrap_axis(pos, ref, 1, lo, hi, length)
    assert np.array_equal(pos, want_pos) and np.array_equal(ref, want_ref)
    wrap_axis(alone, alone[:0], 1, lo, hi, length)  # without a pos_ref
    assert np.array_equal(alone, want_pos)
