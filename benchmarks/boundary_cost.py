"""A boundary particle's pair-kernel time against a fluid particle's, the weight slabs are balanced by.

    python -m benchmarks.boundary_cost [--particles 100000 500000] [--repeat 3]

On the 3D dam break (1 thread), the fluid kernel runs with only the fluid particles active, then with
only the boundary particles; the time per active particle of each gives the ratio that
`psph.assemble.BOUNDARY_COST` holds.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba

from benchmarks.throughput import dp_for, simulation_for

KIND_ARG, ACTIVE_ARG = 7, 8  # positions of kind and active in the fluid kernel's arguments


def seconds_per_particle(sim, fluid: bool, repeat: int) -> float:
    """Median kernel seconds per active particle, with only fluid (or only boundary) particles active."""
    rhs = sim.rhs
    kernel = rhs.kernel
    runs = []

    def only_some(*args):
        args = list(args)
        kind = args[KIND_ARG]
        args[ACTIVE_ARG] = args[ACTIVE_ARG] & ((kind == 0) if fluid else (kind != 0))
        t0 = time.perf_counter()
        kernel(*args)
        runs.append((time.perf_counter() - t0) / max(int(args[ACTIVE_ARG].sum()), 1))

    rhs.kernel = only_some
    try:
        for _ in range(repeat):
            rhs.evaluate(sim.ps)
    finally:
        rhs.kernel = kernel
    return statistics.median(runs)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, nargs="+", default=[100_000, 500_000])
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    numba.set_num_threads(1)
    for target in args.particles:
        dp = dp_for("dam-break-3d", target, [])
        _, sim = simulation_for("dam-break-3d", dp, [], "benchmark-results/boundary-cost")
        sim.integrator.step(sim.ps, 0.0, 0)  # compiles, sorts
        fluid = seconds_per_particle(sim, True, args.repeat)
        wall = seconds_per_particle(sim, False, args.repeat)
        print(f"{len(sim.ps)} particles: fluid {fluid * 1e6:.3f} us, boundary {wall * 1e6:.3f} us per particle "
              f"and evaluation; boundary / fluid = {wall / fluid:.3f}", flush=True)


if __name__ == "__main__":
    main()
