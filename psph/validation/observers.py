"""Per-case observers: extra time-series columns during a run and validation errors at its end.

`make_observer(case)` picks the observer from `case.case.validation`. The driver calls
`observe(t, fields, reduce)` at every time-series row with the rank-local owned particles and
`metrics(t, fields)` once at the end with all particles, then `comparison(t, fields)` with the same: the
panels of the comparison picture (psph.validation.comparison; none by default). `fields` holds numpy
arrays 'pos' (n, dim), 'vel' (n, dim), 'rho', 'mass', 'kind' (psph.kinds.Kind) and 'gid'; `reduce` has
global .max, .min and .sum (floats; arrays for .sum). Every observer keeps its own columns' history, so all ranks hold
the same history and `metrics` needs no communication. Metrics are plain floats, nan when not
computable. Geometry is taken from the case: fluid edges are those of the particle lattice (the
block corner plus a whole number of spacings dp, as psph.cases.build fills it).
"""

from __future__ import annotations

import importlib
import math
from array import array

import numpy as np

from psph.kernels import KERNELS, kernel_w, normalisation
from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.references import (GHIA_REYNOLDS, ghia_cavity, hydrostatic_pressure, martin_moyce,
                                        poiseuille_velocity, taylor_green_decay_rate, taylor_green_velocity,
                                        LATTICE_PHASE)

NAN = math.nan


class LocalReduce:
    """Reductions over one process: what `observe` gets in a serial run (and what `metrics` uses)."""

    @staticmethod
    def max(x):
        return x

    min = sum = max


def _tait_pressure(rho, rho0, c0, gamma):
    """Tait gauge pressure p = c0^2 rho0 / gamma ((rho / rho0)^gamma - 1) (as psph.physics.eos).

    The background pressure is left out: it is a constant offset, and the hydrostatic start
    (psph.cases.build) encodes the gauge pressure in the density without it.
    """
    return c0 * c0 * rho0 / gamma * (np.power(np.asarray(rho, dtype=float) / rho0, gamma) - 1.0)


def late_part(times: np.ndarray, fraction: float) -> np.ndarray:
    """Which rows of a history lie in its last `fraction` of time (the steady part a metric averages)."""
    return times >= times[-1] - fraction * (times[-1] - times[0])


def _lattice_box(blocks, dp):
    """Lower and upper edges of the particle lattices filling the blocks: min + max(round(extent/dp), 1) dp."""
    lo = np.array([b.min for b in blocks], dtype=float)
    n = np.maximum(np.round((np.array([b.max for b in blocks], dtype=float) - lo) / dp), 1.0)
    return lo.min(axis=0), (lo + n * dp).max(axis=0)


def _vertical(case):
    """(axis, sign, |g|): gravity is taken along one axis, height = sign * pos[:, axis] (axis 1 without gravity)."""
    g = np.asarray(case.gravity, dtype=float)
    if not g.any():
        return 1, 1.0, 0.0
    axis = int(np.argmax(np.abs(g)))
    return axis, -float(np.sign(g[axis])), float(np.linalg.norm(g))


def _local_max(x):
    return float(np.max(x)) if np.size(x) else -math.inf


def _speed(fields, fluid):
    return np.linalg.norm(fields["vel"][fluid], axis=1)


def _kinetic_energy(fields, fluid):
    """Sum of m |v|^2 / 2 over the selected particles."""
    vel = fields["vel"][fluid]
    return float(0.5 * np.sum(fields["mass"][fluid] * np.sum(vel * vel, axis=1)))


def _finite_or_nan(x):
    x = float(x)
    return x if math.isfinite(x) else NAN


def _log_slope(t, y, t_start):
    """Least-squares slope of log(y) against t over t >= t_start and y > 0 (nan with fewer than two times)."""
    sel = (t >= t_start) & (y > 0) & np.isfinite(y)
    if np.unique(t[sel]).size < 2:
        return NAN
    return float(np.polyfit(t[sel], np.log(y[sel]), 1)[0])


class Observer:
    """No validation: no columns and no metrics. Subclasses fill `_row` and `metrics`."""

    columns: tuple[str, ...] = ()

    def __init__(self, case):
        self.case = case
        self._history = {name: array("d") for name in ("t",) + self.columns}

    def observe(self, t: float, fields: dict, reduce) -> dict[str, float]:
        """The columns of this row, from rank-local fields and global reductions; kept for `metrics`."""
        row = {name: float(v) for name, v in self._row(t, fields, reduce).items()}
        self._history["t"].append(float(t))
        for name in self.columns:
            self._history[name].append(row[name])
        return row

    def _row(self, t, fields, reduce) -> dict[str, float]:
        return {}

    def attach(self, structure) -> None:
        """The structure in the fluid (psph.coupling.structure.CoupledStructure), on every rank; unused here."""

    def loads(self, t: float, row: dict) -> None:
        """The bodies' loads of a time-series row (psph.io.body_columns names them), on every rank; unused here."""

    def resume(self, rows: list[dict]) -> None:
        """Take up the history of an earlier run (time-series rows as read from its CSV) after a restart."""
        for r in rows:
            self._history["t"].append(float(r["time"]))
            for name in self.columns:
                self._history[name].append(float(r[name]))

    def series(self, name: str) -> np.ndarray:
        """The recorded history of a column ('t' for the times)."""
        return np.array(self._history[name])

    def _catch_up(self, t, fields):
        """Record the final state if the last row is older than t (fields are all particles: local reductions)."""
        times = self._history["t"]
        if self.columns and (not times or t > times[-1]):
            self.observe(t, fields, LocalReduce)

    def metrics(self, t: float, fields: dict) -> dict[str, float]:
        return {}

    def comparison(self, t: float, fields: dict) -> list[Panel]:
        """psph against the reference for the comparison picture (psph.validation.comparison), from what
        `metrics` gets; an empty list draws no picture."""
        return []


class BodyLoadObserver(Observer):
    """An observer of the loads on the case's first body: it keeps their history (fx, fy) for `metrics`."""

    def __init__(self, case):
        super().__init__(case)
        self.body = case.bodies[0].name
        self._t, self._fx, self._fy = array("d"), array("d"), array("d")

    def loads(self, t, row):
        self._t.append(float(t))
        self._fx.append(float(row[f"{self.body}_fx"]))
        self._fy.append(float(row[f"{self.body}_fy"]))

    def resume(self, rows):
        super().resume(rows)
        for r in rows:
            if r.get(f"{self.body}_fx", "") != "":
                self.loads(float(r["time"]), r)

    def history(self):
        """(t, fx, fy) arrays of the body's loads."""
        return np.array(self._t), np.array(self._fx), np.array(self._fy)


class HydrostaticObserver(Observer):
    """Water at rest in a tank: pressure against p = rho0 |g| (surface - height), and spurious motion.

    The surface is fluid.free_surface_height if set, else the top edge of the fluid lattice (top particle
    + dp/2), as the hydrostatic start uses. Errors are relative to rho0 |g| H, H the fluid depth; speeds to
    sqrt(|g| H) and kinetic energy per unit mass to |g| H.
    """

    columns = ("max_speed", "kinetic_energy_per_mass")

    def __init__(self, case):
        super().__init__(case)
        self.axis, self.sign, self.g = _vertical(case)
        lo, hi = _lattice_box(case.fluid.blocks, case.numerics.dp)
        edges = sorted((self.sign * lo[self.axis], self.sign * hi[self.axis]))
        surface = case.fluid.free_surface_height
        self.surface = edges[1] if math.isnan(surface) else surface
        self.depth = self.surface - edges[0]

    def _row(self, t, fields, reduce):
        fluid = fields["kind"] == Kind.FLUID
        ke, mass = reduce.sum(np.array([_kinetic_energy(fields, fluid), float(np.sum(fields["mass"][fluid]))]))
        return {"max_speed": reduce.max(_local_max(_speed(fields, fluid))),
                "kinetic_energy_per_mass": ke / mass if mass > 0 else NAN}

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        case, gh = self.case, self.g * self.depth
        fluid = fields["kind"] == Kind.FLUID
        if not (gh > 0 and fluid.any()):
            return dict.fromkeys(("pressure_max_rel_error", "pressure_l2_rel_error", "pressure_rel_error_bottom",
                                  "drift_max_speed_over_sqrt_gH", "kinetic_energy_per_mass_max_over_gH"), NAN)
        height, p_num, p_exact = self._pressures(fields, fluid)
        err = (p_num - p_exact) / (case.fluid.rho0 * gh)
        bottom = height < height.min() + 0.5 * case.numerics.dp
        return {
            "pressure_max_rel_error": float(np.max(np.abs(err))),
            "pressure_l2_rel_error": float(np.sqrt(np.mean(err ** 2))),
            "pressure_rel_error_bottom": float(abs(np.mean(err[bottom]))),
            "drift_max_speed_over_sqrt_gH": _finite_or_nan(np.max(self.series("max_speed")) / math.sqrt(gh)),
            "kinetic_energy_per_mass_max_over_gH": _finite_or_nan(np.max(self.series("kinetic_energy_per_mass")) / gh),
        }

    def _pressures(self, fields, fluid):
        """Height, psph's pressure and the exact one of the selected particles."""
        rho0, num = self.case.fluid.rho0, self.case.numerics
        height = self.sign * fields["pos"][fluid, self.axis]
        p_num = _tait_pressure(fields["rho"][fluid], rho0, num.sound_speed, num.gamma)
        return height, p_num, hydrostatic_pressure(self.surface - height, rho0, self.g)

    def comparison(self, t, fields):
        fluid = fields["kind"] == Kind.FLUID
        if not (self.g * self.depth > 0 and fluid.any()):
            return []
        height, p_num, _ = self._pressures(fields, fluid)
        floor = self.surface - self.depth
        return [Panel(f"pressure at t = {t:.3g} s", r"$p\ /\ \rho_0 g H$", "height above the floor / H", (
            Curve("psph, one dot per particle", p_num / (self.case.fluid.rho0 * self.g * self.depth),
                  (height - floor) / self.depth, points=True),
            Curve(r"$\rho_0 g\,(H - y)$", np.array([1.0, 0.0]), np.array([0.0, 1.0]), reference=True)))]


class PoiseuilleObserver(Observer):
    """Start-up channel flow: walls at the fluid's lower and upper y edges, body force F = gravity[0].

    Velocity errors are relative to the steady centreline speed F L^2 / (8 nu), against the series at the
    final time and against the steady parabola.
    """

    columns = ("u_max",)

    def __init__(self, case):
        super().__init__(case)
        lo, hi = _lattice_box(case.fluid.blocks, case.numerics.dp)
        self.y0, self.L = lo[1], hi[1] - lo[1]
        self.F, self.nu = float(case.gravity[0]), case.fluid.nu

    def _row(self, t, fields, reduce):
        return {"u_max": reduce.max(_local_max(fields["vel"][fields["kind"] == Kind.FLUID, 0]))}

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        fluid = fields["kind"] == Kind.FLUID
        if not (self.nu > 0 and self.F != 0 and fluid.any()):
            return dict.fromkeys(("velocity_linf_error", "velocity_l2_error", "velocity_linf_error_steady"), NAN)
        y, u = fields["pos"][fluid, 1] - self.y0, fields["vel"][fluid, 0]
        scale = self.F * self.L ** 2 / (8.0 * self.nu)
        err = (u - poiseuille_velocity(y, t, self.L, self.nu, self.F)) / scale
        err_steady = (u - poiseuille_velocity(y, math.inf, self.L, self.nu, self.F)) / scale
        return {"velocity_linf_error": float(np.max(np.abs(err))),
                "velocity_l2_error": float(np.sqrt(np.mean(err ** 2))),
                "velocity_linf_error_steady": float(np.max(np.abs(err_steady)))}

    def comparison(self, t, fields):
        self._catch_up(t, fields)
        fluid = fields["kind"] == Kind.FLUID
        if not (self.nu > 0 and self.F != 0 and fluid.any()):
            return []
        scale = self.F * self.L ** 2 / (8.0 * self.nu)

        def exact(y, at):
            return poiseuille_velocity(y, at, self.L, self.nu, self.F) / scale

        y = np.linspace(0.0, self.L, 101)
        y_sph, u_sph = fields["pos"][fluid, 1] - self.y0, fields["vel"][fluid, 0] / scale
        profile = Panel(f"velocity profile at t = {t:.3g} s", "y / L", r"$u\ /\ u_{steady}$", (
            Curve("psph, one dot per particle", y_sph / self.L, u_sph, points=True),
            Curve("series solution (Morris et al. 1997)", y / self.L, exact(y, t), reference=True),
            Curve("steady parabola", y / self.L, exact(y, math.inf), reference=True)))
        error = Panel("psph against the series", "y / L", r"$(u - u_{series})\ /\ u_{steady}$ (%)", (
            Curve("psph, one dot per particle", y_sph / self.L, 100 * (u_sph - exact(y_sph, t)), points=True),
            Curve("series solution", np.array([0.0, 1.0]), np.zeros(2), reference=True)))
        times = self.series("t")
        at = np.linspace(0.0, times[-1], 200)
        start_up = Panel("start-up", "t (s)", r"peak $u\ /\ u_{steady}$", (
            Curve("psph, fastest particle", times, self.series("u_max") / scale),
            Curve("series solution at y = L/2", at, np.array([float(exact(0.5 * self.L, s)) for s in at]),
                  reference=True)))
        return [profile, error, start_up]


class TaylorGreenObserver(Observer):
    """2D Taylor-Green vortex on the periodic domain square: U = 1, L = its x extent, Re = U L / nu.

    The decay rate is fitted (least squares on the log) to the whole history after a start-up of
    min(0.1 L/U, 0.05 t_last), which skips the initial acoustic transient of a weakly compressible
    start yet keeps most of a short run. The energy slope is halved (it decays at 2b). Final velocity
    errors are |v - v_exact| (vector norm) relative to the current exact amplitude U e^{bt}: the mean
    (velocity_l1_error) and the maximum (velocity_linf_error) over fluid particles.
    """

    columns = ("u_max", "kinetic_energy")
    U = 1.0

    def __init__(self, case):
        super().__init__(case)
        self.origin = np.asarray(case.domain.min, dtype=float)
        self.L = case.domain.max[0] - case.domain.min[0]
        self.Re = self.U * self.L / case.fluid.nu if case.fluid.nu > 0 else math.inf

    def _row(self, t, fields, reduce):
        fluid = fields["kind"] == Kind.FLUID
        return {"u_max": reduce.max(_local_max(_speed(fields, fluid))),
                "kinetic_energy": reduce.sum(_kinetic_energy(fields, fluid))}

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        b = taylor_green_decay_rate(self.Re, self.L, self.U)
        times = self.series("t")
        t_start = min(0.1 * self.L / self.U, 0.05 * times[-1])
        b_fit = _log_slope(times, self.series("u_max"), t_start)
        b_energy = 0.5 * _log_slope(times, self.series("kinetic_energy"), t_start)
        out = {"decay_rate_error": abs(b_fit - b) / abs(b) if b else NAN,
               "decay_rate_error_energy": abs(b_energy - b) / abs(b) if b else NAN}
        fluid = fields["kind"] == Kind.FLUID
        if not fluid.any():
            return {**out, "velocity_l1_error": NAN, "velocity_linf_error": NAN}
        rel = fields["pos"][fluid, :2] - self.origin[:2]
        exact = np.stack(taylor_green_velocity(rel[:, 0], rel[:, 1], t, self.Re, self.L, self.U,
                                                  phase=LATTICE_PHASE), axis=1)
        err = np.linalg.norm(fields["vel"][fluid, :2] - exact, axis=1) / (self.U * math.exp(b * t))
        return {**out, "velocity_l1_error": float(np.mean(err)), "velocity_linf_error": float(np.max(err))}

    def comparison(self, t, fields):
        self._catch_up(t, fields)
        times, energy = self.series("t"), self.series("kinetic_energy")
        if not energy.size or energy[0] <= 0:
            return []
        exact = np.exp(taylor_green_decay_rate(self.Re, self.L, self.U) * times)
        amplitude = self.series("u_max") / self.U
        return [Panel("velocity amplitude", "t (s)", "max |v| / U", (
                    Curve("psph", times, amplitude),
                    Curve(r"exact, $e^{bt}$ with $b = -8\pi^2\nu / L^2$", times, exact, reference=True)), ylog=True),
                Panel("psph against the exact decay", "t (s)", "deviation (%)", (
                    Curve(r"velocity amplitude, $\max|v| / (U e^{bt}) - 1$", times, 100 * (amplitude / exact - 1)),
                    Curve(r"kinetic energy, $E / (E_0 e^{2bt}) - 1$", times,
                          100 * (energy / energy[0] / exact ** 2 - 1)),
                    Curve("exact", times[[0, -1]], np.zeros(2), reference=True)))]


class DamBreakObserver(Observer):
    """Collapse of the first fluid block (width a along x, on the floor) against Martin & Moyce (1952).

    The vertical axis is that of gravity. The front is the largest x of fluid particles less than a/2
    above the floor (the toe), plus dp/2, measured from the column's back wall (block min x): z, Z = z/a
    (Z = 1 at t = 0) and T = t sqrt(2 |g| / a).

    Martin & Moyce did not record the instant of release: they normalised the time of every record so that
    all pass the same T at Z = 1.44 (their section 4 and table footnote). The comparison does the same: the
    simulated time axis is shifted so that the simulated front passes Z = 1.44 when the experimental set does
    (interpolated in that set), and the shift is reported. Errors then compare Z(T), interpolated linearly in
    the recorded history, with the experimental points at 0 < T <= 2.5 that the history covers; relative to
    Z_exp.
    """

    columns = ("front_z", "front_Z", "front_T")
    T_MAX = 2.5
    Z_ALIGN = 1.44   # Martin & Moyce's normalisation point

    def __init__(self, case):
        super().__init__(case)
        dp = case.numerics.dp
        self.axis, self.sign, g = _vertical(case)
        lo, hi = _lattice_box(case.fluid.blocks[:1], dp)
        self.a = hi[0] - lo[0]
        self.back = lo[0] - 0.5 * dp
        self.floor = min(self.sign * lo[self.axis], self.sign * hi[self.axis])
        self.time_scale = math.sqrt(2.0 * g / self.a)

    def _row(self, t, fields, reduce):
        toe = (fields["kind"] == Kind.FLUID) & (self.sign * fields["pos"][:, self.axis] - self.floor < 0.5 * self.a)
        front = reduce.max(_local_max(fields["pos"][toe, 0]))
        z = front - self.back if math.isfinite(front) else NAN
        return {"front_z": z, "front_Z": z / self.a, "front_T": t * self.time_scale}

    def _front_history(self):
        T, Z = self.series("front_T"), self.series("front_Z")
        ok = np.isfinite(T) & np.isfinite(Z)
        order = np.argsort(T[ok], kind="stable")
        return T[ok][order], Z[ok][order]

    def _aligned_errors(self, a_in):
        """(Z_sim - Z_exp) / Z_exp at the covered experimental points of one Martin & Moyce set, and the shift
        of the simulated time axis (in T) that puts both through Z = 1.44 together."""
        T, Z = self._front_history()
        T_exp, Z_exp = martin_moyce(a_in)
        reached = np.flatnonzero(Z >= self.Z_ALIGN)
        if reached.size == 0 or reached[0] == 0:
            return np.array([]), NAN
        k = reached[0]
        T_sim_align = T[k - 1] + (self.Z_ALIGN - Z[k - 1]) * (T[k] - T[k - 1]) / (Z[k] - Z[k - 1])
        shift = float(np.interp(self.Z_ALIGN, Z_exp, T_exp)) - T_sim_align
        T_at = T_exp - shift
        use = (T_exp > 0) & (T_exp <= self.T_MAX) & (T_at >= T[0]) & (T_at <= T[-1])
        return (np.interp(T_at[use], T, Z) - Z_exp[use]) / Z_exp[use], shift

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        (rel, shift), (rel_small, _) = self._aligned_errors(2.25), self._aligned_errors(1.125)

        def stat(f, x):
            return float(f(x)) if x.size else NAN

        return {"surge_front_max_rel_error": stat(np.max, np.abs(rel)),
                "surge_front_mean_rel_error": stat(np.mean, np.abs(rel)),
                "surge_front_signed_mean": stat(np.mean, rel),
                "surge_front_max_rel_error_a1125": stat(np.max, np.abs(rel_small)),
                "time_origin_shift_T": shift,
                "time_origin_shift_s": shift / self.time_scale}

    def comparison(self, t, fields):
        self._catch_up(t, fields)
        T, Z = self._front_history()
        if not T.size:
            return []
        rel, shift = self._aligned_errors(2.25)
        curves = [Curve("psph, released at T = 0", T, Z)]
        title = "surge front"
        if math.isfinite(shift):   # on Martin & Moyce's own time axis, as the metrics compare
            curves.insert(0, Curve(f"psph, time shifted by {shift:+.2f} to pass Z = {self.Z_ALIGN} with the data "
                                   "(as Martin & Moyce's records)", T + shift, Z))
            title += f": max error {100 * np.max(np.abs(rel)):.1f} % at T ≤ {self.T_MAX}" if rel.size else ""
        covered = T[-1] + max(shift, 0.0) if math.isfinite(shift) else T[-1]
        for a in (2.25, 1.125):   # the points of the time the run covers
            T_exp, Z_exp = martin_moyce(a)
            near = T_exp <= covered + 0.25
            curves.append(Curve(f"Martin & Moyce (1952), a = {a} in", T_exp[near], Z_exp[near], reference=True,
                                points=True))
        return [Panel(title, r"$T = t\,\sqrt{2g/a}$", "Z = z / a", tuple(curves))]


def corrected_interpolation(case, fields, points, values):
    """values (n, k) of the fluid particles at `points` (m, dim) by a first-order corrected kernel interpolation:
    the weighted least-squares fit value + gradient . (x_j - x) with weights V_j W(x - x_j), exact for a
    linear field even where the support is cut by a wall; nan where fewer than dim + 1 fluid particles
    are in reach. Brute force over all particles: for a few dozen points at the end of a run."""
    fluid = fields["kind"] == Kind.FLUID
    pos, vol = fields["pos"][fluid], fields["mass"][fluid] / fields["rho"][fluid]
    values = np.asarray(values, dtype=float)[fluid]
    h, dim = case.h, case.dim
    kern = KERNELS[case.numerics.kernel]
    a_d = normalisation(kern, dim, h)
    weight = np.vectorize(lambda q: kernel_w(kern, q, a_d))
    out = np.full((len(points), values.shape[1]), NAN)
    for m, x in enumerate(np.asarray(points, dtype=float)):
        d = pos - x
        near = np.flatnonzero(np.einsum("ij,ij->i", d, d) < 4 * h * h)
        if near.size <= dim:
            continue
        w = vol[near] * weight(np.linalg.norm(d[near], axis=1) / h)
        basis = np.hstack([np.ones((near.size, 1)), d[near] / h])
        normal = basis.T @ (w[:, None] * basis)
        if np.linalg.cond(normal) > 1e8:
            continue
        out[m] = np.linalg.solve(normal, basis.T @ (w[:, None] * values[near]))[0]
    return out


class CavityObserver(Observer):
    """Lid-driven square cavity against Ghia, Ghia & Shin (1982) at Re = U L / nu = 100, 400 or 1000.

    The lid is the wall whose surface slides (speed U); the cavity is the fluid lattice's box, side L. At the
    end of the run the velocities on the two centre lines are interpolated (first-order corrected) at Ghia's
    points, walls excluded: the errors are max |u - u_Ghia| / U along x = L/2 and max |v - v_Ghia| / U along
    y = L/2. Other Reynolds numbers give no errors (nan). The kinetic energy per unit mass over U^2 is a
    column: flat once the flow is steady.
    """

    columns = ("kinetic_energy_per_mass",)
    RE_TOLERANCE = 0.01

    def __init__(self, case):
        super().__init__(case)
        self.lo, hi = _lattice_box(case.fluid.blocks, case.numerics.dp)
        self.L = float(hi[0] - self.lo[0])
        lids = [w for w in case.walls if w.surface_velocity]
        self.U = math.hypot(*lids[0].surface_velocity) if lids else NAN
        self.re = self.U * self.L / case.fluid.nu if case.fluid.nu > 0 else math.inf
        near = [r for r in GHIA_REYNOLDS if abs(self.re - r) <= self.RE_TOLERANCE * r]
        self.ghia = ghia_cavity(near[0]) if near else None

    def _row(self, t, fields, reduce):
        fluid = fields["kind"] == Kind.FLUID
        ke, mass = reduce.sum(np.array([_kinetic_energy(fields, fluid), float(np.sum(fields["mass"][fluid]))]))
        return {"kinetic_energy_per_mass": ke / mass / self.U ** 2 if mass > 0 else NAN}

    def _centre_line(self, fields, s, along):
        """The velocity component along the other axis, over U, at the points s (over L) of the centre line that
        runs along axis `along` (1: x = L/2, u; 0: y = L/2, v)."""
        pts = np.empty((len(s), 2))
        pts[:, along], pts[:, 1 - along] = s, 0.5
        comp = 1 - along
        sph = corrected_interpolation(self.case, fields, self.lo[:2] + self.L * pts, fields["vel"][:, comp:comp + 1])
        return sph[:, 0] / self.U

    def centre_lines(self, fields):
        """((y/L, u/U, Ghia's u/U) on x = L/2, (x/L, v/U, Ghia's v/U) on y = L/2) at Ghia's points inside the
        cavity; None without a reference."""
        if self.ghia is None:
            return None
        lines = []
        for (s, ref), along in zip(self.ghia, (1, 0)):
            inside = (s > 0) & (s < 1)
            lines.append((s[inside], self._centre_line(fields, s[inside], along), ref[inside]))
        return tuple(lines)

    def comparison(self, t, fields):
        if self.ghia is None or not (fields["kind"] == Kind.FLUID).any():
            return []
        s = np.linspace(0.01, 0.99, 99)
        re = f"Ghia et al. (1982), Re = {self.re:.0f}"
        (gy, gu), (gx, gv) = self.ghia
        return [Panel(f"u on the vertical centre line, t = {t:.3g} s", "u / U", "y / L", (
                    Curve("psph", self._centre_line(fields, s, 1), s),
                    Curve(re, gu, gy, reference=True, points=True))),
                Panel(f"v on the horizontal centre line, t = {t:.3g} s", "x / L", "v / U", (
                    Curve("psph", s, self._centre_line(fields, s, 0)),
                    Curve(re, gx, gv, reference=True, points=True)))]

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        lines = self.centre_lines(fields)
        errors = [NAN, NAN] if lines is None else [_finite_or_nan(np.max(np.abs(sph - ref))) for _, sph, ref in lines]
        return {"reynolds": self.re, "u_centre_line_max_error": errors[0], "v_centre_line_max_error": errors[1]}


OBSERVERS = {"none": Observer, "hydrostatic": HydrostaticObserver, "poiseuille": PoiseuilleObserver,
             "taylor_green": TaylorGreenObserver, "dam_break": DamBreakObserver,
             "cavity": CavityObserver}


# observers in modules of their own (which build on this one), imported when a case asks for them
OBSERVER_MODULES = {"channel": ("channel", "ChannelObserver"), "wind_tunnel": ("wind_tunnel", "WindTunnelObserver"),
                    "turek_hron_cfd": ("turek_hron_cfd", "TurekHronCfdObserver"),
                    "thin_plate": ("thin_plate", "ThinPlateObserver"),
                    "elastic_plate": ("elastic_plate", "ElasticPlateObserver"),
                    "membrane_column": ("membrane_column", "MembraneColumnObserver"),
                    "elastic_gate": ("elastic_gate", "ElasticGateObserver"),
                    "turek_hron_fsi": ("turek_hron_fsi", "TurekHronFsiObserver"),
                    "clapping_wing": ("clapping_wing", "ClappingWingObserver")}


def make_observer(case) -> Observer:
    """The observer for `case.case.validation`."""
    kind = case.case.validation
    if kind in OBSERVER_MODULES:
        module, name = OBSERVER_MODULES[kind]
        return getattr(importlib.import_module(f"psph.validation.{module}"), name)(case)
    if kind not in OBSERVERS:
        raise ValueError(f"no observer for validation {kind!r}; known: {', '.join(OBSERVERS)}")
    return OBSERVERS[kind](case)
