"""The run of a structure-only case: static equilibrium or a time history, with output like a fluid run.

Writes into the output directory: case.toml, log.txt, timeseries.csv (the tracked point's displacement and the
energies), snapshots/solid_NNNN.vtu with solid.pvd (ParaView), tip_displacement.png and summary.json. The
tracked point is the strip's tip, the membrane's centre or the wing tip (for a driven wing: its deflection from
where the rigid drive would hold it); a driven wing's time history adds the force on its root (root_fx, _fy,
_fz: minus the drive's reaction, what a force balance at the root measures). The energy balance, kinetic +
strain + load potential + damping work - work of the supports and the drive, is the total_energy column.
"""

from __future__ import annotations

import resource
import sys
import time
from pathlib import Path

import numpy as np

from psph import __version__
from psph.errors import SimulationDiverged
from psph.io.mesh_output import write_mesh_vtu
from psph.io.paraview import write_pvd
from psph.io.summary import hms, write_summary
from psph.io.timeseries import TimeSeries
from psph.solid.build import build_model, newton_settings
from psph.validation.structural import structural_metrics

ENERGIES = ("kinetic_energy", "strain_energy", "load_potential", "dissipated", "boundary_work")


class _Stopped(Exception):
    """A stop request ended the time history after `step`."""

    def __init__(self, step: int):
        super().__init__(step)
        self.step = step


class SolidRun:
    def __init__(self, case, case_toml: str, out_dir, log=print, n_ranks: int = 1, stop_request=None):
        self.case, self.case_toml, self.out = case, case_toml, Path(out_dir)
        self.log, self.n_ranks = log, n_ranks
        self.stop_request = stop_request   # SIGINT/SIGTERM end the time history at the end of a step
        self.model = build_model(case)
        n = case.solid_numerics
        self.newton = newton_settings(n)
        self.axes = "xyz"[: case.dim]
        # a driven wing in a time history: the force on its root, which a force balance there measures
        self.root = case.flapping is not None and n.analysis == "dynamic" and hasattr(self.model, "support_force")
        self.columns = ("step", "time", *(f"u{a}_tip" for a in self.axes), *ENERGIES, "total_energy",
                        "newton_iterations", *(f"root_f{a}" for a in self.axes if self.root))
        self.times, self.tips, self.snapshots, self.root_forces = [], [], [], []
        self.energy = []
        self.state = None

    def say(self, text: str):
        self.log(text)
        self._log_fh.write(text + "\n")
        self._log_fh.flush()

    def run(self) -> dict:
        (self.out / "snapshots").mkdir(parents=True, exist_ok=True)
        (self.out / "case.toml").write_text(self.case_toml)
        self._log_fh = open(self.out / "log.txt", "w")
        self.series = TimeSeries(self.out / "timeseries.csv", self.columns)
        case = self.case
        nodes, elements, free = self.model.counts()
        self.say(f"psph {__version__}: case {case.case.name}, structure of {nodes} nodes, {elements} "
                 f"{self.model.label} elements, {free} free dofs, {case.solid_numerics.analysis} analysis")
        wall0 = time.perf_counter()
        status, message = "completed", ""
        try:
            steps = self._static() if case.solid_numerics.analysis == "static" else self._dynamic(wall0)
        except SimulationDiverged as exc:
            status, message, steps = "diverged", str(exc), len(self.times) - 1
            self.say(f"stopped: {exc}; the last good state is the last snapshot and time-series row")
        except _Stopped as stop:
            status, steps = "interrupted", stop.step
            message = f"stopped by {self.stop_request.name} at step {stop.step}, t = {self.times[-1]:.6g} s"
            self.say(f"interrupted: {message}; the output so far is kept (a structure-only case does not restart)")
        wall = time.perf_counter() - wall0
        self.series.close()
        metrics = {}
        if status == "completed":
            try:
                metrics = self._metrics()
            except RuntimeError as exc:   # a reference with no solution for this load (e.g. the elastica)
                message = f"the reference could not be computed: {exc}"
                self.say(f"warning: {message}; summary.json holds no metrics")
        summary = self._summary(status, message, wall, steps, metrics)
        write_summary(self.out, summary)
        if status == "completed":
            self._plot()
        self.say(f"{status}: {steps} step(s) in {wall:.1f} s; output in {self.out}")
        self._log_fh.close()
        return summary

    def _static(self) -> int:
        self.state = self.model.static(self.case.solid_numerics, self.newton)
        self._record(0, self.state, 0)
        self._snapshot(self.state)
        return 1

    def _dynamic(self, wall0) -> int:
        n, run = self.case.solid_numerics, self.case.run
        nm = self.state = self.model.integrator(n, self.newton)
        t_end = run.steps * n.dt if run.steps else run.t_end
        total = run.steps or int(round(t_end / n.dt))
        out_every = run.output_interval or t_end / 10
        self._record(0, nm, 0)
        self._snapshot(nm)
        next_out, next_row, last_progress = out_every, run.series_interval, wall0
        for step in range(1, total + 1):
            nm.advance(n.dt)   # sub-stepped through a contact
            its = nm.iterations
            stop = self.stop_request is not None and self.stop_request.requested
            if nm.t >= next_row * (1 - 1e-12) or step == total or stop:
                self._record(step, nm, its)
                next_row = nm.t + run.series_interval
            if nm.t >= next_out * (1 - 1e-12) or step == total or stop:
                self._snapshot(nm)
                next_out += out_every
            if stop:
                raise _Stopped(step)
            now = time.perf_counter()
            if now - last_progress >= run.progress_interval:
                rate = step / (now - wall0)
                self.say(f"step {step:8d}  t = {nm.t:.5g} s  dt = {n.dt:.3g} s  {rate:.3g} steps/s  "
                         f"{100 * step / total:5.1f} %  ETA {hms((total - step) / rate)}")
                last_progress = now
        return total

    def _record(self, step, state, its):
        tip = np.array(self.model.probe(state), dtype=float)
        e = self.model.energies(state)
        total = sum(e[k] for k in ENERGIES[:-1]) - e["boundary_work"]
        self.times.append(state.t)
        self.tips.append(tip)
        self.energy.append((e["kinetic_energy"], e["strain_energy"], total, e["boundary_work"]))
        root = {}
        if self.root:
            force = self.model.support_force(state)
            self.root_forces.append(force)
            root = {f"root_f{a}": float(f) for a, f in zip(self.axes, force)}
        self.series.write({"step": step, "time": state.t, **{f"u{a}_tip": float(x) for a, x in zip(self.axes, tip)},
                           **e, "total_energy": total, "newton_iterations": its, **root})

    def _snapshot(self, state):
        if not self.case.run.vtu:
            return
        name = f"solid_{len(self.snapshots):04d}.vtu"
        points, cells, data = self.model.mesh(state)
        write_mesh_vtu(self.out / "snapshots" / name, points, cells, data)
        self.snapshots.append((state.t, f"snapshots/{name}"))
        write_pvd(self.out / "solid.pvd", self.snapshots)

    def _metrics(self) -> dict:
        m = structural_metrics(self.case, np.array(self.times), np.array(self.tips))
        m.update(self.model.metrics(self.state))
        if len(self.energy) > 1:
            e = np.array(self.energy)
            scale = max(float(np.max(e[:, 0] + e[:, 1])), 1e-300)
            drift = float(e[:, 2].max() - e[:, 2].min())
            m["energy_drift_over_peak_energy"] = drift / scale
            if np.any(e[:, 3]):   # a drive did work: the balance against it
                m["peak_boundary_work_j"] = float(np.abs(e[:, 3]).max())
                m["energy_drift_over_peak_boundary_work"] = drift / float(np.abs(e[:, 3]).max())
        if self.root_forces:
            fl = self.case.flapping
            m.update(root_force_metrics(np.array(self.times), np.array(self.root_forces), fl.frequency,
                                        fl.filter_cutoff))
        return m

    def _summary(self, status, message, wall, steps, metrics) -> dict:
        nodes, elements, free = self.model.counts()
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        return {"case": self.case.case.name, "dim": self.case.dim, "kind": "structure",
                "n_nodes": nodes, "n_elements": elements, "n_free_dofs": free,
                "n_ranks": self.n_ranks, "steps": steps, "t_end": self.times[-1] if self.times else 0.0,
                "wall_seconds": wall, "steps_per_second": steps / wall if wall > 0 else 0.0,
                "peak_memory_bytes": int(peak), "status": status, "message": message, "metrics": metrics,
                "psph_version": __version__, "python": sys.version.split()[0]}

    def _plot(self):
        """Tip displacement against time (and the reference history for CSM3); a driven wing's root force."""
        if len(self.times) < 2:
            return
        if self.root_forces:
            fl = self.case.flapping
            plot_root_force(self.out / "root_force.png", np.array(self.times), np.array(self.root_forces),
                            fl.frequency, fl.filter_cutoff, self.case.case.name)
        from psph.io.pictures import pyplot

        plt = pyplot()

        t, tip = np.array(self.times), np.array(self.tips) * 1e3
        fig, axes = plt.subplots(len(self.axes), 1, figsize=(8, 2.5 * len(self.axes)), sharex=True)
        if self.case.case.validation == "turek_hron_csm3":
            from psph.validation.structural import csm3_series

            rt, rux, ruy = csm3_series()
            for ax, r in zip(axes, (rux, ruy)):
                ax.plot(rt, r * 1e3, "k--", lw=1, label="Turek & Hron, featflow level 4")
        what = "tip deflection from the rigid wing" if self.case.flapping is not None else "tip"
        for k, (ax, a) in enumerate(zip(axes, self.axes)):
            ax.plot(t, tip[:, k], lw=1.2, label="psph")
            ax.set_ylabel(f"{what} u_{a} (mm)", fontsize=8 if self.case.flapping is not None else None)
            ax.grid(alpha=0.3)
        axes[0].legend(loc="lower left", fontsize=8)
        axes[1].set_xlabel("t (s)")
        fig.suptitle(self.case.case.name)
        fig.tight_layout()
        fig.savefig(self.out / "tip_displacement.png", dpi=110)
        plt.close(fig)


def root_force_metrics(times, forces, frequency: float, cutoff: float) -> dict:
    """The root force's mean over the last whole periods (zero in vacuo once the start has passed: the wing's
    momentum is periodic) and the peak of its magnitude low-pass filtered at `cutoff` Hz there; {} without a whole
    period."""
    from psph.analysis.flapping import low_pass, period_window, window_mean

    window = period_window(times, frequency)
    if window is None:
        return {}
    start, end, count = window
    inside = (times >= start) & (times <= end)
    filtered = np.column_stack([low_pass(times, f, cutoff) for f in forces.T])
    out = {"root_force_periods": count}
    for a, f in zip("xyz", forces.T):
        out[f"root_force_mean_{a}"] = window_mean(times, f, start, end)
    out["root_force_peak"] = float(np.linalg.norm(filtered[inside], axis=1).max())
    return out


def plot_root_force(path, times, forces, frequency: float, cutoff: float, title: str) -> None:
    """The root force's components against the stroke phase t f: raw (thin) and low-pass filtered."""
    from psph.analysis.flapping import low_pass
    from psph.io.pictures import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    phase = times * frequency
    for a, f, colour in zip("xyz", forces.T, ("C0", "C1", "C2")):
        ax.plot(phase, f, color=colour, lw=0.6, alpha=0.5)
        ax.plot(phase, low_pass(times, f, cutoff), color=colour, lw=1.5, label=f"F_{a} (low-pass {cutoff:g} Hz)")
    ax.set_xlabel("stroke phase t f (periods)")
    ax.set_ylabel("force on the root (N)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{title}: the root's force balance (thin: raw)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
