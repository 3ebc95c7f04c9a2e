"""The planar beam's fast Newton path (psph.solid.integrate: one numba call for the residual, the Jacobian as a
BandedLU) against the generic one (Structure.internal and SuperLU) on the same structure."""

import numpy as np
import scipy.sparse.linalg as spla

from psph.solid.beam2d import CorotationalBeam2D
from psph.solid.integrate import Newmark, NewtonSettings
from psph.solid.sparse import BandedLU
from psph.solid.structure import Structure
from tests.solid.test_integrate import cantilever as quad9_cantilever

L, EI, EA, RHO_A, N = 1.0, 2.0, 2.0e5, 3.0, 24


def beam_cantilever():
    X = np.stack([np.linspace(0.0, L, N + 1), np.zeros(N + 1)], axis=1)
    conn = np.stack([np.arange(N), np.arange(1, N + 1)], axis=1)
    beam = CorotationalBeam2D(X, conn, 1.0, EA, EI, RHO_A / EA)
    return Structure(X, beam, [0, 1, 2], gravity=(0.0, -9.81), dofs_per_node=3)


def test_banded_solve_is_the_sparse_solve_of_a_bent_beams_jacobian():
    s = beam_cantilever()
    nm = Newmark(s, dt=0.01)
    x = s.X[:, 0]
    u = np.zeros(s.n_dof)
    u[1::3], u[2::3] = -0.4 * x * x, -0.8 * x        # bent far: compressed and stretched elements
    _, k, _ = s.internal(u, want_tangent=True)
    jac = nm._jacobian(k, nm.dt)
    lu = BandedLU(jac)
    assert lu.ok and lu.b == 5
    rhs = np.random.default_rng(1).standard_normal(jac.shape[0])
    exact = spla.spsolve(jac.tocsc(), rhs)
    assert np.linalg.norm(lu.solve(rhs) - exact) <= 1e-12 * np.linalg.norm(exact)


def test_only_a_lone_planar_beam_takes_the_banded_path():
    def factorised(s, **kw):
        nm = Newmark(s, dt=0.01, **kw)
        nm._factorise(nm.u, s.internal(nm.u)[1])
        return nm

    s = beam_cantilever()
    assert isinstance(factorised(s)._lu, BandedLU)
    nm = factorised(s, rayleigh=(0.0, 1e-3))   # stiffness damping: the generic residual and SuperLU
    assert nm._beam is None and isinstance(nm._lu, spla.SuperLU)
    nm = factorised(quad9_cantilever()[0])
    assert nm._beam is None and isinstance(nm._lu, spla.SuperLU)


def test_fast_path_swings_as_the_generic_one():
    """A large swing under gravity (the tip down to half the length), HHT-damped and mass-damped, with a kept
    tangent: the fast path and the generic one (Structure.internal, SuperLU) agree to Newton's tolerance."""
    s = beam_cantilever()
    newton = NewtonSettings(reuse_tangent=True)
    fast, generic = (Newmark(s, dt=0.02, alpha=-0.1, rayleigh=(0.05, 0.0), newton=newton) for _ in range(2))
    generic._beam = None
    tip, lowest = 3 * N + 1, 0.0
    for _ in range(60):
        fast.step()
        generic.step()
        assert abs(fast.u[tip] - generic.u[tip]) <= 1e-8 * L
        lowest = min(lowest, fast.u[tip])
    assert lowest < -0.5 * L
    assert np.max(np.abs(fast.u - generic.u)) <= 1e-8 * L
    assert abs(fast.strain_energy - generic.strain_energy) <= 1e-8 * abs(generic.strain_energy)
    assert fast.factorisations == generic.factorisations
