"""Run time against error: each validation case at several resolutions, with the observed order.

    python -m benchmarks.accuracy [--cases poiseuille-2d taylor-green-2d] [--ranks 1 2] [--quick] [--out DIR]

Each run is a real `psph CASE --dp DP` in a subprocess (so start-up counts, as a user sees it), on each
of --ranks. For every run the table (CSV and markdown) gives the error, wall seconds, particle-steps
and pair interactions per second, neighbours and peak memory per particle, and the time per step split
into phases; a PNG of wall seconds against error (the run-time/accuracy front) goes beside it in --out.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import time
from pathlib import Path

from benchmarks.common import plot_runtime_against_error, read_rows
from psph.launch import psph_command

# case: (spacings, quick spacings, error metrics; the first one orders the plot)
STUDIES = {
    "poiseuille-2d": ([5e-5, 2.5e-5, 1.25e-5], [1e-4, 5e-5, 2.5e-5], ["velocity_linf_error", "velocity_l2_error"]),
    "taylor-green-2d": ([0.04, 0.02, 0.01], [0.05, 0.04, 0.02], ["decay_rate_error", "velocity_l1_error"]),
    "hydrostatic-2d": ([0.05, 0.0333, 0.025], [0.05, 0.04], ["pressure_max_rel_error"]),
    "dam-break-2d": ([0.05, 0.025, 0.0125], [0.05, 0.025], ["surge_front_max_rel_error", "surge_front_signed_mean"]),
    "hydrostatic-3d": ([0.06, 0.05, 0.04], [0.06], ["pressure_max_rel_error"]),
    # dividing the 0.4 m periodic span (0.07 and 0.06, used before, left a gap at the seam)
    "dam-break-3d": ([0.08, 0.4 / 6, 0.05], [0.08], ["surge_front_max_rel_error", "surge_front_signed_mean"]),
    "channel-2d": ([0.01, 0.005, 0.0025], [0.01], ["profile_error"]),  # H/10, H/20, H/40
    # the spacing must divide the cylinder's centre and the flag's edges: 0.01, 0.005, 0.0025 m; the last
    # (D/40) would take about four hours on one core, so the study stops at D/20
    "turek-hron-cfd1": ([0.01, 0.005], [0.01], ["drag_error", "lift_error"]),
    "thin-plate-hydrostatic": ([0.02, 0.01, 0.005], [0.02], ["force_error", "face_pressure_error_minus",
                                                             "face_pressure_error_plus"]),
    "elastic-plate-hydrostatic": ([0.05, 0.025, 0.0125], [0.05], ["deflection_error"]),
    # the spacing must divide the cylinder's centre and the flag's edges (0.01, 0.005 m): D/20 is about 8 hours on
    # one core here, so the study has D/10 only
    "turek-hron-fsi2": ([0.01], [0.01], ["uy_amplitude_error", "uy_frequency_error"]),
}
QUICK_T_END = {"poiseuille-2d": 0.3, "taylor-green-2d": 0.5, "dam-break-2d": 0.4, "channel-2d": 2.0,
               "turek-hron-cfd1": 2.0}
PHASES = ["neighbours", "interaction", "halo_exchange", "migration", "rebalancing", "integration_and_output"]


class CannotSplit(Exception):
    """The case's domain is too small at this resolution for that many slabs (psph's own message)."""


def run_case(case, dp, ranks, out, t_end=None, steps=None, timeout=3600, extra=()):
    args = [case, "--dp", repr(dp), "--out", out, "--overwrite", "--quiet",
            "--threads", "1", "--set", "run.vtu=false",  # one thread per rank: ranks, not threads, are compared
            "--set", "run.checkpoint_interval=0",        # no periodic checkpoint inside the timed run
            "--set", "run.pictures=false"]               # nor pictures after it
    if t_end:
        args += ["--t-end", repr(t_end)]
    if steps:
        args += ["--steps", steps]
    cmd = psph_command(*args, *extra, ranks=ranks)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    elapsed = time.perf_counter() - t0
    summary = out / "summary.json"
    if proc.returncode == 2 and "ranks give slabs" in proc.stderr:
        raise CannotSplit(proc.stderr.strip().splitlines()[-1].removeprefix("psph: error: "))
    if proc.returncode != 0 or not summary.exists():
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    s = json.loads(summary.read_text())
    s["process_seconds"] = elapsed  # with interpreter start-up, imports and (cached) compilation
    return s


def _attempt(skipped: list, case, dp, ranks, out, t_end=None, steps=None) -> dict | None:
    """run_case, or None with the reason added to `skipped`: one run that cannot split or fails does not
    end an hour-long benchmark, and the tables list it."""
    try:
        return run_case(case, dp, ranks, out, t_end, steps)
    except CannotSplit as exc:
        reason = str(exc)
    except (RuntimeError, subprocess.TimeoutExpired) as exc:
        reason = f"failed: {exc}"
    skipped.append((case, ranks, dp, reason))
    print(f"{case} ranks={ranks} dp={dp:.4g}: not run: {reason}", flush=True)
    return None


def _run_figures(s: dict) -> dict:
    """One run's size, speed, memory and phase split (seconds per step) from its summary.json."""
    steps = max(s["steps"], 1)
    return dict(n_particles=s["n_particles"], steps=s["steps"], wall_seconds=s["wall_seconds"],
                process_seconds=s["process_seconds"], particle_steps_per_second=s["particle_steps_per_second"],
                pair_interactions_per_second=s.get("pair_interactions_per_second", math.nan),
                neighbours_per_particle=s.get("pairs_per_evaluation", math.nan) / max(s["n_particles"], 1),
                peak_bytes_per_particle=s.get("peak_bytes_per_particle", math.nan),
                **{f"{k}_s_per_step": s["phase_seconds"].get(k, 0.0) / steps for k in PHASES})


def observed_orders(dps, errors):
    """Order between successive resolutions, log(e1 / e2) / log(dp1 / dp2), and the least-squares slope."""
    pairs = [math.log(e1 / e2) / math.log(d1 / d2) for d1, d2, e1, e2 in zip(dps, dps[1:], errors, errors[1:])
             if e1 > 0 and e2 > 0]
    ok = [(math.log(d), math.log(e)) for d, e in zip(dps, errors) if e > 0]
    slope = math.nan
    if len(ok) >= 2:
        mx = sum(x for x, _ in ok) / len(ok)
        my = sum(y for _, y in ok) / len(ok)
        sxx = sum((x - mx) ** 2 for x, _ in ok)
        slope = sum((x - mx) * (y - my) for x, y in ok) / sxx if sxx > 0 else math.nan
    return pairs, slope


def write_tables(rows, out: Path, orders, skipped=()):
    cols = list(rows[0])  # every row has the same keys
    with open(out / "accuracy.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    lines = ["| case | ranks | dp (m) | particles | steps | wall s | particle-steps/s | pairs/s | neighbours "
             "| peak B/particle | metric | error |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['ranks']} | {r['dp']:.4g} | {r['n_particles']} | {r['steps']} | "
                     f"{r['wall_seconds']:.1f} | {r['particle_steps_per_second']:.3g} | "
                     f"{r['pair_interactions_per_second']:.3g} | {r['neighbours_per_particle']:.0f} | "
                     f"{r['peak_bytes_per_particle']:.3g} | {r['metric']} | {r['error']:.3g} |")
    lines += ["", "Time per step (ms) by phase, rank 0 (halo, migration and rebalancing are zero work on one rank):", "",
              "| case | ranks | dp (m) | " + " | ".join(PHASES) + " |", "|---|---|---|" + "---|" * len(PHASES)]
    seen = set()
    for r in rows:
        if (r["case"], r["ranks"], r["dp"]) not in seen:
            seen.add((r["case"], r["ranks"], r["dp"]))
            lines.append(f"| {r['case']} | {r['ranks']} | {r['dp']:.4g} | "
                         + " | ".join(f"{1e3 * r[f'{k}_s_per_step']:.3g}" for k in PHASES) + " |")
    lines += ["", "| case | ranks | metric | successive orders | least-squares order |", "|---|---|---|---|---|"]
    for (case, ranks, metric), (pairs, slope) in orders.items():
        lines.append(f"| {case} | {ranks} | {metric} | {', '.join(f'{p:.2f}' for p in pairs)} | {slope:.2f} |")
    if skipped:
        lines += ["", "Not run (psph refused the split, as it should):", ""]
        lines += [f"- {case}, {ranks} ranks, dp {dp:.4g}: {why}" for case, ranks, dp, why in skipped]
    (out / "accuracy.md").write_text("\n".join(lines) + "\n")


def plot(rows, path: Path):
    plot_runtime_against_error(rows, path, "psph: run time against error", resolution=lambda r: f"dp={r['dp']:.3g}",
                               variant=lambda r: f"{int(r['ranks'])} rank{'s' if r['ranks'] > 1 else ''}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=["poiseuille-2d", "taylor-green-2d"], choices=sorted(STUDIES))
    p.add_argument("--ranks", type=int, nargs="+", default=[1])
    p.add_argument("--quick", action="store_true", help="coarser resolutions and shorter runs (a few minutes)")
    p.add_argument("--out", default="benchmark-results/accuracy")
    p.add_argument("--replot", metavar="CSV", help="only draw the PNG again from a recorded accuracy CSV (beside it)")
    args = p.parse_args(argv)
    if args.replot:
        plot(read_rows(args.replot), Path(args.replot).with_suffix(".png"))
        return None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, orders, skipped = [], {}, []
    for case in args.cases:
        full, quick, metrics = STUDIES[case]
        dps = quick if args.quick else full
        t_end = QUICK_T_END.get(case) if args.quick else None
        if _attempt(skipped, case, dps[0], 1, out / "runs" / f"{case}-warmup", steps=2) is None:  # fills the cache
            continue
        for ranks in args.ranks:
            errors, ran = {m: [] for m in metrics}, []
            for dp in dps:
                s = _attempt(skipped, case, dp, ranks, out / "runs" / f"{case}-{ranks}-{dp:.4g}", t_end)
                if s is None:
                    continue
                ran.append(dp)
                for m in metrics:
                    err = abs(float(s["metrics"].get(m, math.nan)))
                    errors[m].append(err)
                    rows.append(dict(case=case, ranks=ranks, dp=dp, metric=m, error=err, **_run_figures(s)))
                print(f"{case} ranks={ranks} dp={dp:.4g}: {s['wall_seconds']:.1f} s, "
                      + ", ".join(f"{m}={errors[m][-1]:.3g}" for m in metrics), flush=True)
            for m in metrics:
                orders[(case, ranks, m)] = observed_orders(ran, errors[m])
    write_tables(rows, out, orders, skipped)
    plot(rows, out / "accuracy.png")
    print((out / "accuracy.md").read_text())
    return rows


if __name__ == "__main__":
    main()
