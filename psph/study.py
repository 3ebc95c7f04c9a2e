"""`psph study NAME`: a set of clapping-wing runs and their comparison, in one folder.

    psph study wingspan      the five wings of the reference study, wing-100 ... wing-180, at one spacing
    psph study convergence   the 140 mm wing at dp = 8, 4 and 2 mm

Each run is `psph clapping-wing` with the study's changes, in OUT/LABEL, on the ranks the study was started on
(`mpirun -n 2 psph study wingspan` runs each on 2 ranks, one after the other). A run whose summary says it
completed is taken as it is when the study is started again; one that stopped with a checkpoint continues from
it; any other starts afresh. After the runs: OUT/study.csv and OUT/study.md (one row per run: the period
means, peak lift, lift/drag and C_L of summary.json) and OUT/study.png (those against the study's variable, and
the lift histories overlaid).
"""

from __future__ import annotations

import argparse
import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SPANS_MM = (100, 120, 140, 160, 180)
CONVERGENCE_DP = (0.008, 0.004, 0.002)
METRICS = ("mean_lift", "peak_lift", "mean_drag", "lift_to_drag", "lift_coefficient", "root_mean_lift",
           "root_peak_lift")
# the reference study's peak lift (N) where it gives one (Zhang, Wang & Castro 2022), for the table
REFERENCE_PEAK_LIFT = {140: 0.22, 180: 0.35}
RUN_RECORD = "study-run.json"   # in each run's folder: the command it was run with


@dataclass(frozen=True)
class Run:
    label: str
    value: float          # the study's variable: span (mm) or dp (mm)
    args: tuple           # psph clapping-wing arguments


def wingspan_runs(spans, dp: float) -> list[Run]:
    return [Run(f"wing-{mm}", float(mm), ("--set", f"wing.preset=wing-{mm}", "--dp", repr(dp))) for mm in spans]


def convergence_runs(spacings) -> list[Run]:
    return [Run(f"dp-{dp * 1e3:g}mm", dp * 1e3, ("--dp", repr(dp))) for dp in spacings]


STUDIES = {"wingspan": ("span (mm)", "the five wings wing-100 ... wing-180 (spans 100-180 mm) at one spacing "
                                     "(--dp, default 8 mm)"),
           "convergence": ("dp (mm)", "the 140 mm wing at dp = 8, 4 and 2 mm")}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="psph study", description="Clapping-wing studies: " + "; ".join(
        f"{name}: {what}" for name, (_, what) in STUDIES.items()) + ". A study continues where it stopped when "
        "started again.")
    p.add_argument("study", choices=list(STUDIES), help="wingspan or convergence")
    p.add_argument("--out", default=None, help="the study's folder (default runs/study-NAME)")
    p.add_argument("--dp", type=float, default=0.008, help="wingspan: the particle spacing, m (default 0.008)")
    p.add_argument("--spans", type=int, nargs="+", default=list(SPANS_MM), choices=SPANS_MM, metavar="MM",
                   help="wingspan: the spans to run, mm (default all five: 100 120 140 160 180)")
    p.add_argument("--spacings", type=float, nargs="+", default=list(CONVERGENCE_DP), metavar="DP",
                   help="convergence: the spacings, m (default 0.008 0.004 0.002)")
    p.add_argument("--periods", type=float, default=3.0, help="flapping periods per run (default 3)")
    p.add_argument("--steps", type=int, default=None, help="stop each run after this many steps (a trial)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a case key for every run")
    p.add_argument("--threads", type=int, default=None, help="numba threads per rank")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv) -> int:
    from psph import cli

    args = _parser().parse_args(argv)
    runs = (wingspan_runs(args.spans, args.dp) if args.study == "wingspan" else convergence_runs(args.spacings))
    out = Path(args.out or f"runs/study-{args.study}")
    common = ["--set", f"clapping.periods={args.periods!r}", *sum((["--set", s] for s in args.set), [])]
    if args.steps is not None:
        common += ["--steps", str(args.steps)]
    if args.threads is not None:
        common += ["--threads", str(args.threads)]
    if args.quiet:
        common.append("--quiet")
    comm = cli._mpi().COMM_WORLD
    say = print if comm.Get_rank() == 0 else (lambda *a, **k: None)
    codes = {}
    for i, run in enumerate(runs, 1):
        folder = out / run.label
        command = ["clapping-wing", *run.args, *common]
        state = comm.bcast(_state(folder, command) if comm.Get_rank() == 0 else None, root=0)
        if state == "completed":
            say(f"psph study {args.study}: {run.label} ({i}/{len(runs)}) completed before: taken as it is", flush=True)
            codes[run.label] = 0
            continue
        again = ["--restart", str(folder / "checkpoint.h5")] if state == "checkpoint" else ["--overwrite"]
        say(f"psph study {args.study}: {run.label} ({i}/{len(runs)})"
            + (" continues from its checkpoint" if state == "checkpoint" else ""), flush=True)
        codes[run.label] = cli.main([*command, "--out", str(folder), *again])
        if comm.Get_rank() == 0 and folder.is_dir():
            (folder / RUN_RECORD).write_text(json.dumps(command))
    if comm.Get_rank() == 0:
        rows = [_row(run, out / run.label) for run in runs]
        axis = STUDIES[args.study][0]
        write_tables(rows, out, axis)
        draw(rows, runs, out, axis, args.study)
        say(f"psph study {args.study}: {out / 'study.md'}, {out / 'study.csv'}, {out / 'study.png'}")
    return 0 if all(c == 0 for c in codes.values()) else 1


def _state(folder: Path, command: list) -> str:
    """'completed', 'checkpoint' (stopped, to continue) or 'none' (to start afresh): an earlier run counts only
    if it was run with the same command (the same span, spacing, periods and keys)."""
    try:
        if json.loads((folder / RUN_RECORD).read_text()) != command:
            return "none"
        if json.loads((folder / "summary.json").read_text()).get("status") == "completed":
            return "completed"
    except (OSError, ValueError):
        return "none"
    return "checkpoint" if (folder / "checkpoint.h5").is_file() else "none"


def _row(run: Run, folder: Path) -> dict:
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        summary = {"status": "not run"}
    metrics = summary.get("metrics", {})
    row = {"run": run.label, "value": run.value, "status": summary.get("status", "?"),
           "dp_mm": 1e3 * summary.get("dp", float("nan")), "particles": summary.get("n_particles", ""),
           "wall_seconds": summary.get("wall_seconds", float("nan")), "periods": metrics.get("periods", "")}
    row.update({k: metrics.get(k, float("nan")) for k in METRICS})
    return row


def write_tables(rows: list[dict], out: Path, axis: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    keys = list(rows[0])
    with open(out / "study.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    head = [axis if k == "value" else k for k in keys] + ["reference peak lift (N)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ref = REFERENCE_PEAK_LIFT.get(int(r["value"])) if axis.startswith("span") else None
        cells = [_cell(r[k]) for k in keys] + [f"{ref:g}" if ref else ""]
        lines.append("| " + " | ".join(cells) + " |")
    (out / "study.md").write_text("\n".join(lines) + "\n")


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if v != v else f"{v:.4g}"
    return str(v)


def draw(rows, runs, out: Path, axis: str, name: str) -> None:
    from psph.io.pictures import draw_comparison
    from psph.validation.comparison import Curve, Panel

    x = np.array([r["value"] for r in rows])
    panels = [Panel(key.replace("_", " "), axis, key.replace("_", " "),
                    (Curve("psph", x, np.array([r[key] for r in rows], dtype=float), points=True),))
              for key in ("mean_lift", "peak_lift", "lift_to_drag", "lift_coefficient")]
    histories = []
    for run in runs:
        t, lift = _lift_history(out / run.label)
        if len(t):
            histories.append(Curve(run.label, t, lift))
    if histories:
        panels.append(Panel("lift histories", "time (s)", "lift (N)", tuple(histories)))
    draw_comparison(panels, out / "study.png", f"psph study {name}")


def _lift_history(folder: Path):
    try:
        with open(folder / "timeseries.csv") as f:
            rows = [r for r in csv.DictReader(f) if r.get("lift") not in (None, "", "nan")]
    except OSError:
        return np.zeros(0), np.zeros(0)
    return np.array([float(r["time"]) for r in rows]), np.array([float(r["lift"]) for r in rows])
