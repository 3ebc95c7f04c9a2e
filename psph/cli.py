"""`psph CASE`: run a built-in case or a TOML case file, on one rank or under mpirun."""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT, EXIT_DIVERGED = 0, 2, 3


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="psph",
        description="Weakly compressible SPH for flexible flapping wings. "
                    "Run a built-in case by name or a TOML case file; `mpirun -n N psph CASE` runs on N ranks.",
        epilog="psph bench [--quick] runs the benchmarks (python -m benchmarks, installed with psph). Output (in --out): summary.json, timeseries.csv, log.txt, snapshots/*.h5 and *.vtu, "
               "particles.pvd (ParaView), checkpoint.h5 (for --restart).")
    p.add_argument("case", nargs="?", help="built-in case name (see --list) or path to a .toml case file")
    p.add_argument("--list", action="store_true", help="list the built-in cases and exit")
    p.add_argument("--keys", action="store_true", help="list every case key with its default and exit")
    p.add_argument("--dp", type=float, help="particle spacing, m (overrides numerics.dp)")
    p.add_argument("--t-end", type=float, help="simulated end time, s (overrides run.t_end)")
    p.add_argument("--steps", type=int, help="run this many steps in total instead of up to t_end")
    p.add_argument("--out", help="output directory (default runs/CASE)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any case key, e.g. --set numerics.cfl=0.1 (repeatable)")
    p.add_argument("--restart", metavar="CHECKPOINT", help="continue from a checkpoint.h5 of an earlier run")
    p.add_argument("--overwrite", action="store_true", help="replace the output of an earlier run in --out")
    p.add_argument("--threads", type=int, help="numba threads per rank (default: cores / ranks on the node)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def _error(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"psph: error: {msg}", file=sys.stderr)
    return code


def _list_cases() -> int:
    from psph.cases import builtin_cases
    from psph.config import load_toml

    for name, path in sorted(builtin_cases().items()):
        doc = load_toml(path.read_text(), name)
        print(f"{name:24s} {doc.get('case', {}).get('description', '')}")
    return EXIT_OK


def load(args):
    """The validated case and its TOML text (with command-line overrides applied)."""
    from psph.cases import find_case
    from psph.config import apply_overrides, dump_toml, load_toml, parse_case
    from psph.errors import CaseError
    from psph.solid.config import is_structure_case

    source, text = find_case(args.case)
    doc = load_toml(text, source)
    overrides = list(args.set)
    if args.dp is not None and is_structure_case(doc):
        raise CaseError("--dp", "a structure-only case has no particle spacing",
                        "refine its mesh with --set solid.elements_along=N (membrane.elements, wing.element_size)")
    if args.dp is not None:
        overrides.append(f"numerics.dp={args.dp!r}")
    if args.t_end is not None:
        overrides.append(f"run.t_end={args.t_end!r}")
    if args.steps is not None:
        overrides.append(f"run.steps={args.steps}")
    doc = apply_overrides(doc, overrides)
    case = parse_case(doc)
    return case, dump_toml(doc)


def _set_threads(requested, comm) -> None:
    import numba

    cores = os.cpu_count() or 1
    local = comm.Split_type(_mpi().COMM_TYPE_SHARED).Get_size() if comm is not None else 1
    default = max(1, cores // local)
    n = requested or default
    if n * local > cores and comm.Get_rank() == 0:
        print(f"psph: warning: {local} ranks x {n} threads exceed the {cores} cores (oversubscribed)", file=sys.stderr)
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def _launcher_size() -> int:
    """How many processes an MPI launcher says it started (MPICH/Hydra: PMI_SIZE; Open MPI: OMPI_COMM_WORLD_SIZE)."""
    for var in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE"):
        try:
            return int(os.environ[var])
        except (KeyError, ValueError):
            continue
    return 1


def _mpi():
    from mpi4py import MPI

    return MPI


def _earlier_run_problem(out: Path, overwrite: bool, restart: bool) -> str | None:
    if not restart and not overwrite and out.exists() and any(out.iterdir()):
        return f"output directory {out} holds an earlier run; use another --out, or --overwrite to replace it"
    return None


def _clear_earlier_run(out: Path, restart: bool):
    if restart or not out.exists():
        return
    shutil.rmtree(out / "snapshots", ignore_errors=True)
    for f in ("summary.json", "timeseries.csv", "log.txt", "checkpoint.h5", "particles.pvd", "case.toml",
              "solid.pvd", "tip_displacement.png"):
        (out / f).unlink(missing_ok=True)


def _out_allowed(out: Path, args, comm) -> bool:
    """Rank 0 looks at --out and every rank learns its verdict, so that none goes on alone into the run's
    collective steps."""
    problem = _earlier_run_problem(out, args.overwrite, args.restart is not None) if comm.Get_rank() == 0 else None
    problem = comm.bcast(problem, root=0)
    if problem is not None and comm.Get_rank() == 0:
        _error(problem)
    return problem is None


def _bench(argv) -> int:
    """`psph bench ...` is `python -m benchmarks ...`: the benchmarks package installed with psph, or, for
    psph run from a source checkout (an editable install), that checkout's."""
    import importlib
    import importlib.util

    checkout = Path(__file__).resolve().parents[1]
    if (checkout / "pyproject.toml").is_file() and (checkout / "benchmarks" / "__main__.py").is_file():
        sys.path.insert(0, str(checkout))
    fix = ("reinstall psph from its source folder or a wheel built from it (pip install PATH), which installs "
           "the benchmarks with it, or run python -m benchmarks in a psph checkout")
    try:
        spec = importlib.util.find_spec("benchmarks")
    except (ImportError, ValueError):
        spec = None
    if spec is None:
        return _error(f"psph bench: no benchmarks package is installed with this psph: {fix}")
    package = importlib.import_module("benchmarks")
    if not getattr(package, "PSPH_BENCHMARKS", False):
        where = getattr(package, "__file__", None) or list(getattr(package, "__path__", []))
        return _error(f"psph bench: the benchmarks package found ({where}) is not psph's: {fix}")
    from benchmarks.__main__ import main as bench_main

    bench_main(argv)
    return EXIT_OK


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:
        return _bench(argv[1:])
    args = _parser().parse_args(argv)
    if args.list:
        return _list_cases()
    if args.keys:
        from psph.config import describe_defaults

        print(describe_defaults())
        return EXIT_OK
    if not args.case:
        _parser().print_usage(sys.stderr)
        return _error("name a case (psph --list shows the built-in ones) or a .toml case file")
    from psph.errors import CaseError, CheckpointError

    try:
        case, toml_text = load(args)
    except CaseError as exc:
        return _error(str(exc))
    comm = _mpi().COMM_WORLD
    rank = comm.Get_rank()
    launched = _launcher_size()
    if launched > 1 and comm.Get_size() == 1:
        return _error(f"the launcher started {launched} processes but MPI sees each as a lone rank: mpi4py is built "
                      f"against another MPI than the mpirun used (run the mpirun of the same MPI as mpi4py, e.g. "
                      f"the one in {Path(sys.executable).parent}, or rebuild mpi4py for the site's MPI)")
    _set_threads(args.threads, comm)
    out = Path(args.out or Path("runs") / case.case.name)
    log = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    from psph.solid.config import SolidCase

    if not _out_allowed(out, args, comm):
        return EXIT_BAD_INPUT
    if isinstance(case, SolidCase):
        if rank == 0:
            _clear_earlier_run(out, args.restart is not None)
        return _run_structure(case, toml_text, out, args, comm, log)
    from psph.decomposition.slabs import DecompositionError
    from psph.simulation import Simulation

    try:  # built first: slabs that cannot be cut or a bad checkpoint stop here, before --out is touched
        sim = Simulation(case, toml_text, out, comm=comm, restart=args.restart, log=log)
    except (CaseError, CheckpointError, DecompositionError) as exc:
        return _error(str(exc)) if rank == 0 else EXIT_BAD_INPUT
    if rank == 0:
        _clear_earlier_run(out, args.restart is not None)
    try:
        summary = sim.run(restarted=args.restart is not None)
    except (CaseError, CheckpointError, DecompositionError) as exc:
        return _error(str(exc)) if rank == 0 else EXIT_BAD_INPUT
    if summary["status"] != "completed":
        return EXIT_DIVERGED
    return EXIT_OK


def _run_structure(case, toml_text, out, args, comm, log) -> int:
    """A structure-only case is small: rank 0 runs it, any other ranks wait for it."""
    if args.restart is not None:
        return _error("structure-only cases run in seconds and do not restart; run the case again") \
            if comm.Get_rank() == 0 else EXIT_BAD_INPUT
    status = "completed"
    if comm.Get_rank() == 0:
        from psph.solid.run import SolidRun

        if comm.Get_size() > 1:
            log(f"psph: a structure-only case runs on rank 0; the other {comm.Get_size() - 1} rank(s) wait")
        status = SolidRun(case, toml_text, out, log=log, n_ranks=comm.Get_size()).run()["status"]
    status = comm.bcast(status, root=0)
    return EXIT_OK if status == "completed" else EXIT_DIVERGED


if __name__ == "__main__":
    raise SystemExit(main())
