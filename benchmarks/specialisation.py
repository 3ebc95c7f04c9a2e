"""The saving from compiling each scene's own kernel: the same 3D dam break with terms switched off and on.

    python -m benchmarks.specialisation [--particles 100000] [--threads 1] [--repeat 3]

A term that is off must cost nothing: its kernel is compiled without it, so the interaction time
falls with each term removed. The second table switches off what is not a kernel term: gravity, the
periodic axis, the walls (a fully periodic cube of water against the same cube walled), and MPI (one
rank with no communicator against a communicator of one, whose halo goes through MPI to itself).
Times are medians of --repeat runs, all in one process.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.throughput import dp_for, measure

VARIANTS = {
    "bare (pressure only)": ["numerics.viscosity=none", "numerics.density_diffusion=none"],
    "+ artificial viscosity": ["numerics.viscosity=artificial", "numerics.density_diffusion=none"],
    "+ density diffusion (dam-break set)": ["numerics.viscosity=artificial", "numerics.density_diffusion=fourtakas"],
    "laminar viscosity + diffusion": ["numerics.viscosity=laminar", "fluid.nu=1e-6",
                                      "numerics.density_diffusion=fourtakas"],
    "laminar + SPS + diffusion": ["numerics.viscosity=laminar", "fluid.nu=1e-6", "numerics.sps=true",
                                  "numerics.density_diffusion=fourtakas"],
    "dam-break set + shifting": ["numerics.shifting=fickian"],
}

# a unit cube of still water: periodic on every axis (no walls), or walled on every side
CUBE = """
[case]
name = "{name}"
dim = 3
[domain]
min = [{lo}, {lo}, {lo}]
max = [{hi}, {hi}, {hi}]
periodic = [{periodic}, {periodic}, {periodic}]
[fluid]
rho0 = 1000.0
max_speed = 1.0
[[fluid.blocks]]
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]
{walls}
[numerics]
dp = {dp!r}
sound_speed = 20.0
viscosity = "artificial"
alpha = 0.01
density_diffusion = "fourtakas"
[run]
t_end = 1.0
"""
CUBE_WALLS = """[[walls]]
type = "box"
min = [0.0, 0.0, 0.0]
max = [1.0, 1.0, 1.0]"""


def kernel_terms(args, dp, out: Path) -> list[dict]:
    rows = []
    for name, overrides in VARIANTS.items():
        rows.append(_measure(name, "dam-break-3d", dp, args, overrides, out))
    ref = next(r for r in rows if r["variant"].startswith("+ density"))
    for r in rows:
        r["vs_reference"] = r["interaction_s"] / ref["interaction_s"]
    return rows


def scene_features(args, dp, out: Path) -> list[dict]:
    """What is not a kernel term, off against on, each against the reference above it. The scenes differ
    in pairs (walls add particles, an open z face loses neighbours), so they compare by the whole step's
    time per pair interaction."""
    from mpi4py import MPI

    cube_dp = (1.0 / args.particles) ** (1 / 3)  # the unit cube holds --particles
    for name, periodic, walls, lo, hi in (("open-cube", "true", "", 0.0, 1.0),
                                          ("walled-cube", "false", CUBE_WALLS, -0.2, 1.2)):
        (out / f"{name}.toml").write_text(CUBE.format(name=name, periodic=periodic, walls=walls, lo=lo, hi=hi,
                                                      dp=cube_dp))
    runs = [("dam-break set (reference)", "dam-break-3d", dp, [], None),
            ("  gravity off", "dam-break-3d", dp, ["fluid.gravity=[0.0, 0.0, 0.0]", "fluid.hydrostatic_start=false",
                                                  "case.validation=none"],
             None),
            ("  not periodic in z", "dam-break-3d", dp, ["domain.periodic=[false, false, false]"], None),
            ("  communicator of one (MPI to itself)", "dam-break-3d", dp, [], MPI.COMM_WORLD),
            ("walled cube (reference)", str(out / "walled-cube.toml"), cube_dp, [], None),
            ("  the same cube, no walls (periodic)", str(out / "open-cube.toml"), cube_dp, [], None)]
    rows, ref = [], None
    for name, case, case_dp, overrides, comm in runs:
        r = _measure(name, case, case_dp, args, overrides, out, comm)
        r["step_seconds_per_pair"] = r["seconds_per_step"] / (r["neighbours_per_particle"] * r["n_particles"])
        ref = r if not name.startswith(" ") else ref
        r["vs_reference"] = r["step_seconds_per_pair"] / ref["step_seconds_per_pair"]
        rows.append(r)
    return rows


def _measure(name, case, dp, args, overrides, out, comm=None) -> dict:
    r, = measure(case, dp, [args.threads], args.steps, args.repeat, overrides, out / "run", comm=comm)
    r["variant"] = name
    print(f"{name:38s} interaction {r['interaction_s']:.3f} s/step, {r['seconds_per_step']:.3f} s/step total, "
          f"{r['pair_interactions_per_s']:.3g} pairs/s", flush=True)
    return r


def _table(rows, ratio_label) -> list[str]:
    lines = [f"| variant | interaction s/step | total s/step | pairs/s | {ratio_label} |", "|---|---|---|---|---|"]
    lines += [f"| {r['variant']} | {r['interaction_s']:.3f} | {r['seconds_per_step']:.3f} | "
              f"{r['pair_interactions_per_s']:.3g} | {r['vs_reference']:.2f} |" for r in rows]
    return lines


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=100_000)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=3)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default="benchmark-results/specialisation")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dp = dp_for("dam-break-3d", args.particles, [])
    terms = kernel_terms(args, dp, out)
    scenes = scene_features(args, dp, out)
    lines = (_table(terms, "interaction vs dam-break set") + [""]
             + _table(scenes, "step time per pair vs its reference"))
    (out / "specialisation.md").write_text("\n".join(lines) + "\n")
    (out / "specialisation.json").write_text(json.dumps(terms + scenes, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
