"""The bad-input suite: every kind of bad input a user can give psph gets exit status 2, one
`psph: error:` line that names the problem and the fix, no traceback, and leaves the earlier output in
--out exactly as it was, even with --overwrite (the check comes before anything is written)."""

import json
import os
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.launch import psph_command

TIMEOUT = 120  # s: numba start-up included


def psph(*args, cwd=None, ranks=1) -> subprocess.CompletedProcess:
    return subprocess.run(psph_command(*args, ranks=ranks), capture_output=True, text=True, timeout=TIMEOUT, cwd=cwd,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))


def assert_bad_input(result, *fragments) -> str:
    """Exit status 2 with one `psph: error:` line on stderr that contains every fragment."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr + result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr  # on 2 ranks too: rank 0 alone speaks
    assert lines[0].startswith("psph: error: ")
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def earlier_output(out: Path) -> dict[str, bytes]:
    """An output directory holding an earlier run's files; returns their contents."""
    (out / "snapshots").mkdir(parents=True)
    files = {"summary.json": json.dumps({"case": "earlier", "status": "completed"}).encode(),
             "keep-me.txt": b"sentinel \x00\x01\x02",
             "snapshots/snap_00000.h5": b"not really hdf5"}
    for name, data in files.items():
        (out / name).write_bytes(data)
    return files


def contents(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def case_with(tmp_path, name, old, new) -> Path:
    """A built-in case file with one line edited."""
    text = builtin_cases()[name].read_text()
    assert old in text
    path = tmp_path / f"edited-{name}.toml"
    path.write_text(text.replace(old, new, 1))
    return path


WALL_BLOCK_IN_THE_COLUMN = """
[[walls]]
type = "block"
min = [0.2, 0.2]
max = [0.4, 0.4]
normal = [1.0, 0.0]
"""


TANK_AGAIN = """
[[walls]]
type = "box"
min = [0.0, 0.0]
max = [1.0, 1.5]
open_sides = ["+y"]
"""

# a disk in hydrostatic-2d's water (fluid [0, 1]^2, dp = 0.05)
DISK_OF_NO_BODY = """
[[walls]]
type = "disk"
centre = [0.5, 0.5]
radius = 0.1
body = "cylinder"
"""

THIN_WALL_BLOCK = """
[[walls]]
type = "block"
min = [2.0, 0.0]
max = [2.01, 0.5]
normal = [-1.0, 0.0]
"""


def probes(name="gauges", quantities='["pressure"]', points="[[0.5, 0.5]]") -> str:
    return f"""
[[probes]]
name = "{name}"
quantities = {quantities}
points = {points}
"""


def _wing_mesh_args(tmp_path, triangles, duplicate=False) -> list:
    """wing-flap-dry on a mesh file of four nodes (a root rod along y = 0) and the given triangles."""
    import meshio

    X = np.array([[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [-0.09, 0.05, 0.0], [-0.09, 0.0, 0.0]])
    if duplicate:
        X = np.vstack([X, X[:1]])
    path = tmp_path / "wing.vtu"
    meshio.write(path, meshio.Mesh(X, [("triangle", np.array(triangles)), ("line", np.array([[0, 3]]))]))
    return ["wing-flap-dry", "--set", "wing.preset=", "--set", f"wing.mesh={path}"]


def case_plus(tmp_path, name, extra: str) -> Path:
    """A built-in case file with tables added at its end."""
    path = tmp_path / f"extended-{name}.toml"
    path.write_text(builtin_cases()[name].read_text() + extra)
    return path


def _file(tmp_path, name, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _hdf5_without_particles(tmp_path) -> Path:
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["x"] = np.arange(3)
    return path


def _truncated(tmp_path, checkpoint) -> Path:
    data = checkpoint.read_bytes()
    return _file(tmp_path, "truncated.h5", data[: len(data) // 2])


# id: (arguments from (tmp_path, checkpoint), fragments the one error line must hold)
CASES = {
    # the case file itself
    "malformed-toml": (lambda t, c: [_file(t, "broken.toml", b"[numerics\ndp = 0.05\n")],
                       ["broken.toml", "not valid TOML", "line 1"]),
    "misspelt-key": (lambda t, c: [case_with(t, "hydrostatic-2d", "sound_speed = ", "sound_sped = ")],
                     ["numerics.sound_sped", "unknown key", "did you mean 'sound_speed'?"]),
    "misspelt-section": (lambda t, c: ["hydrostatic-2d", "--set", "nmerics.cfl=0.1"],
                         ["nmerics", "did you mean 'numerics'?"]),
    "missing-key": (lambda t, c: [case_with(t, "hydrostatic-2d", "rho0 = 1000.0", "")],
                    ["fluid.rho0", "missing", "add 'rho0 = ...' to [fluid]"]),
    "unknown-case": (lambda t, c: ["dam-brake-2d"], ["dam-brake-2d", "neither a built-in case",
                                                     "did you mean 'dam-break-2d'?"]),
    "not-a-file": (lambda t, c: ["no-such-case-at-all"], ["no-such-case-at-all", "psph --list"]),
    "unreadable-file": (lambda t, c: [_file(t, "binary.toml", b"\xff\xfe\x00 not text")], ["binary.toml"]),
    # wrong types and units
    "number-as-text": (lambda t, c: ["hydrostatic-2d", "--set", "numerics.cfl=abc"],
                       ["numerics.cfl", "expected a number", "'abc'"]),
    "number-with-units": (lambda t, c: ["hydrostatic-2d", "--set", 'numerics.dp="5 cm"'],
                          ["numerics.dp", "expected a number", "without quotes or units"]),
    "bad-choice": (lambda t, c: ["hydrostatic-2d", "--set", "numerics.kernel=gauss"], ["numerics.kernel", "'gauss'"]),
    "override-without-value": (lambda t, c: ["hydrostatic-2d", "--set", "numerics.cfl"], ["section.key=value"]),
    "negative-density": (lambda t, c: ["hydrostatic-2d", "--set", "fluid.rho0=-1"], ["fluid.rho0", "must be positive"]),
    "negative-dp": (lambda t, c: ["hydrostatic-2d", "--dp", "-0.05"], ["numerics.dp", "must be positive"]),
    "zero-t-end": (lambda t, c: ["hydrostatic-2d", "--t-end", "0"], ["run.t_end", "must be positive"]),
    # physics that cannot be stable
    "sound-speed-too-low": (lambda t, c: ["hydrostatic-2d", "--set", "numerics.sound_speed=5"],
                            ["numerics.sound_speed", "at least"]),
    # impossible geometry
    "block-outside-domain": (lambda t, c: ["hydrostatic-2d", "--set", "fluid.blocks=[{min=[0.0,0.0],max=[3.0,1.0]}]"],
                             ["fluid.blocks[0]", "outside the domain", "enlarge [domain]"]),
    "empty-block": (lambda t, c: ["hydrostatic-2d", "--set", "fluid.blocks=[{min=[0.5,0.5],max=[0.5,1.0]}]"],
                    ["fluid.blocks[0].max", "empty region"]),
    "overlapping-blocks": (lambda t, c: ["hydrostatic-2d", "--set",
                                         "fluid.blocks=[{min=[0.0,0.0],max=[0.6,0.6]},{min=[0.5,0.5],max=[0.9,0.9]}]"],
                           ["fluid.blocks[1]", "overlaps fluid.blocks[0]", "disjoint"]),
    "spacing-above-block": (lambda t, c: ["hydrostatic-2d", "--dp", "5.0"],
                            ["fluid.blocks[0]", "thinner than one particle spacing"]),
    # the wing's geometry
    "missing-mesh-file": (lambda t, c: ["wing-flap-dry", "--set", "wing.preset=", "--set", "wing.mesh=missing.msh"],
                          ["wing.mesh", "missing.msh does not exist", "give the path of a mesh file"]),
    "unreadable-mesh-file": (lambda t, c: ["wing-flap-dry", "--set", "wing.preset=", "--set",
                                           f"wing.mesh={_file(t, 'bad.msh', b'garbage')}"],
                             ["wing.mesh", "cannot be read by meshio", "bad.msh"]),
    "unknown-wing-preset": (lambda t, c: ["wing-flap-dry", "--set", "wing.preset=wing-145"],
                            ["wing.preset", "'wing-145' is not a preset", "did you mean 'wing-140'?"]),
    # lists of the wrong kind, and directions that are not
    "text-in-a-vector": (lambda t, c: ["hydrostatic-2d", "--set", 'fluid.gravity=[0.0, "down"]'],
                         ["fluid.gravity", "expected a list of finite numbers", "'down'"]),
    "number-for-a-side": (lambda t, c: ["dam-break-2d", "--set", "fluid.blocks=[{min=[0.0,0.0],max=[1.0,[2.0]]}]"],
                          ["fluid.blocks[0].max", "expected a list of finite numbers"]),
    "zero-stroke-axis": (lambda t, c: ["wing-flap-dry", "--set", "flapping.stroke_axis=[0, 0, 0]"],
                         ["flapping.stroke_axis", "cannot be all zeros", "non-zero vector"]),
    "bad-choice-names-the-choices": (lambda t, c: ["hydrostatic-2d", "--set", "case.dim=4"],
                                     ["case.dim", "4 is not one of 2, 3"]),
    # settings the code cannot honour
    "cell-split-above-the-grid": (lambda t, c: ["hydrostatic-3d", "--set", "numerics.cell_split=7"],
                                  ["numerics.cell_split", "7", "use 1 to 5"]),
    "taylor-green-without-viscosity": (lambda t, c: ["taylor-green-2d", "--set", "fluid.nu=0.0", "--set",
                                                     "numerics.viscosity=artificial"],
                                       ["fluid.nu", "Taylor-Green", "positive kinematic viscosity"]),
    "spacing-beyond-memory": (lambda t, c: ["dam-break-2d", "--dp", "1e-6"],
                              ["numerics.dp", "particles", "GiB on this node", "memory", "larger dp"]),
    "spacing-beyond-memory-3d": (lambda t, c: ["dam-break-3d", "--dp", "1e-4"],
                                 ["numerics.dp", "particles", "GiB", "larger dp"]),
    "wing-mesh-beyond-memory": (lambda t, c: ["wing-flap-dry", "--set", "wing.element_size=1e-6"],
                                ["wing.element_size", "degrees of freedom", "GiB", "coarser mesh"]),
    "strip-beyond-memory": (lambda t, c: ["turek-hron-csm3", "--set", "solid.elements_along=100000000"],
                            ["solid.elements_along", "degrees of freedom"]),
    # nonsense that used to run
    "case-name-is-a-path": (lambda t, c: ["hydrostatic-2d", "--set", "case.name=../../etc/x"],
                            ["case.name", "not a plain name", "runs/NAME"]),
    "case-name-absolute": (lambda t, c: ["hydrostatic-2d", "--set", "case.name=/tmp/x"], ["case.name"]),
    "fluid-inside-a-tank-wall": (lambda t, c: ["hydrostatic-2d", "--set",
                                               "fluid.blocks=[{min=[-0.075,0.0],max=[1.0,0.5]}]"],
                                 ["fluid.blocks[0]", "overlaps the particles of walls[0]", "tank shell"]),
    "wall-of-an-unknown-body": (lambda t, c: [case_plus(t, "hydrostatic-2d", DISK_OF_NO_BODY)],
                                ["walls[1].body", "'cylinder' is not a body of [[bodies]]", "add a [[bodies]] table"]),
    "disk-off-the-fluid-lattice": (lambda t, c: [case_plus(t, "hydrostatic-2d", DISK_OF_NO_BODY.replace(
        "centre = [0.5, 0.5]", "centre = [0.52, 0.5]").replace('body = "cylinder"', ""))],
                                   ["walls[1]", "0.4 spacings off that of fluid.blocks[0] along x",
                                    "whole number of spacings"]),
    "fluid-inside-a-wall-block": (lambda t, c: [case_plus(t, "dam-break-2d", WALL_BLOCK_IN_THE_COLUMN)],
                                  ["fluid.blocks[0]", "overlaps the particles of walls[1]", "wall block"]),
    "closed-wall-across-a-periodic-axis": (lambda t, c: [case_with(t, "poiseuille-2d", 'open_sides = ["-x", "+x"]',
                                                                   'open_sides = []')],
                                           ["walls[0]", "periodic x axis", "open_sides"]),
    "probe-quantity-misspelt": (lambda t, c: [case_plus(t, "hydrostatic-2d", probes(quantities='["presure"]'))],
                                ["probes[0].quantities", "'presure'", "did you mean 'pressure'?"]),
    "probe-outside-the-domain": (lambda t, c: [case_plus(t, "hydrostatic-2d", probes(points="[[0.5, 2.0]]"))],
                                 ["probes[0]", "(0.5, 2) lies outside the domain along y", "move it inside"]),
    "probe-name-is-a-path": (lambda t, c: [case_plus(t, "hydrostatic-2d", probes(name="../x"))],
                             ["probes[0].name", "not a plain name", "OUT/probes/NAME.csv"]),
    "free-surface-below-the-fluid": (lambda t, c: ["hydrostatic-2d", "--set", "fluid.free_surface_height=0.1"],
                                     ["fluid.free_surface_height", "below the top of the fluid"]),
    # found by a sweep of 601 tries
    "fluid-case-with-a-structure-reference": (lambda t, c: ["dam-break-2d", "--set", "case.validation=turek_hron_csm1"],
                                              ["case.validation", "structure-only case"]),
    "reference-the-case-does-not-fit": (lambda t, c: ["dam-break-2d", "--set", "case.validation=taylor_green"],
                                        ["case.validation", "Taylor-Green reference"]),
    "structure-with-another-reference": (lambda t, c: ["cantilever-elastica", "--set",
                                                       "case.validation=turek_hron_csm1"],
                                         ["case.validation", "turek_hron_beam"]),
    "slab-axis-beyond-dim": (lambda t, c: ["dam-break-2d", "--set", "domain.slab_axis=2"],
                             ["domain.slab_axis", "not an axis of a 2D case"]),
    "support-below-a-spacing": (lambda t, c: ["dam-break-2d", "--set", "numerics.coefh=0.3"],
                                ["numerics.coefh", "almost no neighbours"]),
    "number-beyond-meaning": (lambda t, c: ["dam-break-2d", "--set", "numerics.sound_speed=1e300"],
                              ["numerics.sound_speed", "beyond any meaningful value"]),
    "integer-beyond-a-float": (lambda t, c: ["dam-break-2d", "--set", "numerics.dp=" + "9" * 400],
                               ["numerics.dp", "too large for a float"]),
    "spacing-beyond-a-float-count": (lambda t, c: ["dam-break-2d", "--dp", "1e-300"],
                                     ["numerics.dp", "particles", "more than its"]),
    "density-beyond-meaning": (lambda t, c: ["dam-break-2d", "--set", "fluid.rho0=1e-308"],
                               ["fluid.rho0", "at least 1e-06"]),
    "fraction-above-one": (lambda t, c: ["dam-break-2d", "--set", "numerics.dt_floor=2"],
                           ["numerics.dt_floor", "at most 0.5"]),
    "spacing-not-dividing-the-period": (lambda t, c: ["taylor-green-2d", "--dp", "0.03"],
                                        ["numerics.dp", "does not divide the periodic length along x", "0.0303"]),
    "box-wall-with-every-side-open": (lambda t, c: [case_with(t, "dam-break-2d", 'open_sides = ["+y"]',
                                                              'open_sides = ["-x", "+x", "-y", "+y"]')],
                                      ["walls[0]", "makes no particles"]),
    "wall-given-twice": (lambda t, c: [case_plus(t, "hydrostatic-2d", TANK_AGAIN)],
                         ["walls[1]", "overlaps the particles of walls[0]"]),
    "wall-block-thinner-than-a-spacing": (lambda t, c: [case_plus(t, "dam-break-2d", THIN_WALL_BLOCK)],
                                          ["walls[1]", "thinner than one particle spacing"]),
    "free-surface-without-gravity": (lambda t, c: ["hydrostatic-2d", "--set", "fluid.gravity=[0.0, 0.0]",
                                                   "--set", "fluid.free_surface_height=1.0"],
                                     ["fluid.hydrostatic_start", "needs gravity"]),
    "toml-nested-too-deep": (lambda t, c: [_file(t, "deep.toml", b"[numerics]\nalpha = " + b"[" * 5000
                                                  + b"]" * 5000 + b"\n")], ["deep.toml", "nests"]),
    "wing-mesh-naming-a-missing-node": (lambda t, c: _wing_mesh_args(t, [[0, 1, 99]]), ["wing.mesh", "node 99"]),
    "wing-mesh-flat-triangle": (lambda t, c: _wing_mesh_args(t, [[0, 1, 1]]), ["wing.mesh", "of no area"]),
    "wing-mesh-node-twice": (lambda t, c: _wing_mesh_args(t, [[0, 1, 2], [0, 2, 3]], duplicate=True),
                             ["wing.mesh", "given twice"]),
    "wing-mesh-unused-node": (lambda t, c: _wing_mesh_args(t, [[0, 1, 3]]), ["wing.mesh", "belongs to no triangle"]),
    # the command line
    "negative-threads": (lambda t, c: ["hydrostatic-2d", "--threads", "-3"], ["--threads", "at least 1", "-3"]),
    "zero-threads": (lambda t, c: ["hydrostatic-2d", "--threads", "0"], ["--threads", "at least 1"]),
    "unknown-option": (lambda t, c: ["hydrostatic-2d", "--bogus"], ["unrecognized arguments: --bogus",
                                                                    "psph --help"]),
    "option-without-value": (lambda t, c: ["hydrostatic-2d", "--dp"], ["--dp", "psph --help"]),
    "option-of-wrong-type": (lambda t, c: ["hydrostatic-2d", "--steps", "many"], ["--steps", "'many'"]),
    # checkpoints
    "missing-checkpoint": (lambda t, c: ["hydrostatic-2d", "--restart", t / "missing.h5"],
                           ["missing.h5", "does not exist"]),
    "garbage-checkpoint": (lambda t, c: ["hydrostatic-2d", "--restart",
                                         _file(t, "garbage.h5", b"\x89HDF garbage, not a checkpoint" * 37)],
                           ["garbage.h5", "cannot read checkpoint", "corrupt"]),
    "empty-checkpoint": (lambda t, c: ["hydrostatic-2d", "--restart", _file(t, "empty.h5", b"")],
                         ["empty.h5", "cannot read checkpoint"]),
    "truncated-checkpoint": (lambda t, c: ["hydrostatic-2d", "--restart", _truncated(t, c)],
                             ["truncated.h5", "cannot read checkpoint"]),
    "not-a-checkpoint": (lambda t, c: ["hydrostatic-2d", "--restart", _hdf5_without_particles(t)],
                         ["other.h5", "not a psph checkpoint"]),
    "checkpoint-of-another-case": (lambda t, c: ["dam-break-2d", "--restart", c],
                                   ["checkpoint", "holds 752 particles", "the case builds"]),
}


def _run_bad(tmp_path, checkpoint, name, *extra):
    make_args, fragments = CASES[name]
    out = tmp_path / "out"
    before = earlier_output(out)
    args = make_args(tmp_path, checkpoint) + ["--out", out, "--steps", 3, "--quiet", *extra]
    assert_bad_input(psph(*args, cwd=tmp_path), *map(str, fragments))
    assert contents(out) == before


@pytest.mark.parametrize("name", CASES)
def test_bad_input_is_named_and_earlier_output_kept(tmp_path, checkpoint, name):
    """With --overwrite, the bad input is still found before the earlier output is cleared."""
    _run_bad(tmp_path, checkpoint, name, "--overwrite")


@pytest.mark.parametrize("name", ["misspelt-key", "block-outside-domain", "truncated-checkpoint"])
def test_bad_input_is_named_before_the_earlier_output(tmp_path, checkpoint, name):
    """Without --overwrite, the user hears of the bad input first, not of the earlier run in --out."""
    _run_bad(tmp_path, checkpoint, name)


def test_no_output_directory_is_made_for_bad_input(tmp_path):
    assert_bad_input(psph("hydrostatic-2d", "--set", "numerics.cfl=abc", "--out", tmp_path / "new"), "numerics.cfl")
    assert not (tmp_path / "new").exists()


def test_non_empty_out_without_overwrite(tmp_path):
    out = tmp_path / "out"
    before = earlier_output(out)
    assert_bad_input(psph("hydrostatic-2d", "--steps", 2, "--out", out, "--quiet"), str(out), "--overwrite")
    assert contents(out) == before


@pytest.mark.parametrize("args, fragments", [
    (["--steps", "0"], ["--steps", "at least 1"]),
    (["--set", "numerics.dt_fixed=1e-300"], ["numerics.dt_fixed", "steps to reach t_end"]),
    (["--steps", "9" * 23], ["run.steps", "beyond any count"]),
], ids=["zero-steps", "fixed-step-too-small", "count-beyond-reach"])
def test_bad_run_length(tmp_path, args, fragments):
    """Inputs that the table's --steps 3 would hide."""
    assert_bad_input(psph("dam-break-2d", "--quiet", "--out", tmp_path / "out", *args), *fragments)


def test_environment_that_would_break_numba(tmp_path):
    r = subprocess.run(psph_command("dam-break-2d", "--steps", 2, "--out", tmp_path / "out"), capture_output=True,
                       text=True, timeout=TIMEOUT, env=dict(os.environ, NUMBA_NUM_THREADS="abc"))
    assert_bad_input(r, "NUMBA_NUM_THREADS='abc'", "--threads")


def test_a_stray_rank_variable_does_not_silence_the_error(tmp_path):
    r = subprocess.run(psph_command("dam-break-2d", "--set", "numerics.dpp=1", "--out", tmp_path / "out"),
                       capture_output=True, text=True, timeout=TIMEOUT, env=dict(os.environ, PMI_RANK="1"))
    assert_bad_input(r, "numerics.dpp")


def test_overwrite_removes_only_psphs_files(tmp_path):
    """--overwrite into a folder of the user's own files keeps them (even in a snapshots/ folder)."""
    out = tmp_path / "out"
    (out / "snapshots").mkdir(parents=True)
    (out / "snapshots" / "my-photo.png").write_bytes(b"png")
    (out / "notes.txt").write_text("mine")
    (out / "snapshots" / "snap_00007.h5").write_bytes(b"an earlier run's")
    r = psph("hydrostatic-2d", "--steps", 2, "--quiet", "--out", out, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert (out / "snapshots" / "my-photo.png").read_bytes() == b"png" and (out / "notes.txt").read_text() == "mine"
    assert not (out / "snapshots" / "snap_00007.h5").exists()


def test_restart_into_another_cases_run_is_refused(tmp_path, checkpoint):
    out = tmp_path / "out"
    r = psph("dam-break-2d", "--steps", 2, "--quiet", "--out", out)
    assert r.returncode == 0, r.stderr
    before = contents(out)
    assert_bad_input(psph("hydrostatic-2d", "--restart", checkpoint, "--steps", 4, "--quiet", "--out", out),
                     "holds a run of 'dam-break-2d', not of 'hydrostatic-2d'")
    assert contents(out) == before


def test_restart_past_its_target_runs_nothing_and_says_so(tmp_path, checkpoint):
    """--steps counts from the start of the run: a checkpoint at step 2 asked for 2 steps has none to run."""
    out = tmp_path / "out"
    r = psph("hydrostatic-2d", "--restart", checkpoint, "--steps", 2, "--quiet", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "psph: warning: the checkpoint is at step 2, at or past the 2 steps asked for" in r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 0 and summary["total_steps"] == 2


def test_restart_with_another_density_is_refused(tmp_path, checkpoint):
    assert_bad_input(psph("hydrostatic-2d", "--restart", checkpoint, "--steps", 4, "--quiet", "--out",
                          tmp_path / "out", "--set", "fluid.rho0=998.0"), "mass differ from those the case builds")


def test_no_case_named():
    r = psph()
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "psph: error: name a case" in r.stderr


@pytest.mark.mpi
@pytest.mark.parametrize("overwrite, fragments", [
    (True, ["2 ranks give slabs thinner than the halo", "room for 1", "run on fewer ranks"]),
    (False, ["holds an earlier run", "--overwrite"]),
], ids=["overwrite", "plain"])
def test_two_ranks(tmp_path, overwrite, fragments):
    """Poiseuille at dp = 1e-4 is two kernel supports wide: two slabs cannot hold it. And without
    --overwrite the earlier run in --out stops both ranks. Rank 0 says so once, every rank exits
    (no hang: the timeout would fail the test), the earlier output stays."""
    out = tmp_path / "out"
    before = earlier_output(out)
    r = psph("poiseuille-2d", "--dp", "1e-4", "--out", out, "--quiet", *(["--overwrite"] if overwrite else []),
             ranks=2)
    assert_bad_input(r, *fragments)
    assert contents(out) == before
