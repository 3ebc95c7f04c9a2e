"""The observers of the open-boundary cases, on histories and states with known answers."""

import math

import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.cases.build import build_particles
from psph.config import load_toml, parse_case
from psph.kinds import Kind
from psph.validation.observers import make_observer
from psph.validation.periodic import periodic_fit
from psph.validation.turek_hron_cfd import reference_for


def builtin(name, *replacements):
    text = builtin_cases()[name].read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    return parse_case(load_toml(text))


def test_references_are_found_by_mean_speed():
    assert reference_for(0.2)[0] == "CFD1" and reference_for(1.0)[0] == "CFD2" and reference_for(2.0)[0] == "CFD3"
    assert reference_for(0.5) is None


def shedding(t, rng=None, noise=0.0):
    """A lift like CFD3's: about -11.9 N/m at 4.3956 Hz, with a third harmonic, plus white noise."""
    theta = 2 * math.pi * 4.3956 * t + 0.3
    y = -11.9 + 430.0 * np.sin(theta) + 30.0 * np.sin(3 * theta + 0.1)
    return y if rng is None else y + noise * rng.standard_normal(t.size)


THETA = np.linspace(0.0, 2 * math.pi, 200001)
HALF_RANGE = 0.5 * np.ptp(430.0 * np.sin(THETA) + 30.0 * np.sin(3 * THETA + 0.1))  # about 404: the third harmonic
                                                                                  # flattens the peaks


def test_the_periodic_fit_measures_a_clean_shedding_exactly():
    t = np.cumsum(np.random.default_rng(1).uniform(4e-4, 6e-4, 16000))  # a varying dt, as a run's rows
    fit = periodic_fit(t, shedding(t), 2.0, 10.0)
    assert fit.frequency == pytest.approx(4.3956, rel=1e-6)
    assert fit.amplitude == pytest.approx(HALF_RANGE, rel=1e-4) and fit.mean == pytest.approx(-11.9, abs=1e-6)
    assert fit.explained == pytest.approx(1.0, abs=1e-9) and fit.periods == int(4.3956 * (t[-1] - t[0]))


def test_the_periodic_fit_is_not_inflated_by_noise_that_swamps_the_peaks():
    """Noise as strong as the signal (the raw peak-to-peak then overstates the amplitude by half or more)."""
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 4.0, 5e-4)
    y = shedding(t, rng, 300.0)
    fit = periodic_fit(t, y, 2.0, 10.0)
    assert 0.5 * np.ptp(y) > 1.5 * HALF_RANGE
    assert fit.frequency == pytest.approx(4.3956, rel=3e-3) and fit.amplitude == pytest.approx(HALF_RANGE, rel=0.03)
    assert 0.5 < fit.explained < 0.9


def test_the_periodic_fit_claims_nothing_from_too_short_a_record():
    t = np.arange(0.0, 0.5, 1e-3)
    assert periodic_fit(t, np.sin(2 * math.pi * 4.4 * t), 2.0, 10.0) is None


def test_periodic_turek_hron_errors_come_from_the_fit_over_the_second_half():
    case = builtin("turek-hron-cfd3")
    obs = make_observer(case)
    rng = np.random.default_rng(3)
    t = np.arange(5e-4, 8.0, 5e-4)
    lift = np.where(t < 4.0, 0.0, shedding(t, rng, 100.0))   # no shedding in the first half: it is left out
    for tk, fy in zip(t, lift):
        obs.loads(tk, {"cylinder_fx": 439.45 * 1.03, "cylinder_fy": fy})
    m = obs.metrics(8.0, {})
    assert m["drag_error"] == pytest.approx(0.03, abs=1e-9)
    assert m["frequency_error"] < 3e-3 and m["lift_fit_explained"] > 0.8
    assert m["fy_amplitude"] == pytest.approx(HALF_RANGE, rel=0.01)
    assert m["lift_amplitude_error"] == pytest.approx(abs(m["fy_amplitude"] - 437.81) / 437.81, rel=1e-12)


def test_steady_turek_hron_errors_average_the_last_quarter():
    case = builtin("turek-hron-cfd1")
    obs = make_observer(case)
    for k in range(400):
        t = 0.025 * (k + 1)
        ring = 5.0 * math.exp(-t) * math.sin(7.0 * t)   # a transient that the last quarter no longer holds
        obs.loads(t, {"cylinder_fx": 14.29 * 1.02 + ring, "cylinder_fy": 1.119 * 0.95})
    m = obs.metrics(10.0, {})
    assert m["drag_error"] == pytest.approx(0.02, abs=1e-3) and m["lift_error"] == pytest.approx(0.05, abs=1e-9)


def test_inflow_start_carries_the_inlet_profile_down_the_channel():
    case = builtin("turek-hron-cfd1")
    assert case.fluid.initial_flow == "inflow"
    ps = build_particles(case)
    fluid = ps["kind"] == Kind.FLUID
    y = ps["pos"][fluid, 1]
    expected = 6 * 0.2 * (y / 0.41) * (1 - y / 0.41)
    assert np.allclose(ps["vel"][fluid, 0], expected) and not ps["vel"][fluid, 1].any()


def test_channel_profile_error_of_the_exact_profile_is_zero():
    case = builtin("channel-2d")
    ps = build_particles(case)
    fields = dict(ps.fields)
    y = fields["pos"][:, 1]
    fields["vel"] = fields["vel"].copy()
    fields["vel"][:, 0] = 6 * 0.1 * (y / 0.1) * (1 - y / 0.1)
    m = make_observer(case).metrics(10.0, fields)
    assert m["profile_error"] < 1e-12
    # the midpoint rule over the lattice's rows, on a concave parabola: 1 + 1 / (2 n^2) for n = 40 rows
    assert m["flow_rate_ratio"] == pytest.approx(1 + 1 / (2 * 40 ** 2), rel=1e-9)
    fields["vel"][:, 0] *= 1.01
    assert make_observer(case).metrics(10.0, fields)["profile_error"] == pytest.approx(0.01, rel=0.02)
