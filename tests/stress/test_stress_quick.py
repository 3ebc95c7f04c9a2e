"""The quick stability stress subset: every scenario stays stable within its bound or stops with the guard's
diagnosis and keeps its last good state; none crashes or hangs."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from benchmarks import stress  # noqa: E402
from benchmarks.common import load_case  # noqa: E402
from psph.cases.build import build_particles  # noqa: E402
from psph.kinds import Kind  # noqa: E402


def test_jittered_start_moves_fluid_only_within_its_bound_and_repeats():
    case, _ = load_case("hydrostatic-2d", ["fluid.jitter=0.2"])
    still, _ = load_case("hydrostatic-2d", [])
    a, b, ref = build_particles(case), build_particles(case), build_particles(still)
    fluid = a["kind"] == Kind.FLUID
    move = a["pos"] - ref["pos"]
    dp = case.numerics.dp
    assert (a["pos"] == b["pos"]).all()                                   # the same on every run (and rank)
    assert abs(move[fluid]).max() <= 0.2 * dp and abs(move[fluid]).max() > 0.15 * dp
    assert (move[~fluid] == 0).all()


def test_quick_stress_subset(tmp_path):
    results = stress.main(["--quick", "--out", str(tmp_path), "--timeout", "600"])
    assert len(results) == 9
    for r in results:
        assert r["outcome"] in ("stable", "stopped"), r
        assert r["within_bound"], r
        if r["outcome"] == "stopped":
            assert "step" in r["message"] and "t =" in r["message"]
    by_name = {r["scenario"]: r for r in results}
    assert by_name["hydrostatic-hold"]["outcome"] == "stable"
    assert "largest stable CFL" in (tmp_path / "stress.md").read_text()
