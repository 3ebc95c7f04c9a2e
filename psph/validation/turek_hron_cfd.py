"""Turek & Hron (2006) CFD1-3: the drag and lift the flow exerts on the rigid cylinder and flag.

Reference values (finest level, N per metre of depth, cylinder + flag; mean, amplitude, frequency):
    CFD1 (U = 0.2 m/s, Re = 20, steady):   drag 14.29, lift 1.119
    CFD2 (U = 1 m/s, Re = 100, steady):    drag 136.7, lift 10.53
    CFD3 (U = 2 m/s, Re = 200, periodic):  drag 439.45 +/- 5.6183, lift -11.893 +/- 437.81, 4.3956 Hz
from Turek & Hron, "Proposal for numerical benchmarking of fluid-structure interaction between an elastic object
and laminar incompressible flow", LNCSE 53 (2006), pp. 371-385.
"""

from __future__ import annotations

from array import array

import numpy as np

from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, Observer

# U (m/s) -> (drag mean, drag amplitude, lift mean, lift amplitude, frequency Hz or None)
REFERENCES = {0.2: ("CFD1", 14.29, 0.0, 1.119, 0.0, None), 1.0: ("CFD2", 136.7, 0.0, 10.53, 0.0, None),
              2.0: ("CFD3", 439.45, 5.6183, -11.893, 437.81, 4.3956)}
STEADY_WINDOW = 0.25   # the last quarter of a steady run is averaged
PERIODS = 3            # a periodic run is judged over its last whole periods, at most this many


def reference_for(speed: float):
    """The benchmark whose mean inflow speed this is (to 1 %), or None."""
    return next((REFERENCES[u] for u in REFERENCES if abs(speed - u) <= 0.01 * u), None)


class TurekHronCfdObserver(Observer):
    """The loads on the case's one body (cylinder + flag) against the benchmark of the inlet's mean speed. Steady
    cases: drag and lift averaged over the last quarter of the run, their errors relative to the reference.
    CFD3: over the last whole periods of the lift (at most three, found from its upward zero crossings about its
    mean), the mean drag's error, the lift amplitude's error and the frequency's error, each relative."""

    def __init__(self, case):
        super().__init__(case)
        self.body = case.bodies[0].name
        self.ref = reference_for(case.inlets[0].speed)
        self._t, self._fx, self._fy = array("d"), array("d"), array("d")

    def loads(self, t, row):
        self._t.append(float(t))
        self._fx.append(float(row[f"{self.body}_fx"]))
        self._fy.append(float(row[f"{self.body}_fy"]))

    def resume(self, rows):
        super().resume(rows)
        for r in rows:
            if r.get(f"{self.body}_fx", "") != "":
                self.loads(float(r["time"]), r)

    def history(self):
        return np.array(self._t), np.array(self._fx), np.array(self._fy)

    def metrics(self, t, fields):
        t, fx, fy = self.history()
        if self.ref is None or len(t) < 4:
            return {}
        name, drag, drag_amp, lift, lift_amp, freq = self.ref
        if freq is None:
            late = t >= t[-1] - STEADY_WINDOW * (t[-1] - t[0])
            mx, my = float(np.mean(fx[late])), float(np.mean(fy[late]))
            return {"benchmark_cfd": float(name[-1]), "mean_fx": mx, "mean_fy": my,
                    "drag_error": abs(mx - drag) / drag, "lift_error": abs(my - lift) / abs(lift)}
        window = last_periods(t, fy)
        if window is None:
            return {"drag_error": NAN, "lift_amplitude_error": NAN, "frequency_error": NAN}
        lo, hi, n = window
        sel = (t >= t[lo]) & (t <= t[hi])
        f = n / (t[hi] - t[lo])
        amp = 0.5 * (fy[sel].max() - fy[sel].min())
        mx = float(np.mean(fx[sel]))
        return {"benchmark_cfd": 3.0, "mean_fx": mx, "fy_amplitude": float(amp), "frequency_hz": float(f),
                "drag_error": abs(mx - drag) / drag, "lift_amplitude_error": abs(amp - lift_amp) / lift_amp,
                "frequency_error": abs(f - freq) / freq}

    def comparison(self, t, fields):
        t, fx, fy = self.history()
        if self.ref is None or not len(t):
            return []
        name, drag, _, lift, _, _ = self.ref
        ends = np.array([t[0], t[-1]])
        return [Panel(f"{name}: drag on cylinder + flag", "t (s)", "drag (N/m)", (
                    Curve("psph", t, fx),
                    Curve(f"Turek & Hron (2006) {name}", ends, np.full(2, drag), reference=True))),
                Panel(f"{name}: lift on cylinder + flag", "t (s)", "lift (N/m)", (
                    Curve("psph", t, fy),
                    Curve(f"Turek & Hron (2006) {name}", ends, np.full(2, lift), reference=True)))]


def last_periods(t, y):
    """(first index, last index, periods) spanning the last whole periods of y (at most PERIODS), from its
    upward crossings of its mean over the run's second half; None with fewer than two crossings."""
    half = t >= 0.5 * (t[0] + t[-1])
    idx = np.flatnonzero(half)
    if len(idx) < 4:
        return None
    mean = np.mean(y[idx])
    up = idx[:-1][(y[idx[:-1]] < mean) & (y[idx[1:]] >= mean)]
    if len(up) < 2:
        return None
    n = min(PERIODS, len(up) - 1)
    return int(up[-1 - n]), int(up[-1]), n
