"""Corotational Euler-Bernoulli beams in the plane: three dofs per node (u_x, u_y, theta).

Each element follows its chord: with the reference length L0 and chord angle b0, and the current length l
and chord rotation a (the angle from the reference to the current chord), the local deformations are the
stretch u = l - L0 and the end rotations t_k = theta_k - a. They carry the linear beam forces
N = EA u / L0, M1 = EI (4 t1 + 2 t2) / L0, M2 = EI (2 t1 + 4 t2) / L0, and with c, s the current chord
direction, r = (-c, -s, 0, c, s, 0) and z = (s, -c, 0, -s, c, 0),
    f = B^T q,   B = [r; e3 - z / l; e6 - z / l],
    K = B^T D B + N / l z z^T + (M1 + M2) / l^2 (r z^T + z r^T)
(Crisfield, Non-linear Finite Element Analysis of Solids and Structures, vol. 1, ch. 7). Large rotations are
exact in the limit of short elements; the strain stays small.
"""

from __future__ import annotations

import math

import numba
import numpy as np


class CorotationalBeam2D:
    """A chain (or any graph) of two-node beam elements over nodes with dofs (u_x, u_y, theta)."""

    dofs_per_node = 3

    def __init__(self, X, conn, youngs_modulus, area, second_moment, density):
        self.conn = np.ascontiguousarray(conn, dtype=np.int64)
        d = X[self.conn[:, 1]] - X[self.conn[:, 0]]
        self.length0 = np.hypot(d[:, 0], d[:, 1])
        if np.any(self.length0 <= 0):
            raise ValueError("a beam element has zero length")
        self.direction0 = d / self.length0[:, None]   # the reference chords' (cos, sin)
        self.EA, self.EI = youngs_modulus * area, youngs_modulus * second_moment
        self.rho_A, self.rho_I = density * area, density * second_moment
        self.n_nodes = len(X)
        self.X = np.asarray(X, dtype=float)
        self.dofs = (3 * self.conn[:, :, None] + np.arange(3)).reshape(len(conn), 6)
        self._f = np.empty((len(conn), 6))
        self._k = np.empty((len(conn), 6, 6))
        self._w = np.empty(len(conn))

    def mass_vector(self, n_dof):
        """Half of each element's mass on its end nodes, and half its rotary inertia rho I L0 on the rotations."""
        m = np.zeros(n_dof)
        for end in (0, 1):
            base = 3 * self.conn[:, end]
            half = 0.5 * self.length0
            np.add.at(m, base, self.rho_A * half)
            np.add.at(m, base + 1, self.rho_A * half)
            np.add.at(m, base + 2, self.rho_I * half)
        return m

    def vtk_cells(self):
        return "line", self.conn

    def evaluate(self, u, want_tangent):
        beam_forces(self.conn, self.X, u.reshape(-1, 3), self.length0, self.direction0, self.EA, self.EI,
                    want_tangent, self._f, self._k, self._w)
        return self._f, (self._k if want_tangent else None), float(self._w.sum())


@numba.njit(cache=True)
def beam_forces(conn, X, u, length0, direction0, EA, EI, want_tangent, f_el, k_el, energy_el):
    """Element forces (nel, 6), tangents (nel, 6, 6) and strain energies, as in the module docstring; direction0
    (nel, 2) the reference chords' (cos b0, sin b0)."""
    B = np.empty((3, 6))
    D = np.empty((3, 3))
    for e in range(conn.shape[0]):
        a, b = conn[e, 0], conn[e, 1]
        dx = X[b, 0] + u[b, 0] - X[a, 0] - u[a, 0]
        dy = X[b, 1] + u[b, 1] - X[a, 1] - u[a, 1]
        L0 = length0[e]
        l = math.sqrt(dx * dx + dy * dy)
        c, s = dx / l, dy / l
        c0, s0 = direction0[e, 0], direction0[e, 1]
        rot = math.atan2(c0 * s - s0 * c, c0 * c + s0 * s)   # chord rotation, in (-pi, pi]
        stretch = l - L0
        t1 = _wrap(u[a, 2] - rot)
        t2 = _wrap(u[b, 2] - rot)
        N = EA * stretch / L0
        M1 = EI * (4.0 * t1 + 2.0 * t2) / L0
        M2 = EI * (2.0 * t1 + 4.0 * t2) / L0
        energy_el[e] = 0.5 * (N * stretch + M1 * t1 + M2 * t2)
        r = (-c, -s, 0.0, c, s, 0.0)
        z = (s, -c, 0.0, -s, c, 0.0)
        for j in range(6):
            B[0, j] = r[j]
            B[1, j] = -z[j] / l
            B[2, j] = -z[j] / l
        B[1, 2] += 1.0
        B[2, 5] += 1.0
        for j in range(6):
            f_el[e, j] = B[0, j] * N + B[1, j] * M1 + B[2, j] * M2
        if not want_tangent:
            continue
        D[:, :] = 0.0
        D[0, 0] = EA / L0
        D[1, 1] = 4.0 * EI / L0
        D[2, 2] = 4.0 * EI / L0
        D[1, 2] = 2.0 * EI / L0
        D[2, 1] = 2.0 * EI / L0
        for i in range(6):
            for j in range(6):
                v = N / l * z[i] * z[j] + (M1 + M2) / (l * l) * (r[i] * z[j] + z[i] * r[j])
                for p in range(3):
                    for q in range(3):
                        v += B[p, i] * D[p, q] * B[q, j]
                k_el[e, i, j] = v


@numba.njit(cache=True)
def _wrap(angle):
    """An angle in (-pi, pi]: the element's local end rotations stay small, however far the beam turns (the
    trigonometry only for the nodes that turned past half a turn: it is most of the forces' cost)."""
    if -math.pi < angle <= math.pi:
        return angle
    return math.atan2(math.sin(angle), math.cos(angle))
