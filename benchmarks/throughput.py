"""Fluid throughput on the 3D dam break: time per step split into phases, particle-steps per second,
pair interactions per second, memory per particle, at 1 and 2 threads.

    python benchmarks/throughput.py --particles 100000 1000000 --threads 1 2 --steps 5 --repeat 3

Each particle count is one simulation; its thread counts take turns within each of `--repeat` rounds
(after a warm-up step each, which also compiles), so load from elsewhere on a shared machine hits them
alike. The table gives medians, and the speed-up is the median of ratios measured back to back. Pair interactions are counted inside the support (a wall particle counts fluid
neighbours only, as the kernel does), so pairs/s measures useful work, not scanned candidates.

With `--ceiling`, each round also measures what this machine allows two workers at that moment: two more
copies of the simulation, each single-threaded in its own process (they share nothing but the machine),
step once alone and once side by side. Twice the one's time alone over the pair's time side by side is
the round's ceiling, and the threads' speed-up over it their efficiency. Host load we cannot see (a shared
machine's other tenants) lowers both in the same round, so the efficiency tells psph's own shortfall from
the machine's.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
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


def particle_count(text: str) -> int:
    """A particle count as typed: 100000, 100_000 or 1e5."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a particle count (e.g. 100000 or 1e5)") from None
    if not value.is_integer() or value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole, positive particle count (e.g. 100000 or 1e5)")
    return int(value)


def dp_for(case_name: str, target: int, overrides) -> float:
    """The spacing that gives about `target` particles (walls included) for the case, dividing its periodic
    lengths (a lattice that does not close across a periodic seam is refused)."""
    from psph.cases.build import count_particles

    dp = 0.05
    for _ in range(3):
        case, _ = load_case(case_name, overrides + [f"numerics.dp={dp!r}"])
        dp = _dividing(case, dp * (count_particles(case) / target) ** (1 / case.dim))
    return dp


def _dividing(case, dp: float) -> float:
    """The spacing nearest dp that divides the case's first periodic length (dp itself without one)."""
    for a, periodic in enumerate(case.periodic):
        if periodic:
            length = case.domain.max[a] - case.domain.min[a]
            return length / max(round(length / dp), 1)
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


def simulation_for(case_name, dp, overrides, out, comm=None):
    """A built-in case at spacing dp, quiet, without ParaView output, ready to step (output prepared)."""
    case, text = load_case(case_name, overrides + [f"numerics.dp={dp!r}", "run.vtu=false"])
    sim = Simulation(case, text, out, comm=comm, log=lambda s: None)
    sim._prepare_output(append=False)
    return case, sim


def _single_thread_worker(conn, case_name, dp, overrides, out):
    """A ceiling worker: its own simulation on one thread, stepping `steps` steps whenever asked (None: stop)."""
    numba.set_num_threads(1)
    _, sim = simulation_for(case_name, dp, overrides, out)
    sim.integrator.step(sim.ps, 0.0, 0)  # warm-up
    step = 1
    conn.send("ready")
    while (steps := conn.recv()) is not None:
        conn.send(_timed_steps(sim, steps, step)["wall"])
        step += steps


class WorkerDied(RuntimeError):
    pass


class Ceiling:
    """Two single-threaded copies of the simulation in processes of their own, so that each round can
    measure the throughput two workers get on this machine at that moment (see the module's text).
    A context manager: the workers, each holding a whole simulation, stop when it ends."""

    def __init__(self, case_name, dp, overrides, out):
        ctx = multiprocessing.get_context("spawn")  # a fork would inherit the OpenMP thread pool
        self.workers = []
        try:
            for k in range(2):
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_single_thread_worker, daemon=True,
                                   args=(child, case_name, dp, overrides, Path(out) / f"ceiling-{k}"))
                proc.start()
                child.close()  # else a worker that dies leaves the pipe open and recv() waits forever
                self.workers.append((proc, parent))
            for k in range(2):
                self._receive(k)
        except BaseException:
            self.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _receive(self, k):
        proc, conn = self.workers[k]
        try:
            return conn.recv()
        except EOFError:
            proc.join(5)
            raise WorkerDied(f"ceiling worker {k} stopped (exit code {proc.exitcode})") from None

    def seconds(self, steps) -> tuple[float, float]:
        """Seconds per step of one copy alone, then of the slower copy with both running at once."""
        (_, a), (_, b) = self.workers
        a.send(steps)
        alone = self._receive(0)
        a.send(steps)
        b.send(steps)
        return alone, max(self._receive(0), self._receive(1))

    def round(self, steps) -> float:
        """The two workers' throughput over one's: twice one copy's time alone over the pair's side by side."""
        alone, together = self.seconds(steps)
        return 2 * alone / together

    def close(self):
        for proc, conn in self.workers:
            try:
                conn.send(None)
            except OSError:
                pass  # it has stopped already
        for proc, conn in self.workers:
            proc.join(timeout=60)
            if proc.is_alive():
                proc.terminate()
                proc.join()
            conn.close()
        self.workers = []


def measure(case_name, dp, thread_counts, steps, repeat, overrides, out, comm=None, ceiling=False):
    """One row per thread count. The thread counts take turns within each repeat on the same simulation,
    so a burst of load from elsewhere on a shared machine hits them alike, and the speed-up over the
    first thread count is the median of ratios measured back to back. With `ceiling`, each repeat also
    measures the machine's two-worker ceiling (class Ceiling) right after the thread counts' turns."""
    case, sim = simulation_for(case_name, dp, overrides, out, comm)
    step = 0
    for threads in thread_counts:  # warm-up (compiles on a cold cache, starts each thread pool)
        numba.set_num_threads(threads)
        sim.integrator.step(sim.ps, 0.0, step)
        step += 1
    pairs, scanned = pair_counts(sim.rhs, sim.ps)
    runs = {t: [] for t in thread_counts}
    ceilings = []
    with Ceiling(case_name, dp, overrides, out) if ceiling else contextlib.nullcontext() as probe:
        for _ in range(repeat):
            for threads in thread_counts:
                numba.set_num_threads(threads)
                runs[threads].append(_timed_steps(sim, steps, step))
                step += steps
            if probe:
                ceilings.append(probe.round(steps))
    state = sim.ps.nbytes()
    step_peak = step_temporaries_bytes(sim, step)
    n = len(sim.ps)
    base = thread_counts[0]
    rows = []
    for threads in thread_counts:
        med = {k: statistics.median(r[k] for r in runs[threads]) for k in runs[threads][0]}
        integration = med["wall"] - med["neighbours"] - med["interaction"] - med["halo"]
        evals = med["evaluations"]
        ratios = [a["wall"] / b["wall"] for a, b in zip(runs[base], runs[threads])]
        speedup = statistics.median(ratios)
        row_ceiling = {}
        if ceilings and base == 1 and threads == 2:  # the ceiling is that of two single-threaded workers
            row_ceiling = {"ceiling": statistics.median(ceilings), "all_ceilings": ceilings,
                           "efficiency": statistics.median(r / c for r, c in zip(ratios, ceilings)),
                           "all_speedups": ratios}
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
            **row_ceiling,
        })
    return rows


def _listed(values) -> str:
    return " ".join(f"{v:.2f}" for v in values)


def _fmt(value) -> str:
    return "—" if value is None else f"{value:.2f}"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="dam-break-3d")
    p.add_argument("--particles", type=particle_count, nargs="+", default=[100_000], help="e.g. 100000 or 1e6")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--steps", type=int, default=5)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--set", action="append", default=[], help="case overrides, as for psph --set")
    p.add_argument("--ceiling", action="store_true",
                   help="also measure, each round, two single-threaded processes side by side against one alone")
    p.add_argument("--out", default="benchmark-results/throughput")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for target in args.particles:
        dp = dp_for(args.case, target, args.set)
        for r in measure(args.case, dp, args.threads, args.steps, args.repeat, args.set, out / f"run-{target}",
                         ceiling=args.ceiling):
            rows.append(r)
            print(f"N={r['n_particles']:>8d} threads={r['threads']} neighbours={r['neighbours_per_particle']:.0f} "
                  f"s/step={r['seconds_per_step']:.3f} (search {r['neighbour_search_s']:.3f}, "
                  f"interaction {r['interaction_s']:.3f}, integration {r['integration_s']:.3f}) "
                  f"particle-steps/s={r['particle_steps_per_s']:.3g} pairs/s={r['pair_interactions_per_s']:.3g} "
                  f"({r['pair_interactions_per_s_per_thread']:.3g}/thread) speed-up {r['speedup']:.2f}x "
                  f"bytes/particle: state {r['state_bytes_per_particle']:.0f}, "
                  f"during a step {r['step_bytes_per_particle']:.0f} "
                  f"(peak RSS of the process {r['peak_rss_bytes_per_particle']:.0f})", flush=True)
            if "ceiling" in r:
                print(f"    speed-ups by round {_listed(r['all_speedups'])}; two processes' ceiling by round "
                      f"{_listed(r['all_ceilings'])} (median {r['ceiling']:.2f}x); efficiency {r['efficiency']:.2f}",
                      flush=True)
    (out / "throughput.json").write_text(json.dumps(rows, indent=2))
    lines = ["| particles | threads | neighbours | s/step | search s | interaction s | integration s | "
             "particle-steps/s | pairs/s | pairs/s/thread | speed-up | state B/particle | step B/particle | "
             "peak RSS B/particle | ceiling | efficiency |",
             "|" + "---|" * 16]
    for r in rows:
        lines.append(f"| {r['n_particles']} | {r['threads']} | {r['neighbours_per_particle']:.0f} | "
                     f"{r['seconds_per_step']:.3f} | {r['neighbour_search_s']:.3f} | {r['interaction_s']:.3f} | "
                     f"{r['integration_s']:.3f} | {r['particle_steps_per_s']:.3g} | {r['pair_interactions_per_s']:.3g} | "
                     f"{r['pair_interactions_per_s_per_thread']:.3g} | {r['speedup']:.2f} | {r['state_bytes_per_particle']:.0f} | "
                     f"{r['step_bytes_per_particle']:.0f} | {r['peak_rss_bytes_per_particle']:.0f} | "
                     f"{_fmt(r.get('ceiling'))} | {_fmt(r.get('efficiency'))} |")
    (out / "throughput.md").write_text("\n".join(lines) + "\n")
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
