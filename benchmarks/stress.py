"""Stability stress suite: each scenario either stays stable within its stated bound, or stops with the
stability guard's diagnosis (exit status 3, the step, time and particle named). A crash, a silent NaN or a
hang fails it.

    python -m benchmarks.stress [--quick] [--out DIR]

Scenarios (the quick subset, run in CI, takes each to fewer steps):
  hydrostatic-hold   the 2D tank held still for 100,000 steps: kinetic energy under 1e-4 rho0 g H per unit mass
  cfl-sweep          the 2D dam break at CFL 0.2 ... 1.0 with each integrator: the largest stable CFL
  low-mach           the dam break with c0 = 3.3 x the free-fall speed (Mach 0.3): the density error it causes
  jittered-start     the tank with every fluid particle displaced at random by up to 0.2 dp
  impulsive-start    a block of water started at 2 m/s against a tank wall
  hard-paddle        a paddle oscillating fast enough to reach Mach 0.2 in a tank
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import subprocess
import sys
from pathlib import Path

from psph.io.layout import LAST_GOOD

IMPULSIVE = """
[case]
name = "impulsive-start"
dim = 2
[domain]
min = [-0.2, -0.2]
max = [2.2, 1.2]
[fluid]
rho0 = 1000.0
gravity = [0.0, -9.81]
max_speed = 4.0
[[fluid.blocks]]
min = [0.0, 0.0]
max = [0.6, 0.4]
velocity = [2.0, 0.0]
[[walls]]
type = "box"
min = [0.0, 0.0]
max = [2.0, 1.0]
[numerics]
dp = 0.02
sound_speed = 40.0
[run]
t_end = 1.0
"""

PADDLE = """
[case]
name = "hard-paddle"
dim = 2
[domain]
min = [-0.3, -0.2]
max = [2.2, 1.2]
[fluid]
rho0 = 1000.0
gravity = [0.0, -9.81]
hydrostatic_start = true
[[fluid.blocks]]
min = [0.2, 0.0]
max = [2.0, 0.5]
[[walls]]
type = "box"
min = [0.0, 0.0]
max = [2.0, 1.0]
open_sides = ["+y"]
[[walls]]
type = "block"
min = [0.1, 0.0]
max = [0.16, 0.9]
amplitude = [0.02, 0.0]
frequency = 32.0            # peak speed 2 pi f A = 4.0 m/s = 0.2 c0
normal = [1.0, 0.0]
[numerics]
dp = 0.02
sound_speed = 20.0
[run]
t_end = 0.5
"""


def _scenarios(quick: bool):
    """(name, case or TOML text, overrides, bound description, check(metrics, series) -> (ok, figure))."""
    hold = 3000 if quick else 100_000
    short = 300 if quick else 0

    def ke_bound(m, rows):
        ke = m.get("kinetic_energy_per_mass_max_over_gH", math.nan)
        start = rows[0]
        drift = max(max(abs(float(r["rho_max"]) - float(start["rho_max"])),
                        abs(float(r["rho_min"]) - float(start["rho_min"]))) for r in rows) / 1000
        return ke < 1e-4, (f"kinetic energy max {ke:.2e} rho0 g H per unit mass; density range drift at most "
                           f"{100 * drift:.3f} % of rho0")

    def density_error(m, rows):
        err = max(max(abs(float(r["rho_max"]) / 1000 - 1), abs(float(r["rho_min"]) / 1000 - 1)) for r in rows)
        return True, f"density error max {100 * err:.2f} %"

    def finite(m, rows):
        speed = max(float(r["max_speed"]) for r in rows)
        return math.isfinite(speed), f"peak speed {speed:.3g} m/s"

    steps = (["--steps", str(short)] if short else [])
    out = [("hydrostatic-hold", "hydrostatic-2d", ["--steps", str(hold), "--set", "run.series_interval=0.01"],
            "KE < 1e-4 rho0 g H", ke_bound)]
    for integrator in ("symplectic", "verlet"):
        for cfl in ((0.4, 1.0) if quick else (0.2, 0.4, 0.6, 0.8, 1.0)):
            out.append((f"cfl-sweep {integrator} {cfl}", "dam-break-2d",
                        ["--dp", "0.05", "--set", f"numerics.integrator={integrator}", "--set", f"numerics.cfl={cfl}",
                         *steps], "stable or stopped", finite))
    out += [("low-mach", "dam-break-2d", ["--dp", "0.05", "--set", "numerics.sound_speed=20.9", *steps],
             "Mach 0.3: density error reported", density_error),
            ("jittered-start", "hydrostatic-2d", ["--set", "fluid.jitter=0.2", "--steps", str(1000 if quick else 20000)],
             "stable or stopped", finite),
            ("impulsive-start", IMPULSIVE, steps or [], "stable or stopped", finite),
            ("hard-paddle", PADDLE, ["--steps", "400"] if quick else [], "stable or stopped", finite)]
    return out


def run_scenario(name, case, overrides, out: Path, timeout):
    out.mkdir(parents=True, exist_ok=True)
    if "\n" in case:
        path = out / f"{name.split()[0]}.toml"
        path.write_text(case)
        case = str(path)
    cmd = [sys.executable, "-m", "psph", case, "--out", str(out / "run"), "--overwrite", "--quiet",
           "--set", "run.vtu=false", *overrides]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"outcome": "hang", "message": f"no end within {timeout} s"}
    summary = out / "run" / "summary.json"
    if proc.returncode not in (0, 3) or not summary.exists():
        return {"outcome": "crash", "message": proc.stderr.strip()[-300:]}
    s = json.loads(summary.read_text())
    with open(out / "run" / "timeseries.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    if proc.returncode == 3:
        diagnosed = s["status"] == "diverged" and "step" in s["message"]
        kept = (out / "run" / LAST_GOOD).exists()
        return {"outcome": "stopped" if diagnosed and kept else "crash", "message": s["message"], "steps": s["steps"],
                "metrics": s["metrics"], "rows": rows}
    return {"outcome": "stable", "message": "", "steps": s["steps"], "metrics": s["metrics"], "rows": rows}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the CI subset: a few minutes")
    p.add_argument("--out", default="benchmark-results/stress")
    p.add_argument("--timeout", type=float, default=3600)
    args = p.parse_args(argv)
    out = Path(args.out)
    results = []
    for name, case, overrides, bound, check in _scenarios(args.quick):
        r = run_scenario(name, case, overrides, out / name.replace(" ", "-"), args.timeout)
        figure, within = "", r["outcome"] == "stopped"
        if r["outcome"] == "stable":
            within, figure = check(r["metrics"], r["rows"])
        results.append({"scenario": name, "outcome": r["outcome"], "steps": r.get("steps", 0), "bound": bound,
                        "within_bound": within, "figure": figure, "message": r["message"][:200]})
        print(f"{name:28s} {r['outcome']:8s} {figure or r['message'][:120]}", flush=True)
    with open(out / "stress.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(results[0]))
        w.writeheader()
        w.writerows(results)
    lines = ["| scenario | outcome | steps | bound | within | figure or diagnosis |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['scenario']} | {r['outcome']} | {r['steps']} | {r['bound']} | {r['within_bound']} | "
              f"{r['figure'] or r['message'][:100]} |" for r in results]
    sweep = {}
    for r in results:
        if r["scenario"].startswith("cfl-sweep") and r["outcome"] == "stable":
            _, integrator, cfl = r["scenario"].split()
            sweep[integrator] = max(sweep.get(integrator, 0.0), float(cfl))
    lines += ["", "largest stable CFL tried: " + ", ".join(f"{k} {v}" for k, v in sorted(sweep.items()))]
    (out / "stress.md").write_text("\n".join(lines) + "\n")
    print((out / "stress.md").read_text())
    return results


if __name__ == "__main__":
    main()
