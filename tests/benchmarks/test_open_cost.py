"""`python -m benchmarks.open_cost` runs end to end and writes its table with the cost fractions."""

import csv
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_open_cost_writes_its_table(tmp_path):
    r = subprocess.run([sys.executable, "-m", "benchmarks.open_cost", "--particles", "6000", "--steps", "2",
                        "--repeats", "2", "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    row, = csv.DictReader(open(tmp_path / "open_cost.csv"))
    assert 0 < float(row["open_fraction_min"]) <= float(row["open_fraction"]) <= float(row["open_fraction_max"]) < 1
    assert float(row["step_ratio_min"]) <= float(row["step_ratio"]) <= float(row["step_ratio_max"])
    assert float(row["step_ratio"]) > 0 and float(row["s_per_step_periodic"]) > 0
    assert float(row["buffer_state_s"]) > 0 and float(row["buffer_halo_s"]) > 0 and float(row["update_s"]) > 0
    assert float(row["particles_zones"]) > float(row["particles_periodic"])  # the buffers
    assert row["machine"]
    table = (tmp_path / "open_cost.md").read_text()
    assert "| open fraction | step ratio |" in table and " % [" in table
    assert json.loads((tmp_path / "open_cost.json").read_text())["machine"]["cpu"] is not None


def test_the_spacing_divides_both_boxes_periodic_lengths():
    from benchmarks.open_cost import case_docs, spacing_for
    from psph.config import parse_case

    dp = spacing_for(100_000)
    for doc in case_docs(dp).values():
        parse_case(doc)  # refuses a spacing that does not close across a periodic seam
