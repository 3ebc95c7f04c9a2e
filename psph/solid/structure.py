"""A structure: nodes, element sets, lumped masses, constraints and loads, seen by the integrators as vectors.

Each node carries `dofs_per_node` degrees of freedom, dof = node * dofs_per_node + component; the first
`dim` components are displacements, any further ones rotations (beams). Constrained dofs follow a prescribed
value (zero for a clamp, a rigid motion for a driven root); the rest are free. The coupling side sets
`applied` (nodal forces) and reads positions and velocities; nothing here knows about SPH or MPI.

An element set offers:
    dofs              (nel, k) global dof numbers of each element
    mass_vector(n)    its lumped mass (or rotary inertia) per dof
    evaluate(u, want_tangent) -> element forces (nel, k), tangents (nel, k, k) or None, strain energy
and may offer damping(u, v, n_dof) -> velocity-dependent internal forces (n_dof,) (a contact's damping).
"""

from __future__ import annotations

import numpy as np

from psph.solid import quad9
from psph.solid.sparse import FreeDofAssembler


class Quad9Continuum:
    """Plane-strain St. Venant-Kirchhoff solid meshed with nine-node quadrilaterals (two dofs per node)."""

    def __init__(self, X, conn, youngs_modulus, poisson_ratio, density):
        self.conn = np.ascontiguousarray(conn, dtype=np.int64)
        E, nu = youngs_modulus, poisson_ratio
        self.lam = E * nu / ((1 + nu) * (1 - 2 * nu))   # plane strain
        self.mu = E / (2 * (1 + nu))
        self.grads, self.weights, lumped = quad9.reference_geometry(X, self.conn)
        self.nodal_mass = np.bincount(self.conn.ravel(), weights=density * lumped.ravel(), minlength=len(X))
        self.dofs = (2 * self.conn[:, :, None] + np.arange(2)).reshape(len(conn), -1)
        nel = len(conn)
        self._f = np.empty((nel, 18))
        self._k = np.empty((nel, 18, 18))
        self._w = np.empty(nel)

    def mass_vector(self, n_dof):
        return np.repeat(self.nodal_mass, 2)[:n_dof]

    def vtk_cells(self):
        """psph's node numbering (j * 3 + i on the tensor grid) in VTK's biquadratic-quad order: corners
        counter-clockwise, then the mid-side nodes (bottom, right, top, left), then the centre."""
        return "quad9", self.conn[:, [0, 2, 8, 6, 1, 5, 7, 3, 4]]

    def evaluate(self, u, want_tangent):
        quad9.element_forces(self.conn, u.reshape(-1, 2), self.grads, self.weights, self.lam, self.mu,
                             want_tangent, self._f, self._k, self._w)
        return self._f, (self._k if want_tangent else None), float(self._w.sum())


class Structure:
    def __init__(self, X, parts, fixed_dofs, gravity=(), prescribed=None, dofs_per_node=None):
        """X (n, dim) reference positions; parts one element set or a list of them; fixed_dofs the constrained
        dof numbers; prescribed(t) -> values of those dofs (default zero)."""
        self.X = np.asarray(X, dtype=float)
        self.dim = self.X.shape[1]
        self.dofs_per_node = dofs_per_node or self.dim
        self.n_dof = len(self.X) * self.dofs_per_node
        self.parts = list(parts) if isinstance(parts, (list, tuple)) else [parts]
        self.mass = sum(p.mass_vector(self.n_dof) for p in self.parts)
        self.free = np.ones(self.n_dof, dtype=bool)
        self.fixed = np.asarray(fixed_dofs, dtype=np.int64)
        self.free[self.fixed] = False
        self._prescribed = prescribed
        self._assemblers = [FreeDofAssembler(p.dofs, self.free) for p in self.parts]
        self.damped_parts = [p for p in self.parts if hasattr(p, "damping")]   # velocity-dependent forces
        g = np.zeros(self.dofs_per_node)
        g[: len(gravity)] = gravity
        self.dead_load = self.mass * np.tile(g, len(self.X))
        self.applied = np.zeros(self.n_dof)
        self.size = float(np.linalg.norm(self.X.max(axis=0) - self.X.min(axis=0)))

    def prescribed(self, t: float) -> np.ndarray:
        return np.zeros(len(self.fixed)) if self._prescribed is None else self._prescribed(t)

    def internal(self, u: np.ndarray, want_tangent: bool = True):
        """Internal force vector (n_dof,), free-free tangent (sparse) or None, strain energy."""
        f = np.zeros(self.n_dof)
        k_total, energy = None, 0.0
        for part, assembler in zip(self.parts, self._assemblers):
            f_el, k_el, e = part.evaluate(u, want_tangent)
            f += np.bincount(part.dofs.ravel(), weights=f_el.ravel(), minlength=self.n_dof)
            energy += e
            if want_tangent:
                k = assembler.matrix(k_el)
                k_total = k if k_total is None else k_total + k
        return f, k_total, energy

    def damping(self, u: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """Velocity-dependent internal forces (n_dof,) of the parts that have them (a contact's damping), or None
        when no part has any."""
        if not self.damped_parts:
            return None
        return sum(p.damping(u, v, self.n_dof) for p in self.damped_parts)

    def damping_tangent(self, rate_per_displacement: float):
        """d(damping)/du on the free dofs (sparse) of the parts with a damping tangent, at their last damping(),
        the velocity following u at dv/du = rate_per_displacement; or None."""
        total = None
        for part, assembler in zip(self.parts, self._assemblers):
            if hasattr(part, "damping_tangent"):
                c = assembler.matrix(part.damping_tangent(rate_per_displacement))
                total = c if total is None else total + c
        return total

    def support_force(self, reaction: np.ndarray) -> np.ndarray:
        """The force (dim,) the structure exerts on its supports, from the reactions at its constrained dofs (on a
        driven wing: on its root, as a force balance there measures it): minus their sum along each axis (rotations
        left out)."""
        component = self.fixed % self.dofs_per_node
        return -np.array([reaction[component == a].sum() for a in range(self.dim)])

    def external(self, t: float) -> np.ndarray:
        """Dead loads (gravity, fixed tip loads) plus the nodal forces the coupling applied."""
        return self.dead_load + self.applied

    def displacements(self, u: np.ndarray) -> np.ndarray:
        """Nodal displacements (n, dim) of a dof vector."""
        return u.reshape(-1, self.dofs_per_node)[:, : self.dim]

    def vtk_cells(self):
        return [p.vtk_cells() for p in self.parts]

    def node_of(self, point) -> int:
        """The node nearest a reference point (e.g. the tip point a case tracks)."""
        return int(np.argmin(np.sum((self.X - np.asarray(point)) ** 2, axis=1)))
