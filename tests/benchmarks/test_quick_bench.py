"""`psph bench --quick` runs end to end and writes the run-time/accuracy tables and plot."""

import csv
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_quick_benchmark_writes_tables(tmp_path):
    r = subprocess.run([sys.executable, "-m", "benchmarks", "--quick", "--out", str(tmp_path)], cwd=ROOT,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "accuracy" / "accuracy.csv")))
    cases = {row["case"] for row in rows}
    assert cases == {"poiseuille-2d", "taylor-green-2d"}
    assert all(float(row["error"]) >= 0 and float(row["wall_seconds"]) > 0 for row in rows)
    assert len({row["dp"] for row in rows if row["case"] == "taylor-green-2d"}) >= 3  # three resolutions
    assert {row["ranks"] for row in rows} == {"1", "2"}
    tgv = {(row["ranks"], row["dp"], row["metric"]): float(row["error"]) for row in rows
           if row["case"] == "taylor-green-2d"}
    assert all(tgv[("2", dp, m)] == e for (ranks, dp, m), e in tgv.items())  # the rank count changes nothing
    for row in rows:  # every run has its throughput, memory and phase split
        assert float(row["pair_interactions_per_second"]) > 0 and float(row["peak_bytes_per_particle"]) > 0
        assert float(row["interaction_s_per_step"]) > 0 and float(row["neighbours_s_per_step"]) > 0
    assert "| neighbours | interaction | halo_exchange |" in (tmp_path / "accuracy" / "accuracy.md").read_text()
    assert (tmp_path / "accuracy" / "accuracy.png").stat().st_size > 0
    assert "pairs/s" in (tmp_path / "throughput" / "throughput.md").read_text()
    structure = list(csv.DictReader(open(tmp_path / "structure" / "structure.csv")))
    assert len({row["mesh"] for row in structure if row["case"] == "turek-hron-csm1"}) >= 3
    assert (tmp_path / "structure" / "structure.png").stat().st_size > 0


def test_every_benchmark_resolution_is_a_valid_case():
    """The full front runs for half an hour: a spacing its case refuses must fail here, at once."""
    from benchmarks.accuracy import STUDIES
    from benchmarks.common import load_case

    for case, (full, quick, _) in STUDIES.items():
        for dp in full + quick:
            load_case(case, [f"numerics.dp={dp!r}"])  # raises the case's own error
