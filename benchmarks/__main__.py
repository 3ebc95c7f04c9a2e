"""`python -m benchmarks [--quick] [--out DIR]`: the run-time/accuracy front and the throughput table.

--quick (a few minutes): coarse resolutions of Poiseuille and Taylor-Green on 1 and 2 ranks, a 3D
dam-break throughput measurement at 30k particles, and the static structure cases on coarse meshes. The
full run (the README gives its run time) takes every validation case (hydrostatic 2D/3D, Poiseuille,
Taylor-Green, dam break 2D/3D) at three resolutions on 1 and 2 ranks, 100k / 1M particles at 1 and 2
threads, and the CSM3 mesh study. Each run's phase split, pairs/s and memory per particle are in the tables.
"""

import argparse
from pathlib import Path

from benchmarks import accuracy, structure, throughput


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a few minutes: coarse resolutions of two cases")
    p.add_argument("--out", default="benchmark-results")
    args = p.parse_args(argv)
    out = Path(args.out)
    acc = ["--out", str(out / "accuracy"), "--ranks", "1", "2"]
    if args.quick:
        accuracy.main(acc + ["--quick", "--cases", "poiseuille-2d", "taylor-green-2d"])
        throughput.main(["--out", str(out / "throughput"), "--particles", "30000", "--threads", "1",
                         "--steps", "2", "--repeat", "1"])
        structure.main(["--out", str(out / "structure"), "--quick"])
    else:
        accuracy.main(acc + ["--cases", *accuracy.STUDIES])
        throughput.main(["--out", str(out / "throughput"), "--particles", "100000", "1000000"])
        structure.main(["--out", str(out / "structure")])
    for f in [out / "accuracy" / "accuracy.md", out / "accuracy" / "accuracy.csv", out / "throughput" / "throughput.md",
              out / "structure" / "structure.md"]:
        if f.exists():
            (out / f.name).write_text(f.read_text())  # the tables side by side at the top
    print(f"tables and plots in {out}")


if __name__ == "__main__":
    main()
