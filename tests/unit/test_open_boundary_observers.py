"""The observers of the open-boundary cases, on histories and states with known answers."""

import math

import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.cases.build import build_particles
from psph.config import load_toml, parse_case
from psph.kinds import Kind
from psph.validation.observers import make_observer
from psph.validation.turek_hron_cfd import last_periods, reference_for


def builtin(name, *replacements):
    text = builtin_cases()[name].read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    return parse_case(load_toml(text))


def test_references_are_found_by_mean_speed():
    assert reference_for(0.2)[0] == "CFD1" and reference_for(1.0)[0] == "CFD2" and reference_for(2.0)[0] == "CFD3"
    assert reference_for(0.5) is None


def test_last_periods_measure_a_sine():
    t = np.arange(0.0, 10.0, 0.001)
    y = 3.0 + 2.0 * np.sin(2 * math.pi * 4.3956 * t + 0.3)
    lo, hi, n = last_periods(t, y)
    assert n == 3
    assert n / (t[hi] - t[lo]) == pytest.approx(4.3956, rel=2e-3)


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
