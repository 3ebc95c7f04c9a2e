"""The cost of one structural step of the FE wing against one fluid step, measured in one run.

    python -m benchmarks.wing_cost [--wing wing-140] [--element 0.004] [--fluid-particles 312500] [--out DIR]

The structure: the 140 mm wing meshed at the production spacing (4 mm), flapping at 12 Hz through 75 degrees
at 15 degrees angle of attack, stepped at the fluid's time step with the coupling's Newton settings.
The fluid: one step of the 3D dam break sized to the particle count of the clapping-wing box at dp = 8 mm
(0.8 x 1 x 0.2 m / 8 mm^3 = 312,500 particles), a stand-in with the same per-particle work until the
clapping-wing case exists. The fluid time step for the wing: CFL 0.2, h = 1.2 sqrt(3) dp, c0 = 10 x the
largest flow speed (wind 3.5 m/s plus the wing tip's peak speed).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

from benchmarks.throughput import dp_for, measure
from psph.solid.fe_wing import FEWing
from psph.solid.kinematics import Flapping
from psph.solid.wing import WING_PRESETS, mesh_planform

FREQUENCY, AMPLITUDE, AOA, WIND = 12.0, math.radians(75), math.radians(15), 3.5


def fluid_dt(dp: float, span: float) -> float:
    tip = 0.5 * AMPLITUDE * 2 * math.pi * FREQUENCY * span
    c0 = 10 * (WIND + tip)
    return 0.2 * 1.2 * math.sqrt(3) * dp / c0


def structure_step_seconds(wing: str, element: float, dt: float, steps: int, repeat: int):
    mesh = mesh_planform(WING_PRESETS[wing], element)
    drive = Flapping(frequency=FREQUENCY, amplitude=AMPLITUDE, angle_of_attack=AOA)
    fe = FEWing(mesh, drive)
    nm = fe.integrator(dt)
    nm.step()   # compile and first tangent
    runs, iterations = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(steps):
            iterations.append(nm.step())
        runs.append((time.perf_counter() - t0) / steps)
    return {"nodes": len(mesh.X), "triangles": len(mesh.triangles), "free_dofs": int(fe.structure.free.sum()),
            "seconds_per_step": statistics.median(runs), "all_runs": runs,
            "newton_iterations_per_step": statistics.mean(iterations)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--wing", default="wing-140", choices=sorted(WING_PRESETS))
    p.add_argument("--element", type=float, default=0.004, help="wing element size, m")
    p.add_argument("--fluid-dp", type=float, default=0.008, help="fluid spacing the time step is set by, m")
    p.add_argument("--fluid-particles", type=int, default=312_500)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default="benchmark-results/wing-cost")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dt = fluid_dt(args.fluid_dp, WING_PRESETS[args.wing].span)
    solid = structure_step_seconds(args.wing, args.element, dt, args.steps, args.repeat)
    dp = dp_for("dam-break-3d", args.fluid_particles, [])
    fluid, = measure("dam-break-3d", dp, [args.threads], 3, args.repeat, [], out / "fluid")
    ratio = solid["seconds_per_step"] / fluid["seconds_per_step"]
    result = {"wing": args.wing, "element_size": args.element, "fluid_dt": dt, "structure": solid,
              "fluid": {k: fluid[k] for k in ("n_particles", "threads", "seconds_per_step", "all_runs_s_per_step")},
              "structure_over_fluid": ratio}
    (out / "wing_cost.json").write_text(json.dumps(result, indent=2))
    print(f"{args.wing} at {args.element * 1000:g} mm: {solid['nodes']} nodes, {solid['free_dofs']} free dofs, "
          f"{1000 * solid['seconds_per_step']:.1f} ms per structural step at dt = {dt:.3g} s "
          f"({solid['newton_iterations_per_step']:.2f} Newton iterations); fluid step of {fluid['n_particles']} "
          f"particles on {args.threads} thread(s): {fluid['seconds_per_step']:.3f} s; ratio {100 * ratio:.1f} %")
    return result


if __name__ == "__main__":
    main()
