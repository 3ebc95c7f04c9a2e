"""The cost of the fluid-structure coupling per step, as a fraction of the step, on 1 and 2 ranks.

    python -m benchmarks.coupling_cost [--cases elastic-gate turek-hron-fsi2] [--steps N] [--repeats R]
                                       [--ranks 1 2] [--out DIR] [--tag TAG]

Each run is `psph CASE --steps N` in a subprocess (benchmarks.accuracy.run_case: one thread per rank, no output
inside the timed steps). Its summary.json times the coupling's parts on rank 0 over the steps after the first
(psph.simulation: the fluid's forces on the body particles, the relabelling of the film sides, and the structure's
exchange (gather and broadcast, with the wait for the owner), step and particle placement), each as a fraction of
the same steps' compute time. The figures are medians over the repeats of fractions measured within one run; the
repeats of all cases and rank counts interleave, so that load from elsewhere on a shared machine hits them alike.
"""

from __future__ import annotations

import argparse
import datetime
import json
import statistics
from pathlib import Path

from benchmarks.accuracy import run_case
from benchmarks.open_cost import machine
from psph.cases import find_case
from psph.config import load_toml, parse_case

PARTS = ("body_forces", "film_labels", "exchange", "structure_step", "placement")
TARGET = 0.15   # the issue's: the coupling's parts together under 15 % of a step


def default_dp(case: str) -> float:
    source, text = find_case(case)
    return parse_case(load_toml(text, source)).numerics.dp


def measure(cases, steps, repeats, ranks, out: Path) -> list[dict]:
    rows = []
    for r in range(repeats):
        for case in cases:
            for n in ranks:
                s = run_case(case, default_dp(case), n, out / f"{case}-{n}-{r}", steps=str(steps))
                c = s["coupling"]
                rows.append(dict(case=case, ranks=n, repeat=r, particles=s["n_particles"],
                                 step_seconds=c["step_seconds"] / max(s["steps"] - 1, 1),
                                 total=c["total_fraction"], **c["fraction_of_step"]))
                print(f"{case} ranks={n} repeat {r}: coupling {100 * c['total_fraction']:.1f} % of a step", flush=True)
    return rows


def medians(rows) -> list[dict]:
    out = []
    for key in sorted({(r["case"], r["ranks"]) for r in rows}):
        mine = [r for r in rows if (r["case"], r["ranks"]) == key]
        med = {k: statistics.median(r[k] for r in mine) for k in ("step_seconds", "total") + PARTS}
        out.append(dict(case=key[0], ranks=key[1], runs=len(mine), particles=mine[0]["particles"], **med))
    return out


def table(meds) -> str:
    head = "| case | ranks | particles | runs | s/step | " + " | ".join(PARTS) + " | all coupling |"
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for m in meds:
        parts = " | ".join(f"{100 * m[p]:.1f} %" for p in PARTS)
        lines.append(f"| {m['case']} | {m['ranks']} | {m['particles']} | {m['runs']} | {m['step_seconds']:.4f} | "
                     f"{parts} | {100 * m['total']:.1f} % |")
    return "\n".join(lines) + f"\n\nTarget: all coupling under {100 * TARGET:.0f} % of a step. Medians over runs.\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=["elastic-gate", "turek-hron-fsi2"])
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    p.add_argument("--tag", default="")
    p.add_argument("--runs", type=Path, default=Path("runs") / "coupling-cost", help="where the runs write")
    a = p.parse_args(argv)
    meds = medians(measure(a.cases, a.steps, a.repeats, a.ranks, a.runs))
    host = machine()
    stem = f"coupling-cost-{datetime.date.today().isoformat()}" + (f"-{a.tag}" if a.tag else "")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / f"{stem}.json").write_text(json.dumps({"machine": host, "rows": meds}, indent=1))
    text = table(meds) + f"\nMachine: {host['cpu']}, {host['cores']}; load average {host['load_average_1min']:.2f}.\n"
    (a.out / f"{stem}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
