"""The free end of a structure in the fluid: its displacement as time-series columns (tip_dx, tip_dy)."""

from __future__ import annotations

from psph.validation.observers import NAN, Observer


class TipObserver(Observer):
    """Records the displacement of the structure's last mid-line node (a cantilever's free end) at every row."""

    columns = ("tip_dx", "tip_dy")

    def __init__(self, case):
        super().__init__(case)
        self.structure = None

    def attach(self, structure):
        self.structure = structure
        self.tip0 = structure.rest[-1]

    def _row(self, t, fields, reduce):
        if self.structure is None:
            return {"tip_dx": NAN, "tip_dy": NAN}
        d = self.structure.points[-1] - self.tip0
        return {"tip_dx": float(d[0]), "tip_dy": float(d[1])}
