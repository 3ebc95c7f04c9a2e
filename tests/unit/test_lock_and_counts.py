"""The output lock where the file system cannot lock, and the particle count the memory check uses."""

import errno
import fcntl

import pytest

from psph.cases import builtin_cases
from psph.cases.build import build_particles, count_particles
from psph.config import Case, apply_overrides, load_toml, parse_case
from psph.io import lock


def test_lock_without_flock_warns_and_runs_unlocked(tmp_path, monkeypatch):
    def no_flock(fh, op):
        raise OSError(errno.ENOSYS, "Function not implemented")
    monkeypatch.setattr(fcntl, "flock", no_flock)
    held = lock.OutputLock(tmp_path / "out").acquire()
    assert "cannot lock" in held.unsupported and "Function not implemented" in held.unsupported
    assert lock.holder_of(tmp_path / "out") == ""   # nobody holds it, so a later run is not refused
    held.release()


def test_lock_is_exclusive_and_released(tmp_path):
    first = lock.OutputLock(tmp_path).acquire()
    with pytest.raises(lock.OutputBusy, match="in use by a running psph"):
        lock.OutputLock(tmp_path).acquire()
    assert "pid" in lock.holder_of(tmp_path)
    first.release()
    assert lock.holder_of(tmp_path) == ""
    lock.OutputLock(tmp_path).acquire().release()


VARIANTS = {
    "dam-break-2d": [[], ["numerics.dp=0.0173"], ["numerics.coefh=2.0"]],
    "dam-break-3d": [[], ["numerics.dp=0.04"]],
    "hydrostatic-3d": [[]],
    "poiseuille-2d": [[], ["numerics.boundary='dbc'", "numerics.no_slip=false"]],
    "taylor-green-2d": [["numerics.dp=0.04"]],
}


@pytest.mark.parametrize("name, overrides", [(n, o) for n, vs in VARIANTS.items() for o in vs],
                         ids=[f"{n}-{i}" for n, vs in VARIANTS.items() for i in range(len(vs))])
def test_counted_particles_are_the_built_ones(name, overrides):
    case = parse_case(apply_overrides(load_toml(builtin_cases()[name].read_text()), overrides))
    assert isinstance(case, Case)
    assert count_particles(case) == len(build_particles(case))
