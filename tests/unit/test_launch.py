"""The command lines psph's tests and benchmarks launch: one rank as is, more under this environment's mpiexec."""

import os
import sys

from psph.launch import mpiexec, on_ranks, psph_command


def test_one_rank_runs_the_command_as_is():
    assert on_ranks(1, ["python", "x.py"]) == ["python", "x.py"]
    assert psph_command("dam-break-2d", "--dp", 0.01) == [sys.executable, "-m", "psph", "dam-break-2d", "--dp", "0.01"]


def test_more_ranks_go_through_an_executable_mpiexec():
    cmd = psph_command("--list", ranks=2)
    assert cmd[1:3] == ["-n", "2"] and cmd[3:] == [sys.executable, "-m", "psph", "--list"]
    assert cmd[0] == mpiexec() and os.access(cmd[0], os.X_OK)
