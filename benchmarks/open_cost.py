"""The cost of open boundaries per step: the 3D wind tunnel (an inlet and an outlet) at about 1e5 particles.

    python -m benchmarks.open_cost [--particles 1e5] [--steps N] [--repeats R] [--threads 1 2] [--out DIR]

Two simulations in one process, at the same spacing (one that divides every periodic length of both):
- zones: the `wind-tunnel` case as it is, inlet on -x, outlet on +x, periodic across (y, z);
- periodic: the same air box with the zones removed, periodic along x as well (the fluid block is the domain).
Each repeat steps both for `--steps` steps at each thread count in turn, so load from elsewhere on a shared
machine hits them alike. Within the zones run, the open-boundary work is timed apart from the whole step: the
buffers' extrapolated state (`FluidRHS._buffer_state`, both evaluations of a step), its refresh of the ghosts'
copies, and the crossings after the step (`OpenBoundaries.update`: kinds, deletions, creations, imposed
velocities). Two figures tell the cost, each the median over repeats of a ratio measured in one repeat:
  open fraction = open-boundary seconds / step seconds, in the same steps of the zones run;
  step ratio    = a step with zones / a step of the periodic box, back to back.
The step ratio also holds what the timers do not see: the buffer particles in the neighbour search and as
neighbours in the pair kernel, and the halo, whose reach the zones widen.

A uniform inlet moves its buffer particles in lockstep, so a whole column crosses the plane in one step, once
per dp / (speed dt) steps; the outlet's deletions come in batches the same way. The default `--steps` is that
period (from the warm-up step's dt), so that every timed window holds one batch of creations.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from benchmarks.throughput import particle_count
from psph.cases import find_case
from psph.cases.build import count_particles
from psph.config import dump_toml, load_toml, parse_case
from psph.errors import CaseError
from psph.kinds import Kind
from psph.simulation import Simulation

CASE = "wind-tunnel"
PARTS = ("buffer_state", "buffer_halo", "update")  # the open-boundary work timed in the zones run


def case_docs(dp: float) -> dict:
    """The two variants' case documents at spacing dp, quiet and without ParaView output."""
    source, text = find_case(CASE)
    zones = load_toml(text, source)
    zones["numerics"]["dp"] = dp
    zones.setdefault("run", {})["vtu"] = False
    periodic = json.loads(json.dumps(zones))  # a deep copy
    for key in ("inlets", "outlets"):
        periodic.pop(key)
    periodic["case"].pop("validation", None)  # the wind-tunnel check needs its zones
    blocks = periodic["fluid"]["blocks"]
    dim = zones["case"]["dim"]
    periodic["domain"] = {"min": [min(b["min"][a] for b in blocks) for a in range(dim)],
                          "max": [max(b["max"][a] for b in blocks) for a in range(dim)],
                          "periodic": [True] * dim}
    return {"zones": zones, "periodic": periodic}


def spacing_for(target: int) -> float:
    """The spacing, dividing every periodic length of both variants, whose zones run has the particle count
    (buffers included) nearest `target`."""
    docs = case_docs(0.02)
    lengths = set()
    for doc in docs.values():
        d = doc["domain"]
        lengths |= {round(hi - lo, 12) for hi, lo, p in zip(d["max"], d["min"], d["periodic"]) if p}
    base = min(lengths)

    def divides(k):
        return all(abs(n * k / base - round(n * k / base)) < 1e-9 for n in lengths)

    def count(k):
        """Particles of the zones run at dp = base / k; None if a variant refuses that spacing."""
        try:
            cases = [parse_case(doc) for doc in case_docs(base / k).values()]
        except CaseError:
            return None
        return count_particles(cases[0])

    k0 = base / 0.02 * (target / count(base / 0.02)) ** (1 / 3)  # count ~ dp^-3
    counts = {k: count(k) for k in range(max(1, math.floor(k0) - 3), math.ceil(k0) + 4) if divides(k)}
    counts = {k: n for k, n in counts.items() if n is not None}
    if not counts:
        raise ValueError(f"no spacing near {base / k0:.4g} m divides the periodic lengths {sorted(lengths)} "
                         f"and fits the zones: ask for more particles")
    return base / min(counts, key=lambda k: abs(counts[k] - target))


class Run:
    """One variant's simulation and where it stands (time, step index)."""

    def __init__(self, doc: dict, out: Path):
        case = parse_case(doc)
        self.sim = Simulation(case, dump_toml(doc), out, log=lambda s: None)
        self.sim._prepare_output(append=False)
        self.t, self.step_index = 0.0, 0

    def step(self) -> float:
        dt = self.sim.integrator.step(self.sim.ps, self.t, self.step_index)
        self.t += dt
        self.step_index += 1
        return dt

    def clocks(self) -> dict:
        """The run's accumulated phase seconds, open-boundary seconds, halo sizes and zone counts so far."""
        sim = self.sim
        tm, dec, zones = sim.rhs.times, sim.dec, sim.rhs.zones
        c = {k: getattr(tm, k) for k in ("neighbours", "halo", "interaction", "buffer_state", "buffer_halo")}
        c.update(update=zones.seconds if zones else 0.0, ghost_ratios=dec.ghost_ratio_sum, halos=dec.halos,
                 created=zones.counts.created if zones else 0, deleted=zones.counts.deleted if zones else 0)
        return c

    def timed(self, steps: int) -> dict:
        """Per step over `steps` steps: seconds (whole, by phase, and the open-boundary parts), particles, particles
        created and deleted; and the mean ghosts per owned particle, and the steps that created or deleted."""
        first = self.clocks()
        particles = creating = deleting = 0
        t0 = time.perf_counter()
        for _ in range(steps):
            before = self.clocks()
            self.step()
            after = self.clocks()
            creating += after["created"] > before["created"]
            deleting += after["deleted"] > before["deleted"]
            particles += len(self.sim.ps)
        wall = time.perf_counter() - t0
        d = {k: v - first[k] for k, v in self.clocks().items()}
        r = {k: d[k] / steps for k in ("neighbours", "halo", "interaction") + PARTS}
        r.update(wall=wall / steps, particles=particles / steps, created_per_step=d["created"] / steps,
                 deleted_per_step=d["deleted"] / steps, ghosts_per_owned=d["ghost_ratios"] / max(d["halos"], 1),
                 steps_creating=creating, steps_deleting=deleting)
        r["open"] = sum(r[k] for k in PARTS)
        return r


def crossing_steps(run: Run, dt: float) -> int:
    """Steps for a uniform inlet's buffer column to cross one spacing: dp / (speed dt)."""
    case = run.sim.case
    speed = max(z.speed for z in case.inlets)
    return max(1, math.ceil(case.numerics.dp / (speed * dt)))


def measure(target: int, thread_counts, steps: int | None, repeats: int, out: Path) -> list:
    """One row per thread count: medians over the repeats, and the spread of the two ratios."""
    dp = spacing_for(target)
    runs = {v: Run(doc, out / f"run-{v}") for v, doc in case_docs(dp).items()}
    for threads in thread_counts:  # warm-up: compiles on a cold cache, starts each thread pool
        numba.set_num_threads(threads)
        dt = {v: run.step() for v, run in runs.items()}
    steps = steps or crossing_steps(runs["zones"], dt["zones"])
    windows = {t: [] for t in thread_counts}
    for _ in range(repeats):
        for threads in thread_counts:
            numba.set_num_threads(threads)
            windows[threads].append({v: run.timed(steps) for v, run in runs.items()})
    rows = []
    for threads in thread_counts:
        ws = windows[threads]
        z = [w["zones"] for w in ws]
        p = [w["periodic"] for w in ws]
        fractions = [r["open"] / r["wall"] for r in z]
        ratios = [a["wall"] / b["wall"] for a, b in zip(z, p)]
        per_particle = [(a["wall"] / a["particles"]) / (b["wall"] / b["particles"]) for a, b in zip(z, p)]

        def med(rs, k):
            return statistics.median(r[k] for r in rs)

        rows.append({
            "case": CASE, "dp": dp, "h_over_dp": runs["zones"].sim.case.h / dp, "threads": threads,
            "steps": steps, "repeats": repeats,
            "particles_zones": med(z, "particles"), "particles_periodic": med(p, "particles"),
            "buffer_particles": int(np.isin(runs["zones"].sim.ps["kind"], (Kind.INLET, Kind.OUTLET)).sum()),
            "s_per_step_zones": med(z, "wall"), "s_per_step_periodic": med(p, "wall"),
            "buffer_state_s": med(z, "buffer_state"), "buffer_halo_s": med(z, "buffer_halo"),
            "update_s": med(z, "update"), "open_s": med(z, "open"),
            "open_fraction": statistics.median(fractions), "open_fraction_min": min(fractions),
            "open_fraction_max": max(fractions),
            "step_ratio": statistics.median(ratios), "step_ratio_min": min(ratios), "step_ratio_max": max(ratios),
            "step_ratio_per_particle": statistics.median(per_particle),
            "neighbours_s_zones": med(z, "neighbours"), "neighbours_s_periodic": med(p, "neighbours"),
            "halo_s_zones": med(z, "halo"), "halo_s_periodic": med(p, "halo"),
            "interaction_s_zones": med(z, "interaction"), "interaction_s_periodic": med(p, "interaction"),
            "ghosts_per_owned_zones": med(z, "ghosts_per_owned"),
            "ghosts_per_owned_periodic": med(p, "ghosts_per_owned"),
            "created_per_step": med(z, "created_per_step"), "deleted_per_step": med(z, "deleted_per_step"),
            "steps_creating": [r["steps_creating"] for r in z], "steps_deleting": [r["steps_deleting"] for r in z],
            "all_open_fractions": fractions, "all_step_ratios": ratios,
        })
    return rows


def machine() -> dict:
    """What the figures were measured on: the CPU (lscpu), the load average at the time, the versions."""
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        text = ""
    cpu = {k.strip(): v.strip() for k, v in (line.split(":", 1) for line in text.splitlines() if ":" in line)}
    flags = cpu.get("Flags", "").split()
    simd = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "no AVX2"
    return {"cpu": f"{cpu.get('Model name', platform.processor())} (family {cpu.get('CPU family', '?')}, "
                   f"model {cpu.get('Model', '?')}, {simd})",
            "cores": f"{cpu.get('CPU(s)', os.cpu_count())} CPUs, "
                     f"{cpu.get('Thread(s) per core', '?')} thread(s) per core",
            "load_average_1min": os.getloadavg()[0], "date": datetime.date.today().isoformat(),
            "python": platform.python_version(), "numba": numba.__version__}


COLUMNS = ("threads", "particles_zones", "particles_periodic", "s_per_step_zones", "s_per_step_periodic",
           "buffer_state_s", "buffer_halo_s", "update_s", "open_fraction", "open_fraction_min", "open_fraction_max",
           "step_ratio", "step_ratio_min", "step_ratio_max", "step_ratio_per_particle", "ghosts_per_owned_zones",
           "ghosts_per_owned_periodic", "created_per_step", "deleted_per_step", "steps", "repeats", "dp")


def write(rows: list, host: dict, out: Path) -> None:
    (out / "open_cost.json").write_text(json.dumps({"machine": host, "rows": rows}, indent=2))
    with open(out / "open_cost.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS + ("machine",))
        w.writeheader()
        for r in rows:
            w.writerow({**{k: r[k] for k in COLUMNS}, "machine": f"{host['cpu']} ({host['cores']})"})
    lines = [f"Open boundaries against the step, {CASE} (inlet and outlet) and the same box periodic along x, "
             f"one process. {host['cpu']}, {host['cores']}, load average {host['load_average_1min']:.2f} "
             f"at the end, {host['date']}, numba {host['numba']}. Medians over repeats [min-max]; "
             "open fraction = (buffer state + its halo refresh + crossings) / step, in the zones run; "
             "step ratio = zones step / periodic step, back to back.", "",
             "| threads | particles zones / periodic | s/step zones / periodic | buffer state s | buffer halo s | "
             "crossings s | open fraction | step ratio | step ratio per particle | ghosts/owned zones / periodic | "
             "created / deleted per step | steps x repeats |",
             "|" + "---|" * 12]
    for r in rows:
        lines.append(
            f"| {r['threads']} | {r['particles_zones']:.0f} / {r['particles_periodic']:.0f} | "
            f"{r['s_per_step_zones']:.3f} / {r['s_per_step_periodic']:.3f} | {r['buffer_state_s']:.4f} | "
            f"{r['buffer_halo_s']:.4f} | {r['update_s']:.4f} | {100 * r['open_fraction']:.1f} % "
            f"[{100 * r['open_fraction_min']:.1f}-{100 * r['open_fraction_max']:.1f}] | {r['step_ratio']:.2f} "
            f"[{r['step_ratio_min']:.2f}-{r['step_ratio_max']:.2f}] | {r['step_ratio_per_particle']:.2f} | "
            f"{r['ghosts_per_owned_zones']:.2f} / {r['ghosts_per_owned_periodic']:.2f} | "
            f"{r['created_per_step']:.0f} / {r['deleted_per_step']:.0f} | {r['steps']} x {r['repeats']} |")
    (out / "open_cost.md").write_text("\n".join(lines) + "\n")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=particle_count, default=100_000, help="e.g. 100000 or 1e5 (buffers included)")
    p.add_argument("--steps", type=int, default=0, help="steps per timed window (default: one inlet column's crossing)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, nargs="+", default=[1])
    p.add_argument("--out", default="benchmark-results/open-cost")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = measure(args.particles, args.threads, args.steps or None, args.repeats, out)
    write(rows, machine(), out)
    for r in rows:
        print(f"{r['threads']} thread(s), {r['particles_zones']:.0f} particles: {r['s_per_step_zones']:.3f} s/step "
              f"with zones, {r['s_per_step_periodic']:.3f} periodic; open boundaries {1000 * r['open_s']:.1f} ms/step "
              f"(buffer state {1000 * r['buffer_state_s']:.1f}, its halo {1000 * r['buffer_halo_s']:.1f}, "
              f"crossings {1000 * r['update_s']:.1f}) = {100 * r['open_fraction']:.1f} % of a step "
              f"[{100 * r['open_fraction_min']:.1f}-{100 * r['open_fraction_max']:.1f}]; step ratio "
              f"{r['step_ratio']:.2f} [{r['step_ratio_min']:.2f}-{r['step_ratio_max']:.2f}]", flush=True)
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
