"""The channel fed by an inlet: the developed profile near the outlet against plane Poiseuille flow."""

from __future__ import annotations

import math

import numpy as np

from psph.kinds import Kind
from psph.validation.comparison import Curve, Panel
from psph.validation.observers import NAN, Observer, _finite_or_nan, corrected_interpolation

PROFILE_POINTS = 39  # across the channel, walls excluded


def _trapezoid(y, x) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


class ChannelObserver(Observer):
    """A channel along x between walls at the inlet's y edges, fed at mean speed U: at the end of the run the
    velocity u(y) across the channel at x = 80 % of the fluid's length (past the entrance length, before the
    outlet's reach) is interpolated (first-order corrected) and held against u = 6 U y (H - y) / H^2; the error
    is max |u - u_P| / max u_P = 1.5 U. The mass flow through that section over U H is a metric too (1 when
    the inlet's flow reaches it)."""

    SECTION = 0.8

    def __init__(self, case):
        super().__init__(case)
        inlet = case.inlets[0] if case.inlets else None
        self.U = inlet.speed if inlet else NAN
        self.y0, self.H = (inlet.min[1], inlet.max[1] - inlet.min[1]) if inlet else (NAN, NAN)
        blocks = case.fluid.blocks
        x0, x1 = min(b.min[0] for b in blocks), max(b.max[0] for b in blocks)
        self.x = x0 + self.SECTION * (x1 - x0)

    def profile(self, fields):
        """(y / H, u / U, exact u / U) across the section."""
        s = (np.arange(PROFILE_POINTS) + 1.0) / (PROFILE_POINTS + 1)
        pts = np.stack([np.full_like(s, self.x), self.y0 + s * self.H], axis=1)
        u = corrected_interpolation(self.case, fields, pts, fields["vel"][:, :1])[:, 0] / self.U
        return s, u, 6.0 * s * (1.0 - s)

    def metrics(self, t, fields):
        if not (fields["kind"] == Kind.FLUID).any() or not math.isfinite(self.U):
            return {"profile_error": NAN, "flow_rate_ratio": NAN}
        s, u, exact = self.profile(fields)
        return {"profile_error": _finite_or_nan(np.max(np.abs(u - exact)) / 1.5),
                "flow_rate_ratio": _finite_or_nan(_trapezoid(np.r_[0.0, u, 0.0], np.r_[0.0, s, 1.0]))}

    def comparison(self, t, fields):
        if not (fields["kind"] == Kind.FLUID).any() or not math.isfinite(self.U):
            return []
        s, u, exact = self.profile(fields)
        fine = np.linspace(0.0, 1.0, 101)
        return [Panel(f"velocity across the channel at x = {self.x:.3g} m, t = {t:.3g} s", "y / H", "u / U", (
            Curve("psph", s, u, points=True),
            Curve("plane Poiseuille flow", fine, 6.0 * fine * (1.0 - fine), reference=True)))]
