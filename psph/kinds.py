"""The particle kinds: one vocabulary for the state's `kind` field (int8), the kernels and the files.

The values are written to snapshots and checkpoints, so they never change (a test pins them). Numba
folds the members to constants, so a kernel that tests for a kind no scene of it holds costs nothing.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Kind(IntEnum):
    FLUID = 0   # moves by the fluid equations
    WALL = 1    # a boundary particle: fixed, moving or sliding, DBC or mDBC
    INLET = 2   # an inlet buffer particle: moves at the imposed velocity, a fluid neighbour to the fluid
    OUTLET = 3  # an outlet buffer particle: carries the fluid's state out, a fluid neighbour to the fluid


KIND_DTYPE = np.int8
BUFFERS = (Kind.INLET, Kind.OUTLET)


def describe(values) -> str:
    """'0 (fluid), 1 (wall)': the kinds by value and name, for messages."""
    return ", ".join(f"{int(k)} ({Kind(k).name.lower()})" for k in values)


def is_fluid(kind: np.ndarray) -> np.ndarray:
    return kind == Kind.FLUID


def is_wall(kind: np.ndarray) -> np.ndarray:
    return kind == Kind.WALL
