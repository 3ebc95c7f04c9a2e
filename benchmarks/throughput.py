"""Fluid throughput on the 3D dam break: time per step split into phases, particle-steps per second,
pair interactions per second, memory per particle, at 1 and 2 threads.

    python benchmarks/throughput.py --particles 100000 1000000 --threads 1 2 --steps 5 --repeat 3

Each particle count is one simulation; its thread counts take turns within each of `--repeat` rounds
(after a warm-up step each, which also compiles), so load from elsewhere on a shared machine hits them
alike. The table gives medians, and the speed-up is the median of ratios measured back to back. Pair interactions are counted inside the support (a wall particle counts fluid
neighbours only, as the kernel does), so pairs/s measures useful work, not scanned candidates.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numba

from benchmarks.common import load_case
from psph.diagnostics import pair_counts
from psph.simulation import Simulation


def dp_for(case_name: str, target: int, overrides) -> float:
    """The spacing that gives about `target` particles (walls included) for the case."""
    dp = 0.05
    for _ in range(3):
        case, _ = load_case(case_name, overrides + [f"numerics.dp={dp!r}"])
        from psph.cases.build import build_particles

        n = len(build_particles(case))
        dp *= (n / target) ** (1 / case.dim)
    return dp


def _timed_steps(sim, steps, first_step):
    """Seconds per step of `steps` steps, with the right-hand side's phase times per step."""
    tm = sim.rhs.times
    tm.neighbours = tm.halo = tm.interaction = 0.0
    tm.evaluations = 0
    t0 = time.perf_counter()
    for k in range(steps):
        sim.integrator.step(sim.ps, 0.0, first_step + k)
    wall = time.perf_counter() - t0
    return dict(wall=wall / steps, neighbours=tm.neighbours / steps, interaction=tm.interaction / steps,
                halo=tm.halo / steps, evaluations=tm.evaluations / steps)


def step_temporaries_bytes(sim, step_index) -> int:
    """Peak bytes a step allocates on top of what lives before it (numpy reports to tracemalloc).
    The state is copied under tracing first: a step that reorders the particles replaces the state's
    arrays, and had the old ones not been traced, their release would go uncounted and the new state
    would look like temporaries."""
    tracemalloc.start()
    try:
        sim.ps.fields = {k: v.copy() for k, v in sim.ps.fields.items()}
        before = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        sim.integrator.step(sim.ps, 0.0, step_index)
        return tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()


def measure(case_name, dp, thread_counts, steps, repeat, overrides, out, comm=None):
    """One row per thread count. The thread counts take turns within each repeat on the same simulation,
    so a burst of load from elsewhere on a shared machine hits them alike, and the speed-up over the
    first thread count is the median of ratios measured back to back."""
    case, text = load_case(case_name, overrides + [f"numerics.dp={dp!r}", "run.vtu=false"])
    sim = Simulation(case, text, out, comm=comm, log=lambda s: None)
    sim._prepare_output(append=False)
    step = 0
    for threads in thread_counts:  # warm-up (compiles on a cold cache, starts each thread pool)
        numba.set_num_threads(threads)
        sim.integrator.step(sim.ps, 0.0, step)
        step += 1
    pairs, scanned = pair_counts(sim.rhs, sim.ps)
    runs = {t: [] for t in thread_counts}
    for _ in range(repeat):
        for threads in thread_counts:
            numba.set_num_threads(threads)
            runs[threads].append(_timed_steps(sim, steps, step))
            step += steps
    state = sim.ps.nbytes()
    step_peak = step_temporaries_bytes(sim, step)
    n = len(sim.ps)
    base = thread_counts[0]
    rows = []
    for threads in thread_counts:
        med = {k: statistics.median(r[k] for r in runs[threads]) for k in runs[threads][0]}
        integration = med["wall"] - med["neighbours"] - med["interaction"] - med["halo"]
        evals = med["evaluations"]
        speedup = statistics.median(a["wall"] / b["wall"] for a, b in zip(runs[base], runs[threads]))
        rows.append({
            "case": case_name, "dim": case.dim, "n_particles": n, "n_fluid": int((sim.ps["kind"] == 0).sum()),
            "dp": dp, "h_over_dp": case.h / dp, "threads": threads, "steps": steps, "repeat": repeat,
            "neighbours_per_particle": pairs / n, "culled_fraction": 1 - pairs / max(scanned, 1),
            "seconds_per_step": med["wall"], "neighbour_search_s": med["neighbours"],
            "interaction_s": med["interaction"], "integration_s": integration, "halo_s": med["halo"],
            "particle_steps_per_s": n / med["wall"],
            "pair_interactions_per_s": pairs * evals / med["interaction"],
            "pair_interactions_per_s_per_thread": pairs * evals / med["interaction"] / threads,
            "speedup": speedup, "speedup_base_threads": base,
            "state_bytes_per_particle": state / n,
            "step_bytes_per_particle": (state + step_peak) / n,
            "peak_rss_bytes_per_particle": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / n,
            "all_runs_s_per_step": [r["wall"] for r in runs[threads]],
        })
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="dam-break-3d")
    p.add_argument("--particles", type=int, nargs="+", default=[100_000])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--steps", type=int, default=5)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--set", action="append", default=[], help="case overrides, as for psph --set")
    p.add_argument("--out", default="benchmark-results/throughput")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for target in args.particles:
        dp = dp_for(args.case, target, args.set)
        for r in measure(args.case, dp, args.threads, args.steps, args.repeat, args.set, out / f"run-{target}"):
            rows.append(r)
            print(f"N={r['n_particles']:>8d} threads={r['threads']} neighbours={r['neighbours_per_particle']:.0f} "
                  f"s/step={r['seconds_per_step']:.3f} (search {r['neighbour_search_s']:.3f}, "
                  f"interaction {r['interaction_s']:.3f}, integration {r['integration_s']:.3f}) "
                  f"particle-steps/s={r['particle_steps_per_s']:.3g} pairs/s={r['pair_interactions_per_s']:.3g} "
                  f"({r['pair_interactions_per_s_per_thread']:.3g}/thread) speed-up {r['speedup']:.2f}x "
                  f"bytes/particle: state {r['state_bytes_per_particle']:.0f}, "
                  f"during a step {r['step_bytes_per_particle']:.0f} "
                  f"(peak RSS of the process {r['peak_rss_bytes_per_particle']:.0f})", flush=True)
    (out / "throughput.json").write_text(json.dumps(rows, indent=2))
    lines = ["| particles | threads | neighbours | s/step | search s | interaction s | integration s | "
             "particle-steps/s | pairs/s | pairs/s/thread | speed-up | state B/particle | step B/particle | "
             "peak RSS B/particle |",
             "|" + "---|" * 14]
    for r in rows:
        lines.append(f"| {r['n_particles']} | {r['threads']} | {r['neighbours_per_particle']:.0f} | "
                     f"{r['seconds_per_step']:.3f} | {r['neighbour_search_s']:.3f} | {r['interaction_s']:.3f} | "
                     f"{r['integration_s']:.3f} | {r['particle_steps_per_s']:.3g} | {r['pair_interactions_per_s']:.3g} | "
                     f"{r['pair_interactions_per_s_per_thread']:.3g} | {r['speedup']:.2f} | {r['state_bytes_per_particle']:.0f} | "
                     f"{r['step_bytes_per_particle']:.0f} | {r['peak_rss_bytes_per_particle']:.0f} |")
    (out / "throughput.md").write_text("\n".join(lines) + "\n")
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
