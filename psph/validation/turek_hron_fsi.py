"""Turek & Hron (2006) FSI1 and FSI2: the elastic flag behind the cylinder in a channel flow, steady at Re = 20
(FSI1, mean inflow 0.2 m/s), oscillating at Re = 100 (FSI2, 1 m/s).

Reference (the flag tip, point A (0.6, 0.2); displacements in m): FSI1 ux = 0.0227e-3, uy = 0.8209e-3 (averaged
over the run's last quarter here); FSI2 uy = 1.23e-3 +- 80.6e-3 at 2.0 Hz, ux = -14.58e-3 +- 12.44e-3 at 3.8 Hz
(Turek & Hron, "Proposal for numerical benchmarking of fluid-structure
interaction between an elastic object and laminar incompressible flow", LNCSE 53 (2006), pp. 371-385). The tip's
uy is fitted over the run's second half (psph.validation.periodic: a mean and harmonics of one frequency, sought
in 0.5-10 Hz); the amplitude is half the fitted curve's range; ux likewise.
"""

from __future__ import annotations

import numpy as np

from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, late_part
from psph.validation.periodic import periodic_fit
from psph.validation.tip import TipObserver

UY = (1.23e-3, 80.6e-3, 2.0)      # FSI2: mean, amplitude (m), frequency (Hz)
UX = (-14.58e-3, 12.44e-3, 3.8)
BAND = (0.5, 10.0)                # Hz: where the flag's frequency is sought
FSI1 = {"ux": 0.0227e-3, "uy": 0.8209e-3}   # m
STEADY_WINDOW = 0.25


class TurekHronFsiObserver(TipObserver):
    def __init__(self, case):
        super().__init__(case)
        self.steady = abs(case.inlets[0].speed - 0.2) < 0.002   # FSI1

    def metrics(self, t, fields):
        self._catch_up(t, fields)
        times = self.series("t")
        if len(times) < 8:
            return {}
        if self.steady:
            late = late_part(times, STEADY_WINDOW)
            out = {}
            for name, ref in FSI1.items():
                mean = float(np.mean(self.series(f"tip_d{name[1]}")[late]))
                out.update({f"{name}_mean": mean, f"{name}_error": abs(mean - ref) / ref})
            return out
        half = times >= 0.5 * (times[0] + times[-1])
        out = {}
        for name, (mean, amp, freq) in (("uy", UY), ("ux", UX)):
            fit = periodic_fit(times[half], self.series(f"tip_d{name[1]}")[half], *BAND)
            if fit is None:
                out.update({f"{name}_amplitude_error": NAN, f"{name}_frequency_error": NAN})
                continue
            out.update({f"{name}_mean": fit.mean, f"{name}_amplitude": fit.amplitude,
                        f"{name}_frequency": fit.frequency, f"{name}_fit_explained": fit.explained,
                        f"{name}_amplitude_error": abs(fit.amplitude - amp) / amp,
                        f"{name}_frequency_error": abs(fit.frequency - freq) / freq})
        return out

    def comparison(self, t, fields):
        times = self.series("t")
        if not len(times):
            return []
        if self.steady:
            ends = np.array([times[0], times[-1]])
            return [Panel(f"FSI1: flag tip {name}", "t (s)", f"{name} (mm)", (
                Curve("psph", times, 1e3 * self.series(f"tip_d{name[1]}")),
                Curve("Turek & Hron (2006)", ends, np.full(2, 1e3 * ref), reference=True)))
                for name, ref in FSI1.items()]
        ends = np.array([times[0], times[-1]])
        panels = []
        for name, (mean, amp, _) in (("uy", UY), ("ux", UX)):
            panels.append(Panel(f"FSI2: flag tip {name}", "t (s)", f"{name} (mm)", (
                Curve("psph", times, 1e3 * self.series(f"tip_d{name[1]}")),
                Curve("Turek & Hron (2006): mean + amplitude", ends, np.full(2, 1e3 * (mean + amp)), reference=True),
                Curve("Turek & Hron (2006): mean - amplitude", ends, np.full(2, 1e3 * (mean - amp)), reference=True))))
        return panels
