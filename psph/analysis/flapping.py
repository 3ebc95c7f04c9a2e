"""Lift and drag of a flapping wing from its force history: the wind frame, a zero-phase low-pass filter,
averages over whole flapping periods, the peak, and the lift coefficient.

- Wind frame: drag is the force along the wind, lift the force along `lift_direction` made normal to the wind
  (its component along the wind removed), so that lift and drag do not mix whatever the wing's pose.
- Filter: a Butterworth low-pass run forwards and backwards (scipy.signal.sosfiltfilt), so that it shifts no
  phase: the filtered peak stays at the stroke phase of the raw one. The history is first put on a uniform grid
  at its median spacing (a run's rows are nearly uniform; the filter assumes uniform samples).
- Periods: the means are over the last `periods` complete periods of the history (by default all complete ones
  after the first, the start-up), by the trapezoidal rule on the raw history (a filter changes no mean).
- C_L = L / (rho U_tip^2 S) with U_tip the mean wing-tip speed and S the wing's area, the clapping-wing studies'
  definition (note: no factor 1/2). For phi(t) = phi_0 + (A/2) sin(2 pi f t), A the full stroke in radians, the
  mean of |phi'| is 2 A f, so U_tip = 2 A f R at a tip R from the stroke axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FILTER_ORDER = 4


@dataclass(frozen=True)
class WindFrame:
    wind: tuple            # the wind's direction (drag is positive along it)
    lift_direction: tuple  # lift is positive along this, made normal to the wind

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        w = np.asarray(self.wind, float)
        w = w / np.linalg.norm(w)
        up = np.asarray(self.lift_direction, float)
        up = up - (up @ w) * w
        norm = np.linalg.norm(up)
        if norm < 1e-9:
            raise ValueError("the lift direction must not be along the wind")
        return w, up / norm

    def split(self, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lift, drag) of forces (n, 3)."""
        w, up = self.axes()
        force = np.asarray(force, float)
        return force @ up, force @ w


def low_pass(t: np.ndarray, signal: np.ndarray, cutoff: float) -> np.ndarray:
    """The signal (n,) at times t, low-pass filtered at `cutoff` Hz without phase shift. A history too short for
    the filter (or a cut-off at or above the Nyquist frequency) comes back unfiltered."""
    from scipy.signal import butter, sosfiltfilt

    t, signal = np.asarray(t, float), np.asarray(signal, float)
    if len(t) < 4:
        return signal.copy()
    step = float(np.median(np.diff(t)))
    if step <= 0.0 or cutoff >= 0.5 / step:
        return signal.copy()
    grid = t[0] + step * np.arange(int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1)
    uniform = np.interp(grid, t, signal)
    sos = butter(FILTER_ORDER, cutoff, fs=1.0 / step, output="sos")
    pad = min(3 * (2 * len(sos) + 1), len(grid) - 1)
    return np.interp(t, grid, sosfiltfilt(sos, uniform, padlen=pad))


def period_window(t: np.ndarray, frequency: float, periods: int | None = None,
                  origin: float | None = None) -> tuple[float, float, int]:
    """(start, end, count) of the last `periods` complete periods of a history from t[0] to t[-1] (default: all
    complete ones after the first), periods counted from `origin` (default t[0]; the drive's start, t = 0, for a
    history whose first row comes a step later). None if the history holds no complete period."""
    period = 1.0 / frequency
    origin = t[0] if origin is None else origin
    complete = int(math.floor((t[-1] - origin) / period + 1e-9))
    if complete < 1:
        return None
    count = periods if periods is not None else max(complete - 1, 1)
    count = min(count, complete)
    end = origin + complete * period
    return end - count * period, end, count


def window_mean(t: np.ndarray, y: np.ndarray, start: float, end: float) -> float:
    """The mean of y over [start, end] by the trapezoidal rule on the history, interpolated at the ends."""
    inside = (t > start) & (t < end)
    tt = np.concatenate([[start], t[inside], [end]])
    yy = np.concatenate([[np.interp(start, t, y)], y[inside], [np.interp(end, t, y)]])
    return float(np.sum(0.5 * (yy[1:] + yy[:-1]) * np.diff(tt)) / (end - start))


def mean_tip_speed(amplitude: float, frequency: float, radius: float) -> float:
    """The mean wing-tip speed, m/s, of a sinusoidal stroke of full amplitude `amplitude` (rad) at `radius`."""
    return 2.0 * amplitude * frequency * radius


def lift_coefficient(lift: float, rho: float, tip_speed: float, area: float) -> float:
    return lift / (rho * tip_speed * tip_speed * area)


def period_summary(t, lift, drag, frequency: float, cutoff: float, periods: int | None = None,
                   origin: float | None = None) -> dict:
    """Mean lift, mean drag, their ratio and the peak of the filtered lift over the window of whole periods
    (counted from `origin`, see period_window), with the window itself; {} when the history holds no complete
    period."""
    t, lift, drag = (np.asarray(a, float) for a in (t, lift, drag))
    window = period_window(t, frequency, periods, origin)
    if window is None:
        return {}
    start, end, count = window
    mean_lift, mean_drag = window_mean(t, lift, start, end), window_mean(t, drag, start, end)
    inside = (t >= start) & (t <= end)
    filtered = low_pass(t, lift, cutoff)
    return {"periods": count, "window_start": start, "window_end": end, "mean_lift": mean_lift,
            "mean_drag": mean_drag, "lift_to_drag": mean_lift / mean_drag if mean_drag else math.nan,
            "peak_lift": float(filtered[inside].max()), "peak_lift_raw": float(lift[inside].max())}
