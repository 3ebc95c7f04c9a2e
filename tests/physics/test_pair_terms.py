"""The fluid right-hand side (psph.physics.fluid through FluidRHS.evaluate) and the Tait equation of state,
on small periodic boxes against symmetry, conservation and analytic derivatives of smooth fields.

The smooth-field tests use one sine period over 40 particles (h/dp = 1.2 sqrt(dim), so k h = 0.27 in 2D,
0.33 in 3D). Their errors, measured as max |SPH - exact| / amplitude, are the kernel's smoothing error
plus the lattice error of the kernel moments (test_kernels: up to ~1e-2); they do not fall as dp^2
at fixed h/dp, because the lattice part does not shrink. The tolerances are the measured values with
about 30 % headroom.
"""

import math

import numpy as np
import pytest

from psph.assemble import FluidRHS
from psph.cases.build import build_particles
from psph.config import load_toml, parse_case, toml_value
from psph.decomposition.slabs import Decomposition
from psph.physics.eos import density_from_pressure, pressure_and_sound_speed

KERNELS = ["wendland", "cubic"]
RHO0 = 1000.0
C0 = 10.0




def make_case(dim, cells, dp, *, periodic=None, fluid_cells=None, fluid_lo=None, nu=0.0, gravity=(),
              fluid_extra="", c0=C0, **numerics):
    """A box of cells[a] * dp on each axis, fully periodic unless told, filled with fluid unless
    fluid_cells (and fluid_lo, in cells) say otherwise."""
    box = [float(n * dp) for n in cells]
    lo = [float(n * dp) for n in (fluid_lo or [0] * dim)]
    hi = [lo[a] + float(n * dp) for a, n in enumerate(fluid_cells or cells)]
    num = dict(dp=dp, sound_speed=c0, **numerics)
    text = f"""
[case]
name = "pair-terms"
dim = {dim}
[domain]
min = {toml_value([0.0] * dim)}
max = {toml_value(box)}
periodic = {toml_value(list(periodic) if periodic is not None else [True] * dim)}
[fluid]
rho0 = {RHO0}
nu = {nu}
gravity = {toml_value(list(gravity))}
{fluid_extra}
blocks = [{{min = {toml_value(lo)}, max = {toml_value(hi)}}}]
[numerics]
""" + "\n".join(f"{k} = {toml_value(v)}" for k, v in num.items()) + """
[run]
t_end = 1.0
"""
    return parse_case(load_toml(text))


def make_rhs(case, ps):
    rhs = FluidRHS(case, Decomposition(None, case.domain.min, case.domain.max, case.periodic, 2 * case.h))
    return rhs


def evaluate(case, ps):
    """Rates in the (sorted, in place) order of ps after the call."""
    return make_rhs(case, ps).evaluate(ps)


def jitter(ps, case, amount, seed):
    rng = np.random.default_rng(seed)
    ps["pos"][:] += rng.uniform(-amount, amount, ps["pos"].shape) * case.numerics.dp
    return rng


def disordered_state(case, seed):
    """Jittered positions, random velocities, densities, masses (and SPS stresses): no sum cancels by symmetry."""
    ps = build_particles(case)
    rng = jitter(ps, case, 0.3, seed=seed)
    n = len(ps)
    ps["vel"][:] = rng.normal(0.0, 0.5, ps["vel"].shape)
    ps["rho"][:] = RHO0 * (1 + 0.01 * rng.uniform(-1, 1, n))
    ps["mass"][:] *= rng.uniform(0.9, 1.1, n)
    if case.numerics.sps:
        ps["tau"] = rng.normal(0.0, 1e-3, (n, 3 if case.dim == 2 else 6))
    return ps


# ---------------------------------------------------------------- equation of state


def test_tait_pressure_and_sound_speed():
    rho0, c0, gamma, p_back = 1.29, 45.0, 7.0, 12.5
    rho = rho0 * np.linspace(0.97, 1.03, 61)
    p, c = np.empty_like(rho), np.empty_like(rho)
    pressure_and_sound_speed(rho, rho0, c0, gamma, p_back, p, c)
    np.testing.assert_allclose(p, c0 ** 2 * rho0 / gamma * ((rho / rho0) ** gamma - 1) + p_back, rtol=1e-13)
    assert p[30] == pytest.approx(p_back, abs=1e-12)
    # c^2 = dp/drho, against a central difference of the law itself
    step = 1e-6 * rho0
    p_hi, p_lo, scratch = np.empty_like(rho), np.empty_like(rho), np.empty_like(rho)
    pressure_and_sound_speed(rho + step, rho0, c0, gamma, p_back, p_hi, scratch)
    pressure_and_sound_speed(rho - step, rho0, c0, gamma, p_back, p_lo, scratch)
    np.testing.assert_allclose(c ** 2, (p_hi - p_lo) / (2 * step), rtol=1e-7)


@pytest.mark.parametrize("p_back", [0.0, 3.0])
def test_density_from_pressure_inverts_tait(p_back):
    rho0, c0, gamma = 1000.0, 20.0, 7.0
    rho = rho0 * np.linspace(0.9, 1.1, 41)
    p, c = np.empty_like(rho), np.empty_like(rho)
    pressure_and_sound_speed(rho, rho0, c0, gamma, p_back, p, c)
    np.testing.assert_allclose(density_from_pressure(p, rho0, c0, gamma, p_back), rho, rtol=1e-13)
    # hydrostatic: p = rho0 g d gives rho = rho0 (1 + rho0 g d / B)^(1/gamma), B = c0^2 rho0 / gamma
    d = 2.0
    b = c0 ** 2 * rho0 / gamma
    expected = rho0 * (1 + rho0 * 9.81 * d / b) ** (1 / gamma)
    assert density_from_pressure(rho0 * 9.81 * d + p_back, rho0, c0, gamma, p_back) == pytest.approx(expected,
                                                                                                       rel=1e-14)


# ---------------------------------------------------------------- symmetry and conservation

BOX = {2: ([20, 20], 0.05), 3: ([10, 10, 10], 0.1)}


@pytest.mark.parametrize("viscosity", ["artificial", "laminar"])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_uniform_lattice_at_rest_has_no_rates(kernel, dim, viscosity):
    """A periodic lattice at uniform density and rest: every pair sum cancels by symmetry. The density is
    1 % above rho0 so the pressure (and the pressure term's magnitude) is not zero."""
    cells, dp = BOX[dim]
    case = make_case(dim, cells, dp, kernel=kernel, viscosity=viscosity, nu=1e-3, density_diffusion="molteni",
                     alpha=0.1)
    ps = build_particles(case)
    ps["rho"][:] = 1.01 * RHO0
    rates = evaluate(case, ps)
    p = C0 ** 2 * RHO0 / 7.0 * (1.01 ** 7 - 1)
    scale = p / (1.01 * RHO0 * case.h)  # the size of one neighbour's pressure contribution
    np.testing.assert_allclose(rates.acc, 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(rates.drho, 0.0, atol=0.0)


MOMENTUM_MODELS = [("none", False), ("artificial", False), ("laminar", False), ("laminar", True)]


@pytest.mark.parametrize("viscosity,sps", MOMENTUM_MODELS)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_linear_momentum_is_conserved(kernel, dim, viscosity, sps):
    """Pressure, artificial, laminar and SPS forces are antisymmetric pair forces: sum_i m_i a_i = 0.
    Disordered positions, random velocities, densities and (for SPS) random stresses; no gravity."""
    cells, dp = BOX[dim]
    case = make_case(dim, cells, dp, kernel=kernel, viscosity=viscosity, sps=sps, nu=1e-2,
                     density_diffusion="molteni", alpha=0.5)
    ps = disordered_state(case, seed=dim)
    rates = evaluate(case, ps)
    force = ps["mass"][:, None] * rates.acc
    total, size = force.sum(axis=0), np.abs(force).sum(axis=0)
    assert np.all(size > 0)
    np.testing.assert_allclose(total / size, 0.0, atol=1e-13)


@pytest.mark.parametrize("viscosity", ["none", "artificial"])
@pytest.mark.parametrize("dim", [2, 3])
def test_angular_momentum_is_conserved_by_central_forces(dim, viscosity):
    """Pressure and Monaghan viscosity act along x_ij: sum_i m_i x_i x a_i = 0 for an isolated blob.
    (The Lo & Shao term acts along v_ij and does not conserve angular momentum.)"""
    cells, dp = BOX[dim]
    blob = [c // 2 for c in cells]
    case = make_case(dim, cells, dp, periodic=[False] * dim, fluid_cells=blob, fluid_lo=[c // 4 for c in cells],
                     viscosity=viscosity, alpha=0.5, density_diffusion="none")
    ps = build_particles(case)
    rng = jitter(ps, case, 0.3, seed=11 + dim)
    ps["vel"][:] = rng.normal(0.0, 0.5, ps["vel"].shape)
    ps["rho"][:] = RHO0 * (1 + 0.01 * rng.uniform(-1, 1, len(ps)))
    rates = evaluate(case, ps)
    x = ps["pos"] - ps["pos"].mean(axis=0)
    force = ps["mass"][:, None] * rates.acc
    if dim == 2:
        torque = x[:, 0] * force[:, 1] - x[:, 1] * force[:, 0]
        size = np.abs(torque).sum()
        assert abs(torque.sum()) < 1e-13 * size
    else:
        torque = np.cross(x, force)
        size = np.abs(torque).sum(axis=0)
        np.testing.assert_allclose(torque.sum(axis=0) / size, 0.0, atol=1e-13)


# ---------------------------------------------------------------- smooth fields against analytic derivatives

N_WAVE = 40  # particles per sine period
THIN = {2: 8, 3: 6}  # particles across the other axes: a periodic slab a little wider than the support


def wave_case(dim, axis, **kw):
    cells = [THIN[dim]] * dim
    cells[axis] = N_WAVE
    return make_case(dim, cells, 1.0 / N_WAVE, **kw)


def max_rel_error(actual, expected, amplitude):
    return np.abs(actual - expected).max() / amplitude


# measured max |error| / amplitude at 40 particles per period (see the module docstring)
#   (kernel, dim):          laminar  continuity  pressure  diffusion (eta = 0.1)
#   wendland 2D             1.1e-2   1.6e-2      1.6e-2    2.5e-2
#   wendland 3D             0.7e-2   1.4e-2      1.4e-2    1.8e-2
#   cubic 2D                1.3e-2   1.9e-2      1.9e-2    2.6e-2
#   cubic 3D                0.9e-2   1.7e-2      1.7e-2    1.9e-2
TOL_LAMINAR, TOL_DIVERGENCE, TOL_DIFFUSION = 0.018, 0.025, 0.035


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_laminar_viscosity_on_shear_wave(kernel, dim):
    """u = U sin(2 pi y): a_x = nu d2u/dy2 = -nu (2 pi)^2 U sin(2 pi y), a_y = a_z = 0 (rho = rho0, so p = 0).
    eta = 0.01 h: the regularisation biases the operator by about eta^2 / (r^2 / h^2), 1e-4 here."""
    nu, u = 1e-2, 0.3
    case = wave_case(dim, 1, kernel=kernel, viscosity="laminar", nu=nu, eta=0.01, density_diffusion="none")
    ps = build_particles(case)
    ps["vel"][:, 0] = u * np.sin(2 * math.pi * ps["pos"][:, 1])
    rates = evaluate(case, ps)
    y = ps["pos"][:, 1]
    amplitude = nu * (2 * math.pi) ** 2 * u
    err = max_rel_error(rates.acc[:, 0], -amplitude * np.sin(2 * math.pi * y), amplitude)
    assert err < TOL_LAMINAR
    np.testing.assert_allclose(rates.acc[:, 1:], 0.0, atol=1e-12 * amplitude)
    np.testing.assert_allclose(rates.drho, 0.0, atol=1e-9 * RHO0 * u)  # divergence free


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_pressure_gradient_of_sine_pressure(kernel, dim):
    """p = p0 + A sin(2 pi x), rho from the inverse Tait law, masses rho dp^dim (so the particle volumes are
    the lattice volume, as for a real compressed state): a = -dp/dx / rho. The constant p0 must not push."""
    a_p = 2.0
    case = wave_case(dim, 0, kernel=kernel, viscosity="none", density_diffusion="none")
    ps = build_particles(case)
    x = ps["pos"][:, 0]
    ps["rho"][:] = density_from_pressure(3 * a_p + a_p * np.sin(2 * math.pi * x), RHO0, C0, 7.0)
    ps["mass"][:] = ps["rho"] * case.numerics.dp ** dim
    rates = evaluate(case, ps)
    x, rho = ps["pos"][:, 0], ps["rho"]
    amplitude = 2 * math.pi * a_p / RHO0
    err = max_rel_error(rates.acc[:, 0], -2 * math.pi * a_p * np.cos(2 * math.pi * x) / rho, amplitude)
    assert err < TOL_DIVERGENCE
    np.testing.assert_allclose(rates.acc[:, 1:], 0.0, atol=1e-12 * amplitude)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_continuity_of_compressive_wave(kernel, dim):
    """v_x = U sin(2 pi x) at uniform density: drho/dt = -rho0 div v = -rho0 2 pi U cos(2 pi x)."""
    u = 0.2
    case = wave_case(dim, 0, kernel=kernel, viscosity="none", density_diffusion="none")
    ps = build_particles(case)
    ps["vel"][:, 0] = u * np.sin(2 * math.pi * ps["pos"][:, 0])
    rates = evaluate(case, ps)
    x = ps["pos"][:, 0]
    amplitude = RHO0 * 2 * math.pi * u
    assert max_rel_error(rates.drho, -amplitude * np.cos(2 * math.pi * x), amplitude) < TOL_DIVERGENCE


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_molteni_diffusion_smooths_density_wave(kernel, dim):
    """At rest, rho = rho0 (1 + e sin(2 pi x)): drho/dt is the diffusion alone, delta h c0 lap rho
    = -delta h c0 (2 pi)^2 rho0 e sin(2 pi x): opposite to the perturbation, and it conserves
    sum_i V_i drho_i (the pair term is antisymmetric in i, j). Default eta = 0.1 h: it lowers the
    operator by about 1.4 % on top of the smoothing error (1.1 % at eta = 0.01 h, 2D Wendland)."""
    eps, delta = 1e-3, 0.1
    case = wave_case(dim, 0, kernel=kernel, viscosity="none", density_diffusion="molteni", delta=delta)
    ps = build_particles(case)
    ps["rho"][:] = RHO0 * (1 + eps * np.sin(2 * math.pi * ps["pos"][:, 0]))
    rates = evaluate(case, ps)
    x = ps["pos"][:, 0]
    amplitude = delta * case.h * C0 * (2 * math.pi) ** 2 * RHO0 * eps
    perturbation = np.sin(2 * math.pi * x)
    assert max_rel_error(rates.drho, -amplitude * perturbation, amplitude) < TOL_DIFFUSION
    crest = np.abs(perturbation) > 0.9
    assert np.all(np.sign(rates.drho[crest]) == -np.sign(perturbation[crest]))
    vol = ps["mass"] / ps["rho"]
    assert abs((vol * rates.drho).sum()) < 1e-13 * (vol * np.abs(rates.drho)).sum()


@pytest.mark.parametrize("kernel", KERNELS)
def test_fourtakas_diffusion_leaves_hydrostatic_column_alone(kernel):
    """A hydrostatic column (periodic in x, free top and bottom, no walls). The Molteni term vanishes inside,
    where the Tait density is nearly linear in depth, but not where the support is cut (top and bottom rows).
    The Fourtakas term subtracts the hydrostatic rho^H_ji = rho0 ((1 + rho0 g . x_ji / B)^(1/gamma) - 1),
    which is exact for a pair at the surface; at depth d the Tait law's curvature leaves a fraction
    (1 - 1/gamma) rho0 g d / B of the pair difference (1.8 % at the bottom here; measured 1.7 %).
    A sign error in rho^H would double the Molteni rate instead."""
    dp, gravity, c0, gamma = 0.05, 9.81, 40.0, 7.0
    depth = 10 * dp
    common = dict(periodic=[True, False], fluid_cells=[10, 10], fluid_lo=[0, 5], gravity=[0.0, -gravity],
                  fluid_extra="hydrostatic_start = true", kernel=kernel, viscosity="none", delta=0.1, c0=c0)
    drho = {}
    for model in ("molteni", "fourtakas"):
        case = make_case(2, [10, 20], dp, density_diffusion=model, **common)
        ps = build_particles(case)
        drho[model] = evaluate(case, ps).drho
    molteni, fourtakas = np.abs(drho["molteni"]).max(), np.abs(drho["fourtakas"]).max()
    # the Molteni scale: delta h c0 |grad rho| / h, grad rho = rho0 g / c0^2 at the surface
    assert molteni > 0.5 * 0.1 * c0 * RHO0 * gravity / c0 ** 2
    remainder = (1 - 1 / gamma) * RHO0 * gravity * depth / (c0 ** 2 * RHO0 / gamma)
    assert fourtakas < 1.25 * remainder * molteni


# ---------------------------------------------------------------- SPS turbulence


def reference_f(kernel, q, h, a_d):
    """F = (dW/dr) / r, written out independently of psph.kernels (formulas checked in test_kernels)."""
    if kernel == "wendland":
        return np.where(q < 2, -5 * a_d / h ** 2 * (1 - q / 2) ** 3, 0.0)
    inner = a_d * (-3 + 2.25 * q) / h ** 2
    outer = -0.75 * a_d * (2 - q) ** 2 / (h ** 2 * np.maximum(q, 1e-300))
    return np.where(q < 1, inner, np.where(q < 2, outer, 0.0))


def velocity_gradient(ps, case, kernel):
    """G_ab = du_a/dx_b = sum_j V_j (u_j - u_i)_a dW/dx_b, brute force over minimum images."""
    from psph.kernels import KERNELS as IDS, normalisation

    pos, vel = ps["pos"], ps["vel"]
    box = np.array(case.domain.max) - np.array(case.domain.min)
    d = pos[:, None, :] - pos[None, :, :]
    d -= box * np.round(d / box)
    r = np.sqrt((d * d).sum(axis=-1))
    h = case.h
    f = reference_f(kernel, r / h, h, normalisation(IDS[kernel], case.dim, h))
    np.fill_diagonal(f, 0.0)
    vol = ps["mass"] / ps["rho"]
    du = vel[None, :, :] - vel[:, None, :]  # u_j - u_i
    return np.einsum("ij,ija,ijb->iab", vol[None, :] * f, du, d)  # grad_i W = F x_ij


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", KERNELS)
def test_sps_stress_and_dissipation(kernel, dim):
    """Dalrymple & Rogers (2006): tau / rho = 2 nu_t S - 2/3 nu_t tr(S) I - 2/3 C_I dp^2 |S|^2 I,
    nu_t = (Cs dp)^2 |S|, |S| = sqrt(2 S:S); psph stores tau / rho^2. The stress must equal that formula on
    an independently computed velocity gradient, and its power, sum_i m_i v_i . a_i^SPS, is exactly
    -sum_i m_i (tau_i / rho_i) : G_i for these pair forms (uniform rho) -- negative: SPS dissipates."""
    cells, dp = BOX[dim]  # box edge > 2 supports: minimum image is the only image
    case = make_case(dim, cells, dp, kernel=kernel, viscosity="laminar", nu=1e-6, sps=True,
                     density_diffusion="none")
    ps = build_particles(case)
    rng = jitter(ps, case, 0.2, seed=5 + dim)
    n = len(ps)
    ps["vel"][:] = rng.normal(0.0, 0.5, ps["vel"].shape)
    ps["tau"] = np.zeros((n, 3 if dim == 2 else 6))
    first = evaluate(case, ps)  # tau = 0: no SPS force yet, the stress of this state comes back
    g = velocity_gradient(ps, case, kernel)
    s = 0.5 * (g + g.transpose(0, 2, 1))
    s_norm = np.sqrt(2 * np.einsum("iab,iab->i", s, s))
    nu_t = (case.numerics.sps_cs * dp) ** 2 * s_norm
    trace = np.trace(s, axis1=1, axis2=2)
    eye = np.eye(dim)[None]
    kin = 2 * nu_t[:, None, None] * s - (2 / 3) * (nu_t * trace)[:, None, None] * eye \
        - (2 / 3) * case.numerics.sps_ci * dp ** 2 * (s_norm ** 2)[:, None, None] * eye
    stored = kin / ps["rho"][:, None, None]
    upper = [(0, 0), (0, 1), (1, 1)] if dim == 2 else [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
    expected = np.stack([stored[:, a, b] for a, b in upper], axis=1)
    np.testing.assert_allclose(first.tau, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())

    ps["tau"][:] = first.tau
    second = evaluate(case, ps)
    power_off = (ps["mass"] * (ps["vel"] * first.acc).sum(axis=1)).sum()
    power_on = (ps["mass"] * (ps["vel"] * second.acc).sum(axis=1)).sum()
    dissipation = -(ps["mass"] * np.einsum("iab,iab->i", kin, g)).sum()
    assert power_off < 0  # laminar viscosity alone dissipates: 1/2 sum m_i m_j K_ij |v_ij|^2, K_ij <= 0
    assert dissipation < 0
    assert power_on - power_off == pytest.approx(dissipation, rel=1e-9)
    assert power_on < power_off


# ---------------------------------------------------------------- float32 pair terms

FLOAT32_SCENES = [("artificial", False, "fourtakas", "none"), ("laminar", True, "molteni", "delta_plus")]


@pytest.mark.parametrize("viscosity,sps,diffusion,shifting", FLOAT32_SCENES)
@pytest.mark.parametrize("dim", [2, 3])
def test_float32_pair_terms_agree_with_float64_to_single_precision(dim, viscosity, sps, diffusion, shifting):
    """numerics.precision = "float32" rounds each pair's inputs and terms to single precision (epsilon 6e-8)
    and sums them per lane. On the same disordered state every rate agrees with float64 to that precision
    times the cancellation of its sum (measured 1e-7 to 2.3e-6 of each rate's largest value), and differs
    from it, so the float32 kernel ran."""
    cells, dp = BOX[dim]
    rates = {}
    for precision in ("float64", "float32"):
        case = make_case(dim, cells, dp, viscosity=viscosity, sps=sps, nu=1e-2, density_diffusion=diffusion,
                         shifting=shifting, alpha=0.5, gravity=[0.0] * (dim - 1) + [-9.81], c0=50.0,
                         precision=precision)
        ps = disordered_state(case, seed=dim)
        r = make_rhs(case, ps).evaluate(ps)
        order = np.argsort(ps["gid"])
        rates[precision] = {k: getattr(r, k)[order] for k in ("acc", "drho", "signal", "tau", "gradc", "divr")
                            if getattr(r, k) is not None}
    for k, want in rates["float64"].items():
        got = rates["float32"][k]
        scale = np.abs(want).max()
        assert scale > 0 and not np.array_equal(got, want), k
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-5 * scale, err_msg=k)


@pytest.mark.parametrize("dim", [2, 3])
def test_float32_pair_forces_conserve_momentum_to_single_precision(dim):
    """Each pair's force is computed twice (gather form), at i and at j, each rounded to float32: the total
    force cancels to float32 round-off of the forces' sizes (measured 2e-8), not to float64's 1e-13."""
    cells, dp = BOX[dim]
    case = make_case(dim, cells, dp, viscosity="laminar", sps=True, nu=1e-2, density_diffusion="molteni",
                     shifting="delta_plus", precision="float32")  # the second scene's kernel, without gravity
    ps = disordered_state(case, seed=dim + 10)
    rates = evaluate(case, ps)
    force = ps["mass"][:, None] * rates.acc
    total, size = force.sum(axis=0), np.abs(force).sum(axis=0)
    np.testing.assert_allclose(total / size, 0.0, atol=2e-7)
    assert np.abs(total / size).max() > 1e-12  # rounded in float32, not float64
