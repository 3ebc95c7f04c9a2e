"""Command lines that start psph (or any Python script) in new processes, on one rank or under mpiexec.

The mpich wheel installs its mpiexec beside the environment's Python, so that one is preferred over
whatever mpiexec the PATH finds: it matches the MPI library mpi4py was built against.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path


def mpiexec() -> str | None:
    """The environment's mpiexec, else the first on the PATH, else None."""
    return shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")


def on_ranks(ranks: int, cmd: list[str]) -> list[str]:
    """`cmd` as it is for one rank, prefixed with `mpiexec -n ranks` for more."""
    if ranks <= 1:
        return list(cmd)
    exe = mpiexec()
    if exe is None:
        raise RuntimeError("no mpiexec found: install psph's dependencies (the mpich wheel provides one)")
    return [exe, "-n", str(ranks), *cmd]


def psph_command(*args, ranks: int = 1) -> list[str]:
    """The command line of `psph ARGS` with this Python, on `ranks` ranks."""
    return on_ranks(ranks, [sys.executable, "-m", "psph", *map(str, args)])
