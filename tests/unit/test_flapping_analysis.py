"""The analysis of a flapping wing's force history (psph.analysis.flapping) on signals with known answers."""

import math

import numpy as np
import pytest

from psph.analysis.flapping import (WindFrame, lift_coefficient, low_pass, mean_tip_speed, period_summary,
                                    period_window, window_mean)

F = 12.0   # Hz, the clapping wing's flapping frequency


def test_the_low_pass_removes_noise_above_the_cutoff_without_shifting_the_phase():
    """12 Hz plus 400 Hz noise, sampled with jitter, filtered at 48 Hz: the 12 Hz wave comes back within 1 % of
    its amplitude away from the ends, and its peaks at the raw wave's phase (to a sample)."""
    rng = np.random.default_rng(3)
    t = np.sort(np.linspace(0.0, 0.5, 2001) + rng.uniform(-5e-5, 5e-5, 2001))
    wave = np.sin(2 * math.pi * F * t)
    out = low_pass(t, wave + 0.3 * np.sin(2 * math.pi * 400.0 * t), 4 * F)
    middle = (t > 0.05) & (t < 0.45)
    assert np.abs(out - wave)[middle].max() < 0.01
    peaks = [np.argmax(np.where((t > k / F) & (t < (k + 1) / F), out, -np.inf)) for k in range(1, 5)]
    true = [np.argmax(np.where((t > k / F) & (t < (k + 1) / F), wave, -np.inf)) for k in range(1, 5)]
    assert np.abs(np.array(peaks) - np.array(true)).max() <= 1


def test_a_history_too_short_or_too_coarse_for_the_filter_comes_back_unfiltered():
    t = np.linspace(0.0, 0.1, 3)
    np.testing.assert_array_equal(low_pass(t, t ** 2, 48.0), t ** 2)
    t = np.linspace(0.0, 0.1, 11)   # 0.01 s rows: Nyquist 50 Hz
    np.testing.assert_array_equal(low_pass(t, np.cos(t), 60.0), np.cos(t))


def test_means_are_over_the_last_complete_periods():
    t = np.linspace(0.0, 3.3 / F, 3301)
    start, end, count = period_window(t, F)
    assert count == 2 and start == pytest.approx(1 / F) and end == pytest.approx(3 / F)
    assert period_window(t, F, periods=1)[:2] == pytest.approx((2 / F, 3 / F))
    assert period_window(t[t < 0.9 / F], F) is None
    y = 0.2 + 0.5 * np.sin(2 * math.pi * F * t + 0.3)
    assert window_mean(t, y, start, end) == pytest.approx(0.2, abs=1e-6)


def test_the_summary_of_known_lift_and_drag():
    t = np.linspace(0.0, 4.0 / F, 4001)
    lift = 0.1 + 0.12 * np.sin(2 * math.pi * F * t)
    drag = 0.04 + 0.02 * np.cos(4 * math.pi * F * t)
    s = period_summary(t, lift, drag, F, cutoff=5 * F)
    assert s["periods"] == 3
    assert s["mean_lift"] == pytest.approx(0.1, abs=1e-7) and s["mean_drag"] == pytest.approx(0.04, abs=1e-7)
    assert s["lift_to_drag"] == pytest.approx(2.5, rel=1e-5)
    assert s["peak_lift"] == pytest.approx(0.22, abs=1e-4) and s["peak_lift_raw"] == pytest.approx(0.22, abs=1e-6)
    assert period_summary(t[:500], lift[:500], drag[:500], F, 5 * F) == {}


def test_the_wind_frame_splits_lift_normal_to_the_wind_and_drag_along_it():
    frame = WindFrame(wind=(2.0, 0.0, 0.0), lift_direction=(0.5, 0.0, 1.0))   # made normal to the wind
    lift, drag = frame.split(np.array([[1.0, 2.0, 3.0], [-1.0, 0.0, 0.5]]))
    np.testing.assert_allclose(lift, [3.0, 0.5])
    np.testing.assert_allclose(drag, [1.0, -1.0])
    with pytest.raises(ValueError, match="must not be along the wind"):
        WindFrame((1.0, 0.0, 0.0), (3.0, 0.0, 0.0)).axes()


def test_the_mean_tip_speed_of_a_sinusoidal_stroke_and_the_lift_coefficient():
    amplitude, radius = math.radians(75.0), 0.083
    t = np.linspace(0.0, 1.0 / F, 200001)
    rate = 0.5 * amplitude * 2 * math.pi * F * np.cos(2 * math.pi * F * t)
    assert mean_tip_speed(amplitude, F, radius) == pytest.approx(radius * np.mean(np.abs(rate)), rel=1e-5)
    # C_L = L / (rho U^2 S), no factor 1/2
    assert lift_coefficient(0.2, 1.29, 2.0, 0.005) == pytest.approx(0.2 / (1.29 * 4.0 * 0.005))
