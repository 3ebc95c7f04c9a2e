"""What a case will need of the machine, estimated before anything is built, and the machine's own limits.

A spacing too fine for the machine must be refused with figures, not found out by an allocation that
fails half-way through the build (or by the kernel's out-of-memory killer).
"""

from __future__ import annotations

import os

from psph.errors import CaseError

# Peak bytes per particle of a run: the state, the neighbour phase's sorted copies and the pair kernel's
# lanes (benchmarks.throughput measures 310-440 depending on precision and size), with room for the build's
# temporaries. Every rank builds the whole case before it keeps its slab, so the build counts once per rank.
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
    """Particles and cells a fluid case will hold, and the bytes they need on one node."""
    from psph.assemble import neighbour_grid
    from psph.cases.build import count_particles

    n = count_particles(case)
    grid = neighbour_grid(case)
    return {"particles": n, "cells": grid.n_cells}


def check_fits(case, ranks_on_node: int = 1, ranks: int = 1) -> dict:
    """Refuse (CaseError on numerics.dp) a case whose particles, or whose neighbour grid, cannot fit in this
    node's memory; returns the estimate with the bytes expected on the node."""
    est = estimate(case)
    n, cells = est["particles"], est["cells"]
    share = n * ranks_on_node / max(ranks, 1)
    need = int(share * BYTES_PER_PARTICLE + ranks_on_node * (n * BUILD_BYTES_PER_PARTICLE + cells * CELL_BYTES))
    est["bytes_on_node"] = need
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


# The structure's sparse tangent and its factorisation (fill-in included), per degree of freedom
BYTES_PER_DOF = 20_000


def check_structure_fits(case) -> None:
    """Refuse a structure-only case whose mesh is too fine for this node's memory (CaseError naming the key)."""
    from psph.solid.build import estimated_dofs

    dofs = estimated_dofs(case)
    need = dofs * BYTES_PER_DOF
    total, _ = machine_memory()
    if need > total:
        key = {"solid": "solid.elements_along", "membrane": "membrane.elements", "wing": "wing.element_size"}[
            case.structure]
        raise CaseError(key, f"gives about {dofs:.3g} degrees of freedom, about {_gib(need)} for the solver, more "
                             f"than this node's {_gib(total)} of memory", "use a coarser mesh")
