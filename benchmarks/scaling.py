"""Strong scaling over MPI ranks on this machine: the 3D dam break at --particles, one thread per rank.

    python -m benchmarks.scaling [--particles 500000] [--ranks 1 2] [--steps 20] [--repeat 3]

Each run is `mpiexec -n N psph dam-break-3d --dp DP --steps S --threads 1`, the rank counts taking
turns --repeat times. The table gives the median steady seconds per step (summary.json's
steady_seconds_per_step: a step's compute after the first, which also loads the kernels), the median
wall seconds per step of the whole run for comparison, the phase split (over the whole run) rank 0
measured (neighbour search, interaction, halo exchange, migration, rebalancing, integration and
output), halo particles as a fraction of owned ones, and the speed-up over one rank (the median of
the ratios of runs made one after the other).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from benchmarks.accuracy import run_case
from benchmarks.throughput import dp_for


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="dam-break-3d")
    p.add_argument("--particles", type=int, default=500_000)
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default="benchmark-results/scaling")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dp = dp_for(args.case, args.particles, [])
    run_case(args.case, dp, 1, out / "warmup", steps=2, extra=["--threads", "1"])  # compile once
    runs = {ranks: [] for ranks in args.ranks}
    for k in range(args.repeat):  # the rank counts take turns, so load from elsewhere hits them alike
        for ranks in args.ranks:
            runs[ranks].append(run_case(args.case, dp, ranks, out / f"n{ranks}-{k}", steps=args.steps,
                                        extra=["--threads", "1"]))
    rows = []
    for ranks in args.ranks:
        per_step = [r["steady_seconds_per_step"] for r in runs[ranks]]
        med = runs[ranks][per_step.index(statistics.median(per_step))] if len(per_step) % 2 else runs[ranks][0]
        rows.append(dict(ranks=ranks, n_particles=med["n_particles"], seconds_per_step=statistics.median(per_step),
                         wall_seconds_per_step=statistics.median(r["wall_seconds"] / r["steps"] for r in runs[ranks]),
                         all_seconds_per_step=per_step, halo_fraction=med["halo_fraction"],
                         phases_per_step={k: v / med["steps"] for k, v in med["phase_seconds"].items()}))
    for r in rows:  # speed-up: the median of the ratios of runs made one after the other
        r["speedup"] = statistics.median(a / b for a, b in zip(rows[0]["all_seconds_per_step"],
                                                               r["all_seconds_per_step"]))
    lines = ["| ranks | particles | s/step (median) | wall s/step | speed-up | halo / owned | " +
             " | ".join(rows[0]["phases_per_step"]) + " |", "|" + "---|" * (6 + len(rows[0]["phases_per_step"]))]
    for r in rows:
        lines.append(f"| {r['ranks']} | {r['n_particles']} | {r['seconds_per_step']:.3f} | "
                     f"{r['wall_seconds_per_step']:.3f} | {r['speedup']:.2f} | "
                     f"{r['halo_fraction']:.3f} | " + " | ".join(f"{v:.3f}" for v in r["phases_per_step"].values()) + " |")
    (out / "scaling.md").write_text("\n".join(lines) + "\n")
    (out / "scaling.json").write_text(json.dumps(rows, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
