"""What a case will need of the machine, estimated before anything is built, and the machine's own limits.

A spacing too fine for the machine must be refused with figures, not found out by an allocation that
fails half-way through the build (or by the kernel's out-of-memory killer).
"""

from __future__ import annotations

import math
import os

from psph.errors import CaseError

# Peak bytes per particle of a run: the state, the neighbour phase's sorted copies, the pair kernel's lanes and
# the copy kept for last_good.h5, rounded up from what benchmarks.throughput measures (see the README). Every
# rank builds the whole case before it keeps its slab, so the build counts once per rank.
BYTES_PER_PARTICLE = 500
BUILD_BYTES_PER_PARTICLE = 200
CELL_BYTES = 16          # the cell-start array and its counts, per cell of the neighbour grid
KEY_LIMIT = 2 ** 62      # sort keys are cell * id span + id in int64


def machine_memory() -> tuple[int, int]:
    """(total, available) bytes of this node's memory, from /proc/meminfo where there is one."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    available = total
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return total, available


def _gib(n: float) -> str:
    return f"{n / 2 ** 30:.3g} GiB"


def estimate(case) -> dict:
    """Particles and neighbour cells a fluid case will hold, counted in floats (a count too large for int64 is
    what this check is for)."""
    from psph.cases.build import count_particles

    support = 2 * case.h
    cell = support / case.numerics.cell_split
    cells = 1.0
    for lo, hi in zip(case.domain.min, case.domain.max):   # as neighbours.Grid.covering pads the domain
        cells *= math.ceil((hi - lo + 2 * (support + cell)) / cell)
    try:
        particles = float(count_particles(case))
    except OverflowError:   # more particles than a float can count
        particles = math.inf
    return {"particles": particles, "cells": cells}


def check_fits(case, ranks_on_node: int = 1, ranks: int = 1) -> dict:
    """Refuse (CaseError on numerics.dp) a case whose particles, or whose neighbour grid, cannot fit in this
    node's memory; returns the estimate, with a warning if it needs more than is free now."""
    est = estimate(case)
    n, cells = est["particles"], est["cells"]
    share = n * ranks_on_node / max(ranks, 1)
    need = share * BYTES_PER_PARTICLE + ranks_on_node * (n * BUILD_BYTES_PER_PARTICLE + cells * CELL_BYTES)
    total, available = machine_memory()
    dp = case.numerics.dp
    if need > total:
        raise CaseError("numerics.dp", f"{dp:g} m gives about {n:.3g} particles and {cells:.3g} neighbour cells, "
                                       f"about {_gib(need)} on this node ({ranks_on_node} rank(s) here), more than "
                                       f"its {_gib(total)} of memory",
                        f"use a larger dp (memory goes as dp^-{case.dim}), or more nodes")
    if cells * max(n, 1) >= KEY_LIMIT:
        raise CaseError("numerics.dp", f"{dp:g} m gives {cells:.3g} neighbour cells for {n:.3g} particles, more "
                                       f"than the neighbour search's sort keys can number",
                        "use a larger dp, or a domain closer around the fluid")
    est["warning"] = (f"the case needs about {_gib(need)}, more than the {_gib(available)} now free of this node's "
                      f"{_gib(total)}: it may swap or be killed") if need > available else ""
    return est


# The structure's sparse tangent and its factorisation, per degree of freedom: a shell mesh's tangent holds
# about 50 entries a row, and a direct factorisation's fill-in some tens of times that; a generous bound, since
# the check is against a mesh many times too fine, not a tight budget
BYTES_PER_DOF = 20_000


def check_structure_fits(case) -> None:
    """Refuse a structure-only case whose mesh is too fine for this node's memory (CaseError naming the key)."""
    from psph.solid.build import estimated_dofs

    dofs = estimated_dofs(case)
    need = dofs * BYTES_PER_DOF
    total, _ = machine_memory()
    if need > total:
        key = {"solid": "solid.elements_along", "membrane": "membrane.elements",
               "wing": "wing.mesh" if case.structure == "wing" and case.wing.mesh else "wing.element_size"}[
            case.structure]
        raise CaseError(key, f"gives about {dofs:.3g} degrees of freedom, about {_gib(need)} for the solver, more "
                             f"than this node's {_gib(total)} of memory", "use a coarser mesh")
