"""The kernels built for a scene are cached on disk and loaded, not compiled, by the next run.

numba keys the cache of a closure on the pickled values it captures; a captured dispatcher pickles with an id
that is new in every process, so a kernel capturing one was compiled anew on every run (about 20 s)."""

import os
import shutil
import subprocess
import sys

import numba
import pytest

from psph.kernel_cache import PACKAGE, source_hash
from psph.physics import fluid, walls
from psph.physics.fluid import Switches

SCENES = {
    "float64": dict(dim=2, kernel=0, viscosity=1, sps=False, diffusion=2, shifting=False, dbc_walls=True),
    "float32-3d": dict(dim=3, kernel=0, viscosity=2, sps=True, diffusion=1, shifting=True, dbc_walls=False,
                       float32=True),
}


def _captured(f) -> list:
    return [c.cell_contents for c in (f.__closure__ or ())]


@pytest.mark.parametrize("scene", SCENES)
def test_no_kernel_captures_a_dispatcher(scene):
    rates = fluid.rates_kernel(Switches(**SCENES[scene])).kernel
    kernels = [rates, walls.mdbc_kernel(3, 0, True, True), walls.mdbc_kernel(2, 1, False)]
    for k in kernels:
        assert isinstance(k, numba.core.registry.CPUDispatcher)
        bad = [type(v).__name__ for v in _captured(k.py_func) if isinstance(v, numba.core.dispatcher.Dispatcher)]
        assert not bad, (k.py_func.__qualname__, bad)


PROBE = """
import sys
import numpy as np
from psph.cases import builtin_cases
from psph.config import load_toml, parse_case, apply_overrides
from psph.simulation import Simulation
doc = apply_overrides(load_toml(builtin_cases()["hydrostatic-2d"].read_text()), sys.argv[1:])
sim = Simulation(parse_case(doc), "", "unused", log=lambda s: None)
sim.integrator.step(sim.ps, 0.0, 0)
stats = sim.rhs.kernel.kernel.stats
print(stats.cache_hits.most_common(1)[0][1] if stats.cache_hits else 0, sum(stats.cache_misses.values()))
"""


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_second_run_loads_the_pair_kernel_from_the_cache(precision):
    runs = [subprocess.run([sys.executable, "-c", PROBE, f"numerics.precision={precision!r}"], capture_output=True,
                           text=True, timeout=300) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    hits, misses = map(int, runs[1].stdout.split())
    assert hits >= 1 and misses == 0, runs[1].stdout


def test_the_cache_directory_changes_with_any_source_file(tmp_path):
    """A kernel in buffers.py inlines interpolation.py: numba's own check (the defining file) misses an edit
    there, so the cache is kept per hash of the whole package."""
    copy = tmp_path / "psph"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = source_hash(copy)
    assert source_hash(copy) == before
    inlined = copy / "physics" / "interpolation.py"
    inlined.write_text(inlined.read_text() + "\n# an edit to an inlined helper\n")
    assert source_hash(copy) != before


def test_kernels_are_cached_under_the_source_version_unless_the_user_chose_a_directory(tmp_path):
    probe = "import psph, numba; print(numba.config.CACHE_DIR)"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    ours = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=60)
    assert ours.stdout.strip().endswith("numba-" + source_hash()), ours.stderr
    theirs = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60,
                            env=dict(env, NUMBA_CACHE_DIR=str(tmp_path)))
    assert theirs.stdout.strip() == str(tmp_path), theirs.stderr
