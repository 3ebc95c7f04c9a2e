"""The dam break through an elastic gate (the case elastic-gate): the gate tip's displacement histories.

The tip is the free end of the gate's mid-line. Its horizontal and vertical displacements are recorded at every
time-series row and plotted; the metrics are their extremes and when they occur. No reference curve is stored:
Antoci et al. (2007) measured them in a laboratory, and their curves are not public; their peaks, as other SPH
studies of the case report them, are about 40 mm horizontally and 13 mm vertically (unverified: compare with the
paper before quoting).
"""

from __future__ import annotations

import numpy as np

from psph.validation.comparison import Curve, Panel
from psph.validation.tip import TipObserver


class ElasticGateObserver(TipObserver):
    def metrics(self, t, fields):
        self._catch_up(t, fields)
        times = self.series("t")
        out = {}
        for name in self.columns:
            v = self.series(name)
            if not len(v):
                continue
            k = int(np.argmax(np.abs(v)))
            out[f"max_abs_{name}"] = float(abs(v[k]))
            out[f"time_of_max_{name}"] = float(times[k])
        return out

    def comparison(self, t, fields):
        times = self.series("t")
        if not len(times):
            return []
        return [Panel("gate tip displacement", "t (s)", "displacement (mm)", (
            Curve("horizontal", times, 1e3 * self.series("tip_dx")),
            Curve("vertical", times, 1e3 * self.series("tip_dy"))))]
