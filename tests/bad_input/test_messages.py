"""Where a run may write, and how psph speaks: --out targets that cannot hold a run are refused before anything is
written; errors and warnings are said once on any number of ranks; keys that the rest of the case switches off
are warned of; summary.json is strict JSON."""

import json
import os
import shutil
from pathlib import Path

import pytest

from test_bad_input import assert_bad_input, psph


def _file(tmp_path) -> Path:
    path = tmp_path / "a-file"
    path.write_text("keep me")
    return path


# id: (the --out value from tmp_path, fragments of the error line)
OUT_TARGETS = {
    "a-regular-file": (lambda t: _file(t), ["is not a directory", "give a folder"]),
    "under-a-file": (lambda t: _file(t) / "sub", ["lies under", "a-file", "which is a file"]),
    "deep-under-a-file": (lambda t: _file(t) / "sub" / "deeper", ["lies under", "which is a file"]),
    "a-device": (lambda t: Path("/dev/null"), ["/dev/null is not a directory"]),
    "cannot-be-created": (lambda t: Path("/proc/psph-test-out"), ["cannot create a folder in /proc"]),
    "empty": (lambda t: "", ["--out: an empty path"]),
    "blank": (lambda t: "   ", ["--out: an empty path"]),
}


@pytest.mark.parametrize("name", OUT_TARGETS)
def test_out_that_cannot_hold_a_run(tmp_path, name):
    make, fragments = OUT_TARGETS[name]
    out = make(tmp_path)
    assert_bad_input(psph("hydrostatic-2d", "--steps", 2, "--quiet", "--overwrite", "--out", out, cwd=tmp_path),
                     *fragments)
    if (tmp_path / "a-file").exists():
        assert (tmp_path / "a-file").read_text() == "keep me"
    assert not (tmp_path / "runs").exists()   # an empty --out is not the default


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_out_in_a_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    assert_bad_input(psph("hydrostatic-2d", "--steps", 2, "--quiet", "--out", ro / "out"), "cannot create a folder")


@pytest.mark.mpi
@pytest.mark.parametrize("args, fragment", [
    (["--set", "case.dim=4"], "case.dim"),
    (["--bogus"], "unrecognized arguments"),
    (["--threads", "0"], "--threads"),
    (["--out", "/dev/null"], "/dev/null"),
    (["--dp", "1e-6"], "numerics.dp"),
], ids=["case-key", "argparse", "threads", "out", "memory"])
def test_two_ranks_say_it_once(tmp_path, args, fragment):
    assert_bad_input(psph("hydrostatic-2d", "--steps", 2, "--quiet", *args, ranks=2, cwd=tmp_path), fragment)


def test_inert_keys_are_warned_of_and_the_run_goes_on(tmp_path):
    r = psph("hydrostatic-2d", "--steps", 2, "--quiet", "--out", tmp_path / "out", "--set", "fluid.nu=1e3",
             "--set", "numerics.sps_cs=0.2", "--set", "numerics.verlet_euler_every=10")
    assert r.returncode == 0, r.stderr
    warnings = [line for line in r.stderr.splitlines() if line.startswith("psph: warning: ")]
    assert len(warnings) == 3, r.stderr
    assert "fluid.nu = 1000.0 has no effect with numerics.viscosity = 'artificial'" in warnings[0]
    assert "numerics.sps_cs = 0.2 has no effect without numerics.sps" in warnings[1]
    assert "numerics.verlet_euler_every = 10 has no effect" in warnings[2]


@pytest.mark.mpi
def test_warnings_once_on_two_ranks(tmp_path):
    r = psph("hydrostatic-2d", "--steps", 2, "--quiet", "--out", tmp_path / "out", "--set", "fluid.nu=1e3", ranks=2)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("psph: warning: fluid.nu") == 1, r.stderr


def test_summary_is_strict_json(tmp_path):
    """Three steps of the dam break are too few for its surge-front metrics: they are null, not NaN."""
    out = tmp_path / "out"
    r = psph("dam-break-2d", "--steps", 3, "--quiet", "--out", out, "--set", "run.vtu=false")
    assert r.returncode == 0, r.stderr

    def refuse(constant):
        raise AssertionError(f"{constant} in summary.json")
    summary = json.loads((out / "summary.json").read_text(), parse_constant=refuse)
    assert summary["metrics"]["surge_front_max_rel_error"] is None


def test_a_write_that_fails_is_one_line(tmp_path):
    """Output that cannot be written (here a file where the snapshots folder goes) stops the run with one line
    naming the path, not a traceback."""
    out = tmp_path / "out"
    r = psph("hydrostatic-2d", "--steps", 2, "--quiet", "--out", out)
    assert r.returncode == 0, r.stderr
    checkpoint = tmp_path / "checkpoint.h5"
    (out / "checkpoint.h5").rename(checkpoint)
    shutil.rmtree(out / "snapshots")
    (out / "snapshots").write_text("in the way")
    r = psph("hydrostatic-2d", "--steps", 4, "--quiet", "--out", out, "--restart", checkpoint)
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("psph: error: ") and "snapshots" in lines[0], r.stderr


@pytest.mark.parametrize("case, overrides, fragment", [
    ("membrane-square", ["membrane.density=2000.0"], "membrane.density has no effect in a static analysis"),
    ("turek-hron-csm1", ["solid.width=2.0"], "solid.width has no effect with continuum elements"),
    ("cantilever-elastica", ["solid.elements_across=8"], "solid.elements_across has no effect with beam elements"),
    ("quasi-flexible-static", ["wing.rod_diameter=0.002"], "wing.rod_diameter has no effect on the quasi-flexible"),
], ids=["static-density", "continuum-width", "beam-across", "panels-rods"])
def test_structure_keys_with_no_effect_are_warned_of(tmp_path, case, overrides, fragment):
    r = psph(case, "--quiet", "--out", tmp_path / "out", *[a for o in overrides for a in ("--set", o)])
    assert r.returncode == 0, r.stderr
    assert f"psph: warning: {fragment}" in r.stderr, r.stderr


def test_reference_without_a_solution_is_a_warning(tmp_path):
    """The elastica has no solution under a load this large: the run completes, without metrics, and says why."""
    out = tmp_path / "out"
    r = psph("cantilever-elastica", "--quiet", "--out", out, "--set", "solid.tip_load=[0.0, -1e30]")
    assert r.returncode == 0, r.stderr
    assert "psph: warning: the reference could not be computed" in r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["metrics"] == {}
