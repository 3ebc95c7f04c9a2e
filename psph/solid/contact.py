"""The clap: penalty contact of a wing with its mirror image across a plane, the partner of a symmetric pair.

Each node is a sphere of radius R (the rods' radius) that meets its own mirror image when it comes nearer the
plane n . x = c than R. Their overlap is delta = 2 (R - d), d = n . x - c the node's distance from the plane,
and the normal force on the node, along n, is Hertz's with the damping of Tsuji, Tanaka & Ishida (1992), the
form of Chrono's SMC contact that the reference study used:
    F = K delta^(3/2) + zeta sqrt(K m*) delta^(1/4) d(delta)/dt, clamped at 0 (contact pushes, never pulls),
    K = 4/3 E* sqrt(R*),
with E* = E / (2 (1 - nu^2)), R* = R / 2 and m* = m / 2 for two equal spheres of the same material (the node
and its image). In units of the contact's own scales the overlap obeys y'' = -y^(3/2) - zeta y^(1/4) y', so the
restitution coefficient (rebound over approach speed) depends on zeta alone, at any speed, mass or stiffness;
`damping_ratio` finds the zeta of the restitution asked for by integrating that equation. (Chrono's closed form,
zeta = -sqrt(5) ln e / sqrt(ln^2 e + pi^2), is close for e near 1 but gives e = 0.15 when asked for 0.001.)
The elastic part is an element set of psph.solid.structure (force, tangent, and energy K delta^(5/2) / 5, the
work of the force on the node: half the pair's); the damping part depends on the velocity and enters the
integrator with the structure's other damping forces (`damping`, and its tangent `damping_tangent` in Newton's
Jacobian). There is no friction against the
image: it slides with the node (its velocity along the plane is the node's), so the two never slip on each other.
"""

from __future__ import annotations

import functools
import math

import numpy as np


# the contact's time scale is taken at an approach speed of at least this, m/s (slower ones last longer)
MIN_CONTACT_SPEED = 0.01
STEPS_PER_CONTACT_SCALE = 30
RELAX_STEPS = 10   # ... and a third of the damping's relaxation time (30 / 10)


class MirrorContact:
    def __init__(self, X, nodal_mass, dofs_per_node: int, plane_point, plane_normal, radius: float,
                 youngs_modulus: float, poisson_ratio: float, restitution: float, nodes=None):
        """X (n, 3) the structure's reference positions, nodal_mass (n,) its nodes' translational masses; nodes
        the ones that make contact (default all; a driven node follows its drive whatever touches it)."""
        if not 0.0 < restitution <= 1.0:
            raise ValueError("the restitution coefficient must lie in (0, 1]")
        nodes = np.arange(len(X)) if nodes is None else np.asarray(nodes, dtype=np.int64)
        self.nodes = nodes
        self.X = np.asarray(X, dtype=float)[nodes]
        nodal_mass = np.asarray(nodal_mass, dtype=float)[nodes]
        n = np.asarray(plane_normal, dtype=float)
        self.normal = n / np.linalg.norm(n)
        self.offset = float(self.normal @ np.asarray(plane_point, dtype=float))
        self.radius = float(radius)
        self.e_star = youngs_modulus / (2.0 * (1.0 - poisson_ratio ** 2))
        self.r_star = 0.5 * self.radius
        self.m_star = 0.5 * np.asarray(nodal_mass, dtype=float)
        self.hertz = 4.0 / 3.0 * self.e_star * math.sqrt(self.r_star)
        self.zeta = damping_ratio(restitution)
        count = len(self.X)
        self.dofs = (dofs_per_node * nodes[:, None] + np.arange(3)).astype(np.int64)
        self._stride = dofs_per_node
        self._f = np.zeros((count, 3))
        self._k = np.zeros((count, 3, 3))
        # d(push)/d(d delta/dt) and d(push)/d(delta) of each node's damping push at the last damping()
        self._gain, self._slope = np.zeros(count), np.zeros(count)

    def _translations(self, u) -> np.ndarray:
        """The contact nodes' displacements (or velocities) (n, 3) from a dof vector."""
        return u.reshape(-1, self._stride)[self.nodes, :3]

    def mass_vector(self, n_dof):
        return np.zeros(n_dof)

    def distances(self, u) -> np.ndarray:
        """Each node's distance from the plane (n,), positive on the side the normal points to."""
        x = self.X + self._translations(u)
        return x @ self.normal - self.offset

    def overlaps(self, u) -> np.ndarray:
        return np.maximum(2.0 * (self.radius - self.distances(u)), 0.0)

    def evaluate(self, u, want_tangent):
        """The elastic Hertz part as internal forces -F n on the nodes, its tangent 2 dF/d(delta) n n^T and its
        energy."""
        delta = self.overlaps(u)
        root = np.sqrt(delta)
        self._f[:] = -(self.hertz * root * delta)[:, None] * self.normal
        if want_tangent:
            stiffness = 2.0 * (1.5 * self.hertz * root)   # d delta / d(n . u) = -2
            self._k[:] = stiffness[:, None, None] * np.outer(self.normal, self.normal)
        energy = float(np.sum(0.2 * self.hertz * root * delta * delta))   # the wing's half of the pair's
        return self._f, (self._k if want_tangent else None), energy

    def damping(self, u, v, n_dof: int) -> np.ndarray:
        """The damping part (n_dof,) as internal forces, limited so that the whole normal force stays >= 0."""
        delta = self.overlaps(u)
        out = np.zeros(n_dof)
        self._gain[:] = 0.0
        self._slope[:] = 0.0
        touching = delta > 0.0
        if not touching.any():
            return out
        d = delta[touching]
        gain = self.zeta * np.sqrt(self.hertz * self.m_star[touching]) * d ** 0.25
        rate = -2.0 * (self._translations(v)[touching] @ self.normal)     # d(delta)/dt
        elastic = self.hertz * np.sqrt(d) * d
        push = np.maximum(gain * rate, -elastic)
        free = gain * rate > -elastic
        self._gain[touching] = np.where(free, gain, 0.0)
        self._slope[touching] = np.where(free, 0.25 * gain * rate / d, -1.5 * self.hertz * np.sqrt(d))
        out[self.dofs[touching].ravel()] = (-push[:, None] * self.normal).ravel()
        return out

    def damping_tangent(self, rate_per_displacement: float) -> np.ndarray:
        """d(damping force)/du (nel, 3, 3) at the last damping() call, the velocity following the displacement
        at dv/du = rate_per_displacement (Newmark's gamma / (beta dt)): through the overlap and its rate,
        d delta / du = -2 n."""
        coefficient = 2.0 * (self._slope + self._gain * rate_per_displacement)
        return coefficient[:, None, None] * np.outer(self.normal, self.normal)

    def step_limit(self, u, v, dt: float) -> float:
        """The longest step that resolves the contacts of the next dt: a 30th of the contact time scale
        (m* / (K sqrt(v)))^(2/5) of each node touching, or coming within reach of its image over dt (the rebound
        of e = 0.001 is within 1 % so, and far too large at a third); inf if none is near."""
        d = self.distances(u)
        closing = np.maximum(-(self._translations(v) @ self.normal), 0.0)
        near = d - self.radius < 2.0 * closing * dt + 1e-3 * self.radius
        if not near.any():
            return math.inf
        speed = np.maximum(2.0 * closing[near], MIN_CONTACT_SPEED)
        scale = (self.m_star[near] / (self.hertz * np.sqrt(speed))) ** 0.4
        # in contact, also its local period sqrt(m* / (K sqrt(delta))): the approach speed falls to nothing
        # at the deepest point, where the rebound is decided
        delta = np.maximum(2.0 * (self.radius - d[near]), 1e-300)
        m = self.m_star[near]
        local = np.sqrt(m / (self.hertz * np.sqrt(delta)))
        # and the damping's relaxation time m* / gain: the trapezoidal rule rings on a decay it steps over
        relax = m / np.maximum(self.zeta * np.sqrt(self.hertz * m) * delta ** 0.25, 1e-300)
        return float(np.minimum(np.minimum(scale, local), RELAX_STEPS * relax).min()) / STEPS_PER_CONTACT_SCALE


@functools.lru_cache(maxsize=16)
def damping_ratio(restitution: float) -> float:
    """The zeta of y'' = -y^(3/2) - zeta y^(1/4) y' (clamped where the force would pull) whose rebound from
    y = 0, y' = 1 leaves at speed `restitution`."""
    if restitution >= 1.0:
        return 0.0
    from scipy.optimize import brentq

    return brentq(lambda z: math.log(_rebound(z)) - math.log(restitution), 0.0, 1e4, xtol=1e-9, rtol=1e-9)


def _rebound(zeta: float) -> float:
    """The speed at which the dimensionless contact ends (the overlap back at zero, or the force at zero)."""
    from scipy.integrate import solve_ivp

    def force(y, rate):
        y = max(y, 0.0)
        return y ** 1.5 + zeta * y ** 0.25 * rate

    def rhs(t, s):
        return [s[1], -max(force(*s), 0.0)]

    def apart(t, s):
        return s[0]

    def released(t, s):
        return force(*s) if t > 1e-9 else 1.0

    for event in (apart, released):
        event.terminal, event.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1e3), [0.0, 1.0], method="LSODA", events=(apart, released), rtol=1e-10, atol=1e-13)
    return max(-float(sol.y[1, -1]), 1e-300)
