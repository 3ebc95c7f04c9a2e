"""The cost of the canonical order: sorting by (global cell, global id) against sorting by cell alone.

    python -m benchmarks.determinism [--particles 1000000] [--repeat 5]

Every code with cell lists sorts by cell for locality; ordering the particles within a cell by id is what
makes sums independent of the decomposition. This measures that premium on the 3D dam break, as a
fraction of the time per step given (median of `benchmarks.throughput`, 1 thread) or measured here.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from benchmarks.common import load_case
from benchmarks.throughput import dp_for
from psph.cases.build import build_particles
from psph.neighbours import Grid, cell_keys, sort_by_cell


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=1_000_000)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--step-seconds", type=float, default=0.0, help="time per step to compare with (0: skip)")
    args = p.parse_args(argv)
    dp = dp_for("dam-break-3d", args.particles, [])
    case, _ = load_case("dam-break-3d", [f"numerics.dp={dp!r}"])
    ps = build_particles(case)
    rng = np.random.default_rng(0)
    ps["pos"] += rng.normal(0, 0.05 * dp, ps["pos"].shape)  # a realistic, slightly disordered state
    grid = Grid.covering(case.domain.min, case.domain.max, 2 * case.h, case.numerics.cell_split)
    order, _ = sort_by_cell(ps["pos"], ps["gid"], grid)
    ps.permute(order)  # the nearly sorted input of a time step
    ps["pos"] += rng.normal(0, 0.01 * dp, ps["pos"].shape)
    span = int(ps["gid"].max()) + 1

    def canonical():
        cells, keys = cell_keys(grid, span, (ps["pos"], ps["gid"]))
        return np.argsort(keys, kind="stable")

    def cell_only():
        cells, _ = cell_keys(grid, span, (ps["pos"], ps["gid"]))
        return np.argsort(cells, kind="stable")

    canonical(), cell_only()  # compile
    times = {}
    for name, fn in (("canonical (cell, id)", canonical), ("cell only", cell_only)):
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        times[name] = statistics.median(ts)
    n = len(ps)
    premium = times["canonical (cell, id)"] - times["cell only"]
    print(f"{n} particles: canonical sort {times['canonical (cell, id)']:.4f} s, cell-only sort "
          f"{times['cell only']:.4f} s, premium {premium:.4f} s per sort ({2 * premium:.4f} s per symplectic step)")
    if args.step_seconds:
        print(f"premium per step: {100 * 2 * premium / args.step_seconds:.2f} % of {args.step_seconds} s")


if __name__ == "__main__":
    main()
