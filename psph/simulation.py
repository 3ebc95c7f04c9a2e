"""The step loop: orchestration only. The physics is in assemble/integrate, the plumbing in
decomposition and io, the checks in guard and validation."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import resource
import sys
import time
from pathlib import Path

import numpy as np

from psph import __version__
from psph.analysis.vorticity import vorticity
from psph.assemble import FluidRHS, neighbour_grid, pair_cost_weights
from psph.cases.build import build_particles, wall_layers
from psph.config import Case
from psph.decomposition import Decomposition
from psph.diagnostics import pair_counts
from psph.errors import CaseError, CheckpointError, SimulationDiverged
from psph.forces import BodyForces
from psph.guard import StabilityGuard
from psph.integrate import Integrator
from psph.io import hdf5, paraview
from psph.io.body_columns import LoadLog, body_columns, body_row
from psph.io.layout import CHECKPOINT, LAST_GOOD, PICTURES, structure_snapshot
from psph.io.pictures import RunPictures
from psph.io.summary import hms, remaining_seconds, write_summary
from psph.io.timeseries import TimeSeries, keep_rows_through
from psph.kinds import Kind
from psph.particles import ParticleSet
from psph.physics.eos import pressure_and_sound_speed
from psph.probes import make_probes
from psph.validation.observers import make_observer
from psph.zones.checks import buffer_layers

BASE_COLUMNS = ("step", "time", "dt", "kinetic_energy", "mass", "max_speed", "rho_min", "rho_max")
ZONE_COLUMNS = ("n_particles", "n_fluid")   # with open boundaries, which change them
# fields a checkpoint must hold beyond the always-present ones, by feature
OPTIONAL_STATE = ("tau", "vel_prev", "rho_prev", "velv")
REBALANCE_EVERY = 50  # steps between imbalance checks
WARMUP_STEPS = 2      # the first steps load the compiled kernels: the ETA goes by the rate after them
# fields a step leaves as they are (it may reorder or migrate them, so they are matched by id); not pos_ref,
# which the periodic wrap shifts with the position
STEADY_FIELDS = ("mass", "kind", "group", "offset", "slide", "body")


class Simulation:
    def __init__(self, case: Case, case_toml: str, out_dir, comm=None, restart=None, log=None,
                 stop_after_steps: int | None = None, stop_request=None):
        self.case = case
        self.stop_request = stop_request   # a psph.interrupt.StopRequest, or None: signals are not watched
        self.case_toml = case_toml
        self.out = Path(out_dir)
        self.dec = make_decomposition(case, comm)
        self.root = self.dec.rank == 0
        self._log_fh = None
        self.log = log or print
        self.stop_after_steps = stop_after_steps
        self.t, self.step_index, self.next_output, self.snap_index = 0.0, 0, 0.0, 0
        self.next_series = 0.0
        self.pvd_entries = []
        self._dt_first = None
        self.notes = []   # what the user should hear of (rank 0 says them): e.g. what a checkpoint held unused
        if restart is not None:
            self.ps = self._from_checkpoint(restart)
        else:
            self.ps = self._own_part(build_particles(case))
            self._add_state_fields()
        self.n_total = int(self.dec.sum(len(self.ps)))
        self.n_range = [self.n_total, self.n_total, self.n_total]   # at the start, the fewest, the most
        self.rhs = FluidRHS(case, self.dec)
        self.integrator = Integrator(case, self.rhs, self.dec)
        self.structure = self.integrator.structure   # a structure in the fluid (psph.coupling), or None
        if restart is not None and self.structure is not None:
            self._restore_structure(restart)
        self.body_forces = BodyForces(case, self.dec) if case.bodies else None   # what a coupled body calls
        self.load_log = LoadLog(case)
        self.guard = StabilityGuard(case, self.dec)
        self.guard.dt_first = self._dt_first   # the run's first step, which the dt-collapse test measures from
        if restart is not None:
            problem = self.guard.state_problem(self.ps)
            if problem:
                raise CheckpointError(f"checkpoint {restart} holds a state the run cannot continue from: {problem}")
        self.observer = make_observer(case)
        if self.structure is not None:
            self.observer.attach(self.structure)
        self.pictures = RunPictures(case, self.out / PICTURES, enabled=self.root and case.run.pictures)
        self.probes = make_probes(case, self.rhs, self.dec, self.out, self.t,
                                  self.step_index if restart is not None else None)
        run = case.run
        self.output_interval = run.output_interval or run.t_end / 10
        self.series_interval = run.series_interval

    # ---- state ---------------------------------------------------------------------------
    def _add_state_fields(self):
        """Fields the numerics need beyond the geometry; a checkpoint's own values are kept."""
        ps, dim = self.ps, self.case.dim
        fresh = {"tau": lambda: np.zeros((len(ps), 3 if dim == 2 else 6)),
                 "vel_prev": lambda: ps["vel"].copy(), "rho_prev": lambda: ps["rho"].copy(),
                 "velv": lambda: ps["vel"].copy()}
        need = self._needed_state()
        for k in OPTIONAL_STATE:
            if k in need and k not in ps:
                ps[k] = fresh[k]()
            elif k not in need and k in ps:
                del ps.fields[k]

    def _needed_state(self) -> set:
        num = self.case.numerics
        need = set()
        if num.sps:
            need.add("tau")
        if num.integrator == "verlet":
            need |= {"vel_prev", "rho_prev"}
        if num.boundary == "mdbc" and num.no_slip:
            need.add("velv")
        return need

    def _from_checkpoint(self, path) -> ParticleSet:
        fields, attrs = hdf5.read_checkpoint(path)
        expected = build_particles(self.case)
        if attrs["dim"] != self.case.dim:
            raise CaseError("--restart", f"checkpoint {path} is of a {attrs['dim']}D case, this one is {self.case.dim}D",
                            "restart with the case the checkpoint was written with")
        self.ps = expected   # the fields a fresh start of this case would hold, to check the file against
        self._add_state_fields()
        unused = hdf5.check_against(path, fields, expected.fields, constant=self._steady_fields(),
                                    open_boundaries=bool(self.case.inlets or self.case.outlets))
        if unused:
            self.notes.append(f"checkpoint {path}: dataset(s) {', '.join(unused)} not used by this case, ignored")
        if _version(attrs.get("psph_version", "")) > _version(__version__):
            self.notes.append(f"checkpoint {path} was written by psph {attrs['psph_version']}, newer than this "
                              f"{__version__}: a restart may not continue it bit for bit")
        if attrs["case_name"] != self.case.case.name:
            self.notes.append(f"checkpoint {path} was written by case {attrs['case_name']!r}; continuing it as "
                              f"{self.case.case.name!r}, whose particles it matches")
        run = self.case.run   # a target already reached: nothing to run, and the user hears why
        if run.steps and attrs["step"] >= run.steps:
            self.notes.append(f"the checkpoint is at step {attrs['step']}, at or past the {run.steps} steps asked "
                              f"for (--steps counts from the start of the run): nothing to run; ask for more "
                              f"with --steps above {attrs['step']}")
        if not run.steps and attrs["time"] >= run.t_end * (1 - 1e-12):
            self.notes.append(f"the checkpoint is at t = {attrs['time']:.6g} s, at or past t_end = {run.t_end:g} s: "
                              f"nothing to run; ask for a later --t-end")
        self.t = attrs["time"]
        self.step_index = attrs["step"]
        self.next_output = attrs["next_output"]
        self.next_series = attrs["next_series"]
        self.snap_index = attrs["snap_index"]
        self.pvd_entries = [tuple(e) for e in attrs["pvd"]]
        self._dt_first = attrs.get("dt_first") or None
        self.ps = self._own_part(ParticleSet(fields))
        self._add_state_fields()
        return self.ps

    def _steady_fields(self) -> tuple:
        """STEADY_FIELDS, less the mDBC offsets where a structure's particles turn with it."""
        return tuple(k for k in STEADY_FIELDS if k != "offset" or self.case.structure is None)

    def _restore_structure(self, path):
        state = hdf5.read_structure_state(path)
        if state is None:
            raise CheckpointError(f"checkpoint {path} holds no state of the case's structure: restart with the case "
                                  "the checkpoint was written with")
        self.structure.restore_state(state)

    def _structure_state(self) -> dict | None:
        return self.structure.save_state() if self.structure is not None and self.root else None

    def gathered(self) -> dict | None:
        """All particles on rank 0, ordered by global id (rank-count independent output); None elsewhere."""
        g = self.dec.gather(self.ps.fields)
        return hdf5.ordered_by_id(g) if g is not None else None

    # ---- output --------------------------------------------------------------------------
    def _prepare_output(self, append: bool):
        if not self.root:
            return
        (self.out / "snapshots").mkdir(parents=True, exist_ok=True)
        self._log_fh = open(self.out / "log.txt", "a" if append else "w")
        for folder in (self.out, self.out / "snapshots"):
            for name in hdf5.remove_partial_writes(folder):
                self.say(f"removed {name}, a file a killed run left half-written")
        cols = BASE_COLUMNS + (ZONE_COLUMNS if self.rhs.zones else ())
        cols += tuple(c for c in self.observer.columns if c not in cols) + body_columns(self.case)
        if append:
            self._resume_series(cols)
        self.series = TimeSeries(self.out / "timeseries.csv", cols, append=append)
        if not append:
            (self.out / "case.toml").write_text(self.case_toml)

    def _resume_series(self, cols):
        """After a restart: keep the earlier run's rows up to the checkpoint, and give them to the observer."""
        rows = keep_rows_through(self.out / "timeseries.csv", self.step_index, cols)
        self.observer.resume(rows)
        self.load_log.resume(rows)

    def say(self, text: str):
        if self.root:
            self.log(text)
            if self._log_fh:
                self._log_fh.write(text + "\n")
                self._log_fh.flush()

    def _diagnostics(self) -> dict:
        ps, dec = self.ps, self.dec
        fl = ps["kind"] == Kind.FLUID
        m, v, rho = ps["mass"][fl], ps["vel"][fl], ps["rho"][fl]
        v2 = (v * v).sum(axis=1) if len(v) else np.zeros(0)
        row = {
            "step": self.step_index, "time": self.t,
            "kinetic_energy": float(dec.sum(float(0.5 * (m * v2).sum()))),
            "mass": float(dec.sum(float(m.sum()))),
            "max_speed": float(dec.max(float(np.sqrt(v2.max())) if len(v2) else 0.0)),
            "rho_min": float(dec.min(float(rho.min()) if len(rho) else math.inf)),
            "rho_max": float(dec.max(float(rho.max()) if len(rho) else -math.inf)),
        }
        if self.rhs.zones:
            row.update(n_particles=self.n_total, n_fluid=int(dec.sum(int(fl.sum()))))
        loads = self._body_row()   # before the observer's row, which may read this row's loads
        row.update(self.observer.observe(self.t, ps.fields, dec))
        row.update(loads)
        return row

    def _body_row(self) -> dict:
        """The bodies' loads over the last step (collective); none before the first step."""
        loads = self.body_forces.reduce(self.integrator.last_body_forces) if self.body_forces else None
        if loads is None:
            return {}
        row = body_row(loads)
        self.load_log.add(row, self.t)
        self.observer.loads(self.t, row)
        return row

    def write_snapshot(self):
        g = self.gathered()
        if not self.root:
            return
        nm = self.case.numerics
        p, c = np.empty(len(g["rho"])), np.empty(len(g["rho"]))
        pressure_and_sound_speed(g["rho"], self.case.fluid.rho0, nm.sound_speed, nm.gamma,
                                 nm.background_pressure, p, c)
        stem = f"snap_{self.snap_index:05d}"
        attrs = dict(time=self.t, step=self.step_index, dim=self.case.dim, case_name=self.case.case.name)
        # with films: each particle's side label (which face's water it is, psph.coupling.films)
        sides = {"side": g["side"]} if "side" in g else {}
        hdf5.write_snapshot(self.out / "snapshots" / f"{stem}.h5", g, attrs, extra={"pressure": p, **sides})
        self.pictures.keep(self.snap_index, self.t, g, p)
        if self.case.run.vtu:
            rel = f"snapshots/{stem}.vtu"
            omega = vorticity(self.case, g["pos"], g["vel"], g["mass"], g["rho"], g["kind"])
            paraview.write_vtu(self.out / rel, g, {"velocity": g["vel"], "density": g["rho"], "pressure": p,
                                                   "vorticity": omega,
                                                   "vorticity_magnitude": np.linalg.norm(omega, axis=1),
                                                   "kind": g["kind"].astype(np.int32),
                                                   "id": g["gid"].astype(np.int64), **sides})
            self.pvd_entries.append((self.t, rel))
            paraview.write_pvd(self.out / "particles.pvd", self.pvd_entries)
            if self.structure is not None:   # the deformed structure beside the particles, at the same times
                self.structure.write_vtu(self.out / structure_snapshot(rel))
                paraview.write_pvd(self.out / "structure.pvd",
                                   [(t, structure_snapshot(f)) for t, f in self.pvd_entries])
        self.snap_index += 1

    def write_checkpoint(self):
        g = self.gathered()
        if self.root:
            self._write_checkpoint_file(self.out / CHECKPOINT, g, self._counters(), self._structure_state())

    def _write_checkpoint_file(self, path, fields, counters, structure=None):
        attrs = dict(counters, dim=self.case.dim, case_name=self.case.case.name, pvd=json.dumps(counters["pvd"]))
        hdf5.write_checkpoint(path, fields, attrs, self.case_toml, structure)

    # ---- the loop ------------------------------------------------------------------------
    def _done(self, start_step: int) -> bool:
        run = self.case.run
        if self.stop_after_steps is not None and self.step_index - start_step >= self.stop_after_steps:
            return True
        if run.steps:
            return self.step_index >= run.steps
        return self.t >= run.t_end * (1 - 1e-12)

    def run(self, restarted: bool = False) -> dict:
        self._prepare_output(append=restarted)
        case = self.case
        self.say(f"psph {__version__}: case {case.case.name}, {case.dim}D, {self.n_total} particles "
                 f"({int(self.dec.sum(int((self.ps['kind'] == Kind.FLUID).sum())))} fluid), dp = {case.numerics.dp:g} m, "
                 f"h = {case.h:.4g} m, {self.dec.size} rank(s), {_threads()} thread(s) each")
        if self.dec.size > 1:
            self.say(f"slabs along {'xyz'[self.dec.axis]}: bounds {np.round(self.dec.bounds[1:-1], 6).tolist()}")
        self.pairs_sampled = [self._pair_count()]
        wall0 = time.perf_counter()
        start_step = self.step_index
        if not restarted:
            row = self._diagnostics()  # collective: every rank takes part in the reductions
            if self.root:
                self.series.write(row)
            if self.probes:
                self.probes.sample(self.ps, self.t, self.step_index, start=True)
            self.write_snapshot()
            self.next_output = self.output_interval
            self.next_series = self.series_interval
        last_progress = wall0
        last_checkpoint = wall0
        self._warm = None   # (fraction done, elapsed) after the warm-up steps, for the ETA
        status, message = "completed", ""
        last_good = None
        steady = []  # wall seconds of each step's compute after the first, output and rebalancing left out
        self._first_step = None   # the timed parts' seconds after the first step (which loads the kernels)
        try:
            while not self._done(start_step):
                last_good = self._save_last_good()
                step_t0 = time.perf_counter()
                dt = self.integrator.step(self.ps, self.t, self.step_index)
                self.t += dt
                self.step_index += 1
                if self.rhs.zones:
                    self._count_particles()
                self.guard.check(self.ps, self.step_index, self.t, dt)
                if self.step_index - start_step > 1:  # the first step also loads the cached kernels
                    steady.append(time.perf_counter() - step_t0)
                else:
                    self._first_step = {"coupling": self._coupling_seconds(), "open": self._open_seconds()}
                if self.t >= self.next_series or self.series_interval == 0:
                    row = self._diagnostics()
                    row["dt"] = dt
                    if self.root:
                        self.series.write(row)
                    self.next_series = self.t + self.series_interval
                if self.probes:
                    self.probes.sample(self.ps, self.t, self.step_index)
                if self.t >= self.next_output * (1 - 1e-12):
                    self.write_snapshot()
                    self.next_output += self.output_interval
                if self.dec.size > 1 and self.step_index % REBALANCE_EVERY == 0:
                    self._rebalance()
                now = time.perf_counter()
                if self.step_index - start_step == WARMUP_STEPS:
                    self._warm = (self._fraction(start_step), now - wall0)
                if now - last_progress >= case.run.progress_interval:
                    self._progress(now - wall0, start_step, dt)
                    last_progress = now
                stop, checkpoint_due = self._loop_signals(now - last_checkpoint)
                if stop:
                    status = "interrupted"
                    message = (f"stopped by {self.stop_request.name} at step {self.step_index}, "
                               f"t = {self.t:.6g} s")
                    break
                if checkpoint_due:
                    self.write_checkpoint()
                    last_checkpoint = time.perf_counter()
        except SimulationDiverged as exc:
            status, message = "diverged", str(exc)
            self.say(f"stopped: {exc}")
            if last_good is not None:
                self._write_last_good(last_good)
        wall = time.perf_counter() - wall0
        if status == "completed":
            self.write_snapshot()
        if status != "diverged":
            self.write_checkpoint()
        if status == "completed":
            self.pairs_sampled.append(self._pair_count())
        summary = self._summary(status, message, wall, start_step, float(np.median(steady)) if steady else None)
        if self.structure is not None or self.rhs.films:
            summary["coupling"] = self._coupling_summary(sum(steady))
        if self.rhs.zones:
            seconds = self._open_seconds() - (self._first_step["open"] if self._first_step else 0.0)
            summary["open_boundaries"].update(seconds=seconds, fraction_of_step=seconds / sum(steady) if steady else 0.0)
        if self.root:
            write_summary(self.out, summary)
            self.series.close()
            self.pictures.draw()
            if status == "interrupted":
                self.say(f"interrupted: {message}; checkpoint written to {self.out / CHECKPOINT}")
            else:
                self.say(f"{status}: {self.step_index - start_step} steps to t = {self.t:.6g} s in {wall:.1f} s "
                         f"({summary['particle_steps_per_second']:.3g} particle-steps/s); output in {self.out}")
        return summary

    def _coupling_seconds(self) -> dict:
        """Wall seconds of the coupling's parts so far on this rank: the fluid's forces on the body particles, the
        film sides' relabelling, and a structure's exchange, step and particle placement."""
        tm = self.rhs.times
        out = {"body_forces": tm.body_forces, "film_labels": tm.film_labels}
        if self.structure is not None:
            out.update(self.structure.seconds)
        return out

    def _open_seconds(self) -> float:
        """Wall seconds of the open boundaries so far on this rank: the buffers' extrapolated state with its ghost
        refresh, and the crossings after each step."""
        tm = self.rhs.times
        return tm.buffer_state + tm.buffer_halo + self.rhs.zones.seconds if self.rhs.zones else 0.0

    def _coupling_summary(self, step_seconds: float) -> dict:
        """Each coupling part's seconds over the steps after the first (rank 0's), and its fraction of them."""
        base = self._first_step["coupling"] if self._first_step else {k: 0.0 for k in self._coupling_seconds()}
        seconds = {k: v - base[k] for k, v in self._coupling_seconds().items()}
        total = sum(seconds.values())
        fraction = {k: v / step_seconds if step_seconds > 0 else 0.0 for k, v in seconds.items()}
        return {"seconds": seconds, "step_seconds": step_seconds, "fraction_of_step": fraction,
                "total_fraction": total / step_seconds if step_seconds > 0 else 0.0}

    def _count_particles(self):
        """The particle count, which open boundaries change."""
        self.n_total = int(self.dec.sum(len(self.ps)))
        self.n_range[1] = min(self.n_range[1], self.n_total)
        self.n_range[2] = max(self.n_range[2], self.n_total)

    def _zone_summary(self) -> dict:
        """What the open boundaries made and deleted in this run (since its start or restart)."""
        c = self.rhs.zones.counts
        created, deleted, backflow, strays = (int(x) for x in
                                              self.dec.sum(np.array([c.created, c.deleted, c.backflow, c.strays])))
        start, fewest, most = self.n_range
        return {"particles_created": created, "particles_deleted": deleted, "backflow_deleted": backflow,
                "outlet_strays_deleted": strays, "n_start": start, "n_end": self.n_total, "n_min": fewest,
                "n_max": most}

    def _loop_signals(self, since_checkpoint: float) -> tuple[bool, bool]:
        """(stop, checkpoint now), the same on every rank: a signal on any rank stops them all, and rank 0's
        clock decides the wall-time checkpoints (each rank's own clock could split them over a collective)."""
        interval = self.case.run.checkpoint_interval
        due = self.root and bool(interval) and since_checkpoint >= interval
        signum = self.stop_request.signal or 0 if self.stop_request is not None else 0
        signum, due = self.dec.maxima(signum, int(due))
        if signum:   # every rank stops, and names the signal, though it may have reached one rank alone
            self.stop_request.adopt(signum)
        return bool(signum), bool(due)

    def _counters(self) -> dict:
        """Where a run stands, beyond the particles: what a checkpoint needs to continue it."""
        return dict(time=self.t, step=self.step_index, next_output=self.next_output, next_series=self.next_series,
                    snap_index=self.snap_index, pvd=list(self.pvd_entries), dt_first=self.guard.dt_first or 0.0)

    def _save_last_good(self):
        """The state before a step, for a checkpoint should the step diverge. Only the fields a step changes
        are copied; the others (STEADY_FIELDS: mass, kind, wall groups, mDBC offsets, sliding velocities) are
        taken by id from the state after the step when needed."""
        steady = () if self.rhs.zones else self._steady_fields()   # particles come and go: nothing to match by id
        return (self._counters(), {k: v.copy() for k, v in self.ps.fields.items() if k not in steady},
                self._structure_state())

    def _write_last_good(self, last_good):
        counters, saved, structure = last_good
        steady = {k: v for k, v in self.ps.fields.items() if k in STEADY_FIELDS and k not in saved}
        steady["gid"] = self.ps["gid"]
        g_saved, g_steady = self.dec.gather(saved), self.dec.gather(steady)
        if self.root:
            fields = hdf5.ordered_by_id(g_saved)
            fields.update({k: v for k, v in hdf5.ordered_by_id(g_steady).items() if k != "gid"})
            path = self.out / LAST_GOOD
            self._write_checkpoint_file(path, fields, counters, structure)
            self.say(f"last good state (step {counters['step']}, t = {counters['time']:.6g} s) kept in {path}: "
                     f"a checkpoint, for --restart (e.g. with a smaller numerics.cfl)")

    def _own_part(self, full: ParticleSet) -> ParticleSet:
        """This rank's slab of a set every rank holds in full, the slabs cut by pair-kernel work."""
        return self.dec.select_own(full, pair_cost_weights(full["kind"]))

    def _rebalance(self):
        weights = pair_cost_weights(self.ps["kind"])
        imbalance = self.dec.imbalance(weights.sum())
        if imbalance > self.case.run.rebalance_threshold:
            before = self.dec.bounds.copy()
            self.dec.balance(self.ps["pos"][:, self.dec.axis], weights)
            self.dec.migrate(self.ps)
            if not np.array_equal(before, self.dec.bounds):   # a crowd the slab widths cannot split stays put
                self.say(f"step {self.step_index}: rebalanced slabs (imbalance was {100 * imbalance:.1f} %), "
                         f"bounds {np.round(self.dec.bounds[1:-1], 6).tolist()}")

    def _fraction(self, start_step) -> float:
        """How much of the run is done: of its steps, or of its simulated time."""
        run = self.case.run
        if run.steps:
            return (self.step_index - start_step) / max(run.steps - start_step, 1)
        return self.t / run.t_end

    def _progress(self, elapsed, start_step, dt):
        steps = self.step_index - start_step
        rate = steps * self.n_total / elapsed
        frac = self._fraction(start_step)
        eta = remaining_seconds(frac, elapsed, self._warm)
        self.say(f"step {self.step_index:8d}  t = {self.t:.5g} s  dt = {dt:.3g} s  {rate:.3g} particle-steps/s  "
                 f"{100 * frac:5.1f} %  ETA {hms(eta)}")

    def _pair_count(self) -> int:
        """Pair interactions inside the support in one evaluation, summed over the ranks; sampled at the
        start and the end of a run for the pairs-per-second figure (its own time is kept out of the phases)."""
        saved = dataclasses.replace(self.rhs.times)
        pairs = self.dec.sum(pair_counts(self.rhs, self.ps)[0])
        self.rhs.times = saved
        return int(pairs)

    def _pair_rate(self) -> dict:
        """Pair interactions per second of interaction time: the mean sampled count times the evaluations,
        over rank 0's interaction seconds (the ranks are balanced, so this is the rate of all ranks together)."""
        pairs = sum(self.pairs_sampled) / len(self.pairs_sampled)
        seconds = self._phases(0.0)["interaction"]
        evaluations = self.rhs.times.evaluations
        return {"pairs_per_evaluation": pairs, "rhs_evaluations": evaluations,
                "pair_interactions_per_second": pairs * evaluations / seconds if seconds > 0 else 0.0}

    def _phases(self, wall) -> dict:
        """Wall seconds per phase on this rank (rank 0's view; the ranks are balanced)."""
        tm, dec = self.rhs.times, self.dec.seconds
        migrate, balance = dec.get("migrate", 0.0), dec.get("balance", 0.0)
        halo = tm.halo + dec.get("refresh", 0.0)
        phases = {"neighbours": tm.neighbours, "interaction": tm.interaction - dec.get("refresh", 0.0),
                  "halo_exchange": halo, "migration": migrate, "rebalancing": balance}
        phases["integration_and_output"] = max(wall - sum(phases.values()), 0.0)
        return phases

    def _summary(self, status, message, wall, start_step, steady_seconds_per_step) -> dict:
        steps = self.step_index - start_step
        metrics = {}
        if status == "completed":
            g = self.gathered()
            if self.root:
                metrics = self.observer.metrics(self.t, g)
                self.pictures.compare(self.observer, self.t, g)
        state_bytes = self.dec.sum(self.ps.nbytes())
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: KiB
        return {
            "case": self.case.case.name, "dim": self.case.dim, "n_particles": self.n_total,
            "n_fluid": int(self.dec.sum(int((self.ps["kind"] == Kind.FLUID).sum()))),
            "n_ranks": self.dec.size, "threads_per_rank": _threads(), "dp": self.case.numerics.dp,
            "h": self.case.h, "steps": steps, "total_steps": self.step_index, "t_end": self.t,
            "wall_seconds": wall,
            "particle_steps_per_second": steps * self.n_total / wall if wall > 0 else 0.0,
            "steady_seconds_per_step": steady_seconds_per_step,
            "peak_memory_bytes": int(self.dec.sum(peak)),
            "state_bytes_per_particle": state_bytes / max(self.n_total, 1),
            "peak_bytes_per_particle": self.dec.sum(peak) / max(self.n_total, 1),
            **self._pair_rate(),
            "phase_seconds": self._phases(wall),
            "halo_fraction": self.dec.ghost_ratio_sum / max(self.dec.halos, 1),
            "rebalances": self.dec.rebalances,
            **({"open_boundaries": self._zone_summary()} if self.rhs.zones else {}),
            **({"films": {"side_flips": int(self.dec.sum(self.rhs.films.side_flips))}} if self.rhs.films else {}),
            "status": status, "message": message, "metrics": metrics,
            **({"bodies": self.load_log.summary()} if self.case.bodies else {}),
            "psph_version": __version__, "python": sys.version.split()[0],
        }


def make_decomposition(case: Case, comm) -> Decomposition:
    """Slabs whose halos carry everything the kernels can reach: a support around each particle, plus
    the reach of the mDBC ghost nodes, plus a skin for the motion within one step; along an open boundary's axis,
    the reach of its buffers' ghost nodes too."""
    support, dp = 2 * case.h * 1.1, case.numerics.dp
    reach = np.full(case.dim, support)
    if case.numerics.boundary == "mdbc" and case.walls:
        reach += 2 * (max(wall_layers(case, w) for w in case.walls) + 1) * dp
    for z in case.inlets + case.outlets:   # a buffer's ghost node lies up to twice its thickness inside the fluid
        reach[z.axis] = max(reach[z.axis], support + (2 * buffer_layers(case) + 1) * dp)
    grid = neighbour_grid(case)
    return Decomposition(comm, case.domain.min, case.domain.max, case.periodic, reach,
                         axis=case.domain.slab_axis, cell=grid.cell, origin=grid.origin)


def _version(text) -> tuple:
    """A version string as a tuple of its numbers, for comparing ('0.10.0' after '0.9.1')."""
    return tuple(int(x) for x in re.findall(r"\d+", str(text)))


def _threads() -> int:
    import numba

    return numba.get_num_threads()
