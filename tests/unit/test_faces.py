"""The slab layer's parallel passes (psph.decomposition.faces) against the numpy they replace."""

import numpy as np
import pytest

from psph.decomposition.faces import BLOCK, near_faces, wrap_axis

RNG = np.random.default_rng(5)
SIZES = (0, 1, BLOCK - 1, BLOCK + 1, 3 * BLOCK + 17)


@pytest.mark.parametrize("n", SIZES)
def test_near_faces_equal_flatnonzero_on_a_strided_column(n):
    pos = RNG.uniform(-0.1, 1.1, (n, 3))
    pos[: n // 7, 2] = 0.1  # exactly on the lower threshold: not below it
    pos[n // 7: n // 5, 2] = 0.9  # exactly on the upper one: at or above it
    x = pos[:, 2]  # a column of an (n, 3) array, as the image plan passes it
    low, high = near_faces(x, 0.1, 0.9)
    assert np.array_equal(low, np.flatnonzero(x < 0.1)) and np.array_equal(high, np.flatnonzero(x >= 0.9))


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
