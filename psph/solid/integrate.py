"""Implicit time integration and static equilibrium of a Structure, by Newton's method on the free dofs.

HHT-alpha (Hilber, Hughes & Taylor 1977): with alpha in [-1/3, 0], beta = (1 - alpha)^2 / 4 and
gamma = 1/2 - alpha, the balance M a_{n+1} + (1 + alpha) r(u_{n+1}) - alpha r(u_n) = 0, r = f_int + C v - f_ext,
is second order and unconditionally stable; alpha = 0 is the trapezoidal Newmark rule, which conserves the
energy of a linear system, and alpha < 0 damps the highest frequencies. Rayleigh damping C = a0 M + a1 K0
uses the tangent at the reference state.

Energy balance: with R the reaction at the constrained dofs (the residual of the step's balance there), the
work R . du of the supports and of a prescribed drive is summed by the trapezoidal rule into `boundary_work`;
kinetic + strain energy - dead-load work + damping work - boundary work then stays constant: exactly for a
linear structure and alpha = 0, otherwise up to the trapezoidal rule's error on the nonlinear internal forces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from psph.errors import SimulationDiverged
from psph.solid.beam2d import CorotationalBeam2D, beam_forces
from psph.solid.sparse import BandedLU, band_solve, half_bandwidth


@dataclass(frozen=True)
class NewtonSettings:
    tolerance: float = 1e-9     # on |R| relative to the force scale of the step
    max_iterations: int = 25
    step_tolerance: float = 1e-11   # or on the largest correction relative to the structure's size
    reuse_tangent: bool = False     # modified Newton: keep the factorised Jacobian across iterations and steps
    refresh_after: int = 4          # ... and refresh it when a step needs more iterations than this


# how far dt may move from the dt a kept factorisation was formed at (relative) before it is formed anew: beyond
# about 0.5 % a beam's modified Newton needs more iterations than refresh_after allows (measured), and the
# factorisation would be dropped after the step anyway
KEPT_DT_CHANGE = 0.005

# how often full Newton halves a correction that raised the residual
MAX_HALVINGS = 12
ROUNDOFF_RESIDUAL = 100.0   # ... above this many times Newton's tolerance

# the widest band (entries within this of the diagonal) factorised as a band rather than by SuperLU: a planar beam
# chain numbered node by node has 5
MAX_BANDWIDTH = 16


class Newmark:
    """State u, v, a (n_dof,) of a structure advanced by HHT-alpha steps of size dt."""

    def __init__(self, structure, dt: float, alpha: float = 0.0, rayleigh=(0.0, 0.0),
                 newton: NewtonSettings = NewtonSettings(), t0: float = 0.0, u0=None, v0=None, a0=None):
        """u0, v0: the initial displacement and velocity (default rest, with the prescribed dofs in place); a0 the
        initial acceleration of the prescribed dofs (a drive's; default zero: a mismatch rings in their reaction
        under the trapezoidal rule). The free dofs' comes from the balance at t0."""
        if not -1.0 / 3.0 <= alpha <= 0.0:
            raise ValueError("HHT alpha must lie in [-1/3, 0]")
        self.s, self.dt, self.alpha, self.newton = structure, dt, alpha, newton
        self.beta, self.gamma = (1 - alpha) ** 2 / 4, 0.5 - alpha
        self.t = t0
        n = structure.n_dof
        self.u = np.zeros(n) if u0 is None else np.array(u0, dtype=float)
        self.v = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
        self.a = np.zeros(n) if a0 is None else np.array(a0, dtype=float)
        self.u[structure.fixed] = structure.prescribed(t0)
        self._lu = None
        self._tangent_at = None     # (u, dt) of the factorised Jacobian, to rebuild it on restore
        self.factorisations = 0
        f_int, k0, self.strain_energy = structure.internal(self.u, want_tangent=True)
        a0, a1 = rayleigh
        self._k0 = k0 if a1 else None
        self._a0, self._a1 = a0, a1
        self._beam = _banded_beam(structure, k0) if not a1 else None
        free = structure.free
        self._free_dofs = np.flatnonzero(free)
        self._undamped = np.zeros(n)   # the damping force without damping, read-only
        self._r_old = f_int + self._damping(self.u, self.v) - structure.external(t0)
        self.a[free] = -self._r_old[free] / structure.mass[free]
        self._reaction = (structure.mass * self.a + self._r_old)[structure.fixed]
        self.dissipated = 0.0
        self.boundary_work = 0.0
        self.iterations = 0

    def _damping(self, u, v):
        """Rayleigh damping C v plus the parts' own velocity-dependent forces (a contact's) at (u, v)."""
        own = self.s.damping(u, v)
        if not (self._a0 or self._a1):
            return self._undamped if own is None else own
        c = self._a0 * self.s.mass * v
        if self._a1:
            free = self.s.free
            c[free] += self._a1 * (self._k0 @ v[free])
        return c if own is None else c + own

    def step(self) -> int:
        """One step; returns the Newton iterations it took. Raises SimulationDiverged if Newton fails (with a
        kept tangent: after one more try with full Newton)."""
        if not self.newton.reuse_tangent:
            return self._solve_step(reuse=False)
        try:
            return self._solve_step(reuse=True)
        except SimulationDiverged:
            return self._solve_step(reuse=False)

    def advance(self, dt: float, max_dt: float | None = None) -> tuple[int, bool]:
        """Steps over dt: one, or as many equal ones as max_dt or a contact (a part's step_limit) asks; returns
        their count and whether the step length changed (a new factorisation)."""
        limits = [p.step_limit(self.u, self.v, dt) for p in self.s.parts if hasattr(p, "step_limit")]
        limit = min([max_dt or math.inf] + limits)
        n = 1 if limit == math.inf else max(1, math.ceil(dt / limit * (1 - 1e-12)))
        changed = self.set_dt(dt / n)
        for _ in range(n):
            self.step()
        return n, changed

    def _solve_step(self, reuse: bool) -> int:
        s = self.s
        t1 = self.t + self.dt
        f_ext = s.external(t1)
        u, scale = _predict(self.u, self.v, self.a, self.dt, self.beta, f_ext, self._r_old, s.mass, self._free_dofs)
        u[s.fixed] = s.prescribed(t1)
        norm_before = np.inf
        res = np.empty(len(self._free_dofs))
        start = None   # where full Newton's last correction started
        for it in range(1, self.newton.max_iterations + 1):
            fresh = self._lu is None or not reuse
            a, v, r_new, k, energy, norm, corrected = self._iterate(u, f_ext, fresh, res)
            halvings = 0
            while (start is not None and not norm <= norm_before and halvings < MAX_HALVINGS
                   and not norm <= ROUNDOFF_RESIDUAL * self.newton.tolerance * scale):
                # full Newton overshot (a contact that switches on within the step): back along its correction
                # (not for a residual's round-off wobble near convergence)
                u = start + 0.5 * (u - start)
                a, v, r_new, k, energy, norm, corrected = self._iterate(u, f_ext, fresh, res)
                halvings += 1
            if not math.isfinite(norm) or (reuse and norm > norm_before):
                break   # diverging (a kept tangent: let full Newton take the step)
            norm_before = norm
            if norm <= self.newton.tolerance * scale and it > 1:
                return self._accept(t1, u, v, a, r_new, energy, it)
            if corrected is None:
                if fresh:
                    self._factorise(u.copy(), k)
                corrected = _corrected(u, self._free_dofs, self._lu.solve(-res))
            if not reuse:
                start = u.copy()
            u, du_max = corrected
            if du_max <= self.newton.step_tolerance * s.size:
                a, v, r_new, _, energy, _, _ = self._iterate(u, f_ext, False, res)
                return self._accept(t1, u, v, a, r_new, energy, it)
        raise SimulationDiverged(f"the structure's Newton iteration did not converge at t = {t1:.6g} s "
                                 f"(residual {np.linalg.norm(res):.3g} against force scale {scale:.3g}); "
                                 "likely cause: a time step too large for the deformation, or an unstable load; "
                                 "try a smaller solid_numerics.dt")

    def _iterate(self, u, f_ext, fresh, res):
        """At the step's end displacement u: Newmark's acceleration and velocity, r_new = f_int + C v - f_ext, the
        HHT balance on the free dofs into res and its norm (not finite if res is not), the free-free tangent if
        fresh (else None), the strain energy, and (u corrected, largest |correction|) by the kept factorisation for
        a lone beam with a BandedLU: one numba call then (else None, for the caller to solve)."""
        args = (u, self.u, self.v, self.a, self.dt, self.beta, self.gamma)
        lu = self._lu
        if not fresh and isinstance(lu, BandedLU):
            b = self._beam
            a, v, r_new, energy, norm, u_next, du_max = _beam_iteration(
                b.conn, b.X, b.length0, b.direction0, b.EA, b.EI, b.dofs, b._f, b._k, b._w, *args,
                f_ext, self.s.mass, self._r_old, self.alpha, self._a0, self._free_dofs, lu.band, lu.b, res)
            return a, v, r_new, None, energy, norm, (u_next, du_max)
        a, v = np.empty_like(u), np.empty_like(u)
        _kinematics(*args, a, v)
        f_int, k, energy = self.s.internal(u, want_tangent=fresh)
        r_new = np.empty_like(u)
        norm = _balance(f_int, self._damping(u, v), f_ext, self.s.mass, a, self._r_old, self.alpha, self._free_dofs,
                        r_new, res)
        return a, v, r_new, k, energy, norm, None

    def _jacobian(self, k, dt):
        """dR/du on the free dofs at step dt: (1 + alpha) (K + gamma / (beta dt) C) + M / (beta dt^2)."""
        be, al = self.beta, self.alpha
        m = self.s.mass[self.s.free]
        jac = (1 + al) * k + sp.diags(m / (be * dt * dt))
        if self._a0 or self._a1:
            c = self._a0 * sp.diags(m) + (self._a1 * self._k0 if self._a1 else 0)
            jac = jac + (1 + al) * self.gamma / (be * dt) * c
        own = self.s.damping_tangent(self.gamma / (be * dt)) if self.s.damped_parts else None   # a contact's
        if own is not None:
            jac = jac + (1 + al) * own
        return jac

    def _accept(self, t1, u, v, a, r_new, energy, iterations):
        if self._a0 or self._a1 or self.s.damped_parts:  # trapezoidal work of the damping forces over the step
            self.dissipated += float(0.5 * (self._damping(u, v) + self._damping(self.u, self.v)) @ (u - self.u))
        self._reaction, work = _reaction(self.s.mass, a, r_new, self._r_old, self.alpha, self.s.fixed, u, self.u,
                                         self._reaction)
        self.boundary_work += work
        self.t, self.u, self.v, self.a = t1, u, v, a
        self._r_old, self.strain_energy = r_new, energy
        self.iterations = iterations
        if iterations > self.newton.refresh_after:
            self._lu = None   # converging slowly: the kept tangent has aged
        return iterations

    @property
    def reaction(self) -> np.ndarray:
        """The supports' forces on the structure at its constrained dofs (structure.fixed), at the current step: the
        balance M a + (1 + alpha) r_new - alpha r_old there (a reaction, or the drive's force on a driven root)."""
        return self._reaction

    def kinetic_energy(self) -> float:
        return 0.5 * float(self.s.mass @ (self.v * self.v))

    def _factorise(self, u, k, dt=None):
        """Factorise the Jacobian of tangent k, formed at displacement u and step dt (default: the current one;
        both kept, to rebuild it on a restore)."""
        dt = self.dt if dt is None else dt
        jac = self._jacobian(k, dt)
        lu = BandedLU(jac) if self._beam is not None else None
        self._lu = lu if lu is not None and lu.ok else spla.splu(jac.tocsc())
        self._tangent_at = (u, dt)
        self.factorisations += 1

    # -- state, for a changing step and for checkpoints ----------------------------------------------------
    _ARRAYS = ("u", "v", "a", "_r_old", "_reaction")
    _NUMBERS = ("t", "strain_energy", "dissipated", "boundary_work", "iterations")

    def set_dt(self, dt: float) -> bool:
        """Take steps of dt from now on (the state u, v, a, t carries over unchanged); returns whether dt changed.
        The Jacobian depends on dt: a kept factorisation (reuse_tangent) stays while dt is within
        KEPT_DT_CHANGE of the dt it was formed at (modified Newton converges with it, a little more slowly, as
        with a tangent formed at another displacement), and is dropped beyond."""
        if dt == self.dt:
            return False
        self.dt = dt
        if self._tangent_at is None or abs(dt / self._tangent_at[1] - 1.0) > KEPT_DT_CHANGE:
            self._lu = self._tangent_at = None
        return True

    def load_changed(self, jump: np.ndarray) -> None:
        """The external load (n_dof,) jumped by `jump` at the current time (the coupling's nodal forces changed):
        re-balance the start of the next step under the new load, the acceleration jumping with it while u and v
        stay, so that a load held over a step acts over all of it (impulse F dt) rather than half of it (the
        trapezoidal rule on the old and the new load)."""
        s = self.s
        self._r_old = self._r_old - jump
        self.a = self.a.copy()
        self.a[s.free] += jump[s.free] / s.mass[s.free]
        self._reaction = self._reaction - jump[s.fixed]

    def state(self) -> dict:
        """Everything the next step depends on, as copies (numpy arrays and numbers): set_state of it continues
        bit for bit, also in a fresh integrator of the same structure and settings. A kept tangent (modified
        Newton) is stored as the displacement and dt it was formed at, and refactorised by set_state."""
        d = {k.lstrip("_"): getattr(self, k).copy() for k in self._ARRAYS}
        d.update({k: getattr(self, k) for k in self._NUMBERS})
        if self.newton.reuse_tangent and self._lu is not None:
            d["tangent_u"], d["tangent_dt"] = self._tangent_at[0].copy(), self._tangent_at[1]
        return d

    def set_state(self, state: dict) -> None:
        """Continue from state() (of this or an equal integrator). The step stays this integrator's dt; a kept
        tangent formed at another dt is dropped, as set_dt would."""
        for k in self._ARRAYS:
            setattr(self, k, np.array(state[k.lstrip("_")], dtype=float))
        for k in self._NUMBERS:
            setattr(self, k, int(state[k]) if k == "iterations" else float(state[k]))
        self._lu = self._tangent_at = None
        kept_dt = float(state.get("tangent_dt", 0.0))
        if (self.newton.reuse_tangent and "tangent_u" in state and kept_dt > 0
                and abs(self.dt / kept_dt - 1.0) <= KEPT_DT_CHANGE):
            u = np.array(state["tangent_u"], dtype=float)
            self._factorise(u, self.s.internal(u, want_tangent=True)[1], kept_dt)


# the Newton iteration's vector work in numba: a few dozen numpy calls an iteration cost more than the structure's
# elements (each kernel keeps the numpy expressions' order of operations, so the bits are theirs)
@numba.njit(cache=True)
def _kinematics(u, u0, v0, a0, dt, be, ga, a, v):
    """a = (u - u0 - dt v0) / (beta dt^2) - (1 / (2 beta) - 1) a0, v = v0 + dt ((1 - gamma) a0 + gamma a)."""
    c = be * dt * dt
    c0 = 0.5 / be - 1.0
    for i in range(u.shape[0]):
        a[i] = (u[i] - u0[i] - dt * v0[i]) / c - c0 * a0[i]
        v[i] = v0[i] + dt * ((1 - ga) * a0[i] + ga * a[i])


@numba.njit(cache=True)
def _predict(u0, v0, a0, dt, be, f_ext, r_old, m, free_dofs):
    """The predictor u0 + dt v0 + dt^2 (1/2 - beta) a0 (a_{n+1} = 0), and the step's force scale: the largest norm
    on the free dofs of the loads, the internal or the inertial forces."""
    u = u0 + dt * v0 + dt * dt * (0.5 - be) * a0
    loads = internal = inertial = 0.0
    for i in free_dofs:
        loads += f_ext[i] * f_ext[i]
        internal += r_old[i] * r_old[i]
        inertial += (m[i] * a0[i]) ** 2
    return u, max(math.sqrt(loads), math.sqrt(internal), math.sqrt(inertial), 1e-300)


@numba.njit(cache=True)
def _balance(f_int, damping, f_ext, m, a, r_old, al, free_dofs, r_new, res):
    """r_new = f_int + C v - f_ext, and res the HHT balance M a + (1 + alpha) r_new - alpha r_old on the free dofs;
    returns the norm of res."""
    for i in range(f_int.shape[0]):
        r_new[i] = f_int[i] + damping[i] - f_ext[i]
    total = 0.0
    for j in range(free_dofs.shape[0]):
        res[j] = _hht(m, a, r_new, r_old, al, free_dofs[j])
        total += res[j] * res[j]
    return math.sqrt(total)


@numba.njit(cache=True)
def _reaction(m, a, r_new, r_old, al, fixed, u, u0, reaction0):
    """The reaction at the constrained dofs (the HHT balance there) at the end of the step from u0 to u, and the
    supports' work over it by the trapezoidal rule from the reaction at its start, reaction0."""
    reaction = np.empty(fixed.shape[0])
    work = 0.0
    for j in range(fixed.shape[0]):
        i = fixed[j]
        reaction[j] = _hht(m, a, r_new, r_old, al, i)
        work += 0.5 * (reaction[j] + reaction0[j]) * (u[i] - u0[i])
    return reaction, work


@numba.njit(cache=True)
def _hht(m, a, r_new, r_old, al, i):
    """The HHT balance M a + (1 + alpha) r_new - alpha r_old at dof i."""
    return m[i] * a[i] + (1 + al) * r_new[i] - al * r_old[i]


@numba.njit(cache=True)
def _corrected(u, free_dofs, du):
    """A copy of u with the correction du (on the free dofs) added, and the largest |du| (NaN if any is)."""
    out = u.copy()
    largest = 0.0
    for j in range(free_dofs.shape[0]):
        out[free_dofs[j]] += du[j]
        d = abs(du[j])
        if d > largest or d != d:   # a NaN stays: no step tolerance is met by it
            largest = d
    return out, largest


def _banded_beam(structure, k0):
    """The structure's planar beam if it is its only element set and its tangent k0 is banded: its Jacobian is then
    a BandedLU, and a Newton iteration with it kept one numba call (_beam_iteration), where the generic calls
    (Structure.internal, SuperLU) cost the coupled step of a flag or gate several times its arithmetic."""
    parts = structure.parts
    if len(parts) == 1 and isinstance(parts[0], CorotationalBeam2D) and half_bandwidth(k0) <= MAX_BANDWIDTH:
        return parts[0]
    return None


@numba.njit(cache=True)
def _beam_iteration(conn, X, length0, direction0, EA, EI, dofs, f_el, k_el, energy_el,
                    u, u0, v0, a0, dt, be, ga, f_ext, m, r_old, al, mass_damping, free_dofs, band, b, res):
    """Newmark._iterate for a structure made of one CorotationalBeam2D (with mass-proportional damping only) and a
    kept BandedLU (band, b): the kinematics, the beam's forces summed over its elements, the balance into res, and
    the correction; returns a, v, r_new, the strain energy, |res|, the corrected u and the largest correction."""
    n = u.shape[0]
    a, v = np.empty(n), np.empty(n)
    _kinematics(u, u0, v0, a0, dt, be, ga, a, v)
    beam_forces(conn, X, u.reshape((-1, 3)), length0, direction0, EA, EI, False, f_el, k_el, energy_el)
    f_int = np.zeros(n)
    for e in range(dofs.shape[0]):
        for j in range(dofs.shape[1]):
            f_int[dofs[e, j]] += f_el[e, j]
    r_new = np.empty(n)
    norm = _balance(f_int, mass_damping * m * v, f_ext, m, a, r_old, al, free_dofs, r_new, res)
    du = -res
    band_solve(band, b, du)
    u_next, du_max = _corrected(u, free_dofs, du)
    return a, v, r_new, energy_el.sum(), norm, u_next, du_max


def solve_static(structure, load_steps: int = 10, newton: NewtonSettings = NewtonSettings(), load_scale: float = 1.0):
    """Equilibrium f_int(u) = f_ext under the full load (times load_scale), reached in equal load increments.
    Returns the displacement (n_dof,) and the strain energy."""
    s = structure
    free = s.free
    u = np.zeros(s.n_dof)
    u[s.fixed] = s.prescribed(0.0)
    f_full = load_scale * s.external(0.0)
    for k in range(1, load_steps + 1):
        f_ext = f_full * k / load_steps
        scale = max(np.linalg.norm(f_ext[free]), 1e-300)
        for it in range(newton.max_iterations):
            f_int, kmat, energy = s.internal(u, want_tangent=True)
            res = (f_int - f_ext)[free]
            if np.linalg.norm(res) <= newton.tolerance * scale:
                break
            du = spla.spsolve(kmat.tocsc(), -res)
            u[free] += du
            if np.max(np.abs(du)) <= newton.step_tolerance * s.size:
                break
        else:
            raise SimulationDiverged(f"static Newton iteration did not converge at load step {k} of {load_steps} "
                                     f"(residual {np.linalg.norm(res):.3g}); try more solid_numerics.load_steps")
    return u, energy
