"""The particle kinds: values are written to files, so they are pinned; the kernels fold them."""

import numpy as np
from numba import njit

from psph.kinds import Kind, describe


def test_kind_values_are_pinned():
    # snapshots and checkpoints store these numbers: changing one would misread every earlier file
    assert {k.name: int(k) for k in Kind} == {"FLUID": 0, "WALL": 1, "INLET": 2, "OUTLET": 3}


def test_describe_names_each_kind():
    assert describe(Kind) == "0 (fluid), 1 (wall), 2 (inlet), 3 (outlet)"


def test_numba_compares_int8_kinds_with_members():
    @njit
    def count(kind):
        n = 0
        for k in kind:
            if k == Kind.WALL:
                n += 1
        return n

    assert count(np.array([0, 1, 1, 2, 3], np.int8)) == 2
