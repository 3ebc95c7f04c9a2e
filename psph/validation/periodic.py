"""The periodic part of a noisy signal: its frequency, amplitude and mean (vortex shedding, a flapping flag).

A weakly compressible run's loads carry acoustic noise (pressure waves of period 2L/c0 and shorter, and
particle noise at every step) on top of the shedding. Peak-to-peak values and mean crossings of the raw signal
measure the noise; here the signal is instead fitted, by least squares, with a mean and the first HARMONICS
harmonics of one frequency f, and f is the one whose fit explains the most of the signal. The amplitude is
half the range of the fitted periodic curve (the benchmarks' "amplitude" of a non-sinusoidal lift), the mean
is its constant term, and both are taken over whole periods ending at the end of the record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HARMONICS = 3       # the fit's harmonics of f: the lift of a shedding cylinder is close to a sine, with small odd ones
MIN_PERIODS = 3     # fewer whole periods in the window than this: no frequency is claimed
RESAMPLE = 16384    # uniform samples for the spectrum's first guess (the run's rows come at a varying dt)


@dataclass(frozen=True)
class PeriodicFit:
    frequency: float   # Hz
    amplitude: float   # half the range of the fitted periodic curve
    mean: float
    periods: int       # whole periods the fit spans
    t0: float          # the window [t0, t1] over which it was fitted
    t1: float
    explained: float   # the share of the window's variance the fit explains (1: no noise)


def _design(t, f, harmonics):
    cols = [np.ones_like(t)]
    for k in range(1, harmonics + 1):
        cols += [np.cos(2 * np.pi * k * f * t), np.sin(2 * np.pi * k * f * t)]
    return np.column_stack(cols)


def _fit(t, y, f, harmonics):
    """(coefficients, residual sum of squares) of the least-squares harmonic fit at frequency f."""
    a = _design(t, f, harmonics)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ coef
    return coef, float(r @ r)


def _spectral_peak(t, y, f_min, f_max):
    """The strongest frequency in [f_min, f_max] of y resampled uniformly (Hann window, zero-padded FFT)."""
    tu = np.linspace(t[0], t[-1], RESAMPLE)
    yu = np.interp(tu, t, y)
    yu = (yu - yu.mean()) * np.hanning(len(yu))
    n_fft = 8 * len(yu)
    power = np.abs(np.fft.rfft(yu, n_fft)) ** 2
    freqs = np.fft.rfftfreq(n_fft, tu[1] - tu[0])
    band = (freqs >= f_min) & (freqs <= f_max)
    if not band.any():
        return None
    return float(freqs[band][np.argmax(power[band])])


def _best_frequency(t, y, f0, harmonics):
    """Refine f0 to the residual's minimum within a spectral bin on either side (golden-section search)."""
    width = 1.0 / (t[-1] - t[0])
    lo, hi = f0 - width, f0 + width
    g = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    ra, rb = _fit(t, y, a, harmonics)[1], _fit(t, y, b, harmonics)[1]
    for _ in range(60):
        if ra < rb:
            hi, b, rb = b, a, ra
            a = hi - g * (hi - lo)
            ra = _fit(t, y, a, harmonics)[1]
        else:
            lo, a, ra = a, b, rb
            b = lo + g * (hi - lo)
            rb = _fit(t, y, b, harmonics)[1]
    return 0.5 * (lo + hi)


def periodic_fit(t, y, f_min: float, f_max: float, harmonics: int = HARMONICS) -> PeriodicFit | None:
    """The periodic part of y(t) (t increasing, any spacing) at its strongest frequency in [f_min, f_max] Hz,
    over the record's last whole periods; None if the record holds fewer than MIN_PERIODS of them."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if len(t) < 8 or t[-1] <= t[0]:
        return None
    f = _spectral_peak(t, y, f_min, f_max)
    if f is None or f * (t[-1] - t[0]) < MIN_PERIODS:
        return None
    f = _best_frequency(t, y, f, harmonics)
    periods = int(np.floor(f * (t[-1] - t[0])))
    if periods < MIN_PERIODS:
        return None
    t0 = t[-1] - periods / f
    sel = t >= t0
    coef, rss = _fit(t[sel], y[sel], f, harmonics)
    phase = np.linspace(0.0, 1.0 / f, 2048, endpoint=False) + t0
    curve = _design(phase, f, harmonics) @ coef
    dev = y[sel] - y[sel].mean()
    total = float(dev @ dev)
    return PeriodicFit(frequency=float(f), amplitude=float(0.5 * (curve.max() - curve.min())), mean=float(coef[0]),
                       periods=periods, t0=float(t0), t1=float(t[-1]),
                       explained=1.0 - rss / total if total > 0 else 0.0)
