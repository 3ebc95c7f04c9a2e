"""The MPI world before there is a decomposition: which ranks share a node, and agreeing on rank 0's verdict.

The command line needs these before it builds a case (threads per rank, checks of the output folder), and
keeps to the rule that MPI is used only in this package."""

from __future__ import annotations


def ranks_on_node(comm) -> int:
    """How many ranks share this rank's node (1 without MPI)."""
    if comm is None:
        return 1
    from mpi4py import MPI

    return comm.Split_type(MPI.COMM_TYPE_SHARED).Get_size()


def agreed(comm, value_on_root):
    """Rank 0's value on every rank, so that no rank goes on alone into the run's collective steps."""
    return comm.bcast(value_on_root, root=0) if comm is not None and comm.Get_size() > 1 else value_on_root


def first_of(comm, value):
    """The first truthy value over the ranks, in rank order, on every rank (None if none is): what one rank
    alone found (its node's memory, a signal) stops them all."""
    values = comm.allgather(value) if comm is not None and comm.Get_size() > 1 else [value]
    return next((v for v in values if v), None)
