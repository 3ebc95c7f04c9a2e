"""float64 against float32 pair arithmetic (numerics.precision): speed on the 3D dam break, errors on the
validation cases.

    python -m benchmarks.precision [--particles 100000] [--threads 1 2] [--repeat 9] [--validation]

Speed: each precision steps its own copy of the same dam break; within each round the precisions take
turns at each thread count, so load from elsewhere on a shared machine hits them alike, and the gain is
the median of the rounds' ratios (float64 seconds per step over float32's). With --validation, every
validation case also runs to its end in both precisions (`psph CASE`, one rank), its errors side by side.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
from pathlib import Path

import numba

from benchmarks.throughput import _timed_steps, dp_for, particle_count, simulation_for, step_temporaries_bytes
from psph.diagnostics import pair_counts
from psph.launch import psph_command

PRECISIONS = ("float64", "float32")
VALIDATION_CASES = ("poiseuille-2d", "taylor-green-2d", "dam-break-2d", "dam-break-3d", "hydrostatic-2d",
                    "hydrostatic-3d")


def speed(case_name, n_target, thread_counts, steps, repeat, out: Path) -> list[dict]:
    dp = dp_for(case_name, n_target, [])
    sims = {p: simulation_for(case_name, dp, [f'numerics.precision="{p}"'], out / p)[1] for p in PRECISIONS}
    step = 0
    for threads in thread_counts:  # warm-up: compiles on a cold cache, starts each thread pool
        numba.set_num_threads(threads)
        for sim in sims.values():
            sim.integrator.step(sim.ps, 0.0, step)
        step += 1
    pairs = pair_counts(sims["float64"].rhs, sims["float64"].ps)[0]
    runs = {(t, p): [] for t in thread_counts for p in PRECISIONS}
    for _ in range(repeat):
        for threads in thread_counts:
            numba.set_num_threads(threads)
            for p, sim in sims.items():
                runs[threads, p].append(_timed_steps(sim, steps, step))
            step += steps
    n = len(sims["float64"].ps)
    rows = []
    for threads in thread_counts:
        ratios = [a["wall"] / b["wall"] for a, b in zip(runs[threads, "float64"], runs[threads, "float32"])]
        for p, sim in sims.items():
            r = runs[threads, p]
            wall = statistics.median(x["wall"] for x in r)
            interaction = statistics.median(x["interaction"] for x in r)
            rows.append({
                "case": case_name, "n_particles": n, "threads": threads, "precision": p, "repeat": repeat,
                "seconds_per_step": wall, "interaction_s": interaction,
                "pair_interactions_per_s": pairs * statistics.median(x["evaluations"] for x in r) / interaction,
                "neighbours_per_particle": pairs / n,
                "step_bytes_per_particle": (sim.ps.nbytes() + step_temporaries_bytes(sim, step)) / n,
                "float32_gain": statistics.median(ratios), "all_gains": ratios,
                "all_runs_s_per_step": [x["wall"] for x in r],
            })
            step += 1
    return rows


def validation(out: Path) -> list[dict]:
    rows = []
    for case in VALIDATION_CASES:
        metrics = {}
        for p in PRECISIONS:
            run_dir = out / f"{case}-{p}"
            r = subprocess.run(psph_command(case, "--out", run_dir, "--overwrite", "--quiet", "--set", "run.vtu=false",
                                            "--set", f'numerics.precision="{p}"'), capture_output=True, text=True)
            if r.returncode != 0:
                raise SystemExit(f"benchmarks.precision: {case} ({p}) failed:\n{r.stderr}")
            summary = json.loads((run_dir / "summary.json").read_text())
            metrics[p] = (summary["metrics"], summary["wall_seconds"])
        for name, value in metrics["float64"][0].items():
            rows.append({"case": case, "metric": name, "float64": value, "float32": metrics["float32"][0].get(name),
                         "wall_s_float64": metrics["float64"][1], "wall_s_float32": metrics["float32"][1]})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dam-break-3d")
    ap.add_argument("--particles", type=particle_count, default=100_000, help="e.g. 100000 or 1e5")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--validation", action="store_true", help="also run the validation cases in both precisions")
    ap.add_argument("--out", default="benchmark-results/precision")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = speed(args.case, args.particles, args.threads, args.steps, args.repeat, out)
    lines = [f"# float32 against float64 pair arithmetic: {args.case}, {rows[0]['n_particles']} particles, "
             f"{rows[0]['neighbours_per_particle']:.0f} neighbours, {args.repeat} rounds", "",
             "| threads | precision | s/step | interaction s | pairs/s | bytes/particle | float32 gain (median) | gains |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        gain = f"{r['float32_gain']:.2f}" if r["precision"] == "float32" else ""
        gains = " ".join(f"{g:.2f}" for g in r["all_gains"]) if r["precision"] == "float32" else ""
        lines.append(f"| {r['threads']} | {r['precision']} | {r['seconds_per_step']:.4f} | {r['interaction_s']:.4f} | "
                     f"{r['pair_interactions_per_s']:.3g} | {r['step_bytes_per_particle']:.0f} | {gain} | {gains} |")
    result = {"speed": rows}
    if args.validation:
        result["validation"] = checks = validation(out)
        lines += ["", "| case | metric | float64 | float32 | wall s float64 / float32 |", "|---|---|---|---|---|"]
        for r in checks:
            f32 = "—" if r["float32"] is None else f"{r['float32']:.4g}"
            lines.append(f"| {r['case']} | {r['metric']} | {r['float64']:.4g} | {f32} | "
                         f"{r['wall_s_float64']:.1f} / {r['wall_s_float32']:.1f} |")
    (out / "precision.json").write_text(json.dumps(result, indent=1))
    (out / "precision.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"results: {out / 'precision.md'}")


if __name__ == "__main__":
    main()
