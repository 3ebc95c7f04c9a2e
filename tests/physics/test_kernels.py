"""Smoothing kernels (psph.kernels): normalisation, gradient factor, support edge, lattice consistency."""

import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate import quad

from psph.kernels import CUBIC, KERNELS, kernel_f, kernel_w, normalisation

KERNEL_NAMES = sorted(KERNELS)
H = 0.37  # any smoothing length: the checks are scale free


@njit(cache=True)
def w_and_f(kernel, r, h, a_d):
    """W and F (grad_i W = F x_ij) for an array of distances, zero outside the support."""
    w = np.zeros(r.shape[0])
    f = np.zeros(r.shape[0])
    for i in range(r.shape[0]):
        q = r[i] / h
        if q < 2.0:
            w[i] = kernel_w(kernel, q, a_d)
            f[i] = kernel_f(kernel, q, a_d, h)
    return w, f


def kernel_values(name, dim, r, h=H):
    kern = KERNELS[name]
    return w_and_f(kern, np.atleast_1d(np.asarray(r, float)), h, normalisation(kern, dim, h))


def reference_w(name, q):
    """The textbook shapes without a_D: Wendland C2 (1 - q/2)^4 (2q + 1) (Wendland 1995; docs/physics.md);
    cubic B-spline 1 - 3/2 q^2 + 3/4 q^3 (q < 1), (2 - q)^3 / 4 (1 <= q < 2) (Monaghan & Lattanzio 1985)."""
    q = np.asarray(q, float)
    if name == "wendland":
        return np.where(q < 2, (1 - q / 2) ** 4 * (2 * q + 1), 0.0)
    return np.where(q < 1, 1 - 1.5 * q ** 2 + 0.75 * q ** 3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0.0))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_shape_matches_textbook_formula(name, dim):
    q = np.linspace(0.0, 2.2, 221)
    w, _ = kernel_values(name, dim, q * H)
    a_d = normalisation(KERNELS[name], dim, H)
    np.testing.assert_allclose(w / a_d, reference_w(name, q), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_normalisation_integrates_to_one(name, dim):
    """int W dV = int_0^2h W(r) S_D(r) dr = 1, S_D = 2 pi r (2D), 4 pi r^2 (3D)."""
    def integrand(r):
        return kernel_values(name, dim, r)[0][0] * (2 * math.pi * r if dim == 2 else 4 * math.pi * r * r)

    # split at q = 1 where the cubic changes branch (quad is exact-ish on each polynomial piece)
    total, err = quad(integrand, 0.0, 2 * H, points=[H], epsabs=0.0, epsrel=1e-12)
    assert err < 1e-10
    assert total == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_grad_factor_is_dw_dr_over_r(name, dim):
    """F = (dW/dr) / r, against a central difference with step 1e-5 h: truncation ~ (1e-5)^2 relative,
    round-off ~ 1e-16 / 1e-5 relative; both far below the 1e-7 asserted."""
    q = np.linspace(0.02, 1.98, 197)
    r = q * H
    step = 1e-5 * H
    w_plus, _ = kernel_values(name, dim, r + step)
    w_minus, _ = kernel_values(name, dim, r - step)
    _, f = kernel_values(name, dim, r)
    fd = (w_plus - w_minus) / (2 * step) / r
    scale = abs(kernel_values(name, dim, [1e-3 * H])[1][0])  # |F| near the centre, its largest value
    np.testing.assert_allclose(f, fd, rtol=1e-7, atol=1e-7 * scale)
    assert np.all(f < 0)  # W decreases monotonically over the support


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_kernel_vanishes_continuously_at_support_edge(name, dim):
    kern = KERNELS[name]
    a_d = normalisation(kern, dim, H)
    assert kernel_w(kern, 2.0, a_d) == 0.0
    assert kernel_f(kern, 2.0, a_d, H) == 0.0
    # approaching q = 2 from inside: W ~ (2 - q)^3 or faster, F ~ (2 - q)^2 or faster
    w0 = kernel_w(kern, 0.0, a_d)
    f0 = abs(kernel_f(kern, 1e-6, a_d, H))
    for eps in (1e-2, 1e-3):
        assert 0.0 < kernel_w(kern, 2.0 - eps, a_d) <= 0.3 * eps ** 3 * w0
        assert 0.0 < -kernel_f(kern, 2.0 - eps, a_d, H) <= eps ** 2 * f0


@pytest.mark.parametrize("dim", [2, 3])
def test_cubic_branches_join_at_q_one(dim):
    """The B-spline is C2: W and dW/dr (hence F) agree on both sides of q = 1."""
    a_d = normalisation(CUBIC, dim, H)
    below, above = 1.0 - 1e-12, 1.0 + 1e-12
    assert kernel_w(CUBIC, below, a_d) == pytest.approx(kernel_w(CUBIC, above, a_d), rel=1e-10)
    assert kernel_f(CUBIC, below, a_d, H) == pytest.approx(kernel_f(CUBIC, above, a_d, H), rel=1e-10)


# ---------------------------------------------------------------- lattice sums

# Largest |sum_j V_j W_ij - 1| and |sum_j V_j x_ji (x) grad W_ij - I| measured on an infinite square/cubic
# lattice with h = 1.2 sqrt(dim) dp, over lattice sites and 20 random points of a cell:
#   wendland 2D 3.1e-3 / 7.8e-3, 3D 4.9e-4 / 4.6e-4;  cubic 2D 1.7e-3 / 1.5e-2, 3D 6.6e-5 / 7.2e-4.
# This is the aliasing error of a lattice sum (Poisson summation: the kernel's Fourier transform at the
# reciprocal lattice vectors 2 pi n / dp), not round-off; it shrinks as h/dp grows, but not monotonically.
# The bounds are the measured values with about 30 % headroom.
LATTICE_TOL = {
    ("wendland", 2): (4e-3, 1e-2), ("wendland", 3): (7e-4, 7e-4),
    ("cubic", 2): (2.5e-3, 2e-2), ("cubic", 3): (1e-4, 1e-3),
}


def lattice_around(x, dim, dp, h):
    n = int(math.ceil(2 * h / dp)) + 2
    axis = np.arange(-n, n + 1) * dp
    pts = np.stack(np.meshgrid(*[axis] * dim, indexing="ij"), axis=-1).reshape(-1, dim)
    return pts - x  # x_j - x_i


def sample_points(dim):
    rng = np.random.default_rng(7)
    return [np.zeros(dim)] + list(rng.uniform(0.0, 1.0, (20, dim)))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_lattice_partition_of_unity(name, dim):
    dp = 0.01
    h = 1.2 * math.sqrt(dim) * dp
    tol = LATTICE_TOL[name, dim][0]
    for x in sample_points(dim):
        d = lattice_around(x * dp, dim, dp, h)
        w, _ = kernel_values(name, dim, np.linalg.norm(d, axis=1), h)
        assert dp ** dim * w.sum() == pytest.approx(1.0, abs=tol)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNEL_NAMES)
def test_lattice_first_order_consistency(name, dim):
    """sum_j V_j x_ji (x) grad_i W_ij = I, with grad_i W_ij = F x_ij = -F x_ji."""
    dp = 0.01
    h = 1.2 * math.sqrt(dim) * dp
    tol = LATTICE_TOL[name, dim][1]
    for x in sample_points(dim):
        d = lattice_around(x * dp, dim, dp, h)
        _, f = kernel_values(name, dim, np.linalg.norm(d, axis=1), h)
        moment = dp ** dim * np.einsum("ja,jb->ab", d, -f[:, None] * d)
        np.testing.assert_allclose(moment, np.eye(dim), atol=tol, rtol=0)
        # and the zeroth moment of the gradient, sum_j V_j grad W_ij, vanishes on the lattice by symmetry
        # only at a site; elsewhere it is the same aliasing error divided by h
        grad = dp ** dim * (-f[:, None] * d).sum(axis=0)
        if not x.any():
            np.testing.assert_allclose(grad * h, 0.0, atol=1e-12)


def lattice_laplacian_of_y_squared(h_over_dp, dp=0.01):
    """The viscous operator's Laplacian, sum_j V_j 2 (u_i - u_j) F_ij (Morris et al. 1997, Lo & Shao's form
    without eta), of u = y^2 at a site of the infinite square lattice. The exact value is 2."""
    h = h_over_dp * dp
    d = lattice_around(np.zeros(2), 2, dp, h)
    d = d[np.any(d != 0.0, axis=1)]
    _, f = kernel_values("wendland", 2, np.linalg.norm(d, axis=1), h)
    return dp ** 2 * np.sum(2.0 * (0.0 - d[:, 1] ** 2) * f)


def test_lattice_laplacian_aliasing_at_the_default_smoothing_length():
    """At h = 1.2 sqrt(2) dp the lattice sum of the viscous operator falls 0.62 % short of the Laplacian.
    The shortfall is set by h/dp alone, so at a fixed h/dp it does not shrink as dp does: it was the floor
    of the Poiseuille error (0.75 % at 40 across, 0.66 % at 80). At h = 2.5 dp, the Poiseuille case's
    smoothing length, the sum is exact to 3e-5."""
    default = lattice_laplacian_of_y_squared(1.2 * math.sqrt(2)) / 2.0 - 1.0
    assert -0.007 < default < -0.005
    assert abs(lattice_laplacian_of_y_squared(2.5) / 2.0 - 1.0) < 1e-4


def test_poiseuille_case_uses_the_aliasing_free_smoothing_length():
    from psph.cases import find_case
    from psph.config import load_toml, parse_case

    source, text = find_case("poiseuille-2d")
    case = parse_case(load_toml(text, source))
    assert case.h / case.numerics.dp == pytest.approx(2.5)
