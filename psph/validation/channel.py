"""The channel fed by an inlet: the developed profile near the outlet against plane Poiseuille flow."""

from __future__ import annotations

import math

import numpy as np

from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, Observer, _finite_or_nan

SLAB = 2.0  # particle spacings: the width of the section whose particles are judged
FLOW_SLAB = 10.0  # and of the one whose flow rate is measured (a wider one: the count in it fluctuates less)


class ChannelObserver(Observer):
    """A channel along x between walls at the inlet's y edges, fed at mean speed U: at the end of the run, the
    fluid particles in a section two spacings wide at x = 80 % of the fluid's length (past the entrance length,
    before the outlet's reach) are held against u = 6 U y (H - y) / H^2; the error is max |u - u_P| / max u_P
    (max u_P = 1.5 U), particle by particle (an interpolation would add its own smoothing of the parabola). The
    section's flow rate over U H is a metric too (1 when the inlet's flow reaches it)."""

    SECTION = 0.8

    def __init__(self, case):
        super().__init__(case)
        inlet = case.inlets[0] if case.inlets else None
        self.U = inlet.speed if inlet else NAN
        self.y0, self.H = (inlet.min[1], inlet.max[1] - inlet.min[1]) if inlet else (NAN, NAN)
        blocks = case.fluid.blocks
        x0, x1 = min(b.min[0] for b in blocks), max(b.max[0] for b in blocks)
        self.x = x0 + self.SECTION * (x1 - x0)
        self.width = SLAB * case.numerics.dp

    def section(self, fields, width=None):
        """(y / H, u / U, exact u / U, volume) of the fluid particles in the section (`width` wide: the profile's
        by default)."""
        width = width or self.width
        sel = (fields["kind"] == Kind.FLUID) & (np.abs(fields["pos"][:, 0] - self.x) < 0.5 * width)
        s = (fields["pos"][sel, 1] - self.y0) / self.H
        return s, fields["vel"][sel, 0] / self.U, 6.0 * s * (1.0 - s), fields["mass"][sel] / fields["rho"][sel]

    def metrics(self, t, fields):
        s, u, exact, _ = self.section(fields)
        if not len(s) or not math.isfinite(self.U):
            return {"profile_error": NAN, "flow_rate_ratio": NAN}
        wide = FLOW_SLAB * self.case.numerics.dp
        _, u_wide, _, vol = self.section(fields, wide)
        return {"profile_error": _finite_or_nan(np.max(np.abs(u - exact)) / 1.5),
                "flow_rate_ratio": float(np.sum(u_wide * vol) / (wide * self.H))}

    def comparison(self, t, fields):
        s, u, _, _ = self.section(fields)
        if not len(s) or not math.isfinite(self.U):
            return []
        fine = np.linspace(0.0, 1.0, 101)
        return [Panel(f"velocity across the channel at x = {self.x:.3g} m, t = {t:.3g} s", "y / H", "u / U", (
            Curve("psph, one dot per particle", s, u, points=True),
            Curve("plane Poiseuille flow", fine, 6.0 * fine * (1.0 - fine), reference=True)))]
