"""Reference solutions (psph.validation.references) and per-case observers on fields with known errors."""

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from psph.cases.build import build_particles
from psph.config import load_toml, parse_case
from psph.validation import references as ref
from psph.validation.observers import LocalReduce, Observer, make_observer

REFDATA = Path(__file__).parents[3] / "shared" / "refdata"
needs_refdata = pytest.mark.skipif(not REFDATA.is_dir(), reason="reference data not present")

# Morris et al. parameters of analytic_poiseuille_couette_profiles.csv (its header)
L_CH, NU_CH, F_CH = 1e-3, 1e-6, 1e-4
U_MAX_CH = F_CH * L_CH ** 2 / (8 * NU_CH)


def read_refdata(name):
    with open(REFDATA / name) as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def make_case(validation, dim=2, domain_max=1.0, block_max=1.0, gravity=(), extra="", dp=0.05):
    """A minimal case: domain [0, domain_max], one fluid block [0, block_max] (scalars fill every axis), with the
    reference `validation` set after parsing: an observer is checked here on fields made up for it, not on a
    case the reference fits (which parse_case would ask for)."""
    def vec(x):
        return list(x) if isinstance(x, (list, tuple)) else [float(x)] * dim
    text = f"""
[case]
name = "t"
dim = {dim}
[domain]
min = {vec(0.0)}
max = {vec(domain_max)}
[fluid]
rho0 = 1000.0
gravity = {list(gravity)}
{extra}
blocks = [{{min = {vec(0.0)}, max = {vec(block_max)}}}]
[numerics]
dp = {dp}
sound_speed = 100.0
[run]
t_end = 1.0
"""
    case = parse_case(load_toml(text))
    return dataclasses.replace(case, case=dataclasses.replace(case.case, validation=validation))


def down(dim, g=9.81):
    """Gravity along -y."""
    return [0.0, -g] + [0.0] * (dim - 2)


def fields_of(particles):
    return {k: particles[k].copy() for k in ("pos", "vel", "rho", "mass", "kind", "gid")}


# ---------------------------------------------------------------- references


@needs_refdata
@pytest.mark.parametrize("t", [0.0225, 0.045, 0.1125, 0.225, 1.0])
def test_poiseuille_series_matches_refdata(t):
    rows = read_refdata("analytic_poiseuille_couette_profiles.csv")
    y = np.array([float(r["y"]) for r in rows])
    expected = np.array([float(r[f"pois_t{t}"]) for r in rows])
    # the CSV prints 7 significant digits (%.6e) of the same 200-term series: half an ulp of the print is
    # 5e-7 relative; atol covers the round-off values (~1e-21) printed at the upper wall
    np.testing.assert_allclose(ref.poiseuille_velocity(y, t, L_CH, NU_CH, F_CH), expected,
                               rtol=1e-6, atol=1e-7 * U_MAX_CH)


def test_poiseuille_limits():
    y = np.linspace(0, L_CH, 41)
    steady = ref.poiseuille_velocity(y, math.inf, L_CH, NU_CH, F_CH)
    np.testing.assert_allclose(steady, F_CH / (2 * NU_CH) * y * (L_CH - y))
    assert steady.max() == pytest.approx(U_MAX_CH)
    # at rest at t = 0 up to the series truncation (< 2e-6 of u_max for 200 terms)
    np.testing.assert_allclose(ref.poiseuille_velocity(y, 0.0, L_CH, NU_CH, F_CH), 0.0, atol=2e-6 * U_MAX_CH)
    # the slowest mode decays as exp(-pi^2 nu t / L^2): after 3 L^2/nu the profile is steady to 1e-12
    late = ref.poiseuille_velocity(y, 3 * L_CH ** 2 / NU_CH, L_CH, NU_CH, F_CH)
    np.testing.assert_allclose(late, steady, atol=1e-12 * U_MAX_CH)


def test_taylor_green_decay_rate():
    assert ref.taylor_green_decay_rate(100.0) == pytest.approx(-8 * math.pi ** 2 / 100)
    L, U, Re = 2.0, 3.0, 50.0
    nu = U * L / Re
    assert ref.taylor_green_decay_rate(Re, L, U) == pytest.approx(-8 * math.pi ** 2 * nu / L ** 2)


@needs_refdata
def test_taylor_green_matches_refdata():
    rows = read_refdata("analytic_taylor_green_decay.csv")
    t = np.array([float(r["t"]) for r in rows])
    # at (x, y) = (0, 1/4): u = -U e^{bt}, v = 0; the CSV prints 7 significant digits
    u, v = zip(*(ref.taylor_green_velocity(0.0, 0.25, ti, 100.0) for ti in t))
    np.testing.assert_allclose(-np.array(u), [float(r["u_max"]) for r in rows], rtol=1e-6)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    b = ref.taylor_green_decay_rate(100.0)
    np.testing.assert_allclose(np.exp(2 * b * t), [float(r["KE_ratio"]) for r in rows], rtol=1e-6)


def test_hydrostatic_pressure():
    assert ref.hydrostatic_pressure(2.0, 1000.0, 9.81) == pytest.approx(19620.0)


@needs_refdata
@pytest.mark.parametrize("a_in, name, n", [(1.125, "MM_a1.125in", 10), (2.25, "MM_a2.25in", 15)])
def test_martin_moyce_shipped_copy_equals_refdata(a_in, name, n):
    rows = [r for r in read_refdata("dam_break_surge_front.csv") if r["set"] == name]
    T, Z = ref.martin_moyce(a_in)
    assert len(T) == len(Z) == len(rows) == n
    np.testing.assert_array_equal(T, [float(r["T"]) for r in rows])
    np.testing.assert_array_equal(Z, [float(r["Z"]) for r in rows])


def test_martin_moyce_unknown_set():
    with pytest.raises(ValueError, match="Martin & Moyce"):
        ref.martin_moyce(3.0)


# ---------------------------------------------------------------- observers


@pytest.mark.parametrize("validation, columns", [
    ("none", ()),
    ("hydrostatic", ("max_speed", "kinetic_energy_per_mass")),
    ("poiseuille", ("u_max",)),
    ("taylor_green", ("u_max", "kinetic_energy")),
    ("dam_break", ("front_z", "front_Z", "front_T")),
])
def test_make_observer_columns(validation, columns):
    gravity = down(2) if validation in ("hydrostatic", "dam_break") else ()
    obs = make_observer(make_case(validation, gravity=gravity))
    assert obs.columns == columns


def test_none_observer_is_empty():
    obs = make_observer(make_case("none"))
    assert type(obs) is Observer
    fields = fields_of(build_particles(obs.case))
    assert obs.observe(0.0, fields, LocalReduce) == {}
    assert obs.metrics(0.1, fields) == {}


@pytest.mark.parametrize("dim", [2, 3])
def test_hydrostatic_exact_densities(dim):
    case = make_case("hydrostatic", dim, domain_max=1.2, block_max=0.5, gravity=down(dim),
                     extra="hydrostatic_start = true")
    obs = make_observer(case)
    fields = fields_of(build_particles(case))
    row = obs.observe(0.0, fields, LocalReduce)
    assert row == {"max_speed": 0.0, "kinetic_energy_per_mass": 0.0}
    m = obs.metrics(0.5, fields)
    assert set(m) == {"pressure_max_rel_error", "pressure_l2_rel_error", "pressure_rel_error_bottom",
                      "drift_max_speed_over_sqrt_gH", "kinetic_energy_per_mass_max_over_gH"}
    assert all(isinstance(v, float) for v in m.values())
    for name in ("pressure_max_rel_error", "pressure_l2_rel_error", "pressure_rel_error_bottom"):
        assert m[name] < 1e-10
    assert m["drift_max_speed_over_sqrt_gH"] == 0.0


def test_hydrostatic_known_errors():
    """Uniform rho0 (zero pressure) misses the bottom layer's p by (H - dp/2)/H; a uniform speed shows as drift."""
    case = make_case("hydrostatic", domain_max=1.2, block_max=0.5, gravity=down(2))
    obs = make_observer(case)
    fields = fields_of(build_particles(case))
    fields["vel"][fields["kind"] == 0] = (0.1, 0.0)
    obs.observe(0.0, fields, LocalReduce)
    m = obs.metrics(0.0, fields)
    H, dp, gH = 0.5, 0.05, 9.81 * 0.5
    assert m["pressure_rel_error_bottom"] == pytest.approx((H - dp / 2) / H)
    assert m["pressure_max_rel_error"] == pytest.approx((H - dp / 2) / H)
    assert m["drift_max_speed_over_sqrt_gH"] == pytest.approx(0.1 / math.sqrt(gH))
    assert m["kinetic_energy_per_mass_max_over_gH"] == pytest.approx(0.5 * 0.1 ** 2 / gH)


@pytest.mark.parametrize("t", [0.5, 5.0])
def test_poiseuille_observer_exact_series(t):
    case = make_case("poiseuille", gravity=(1e-3, 0.0), extra="nu = 0.01")
    obs = make_observer(case)
    fields = fields_of(build_particles(case))
    y = fields["pos"][:, 1]
    u = ref.poiseuille_velocity(y, t, 1.0, 0.01, 1e-3)
    fields["vel"][:, 0] = u
    assert obs.observe(t, fields, LocalReduce)["u_max"] == pytest.approx(u.max())
    m = obs.metrics(t, fields)
    assert m["velocity_linf_error"] < 1e-12 and m["velocity_l2_error"] < 1e-12
    steady = ref.poiseuille_velocity(y, math.inf, 1.0, 0.01, 1e-3)
    u_ref = 1e-3 / (8 * 0.01)
    assert m["velocity_linf_error_steady"] == pytest.approx(np.max(np.abs(u - steady)) / u_ref)


def test_poiseuille_without_viscosity_gives_nan():
    case = make_case("poiseuille", gravity=(1e-3, 0.0))
    m = make_observer(case).metrics(1.0, fields_of(build_particles(case)))
    assert set(m) == {"velocity_linf_error", "velocity_l2_error", "velocity_linf_error_steady"}
    assert all(math.isnan(v) for v in m.values())


def taylor_green_run(rate_factor, times=np.linspace(0.0, 1.0, 21)):
    """The built Taylor-Green start (Re = 100) decayed at rate_factor * b; returns (metrics at the end, max |v0|)."""
    case = make_case("taylor_green", extra='nu = 0.01\ninitial_flow = "taylor_green"')
    obs = make_observer(case)
    fields = fields_of(build_particles(case))
    v0 = fields["vel"].copy()
    b = ref.taylor_green_decay_rate(100.0)
    for t in times:
        fields["vel"] = v0 * math.exp(rate_factor * b * t)
        obs.observe(t, fields, LocalReduce)
    return obs.metrics(times[-1], fields), np.linalg.norm(v0, axis=1).max()


def test_taylor_green_exact_decay():
    m, _ = taylor_green_run(1.0)
    assert set(m) == {"decay_rate_error", "decay_rate_error_energy", "velocity_l1_error", "velocity_linf_error"}
    for v in m.values():
        assert v < 1e-10


def test_taylor_green_wrong_rate():
    """Decaying 10 % too fast: both rate errors are 0.1; at t = 1 the field is short by 1 - e^{0.1 b} of the
    amplitude, times the largest |v0| / U on the lattice for the maximum error."""
    m, v0_max = taylor_green_run(1.1)
    assert m["decay_rate_error"] == pytest.approx(0.1)
    assert m["decay_rate_error_energy"] == pytest.approx(0.1)
    b = ref.taylor_green_decay_rate(100.0)
    assert m["velocity_linf_error"] == pytest.approx(v0_max * (1 - math.exp(0.1 * b)))


def test_taylor_green_build_matches_reference():
    """The builder's initial field is the reference at t = 0 (same phase and sign)."""
    case = make_case("taylor_green", extra='nu = 0.01\ninitial_flow = "taylor_green"')
    p = build_particles(case)
    u, v = ref.taylor_green_velocity(p["pos"][:, 0], p["pos"][:, 1], 0.0, 100.0, phase=ref.LATTICE_PHASE)
    np.testing.assert_allclose(p["vel"], np.stack([u, v], axis=1), atol=1e-14)


def dam_break_case(dim):
    """A column a = 1 wide and 2 high (1 deep in 3D) in a 4 x 2 (x 2) domain."""
    return make_case("dam_break", dim, domain_max=[4.0] + [2.0] * (dim - 1),
                     block_max=[1.0, 2.0] + [1.0] * (dim - 2), gravity=down(dim), dp=0.1)


def dam_break_metrics(dim, factor=1.0, delay=0.0):
    """A front that follows factor * Z of the a = 2.25 in set, `delay` (in T) late (one toe particle per record)."""
    case = dam_break_case(dim)
    obs = make_observer(case)
    fields = fields_of(build_particles(case))
    a, dp, g = 1.0, 0.1, 9.81
    assert obs.observe(0.0, fields, LocalReduce)["front_Z"] == pytest.approx(1.0)
    T, Z = ref.martin_moyce(2.25)
    toe = np.flatnonzero((fields["kind"] == 0) & (fields["pos"][:, 1] < 0.5 * a))[0]
    for Ti, Zi in zip(T + delay, Z):
        fields["pos"][toe, 0] = factor * Zi * a - dp / 2
        row = obs.observe(Ti / math.sqrt(2 * g / a), fields, LocalReduce)
        assert row["front_T"] == pytest.approx(Ti)
    return obs.metrics((T[-1] + delay) / math.sqrt(2 * g / a), fields)


@pytest.mark.parametrize("dim", [2, 3])
def test_dam_break_on_experiment(dim):
    m = dam_break_metrics(dim)
    assert set(m) == {"surge_front_max_rel_error", "surge_front_mean_rel_error", "surge_front_signed_mean",
                      "surge_front_max_rel_error_a1125", "time_origin_shift_T", "time_origin_shift_s"}
    for name in ("surge_front_max_rel_error", "surge_front_mean_rel_error", "surge_front_signed_mean",
                 "time_origin_shift_T"):
        assert abs(m[name]) < 1e-12
    # the other set differs from this one by a few percent
    assert 0 < m["surge_front_max_rel_error_a1125"] < 0.1


@pytest.mark.parametrize("delay", [-0.3, 0.2])
def test_dam_break_time_origin_is_aligned_at_z_1_44(delay):
    """Martin & Moyce normalised their time axis at Z = 1.44: a front that is the experiment moved in time
    has no error, and the shift found is the delay."""
    m = dam_break_metrics(2, delay=delay)
    assert m["time_origin_shift_T"] == pytest.approx(-delay)
    assert m["time_origin_shift_s"] == pytest.approx(-delay / math.sqrt(2 * 9.81))
    assert m["surge_front_max_rel_error"] < 1e-12


def test_dam_break_faster_front_is_an_error():
    """A front 5 % further along at every T passes Z = 1.44 earlier; the alignment takes up part of that, but
    not the faster spread."""
    m = dam_break_metrics(2, factor=1.05)
    assert m["time_origin_shift_T"] > 0
    assert 0.005 < m["surge_front_signed_mean"] < 0.05
    assert m["surge_front_max_rel_error"] < 0.05


def test_dam_break_uncovered_gives_nan():
    case = dam_break_case(2)
    obs = make_observer(case)
    m = obs.metrics(0.0, fields_of(build_particles(case)))
    assert all(math.isnan(v) for v in m.values())
