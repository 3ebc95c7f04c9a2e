"""Turek & Hron (2006) CFD1-3: the drag and lift the flow exerts on the rigid cylinder and flag.

Reference values (finest level, N per metre of depth, cylinder + flag; mean, amplitude, frequency):
    CFD1 (U = 0.2 m/s, Re = 20, steady):   drag 14.29, lift 1.119
    CFD2 (U = 1 m/s, Re = 100, steady):    drag 136.7, lift 10.53
    CFD3 (U = 2 m/s, Re = 200, periodic):  drag 439.45 +/- 5.6183, lift -11.893 +/- 437.81, 4.3956 Hz
from Turek & Hron, "Proposal for numerical benchmarking of fluid-structure interaction between an elastic object
and laminar incompressible flow", LNCSE 53 (2006), pp. 371-385.
"""

from __future__ import annotations

import numpy as np

from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, BodyLoadObserver, late_part
from psph.validation.periodic import periodic_fit

# U (m/s) -> (drag mean, drag amplitude, lift mean, lift amplitude, frequency Hz or None)
REFERENCES = {0.2: ("CFD1", 14.29, 0.0, 1.119, 0.0, None), 1.0: ("CFD2", 136.7, 0.0, 10.53, 0.0, None),
              2.0: ("CFD3", 439.45, 5.6183, -11.893, 437.81, 4.3956)}
DIAMETER = 0.1         # m, the benchmark's cylinder
STEADY_WINDOW = 0.25   # the last quarter of a steady run is averaged
STROUHAL_BAND = np.array([0.1, 0.5])  # f D / U of a bluff body's shedding: where the lift's frequency is sought


def reference_for(speed: float):
    """The benchmark whose mean inflow speed this is (to 1 %), or None."""
    return next((REFERENCES[u] for u in REFERENCES if abs(speed - u) <= 0.01 * u), None)


class TurekHronCfdObserver(BodyLoadObserver):
    """The loads on the case's one body (cylinder + flag) against the benchmark of the inlet's mean speed. Steady
    cases: drag and lift averaged over the last quarter of the run, their errors relative to the reference.
    CFD3: the lift's periodic part over the run's second half (psph.validation.periodic: a harmonic fit, which
    the acoustic noise of the loads does not inflate), and the drag's mean over the fit's whole periods; the
    errors of mean drag, lift amplitude and frequency, each relative, and the share of the lift's variance
    the fit explains (near 1 when shedding dominates the noise)."""

    def __init__(self, case):
        super().__init__(case)
        self.speed = case.inlets[0].speed
        self.ref = reference_for(self.speed)

    def metrics(self, t, fields):
        t, fx, fy = self.history()
        if self.ref is None or len(t) < 4:
            return {}
        name, drag, drag_amp, lift, lift_amp, freq = self.ref
        if freq is None:
            late = late_part(t, STEADY_WINDOW)
            mx, my = float(np.mean(fx[late])), float(np.mean(fy[late]))
            return {"benchmark_cfd": float(name[-1]), "mean_fx": mx, "mean_fy": my,
                    "drag_error": abs(mx - drag) / drag, "lift_error": abs(my - lift) / abs(lift)}
        half = t >= 0.5 * (t[0] + t[-1])  # the start-up's transient left out
        fit = periodic_fit(t[half], fy[half], *STROUHAL_BAND * self.speed / DIAMETER)
        if fit is None:
            return {"drag_error": NAN, "lift_amplitude_error": NAN, "frequency_error": NAN}
        mx = float(np.mean(fx[t >= fit.t0]))
        return {"benchmark_cfd": 3.0, "mean_fx": mx, "fy_amplitude": fit.amplitude, "frequency_hz": fit.frequency,
                "lift_fit_explained": fit.explained, "periods": float(fit.periods),
                "drag_error": abs(mx - drag) / drag, "lift_amplitude_error": abs(fit.amplitude - lift_amp) / lift_amp,
                "frequency_error": abs(fit.frequency - freq) / freq}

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
