"""What this machine's cores give in parallel, so psph's speed-ups can be judged against the ceiling.

    python -m benchmarks.machine

Two pure floating-point loops (no memory traffic), each with 1 and 2 numba threads in one process and
as two single-threaded processes at once against one alone:

- latency-bound: one dependent chain of multiply-adds, which leaves the core's floating-point units
  mostly idle. It scales 2x on two real cores, and also on two hardware threads of one core;
- throughput-bound: 32 independent chains, which keep the floating-point units busy, as an SPH pair loop
  does. It scales 2x only on two real cores; on two hardware threads of one core (which a virtual
  machine does not show) or a host that shares or throttles them it scales less, and no code that is
  bound by floating-point throughput can scale past it.

Then psph's own pair kernel, free of any parallel code: one single-threaded process stepping the 3D dam
break (`benchmarks.throughput`) alone, against two such processes at once. They share nothing but the
machine (cores, caches, memory, clock), so their combined throughput is the ceiling that 2 threads or
2 ranks of psph can reach on it; whatever falls short of it is psph's parallel overhead.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np


@numba.njit(parallel=True, cache=True)
def _spin(n_outer, n_inner):
    out = np.zeros(n_outer)
    for i in numba.prange(n_outer):
        x = 1.0 + i * 1e-9
        acc = 0.0
        for _ in range(n_inner):
            x = x * 1.0000001 + 1e-9
            acc += x * 0.5
        out[i] = acc
    return out


@numba.njit(parallel=True, cache=True, fastmath=True)
def _spin_wide(n_outer, n_inner):
    out = np.zeros(n_outer)
    for i in numba.prange(n_outer):
        x = np.empty(32)
        for k in range(32):
            x[k] = 1.0 + k * 1e-3 + i * 1e-9
        for _ in range(n_inner):
            for k in range(32):  # independent chains: the units stay busy
                x[k] = x[k] * 0.9999999 + 1e-7
        out[i] = x.sum()
    return out


LOOPS = {"latency-bound": ("_spin", (64, 4_000_000), (32, 4_000_000)),
         "throughput-bound": ("_spin_wide", (16, 2_000_000), (8, 2_000_000))}


def threads_speedup(loop, repeat=5):
    name, work, _ = LOOPS[loop]
    fn = globals()[name]
    fn(2, 10)
    times = {}
    for t in (1, 2):
        numba.set_num_threads(t)
        runs = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn(*work)
            runs.append(time.perf_counter() - t0)
        times[t] = statistics.median(runs)
    return times[1] / times[2], times


def _one_process_seconds(loop, count):
    name, _, work = LOOPS[loop]
    code = (f"import time, numba; from benchmarks.machine import {name} as fn; numba.set_num_threads(1); "
            f"fn(2, 10); t = time.perf_counter(); fn{work}; print(time.perf_counter() - t)")
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(count)]
    return [float(p.communicate()[0]) for p in procs]


def processes_speedup(loop, repeat=3):
    alone = statistics.median(_one_process_seconds(loop, 1)[0] for _ in range(repeat))
    together = statistics.median(max(_one_process_seconds(loop, 2)) for _ in range(repeat))
    return 2 * alone / together, alone, together


def kernel_copies_speedup(particles=100_000, steps=4, repeat=3):
    """Throughput of two single-threaded pair-kernel processes at once over one alone
    (`benchmarks.throughput.Ceiling`); alone and together take turns, and the result is the median of
    the ratios, with the median seconds per step alone and together."""
    from benchmarks.throughput import Ceiling, dp_for

    dp = dp_for("dam-break-3d", particles, [])
    with tempfile.TemporaryDirectory() as tmp, Ceiling("dam-break-3d", dp, [], tmp) as probe:
        rounds = [probe.seconds(steps) for _ in range(repeat)]
    return (statistics.median(2 * alone / together for alone, together in rounds),
            statistics.median(alone for alone, _ in rounds), statistics.median(together for _, together in rounds))


def main(argv=None):
    import argparse

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kernel-particles", type=int, default=100_000,
                   help="dam-break particles of the pair-kernel ceiling (0 skips it)")
    args = p.parse_args(argv)
    for loop in LOOPS:
        s_threads, t = threads_speedup(loop)
        s_procs, alone, together = processes_speedup(loop)
        print(f"{loop} compute, 1 -> 2 numba threads: {s_threads:.2f}x ({t[1]:.2f} s -> {t[2]:.2f} s)")
        print(f"{loop} compute, 2 processes at once against 1: {s_procs:.2f}x throughput "
              f"({alone:.2f} s alone, {together:.2f} s side by side)")
    if args.kernel_particles:
        s_kernel, alone, together = kernel_copies_speedup(args.kernel_particles)
        print(f"psph pair kernel ({args.kernel_particles} particles), 2 processes at once against 1: "
              f"{s_kernel:.2f}x throughput ({alone:.3f} s/step alone, {together:.3f} s/step side by side)")


if __name__ == "__main__":
    main()
