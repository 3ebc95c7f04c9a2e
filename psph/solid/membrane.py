"""The wing film: St. Venant-Kirchhoff membrane triangles plus rotation-free hinge bending, in 3D.

Both are element sets of a Structure (see structure.py) over the three translational dofs of each node, so a
film is `Structure(X, film_parts(...), fixed, dofs_per_node=3)`; a node may carry more dofs (beam rotations),
of which these elements use the first three.

Membrane (`MembraneTriangles`): constant-strain triangles, total Lagrangian. In an orthonormal basis of each
reference triangle's plane, F = sum_a x_a (x) grad N_a is 3 x 2, the Green strain E = (F^T F - I) / 2 and the
plane-stress St. Venant-Kirchhoff stress S = lam E_kk I + 2 mu E with lam = E nu / (1 - nu^2); the energy is
t A (lam E_kk^2 / 2 + mu E:E), the force f_a = t A F S grad N_a, and the tangent is that of stvk.py with F 3 x 2
(Bonet & Wood, Nonlinear Continuum Mechanics for FE Analysis, ch. 6-7).

Bending (`HingeBending`): the discrete-shell energy of Grinspun, Hirani, Desbrun & Schroeder (2003), one term
per interior edge, W_e = k_e (theta_e - theta_e0)^2, theta the signed angle between the normals of the edge's two
triangles and theta_e0 its reference value, with k_e = D |e0|^2 / (2 (A1 + A2)) from the reference edge length
and triangle areas, D = E t^3 / (12 (1 - nu^2)). Calibration: on a mesh of equilateral triangles (side l) the
hinge angles of w = kappa x^2 / 2 are kappa l / (2 sqrt 3) on the edges along x and kappa l / sqrt 3 on the others,
and of w = kappa y^2 / 2 are sqrt(3) kappa l / 2 and 0; either way a cylinder of curvature kappa stores D kappa^2 / 2
per unit area, the plate value, and in any direction. The same mesh bent into a sphere stores 2 D kappa^2 / 3, the
plate energy for nu = -1/3: the Gaussian-curvature term is not matched, which only changes boundary integrals (none
for clamped edges or straight simply supported ones, linearly) but does change free and curved supported edges.
On meshes far from equilateral the hinge energy is anisotropic (Grinspun et al. 2006, "Computing discrete shape
operators on general meshes"); trimesh.py makes near-equilateral meshes. The exact gradient and Hessian of
theta follow from theta = atan2(s, c) with, for a = x_k - x_i, e = x_j - x_i, b = x_l - x_i,
c = (e x a).(b x e) = (a.e)(b.e) - |e|^2 (a.b) and s = ((e x a) x (b x e)).e / |e| = -|e| det(e, a, b),
polynomials in a, e, b apart from |e| (cf. Tamstorf & Grinspun 2013, "Discrete bending forces and their
Jacobians", who differentiate the same angle another way).
"""

from __future__ import annotations

import numba
import numpy as np

from psph.solid import stvk, trimesh


def plane_stress_lame(youngs_modulus: float, poisson_ratio: float):
    """lam, mu of S = lam tr(E) I + 2 mu E for a plane stress state (sigma_33 = 0)."""
    E, nu = youngs_modulus, poisson_ratio
    return E * nu / (1 - nu * nu), E / (2 * (1 + nu))


def bending_stiffness(youngs_modulus: float, poisson_ratio: float, thickness: float) -> float:
    """Plate bending stiffness D = E t^3 / (12 (1 - nu^2))."""
    return youngs_modulus * thickness ** 3 / (12 * (1 - poisson_ratio ** 2))


def _element_dofs(conn, dofs_per_node):
    return (dofs_per_node * conn[:, :, None] + np.arange(3)).reshape(len(conn), 3 * conn.shape[1])


def _triangle_areas(X, tri):
    n = np.cross(X[tri[:, 1]] - X[tri[:, 0]], X[tri[:, 2]] - X[tri[:, 0]])
    return 0.5 * np.linalg.norm(n, axis=1)


def triangle_gradients(X, triangles):
    """Reference area A (m,) and shape-function gradients grad N_a (m, 3, 2) of each triangle, in the basis
    t1 = (X1 - X0) / |X1 - X0|, t2 = n x t1 of its own plane."""
    X0, X1, X2 = (X[triangles[:, a]] for a in range(3))
    normal = np.cross(X1 - X0, X2 - X0)
    double_area = np.linalg.norm(normal, axis=1)
    if np.any(double_area <= 1e-14 * np.sum((X1 - X0) ** 2, axis=1)):
        raise ValueError("a triangle is degenerate in the reference mesh")
    t1 = (X1 - X0) / np.linalg.norm(X1 - X0, axis=1)[:, None]
    t2 = np.cross(normal / double_area[:, None], t1)
    p = np.stack([np.stack([np.sum((Xa - X0) * t1, 1), np.sum((Xa - X0) * t2, 1)], 1) for Xa in (X0, X1, X2)], 1)
    grads = np.empty((len(triangles), 3, 2))
    for a in range(3):  # grad N_a = (y_b - y_c, x_c - x_b) / 2A for (a, b, c) cyclic
        b, c = (a + 1) % 3, (a + 2) % 3
        grads[:, a, 0] = (p[:, b, 1] - p[:, c, 1]) / double_area
        grads[:, a, 1] = (p[:, c, 0] - p[:, b, 0]) / double_area
    return 0.5 * double_area, grads


@numba.njit(cache=True)
def membrane_forces(tri, x, grads, areas, lam, mu, thickness, want_tangent, f_el, k_el, energy_el):
    """Forces f_el (m, 9), tangents k_el (m, 9, 9) and energies (m,) of constant-strain St. Venant-Kirchhoff
    triangles at current positions x (n, 3); element dof 3 a + i is node a, direction i."""
    F = np.empty((3, 2))
    S = np.empty((2, 2))
    A = np.empty((3, 2, 3, 2))
    for e in range(tri.shape[0]):
        g = grads[e]
        w = thickness * areas[e]
        for i in range(3):
            for J in range(2):
                F[i, J] = x[tri[e, 0], i] * g[0, J] + x[tri[e, 1], i] * g[1, J] + x[tri[e, 2], i] * g[2, J]
        energy_el[e] = w * stvk.stress(F, lam, mu, S)
        for i in range(3):
            p0 = F[i, 0] * S[0, 0] + F[i, 1] * S[1, 0]   # P = F S
            p1 = F[i, 0] * S[0, 1] + F[i, 1] * S[1, 1]
            for a in range(3):
                f_el[e, 3 * a + i] = w * (p0 * g[a, 0] + p1 * g[a, 1])
        if not want_tangent:
            continue
        stvk.tangent_modulus(F, S, lam, mu, A)
        for a in range(3):
            for b in range(3):
                for i in range(3):
                    for l in range(3):
                        v = 0.0
                        for J in range(2):
                            for M in range(2):
                                v += g[a, J] * A[i, J, l, M] * g[b, M]
                        k_el[e, 3 * a + i, 3 * b + l] = w * v


class MembraneTriangles:
    """Plane-stress St. Venant-Kirchhoff membrane of constant-strain triangles, thickness t, with the lumped
    mass rho t A / 3 at each corner."""

    def __init__(self, X, triangles, youngs_modulus, poisson_ratio, thickness, density, dofs_per_node=3):
        self.tri = np.ascontiguousarray(triangles, dtype=np.int64)
        self.X = np.asarray(X, dtype=float)
        self.lam, self.mu = plane_stress_lame(youngs_modulus, poisson_ratio)
        self.thickness, self.dofs_per_node = thickness, dofs_per_node
        self.areas, self.grads = triangle_gradients(self.X, self.tri)
        self.dofs = _element_dofs(self.tri, dofs_per_node)
        m = len(self.tri)
        self._f, self._k, self._w = np.empty((m, 9)), np.empty((m, 9, 9)), np.empty(m)
        self.nodal_mass = np.bincount(self.tri.ravel(), weights=np.repeat(density * thickness * self.areas / 3, 3),
                                      minlength=len(self.X))

    def mass_vector(self, n_dof):
        m = np.zeros((n_dof // self.dofs_per_node, self.dofs_per_node))
        m[: len(self.nodal_mass), :3] = self.nodal_mass[:, None]
        return m.ravel()

    def stress(self, u):
        """Second Piola-Kirchhoff membrane stress S (m, 2, 2) of each triangle, in its reference basis (t1, t2)."""
        x = self.X + u.reshape(-1, self.dofs_per_node)[: len(self.X), :3]
        F = np.einsum("mai,maJ->miJ", x[self.tri], self.grads)
        green = 0.5 * (np.einsum("miJ,miK->mJK", F, F) - np.eye(2))
        return self.lam * np.trace(green, axis1=1, axis2=2)[:, None, None] * np.eye(2) + 2 * self.mu * green

    def evaluate(self, u, want_tangent):
        x = self.X + u.reshape(-1, self.dofs_per_node)[: len(self.X), :3]
        membrane_forces(self.tri, x, self.grads, self.areas, self.lam, self.mu, self.thickness, want_tangent,
                        self._f, self._k, self._w)
        return self._f, (self._k if want_tangent else None), float(self._w.sum())


VAR_A, VAR_E, VAR_B = 0, 3, 6   # offsets of a, e, b in the 9 edge-frame variables


@numba.njit(cache=True)
def _add_outer(H, r0, c0, p, q, scale):
    """H[r0 + i, c0 + j] += scale p_i q_j, and the transposed block, so H stays symmetric."""
    for i in range(3):
        for j in range(3):
            H[r0 + i, c0 + j] += scale * p[i] * q[j]
            if r0 != c0:
                H[c0 + j, r0 + i] += scale * p[i] * q[j]


@numba.njit(cache=True)
def _add_identity(H, r0, c0, scale):
    for i in range(3):
        H[r0 + i, c0 + i] += scale
        if r0 != c0:
            H[c0 + i, r0 + i] += scale


@numba.njit(cache=True)
def _add_cross(H, r0, c0, v, scale):
    """H[r0:, c0:] += scale [v]x, the matrix of w -> v x w ([v]x_ij = -eps_ijk v_k), and its transpose in the
    mirrored block."""
    for i in range(3):
        j = (i + 1) % 3
        k = (i + 2) % 3
        H[r0 + i, c0 + j] -= scale * v[k]
        H[r0 + j, c0 + i] += scale * v[k]
        H[c0 + j, r0 + i] -= scale * v[k]
        H[c0 + i, r0 + j] += scale * v[k]


@numba.njit(cache=True)
def _dot(p, q):
    return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]


@numba.njit(cache=True)
def _cross(p, q, out):
    out[0] = p[1] * q[2] - p[2] * q[1]
    out[1] = p[2] * q[0] - p[0] * q[2]
    out[2] = p[0] * q[1] - p[1] * q[0]


@numba.njit(cache=True)
def dihedral_angle(a, e, b, want_hessian, ds, dc, Hs, Hc, grad, hess, work):
    """Signed angle theta = atan2(s, c) between the normals e x a and b x e of the triangles (0, e, a) and
    (e, 0, b), with its gradient grad (9,) and, if asked, Hessian hess (9, 9) in the variables (a, e, b).
    ds, dc, Hs, Hc and work (4, 3) are scratch arrays."""
    ae, be, ee, ab = _dot(a, e), _dot(b, e), _dot(e, e), _dot(a, b)
    L = np.sqrt(ee)
    bxe, exa, axb = work[0], work[1], work[2]
    _cross(b, e, bxe)
    _cross(e, a, exa)
    _cross(a, b, axb)
    V = _dot(e, axb)                                       # det(e, a, b)
    c = ae * be - ee * ab
    s = -L * V
    for i in range(3):
        dc[VAR_A + i] = be * e[i] - ee * b[i]
        dc[VAR_B + i] = ae * e[i] - ee * a[i]
        dc[VAR_E + i] = be * a[i] + ae * b[i] - 2.0 * ab * e[i]
        ds[VAR_A + i] = -L * bxe[i]
        ds[VAR_B + i] = -L * exa[i]
        ds[VAR_E + i] = -L * axb[i] - V * e[i] / L
    r2 = s * s + c * c
    theta = np.arctan2(s, c)
    for i in range(9):
        grad[i] = (c * ds[i] - s * dc[i]) / r2
    if not want_hessian:
        return theta
    Hc[:, :] = 0.0
    _add_outer(Hc, VAR_A, VAR_B, e, e, 1.0)
    _add_identity(Hc, VAR_A, VAR_B, -ee)
    _add_outer(Hc, VAR_A, VAR_E, e, b, 1.0)
    _add_outer(Hc, VAR_A, VAR_E, b, e, -2.0)
    _add_identity(Hc, VAR_A, VAR_E, be)
    _add_outer(Hc, VAR_B, VAR_E, e, a, 1.0)
    _add_outer(Hc, VAR_B, VAR_E, a, e, -2.0)
    _add_identity(Hc, VAR_B, VAR_E, ae)
    _add_outer(Hc, VAR_E, VAR_E, a, b, 1.0)
    _add_outer(Hc, VAR_E, VAR_E, b, a, 1.0)
    _add_identity(Hc, VAR_E, VAR_E, -2.0 * ab)
    # s = -L V: V is trilinear, so its Hessian has only the cross blocks; L = |e| adds e-e terms
    Hs[:, :] = 0.0
    _add_cross(Hs, VAR_A, VAR_B, e, L)                     # d2V/da db = -[e]x
    _add_cross(Hs, VAR_A, VAR_E, b, -L)                    # d2V/da de = [b]x
    _add_cross(Hs, VAR_B, VAR_E, a, L)                     # d2V/db de = -[a]x
    dL = work[3]
    for i in range(3):
        dL[i] = e[i] / L
    _add_identity(Hs, VAR_E, VAR_E, -V / L)
    _add_outer(Hs, VAR_E, VAR_E, dL, dL, V / L)
    _add_outer(Hs, VAR_E, VAR_A, dL, bxe, -1.0)            # -(dL dV^T + dV dL^T)
    _add_outer(Hs, VAR_E, VAR_B, dL, exa, -1.0)
    _add_outer(Hs, VAR_E, VAR_E, dL, axb, -1.0)
    _add_outer(Hs, VAR_E, VAR_E, axb, dL, -1.0)
    # d2 atan2(s, c) = (c Hs - s Hc) / r2 + ((s^2 - c^2)(ds dc^T + dc ds^T) - 2 s c (ds ds^T - dc dc^T)) / r2^2
    for i in range(9):
        for j in range(9):
            hess[i, j] = ((c * Hs[i, j] - s * Hc[i, j]) / r2
                          + ((s * s - c * c) * (ds[i] * dc[j] + dc[i] * ds[j])
                             - 2.0 * s * c * (ds[i] * ds[j] - dc[i] * dc[j])) / (r2 * r2))
    return theta


# the edge-frame variables of hinge nodes (i, j, k, l): a = x_k - x_i, e = x_j - x_i, b = x_l - x_i
HINGE_MAP = np.array([[-1.0, 0.0, 1.0, 0.0], [-1.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 1.0]])


@numba.njit(cache=True)
def hinge_forces(hinge, x, stiffness, rest_angle, want_tangent, f_el, k_el, energy_el, angles):
    """Forces f_el (h, 12), tangents k_el (h, 12, 12), energies k (theta - theta0)^2 and angles theta of the
    hinges (i, j, k, l) at positions x (n, 3); element dof 3 p + i is hinge node p, direction i."""
    a, e, b = np.empty(3), np.empty(3), np.empty(3)
    ds, dc, grad = np.empty(9), np.empty(9), np.empty(9)
    Hs, Hc, hess = np.empty((9, 9)), np.empty((9, 9)), np.empty((9, 9))
    work = np.empty((4, 3))
    for h in range(hinge.shape[0]):
        i0, j0, k0, l0 = hinge[h, 0], hinge[h, 1], hinge[h, 2], hinge[h, 3]
        for d in range(3):
            a[d] = x[k0, d] - x[i0, d]
            e[d] = x[j0, d] - x[i0, d]
            b[d] = x[l0, d] - x[i0, d]
        theta = dihedral_angle(a, e, b, want_tangent, ds, dc, Hs, Hc, grad, hess, work)
        angles[h] = theta
        k = stiffness[h]
        dtheta = theta - rest_angle[h]
        energy_el[h] = k * dtheta * dtheta
        for p in range(4):
            for d in range(3):
                v = 0.0
                for q in range(3):
                    v += HINGE_MAP[q, p] * grad[3 * q + d]
                f_el[h, 3 * p + d] = 2.0 * k * dtheta * v
        if not want_tangent:
            continue
        for p in range(4):
            for r in range(4):
                for d in range(3):
                    for m in range(3):
                        v = 0.0
                        for q in range(3):
                            for w in range(3):
                                cqw = HINGE_MAP[q, p] * HINGE_MAP[w, r]
                                if cqw != 0.0:
                                    v += cqw * (grad[3 * q + d] * grad[3 * w + m] + dtheta * hess[3 * q + d, 3 * w + m])
                        k_el[h, 3 * p + d, 3 * r + m] = 2.0 * k * v


# A clamped edge is a hinge to a fixed, flat mirror triangle (trimesh.clamping_ghosts). Its angle is the slope
# phi of the edge triangle; the even mirror image of the film would make the angle 2 phi, and that hinge
# belongs half to the film, so its share is k (2 phi)^2 / 2 = 2 k phi^2: the central-difference clamp
# (ghost w_-1 = w_1, second order) rather than a clamp half an element outside the edge (first order).
CLAMP_WEIGHT = 2.0


class HingeBending:
    """Rotation-free bending of a triangle film: k_e (theta_e - theta_e0)^2 per hinge (see the module docstring),
    k_e scaled by weight (h,) if given. Massless; the film's mass sits in MembraneTriangles."""

    def __init__(self, X, hinges, youngs_modulus, poisson_ratio, thickness, weight=None, dofs_per_node=3):
        self.hinge = np.ascontiguousarray(hinges, dtype=np.int64)
        self.X = np.asarray(X, dtype=float)
        self.dofs_per_node = dofs_per_node
        D = bending_stiffness(youngs_modulus, poisson_ratio, thickness)
        i, j = self.hinge[:, 0], self.hinge[:, 1]
        edge2 = np.sum((self.X[j] - self.X[i]) ** 2, axis=1)
        areas = _triangle_areas(self.X, self.hinge[:, [0, 1, 2]]) + _triangle_areas(self.X, self.hinge[:, [1, 0, 3]])
        self.stiffness = 0.5 * D * edge2 / areas * (1.0 if weight is None else np.asarray(weight, dtype=float))
        self.hinge_area = areas / 3   # each triangle shares its area among its three edges
        self.dofs = _element_dofs(self.hinge, dofs_per_node)
        nh = len(self.hinge)
        self._f, self._k, self._w = np.empty((nh, 12)), np.empty((nh, 12, 12)), np.empty(nh)
        self.angles = np.empty(nh)
        self.rest_angle = np.zeros(nh)
        hinge_forces(self.hinge, self.X, self.stiffness, self.rest_angle, False, self._f, self._k, self._w,
                     self.angles)
        self.rest_angle = self.angles.copy()

    def mass_vector(self, n_dof):
        return np.zeros(n_dof)

    def evaluate(self, u, want_tangent):
        x = self.X + u.reshape(-1, self.dofs_per_node)[: len(self.X), :3]
        hinge_forces(self.hinge, x, self.stiffness, self.rest_angle, want_tangent, self._f, self._k, self._w,
                     self.angles)
        return self._f, (self._k if want_tangent else None), float(self._w.sum())


def film_parts(X, triangles, youngs_modulus, poisson_ratio, thickness, density, clamp_hinges=None,
               dofs_per_node=3):
    """The element sets of a film: its membrane and the bending of its interior edges, plus clamp_hinges (from
    trimesh.clamping_ghosts, whose ghost nodes X must then include) at CLAMP_WEIGHT."""
    h = trimesh.hinges(triangles)
    weight = np.ones(len(h))
    if clamp_hinges is not None:
        h = np.vstack([h, clamp_hinges])
        weight = np.concatenate([weight, np.full(len(clamp_hinges), CLAMP_WEIGHT)])
    return [MembraneTriangles(X, triangles, youngs_modulus, poisson_ratio, thickness, density, dofs_per_node),
            HingeBending(X, h, youngs_modulus, poisson_ratio, thickness, weight, dofs_per_node)]


def pressure_nodal_forces(X, triangles, pressure: float) -> np.ndarray:
    """Consistent nodal forces (n, 3) of a uniform pressure on linear triangles: each corner takes a third of its
    triangle's area vector, p (x1 - x0) x (x2 - x0) / 6 (along +n for counter-clockwise triangles). On the
    reference mesh this is the dead load of the pressure."""
    X = np.asarray(X, dtype=float)
    n = np.cross(X[triangles[:, 1]] - X[triangles[:, 0]], X[triangles[:, 2]] - X[triangles[:, 0]])
    f = np.zeros_like(X)
    for a in range(3):
        np.add.at(f, triangles[:, a], pressure * n / 6)
    return f


def _cross_matrix(v):
    """[v]x (m, 3, 3) of vectors v (m, 3): [v]x w = v x w."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


class FollowerPressure:
    """A uniform pressure that stays normal to the deformed film (gas pressure): the forces of
    `pressure_nodal_forces` on the current triangles, as an element set whose 'internal force' is minus the load,
    with its load stiffness. With n = (x1 - x0) x (x2 - x0), dn/dx0 = [x2 - x1]x, dn/dx1 = [x0 - x2]x and
    dn/dx2 = [x1 - x0]x, so every corner's load p n / 6 has the tangent blocks p [e_b]x / 6 (unsymmetric per
    element; over a film with a held edge the sum is symmetric, the pressure then being conservative). Carries no
    mass and stores no energy (its work is not part of the strain energy)."""

    def __init__(self, X, triangles, pressure, dofs_per_node=3):
        self.tri = np.ascontiguousarray(triangles, dtype=np.int64)
        self.X = np.asarray(X, dtype=float)
        self.pressure, self.dofs_per_node = float(pressure), dofs_per_node
        self.dofs = _element_dofs(self.tri, dofs_per_node)

    def mass_vector(self, n_dof):
        return np.zeros(n_dof)

    def evaluate(self, u, want_tangent):
        x = (self.X + u.reshape(-1, self.dofs_per_node)[: len(self.X), :3])[self.tri]
        share = self.pressure / 6
        n = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
        f_el = -share * np.tile(n, 3)
        if not want_tangent:
            return f_el, None, 0.0
        edges = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], axis=1)   # dn/dx_b = [e_b]x
        blocks = -share * _cross_matrix(edges)                                                   # (m, 3, 3, 3)
        k_el = np.broadcast_to(blocks[:, None], (len(x), 3, 3, 3, 3)).transpose(0, 1, 3, 2, 4).reshape(-1, 9, 9)
        return f_el, np.ascontiguousarray(k_el), 0.0
