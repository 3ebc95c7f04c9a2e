"""The finite-element wing: the film (membrane triangles with hinge bending) on carbon rods (corotational 3D
beams), its root driven by the flapping kinematics, and the coupling interface.

Every node carries six dofs (displacement, rotation vector); the film uses the first three, and the rotations
of nodes off the rods are held at zero (no element sees them). The driven nodes (the root corner, or the
whole root rod) follow the rigid motion of the drive in all six dofs. At t = 0 the whole wing sits in the
drive's pose, at rest in the drive's frame.

For the coupling (nothing here knows about SPH): `applied` takes nodal forces (n, 3); `positions`,
`velocities` and `surface` (triangles and unit normals) return the current wing.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from psph.solid.beam3d import CorotationalBeam3D
from psph.solid.integrate import Newmark, NewtonSettings
from psph.solid.materials import Film, Rod
from psph.solid.membrane import film_parts
from psph.solid.structure import Structure


# At the fluid's step, modified Newton (a kept tangent) to a correction of 1e-8 of the wing's size (about
# 2 nm on the 140 mm wing, far below any particle spacing) or a residual of 1e-6 of the step's forces.
COUPLING_NEWTON = NewtonSettings(tolerance=1e-6, step_tolerance=1e-8, reuse_tangent=True, refresh_after=6)


class FEWing:
    def __init__(self, mesh, drive, film: Film = Film(), rods=None, driven: str = "root_rod",
                 gravity=(0.0, 0.0, 0.0), contact=None):
        """mesh a WingMesh; drive a Flapping (or any object with positions, velocities, rotation);
        rods a Rod or {rod name: Rod} (default Rod() for all); driven 'root_rod', 'root_corner' or 'all' (a rigid
        wing); contact: the keyword arguments of a psph.solid.contact.MirrorContact but X and the masses (the
        clap against the mirror image of a symmetric pair), or None."""
        self.mesh, self.drive = mesh, drive
        X = mesh.X
        n = len(X)
        parts = film_parts(X, mesh.triangles, film.youngs_modulus, film.poisson_ratio, film.thickness,
                           film.density, dofs_per_node=6)
        parts += self._rod_parts(mesh, rods)
        on_rod = np.zeros(n, dtype=bool)
        for r in mesh.rods.values():
            on_rod[r] = True
        if driven not in ("root_rod", "root_corner", "all"):
            raise ValueError("driven must be 'root_rod', 'root_corner' or 'all'")
        corner = np.array([np.argmin(np.sum(X * X, axis=1))])   # the root corner sits at the origin
        if driven == "all":
            self.driven = np.arange(n)
        else:
            self.driven = mesh.rods["root"] if driven == "root_rod" and "root" in mesh.rods else corner
        if contact is not None:
            from psph.solid.contact import MirrorContact

            mass = sum(p.mass_vector(6 * n) for p in parts).reshape(n, 6)[:, 0]
            parts.append(MirrorContact(X, mass, 6, nodes=np.setdiff1d(np.arange(n), self.driven), **contact))
        dofs = np.arange(6 * n).reshape(n, 6)
        idle = dofs[~on_rod, 3:].ravel() if driven != "all" else np.zeros(0, dtype=np.int64)
        self._drive_dofs = dofs[self.driven].ravel()
        self.structure = Structure(X, parts, np.concatenate([self._drive_dofs, idle]), gravity=gravity,
                                   prescribed=self._prescribed, dofs_per_node=6)
        self._idle_count = len(idle)
        self.u0, self.v0, self.a0 = self._rigid_state(0.0)
        if len(idle):
            for state in (self.u0, self.v0, self.a0):    # the idle rotations stay zero
                state.reshape(n, 6)[~on_rod, 3:] = 0.0

    @staticmethod
    def _rod_parts(mesh, rods):
        if not mesh.rods:
            return []
        specs = rods if isinstance(rods, dict) else {name: rods or Rod() for name in mesh.rods}
        parts = []
        for name, nodes in mesh.rods.items():
            rod = specs.get(name, Rod())
            area, inertia, torsion = rod.section()
            seg = np.stack([nodes[:-1], nodes[1:]], axis=1)
            parts.append(CorotationalBeam3D(mesh.X, seg, rod.youngs_modulus, rod.shear_modulus, area, inertia,
                                            inertia, torsion, rod.density, up=(0.0, 0.0, 1.0)))
        return parts

    def _rotation_vector(self, t):
        return Rotation.from_matrix(self.drive.rotation(t)).as_rotvec()

    def _rigid_state(self, t):
        """Displacement, velocity and acceleration (6 n) of the whole wing moving rigidly with the drive (the
        rotations' rates and the accelerations by central differences)."""
        X = self.mesh.X
        u = np.zeros((len(X), 6))
        v = np.zeros((len(X), 6))
        a = np.zeros((len(X), 6))
        u[:, :3] = self.drive.positions(X, t) - X
        v[:, :3] = self.drive.velocities(X, t)
        u[:, 3:] = self._rotation_vector(t)
        h = 1e-6
        v[:, 3:] = (self._rotation_vector(t + h) - self._rotation_vector(t - h)) / (2 * h)
        h = 1e-4 / max(self.drive.frequency, 1.0)
        x = [self.drive.positions(X, t + s * h) for s in (-1, 0, 1)]
        a[:, :3] = (x[0] - 2 * x[1] + x[2]) / (h * h)
        a[:, 3:] = (self._rotation_vector(t + h) - 2 * u[:, 3:] + self._rotation_vector(t - h)) / (h * h)
        return u.ravel(), v.ravel(), a.ravel()

    def _prescribed(self, t):
        X = self.mesh.X[self.driven]
        u = np.zeros((len(self.driven), 6))
        u[:, :3] = self.drive.positions(X, t) - X
        u[:, 3:] = self._rotation_vector(t)
        return np.concatenate([u.ravel(), np.zeros(self._idle_count)])

    def integrator(self, dt, alpha=0.0, newton: NewtonSettings = COUPLING_NEWTON):
        return Newmark(self.structure, dt, alpha=alpha, newton=newton, u0=self.u0, v0=self.v0, a0=self.a0)

    # -- coupling interface --------------------------------------------------------------------------------
    @property
    def applied(self) -> np.ndarray:
        """Nodal forces (n, 3) the coupling sets, N."""
        return self.structure.applied.reshape(-1, 6)[:, :3]

    def positions(self, u) -> np.ndarray:
        return self.mesh.X + u.reshape(-1, 6)[:, :3]

    def velocities(self, v) -> np.ndarray:
        return v.reshape(-1, 6)[:, :3].copy()

    def surface(self, u):
        """Triangles (m, 3) and their unit normals (m, 3) of the current film."""
        x = self.positions(u)
        t = self.mesh.triangles
        n = np.cross(x[t[:, 1]] - x[t[:, 0]], x[t[:, 2]] - x[t[:, 0]])
        return t, n / np.linalg.norm(n, axis=1, keepdims=True)
