"""`python -m benchmarks.coupling_cost` runs end to end and writes its table of the coupling's fractions."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_coupling_cost_writes_its_table(tmp_path):
    r = subprocess.run([sys.executable, "-m", "benchmarks.coupling_cost", "--cases", "elastic-gate", "--steps", "4",
                        "--repeats", "1", "--ranks", "1", "--out", str(tmp_path), "--runs", str(tmp_path / "runs"),
                        "--tag", "test"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    (md,) = tmp_path.glob("coupling-cost-*-test.md")
    assert "| elastic-gate | 1 |" in md.read_text() and "all coupling" in md.read_text()
    (js,) = tmp_path.glob("coupling-cost-*-test.json")
    row, = json.loads(js.read_text())["rows"]
    parts = ("body_forces", "film_labels", "exchange", "structure_step", "placement")
    assert all(row[p] >= 0 for p in parts) and row["structure_step"] > 0 and row["body_forces"] > 0
    assert abs(row["total"] - sum(row[p] for p in parts)) < 1e-9 and 0 < row["total"] < 1
