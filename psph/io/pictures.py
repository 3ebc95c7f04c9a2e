"""The PNGs a person looks at first, in OUT/pictures/ (matplotlib, Agg: no screen needed).

- `comparison.png`: psph against the case's reference, from the observer's `comparison` panels
  (psph.validation.comparison);
- `particles_NNNNN.png`: the particles of a few snapshots (NNNNN as snapshots/snap_NNNNN.h5) spread over
  the run, fluid coloured by pressure (by speed where no gravity holds the fluid up against a wall: a body
  force along a periodic axis drives a flow), walls grey; 3D cases show a slice one spacing thick across
  their thinnest horizontal axis.

Rank 0 alone draws, at the end of the run, from small copies kept at snapshot time, so the step loop never
waits for matplotlib. A picture that cannot be drawn is a one-line warning, never the end of the run.
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass

import numpy as np

from psph.validation.comparison import Panel

FRAMES = 4                 # particle pictures per run: its start, two between, its end
MAX_POINTS = 250_000       # more particles than this are thinned (by id, the same ones in every frame)
REFERENCE_MARKERS = "os^D"
REFERENCE_LINES = ("-", "--", ":")


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_comparison(panels: list[Panel], path, title: str) -> None:
    """The panels side by side: psph's curves coloured, the references black."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.4 * len(panels), 5.0), squeeze=False,
                             layout="constrained")
    for ax, panel in zip(axes[0], panels):
        mine = [c for c in panel.curves if not c.reference]
        refs = [c for c in panel.curves if c.reference]
        for i, c in enumerate(mine):
            if c.points:
                ax.plot(c.x, c.y, ".", color=f"C{i}", ms=3.5, alpha=0.7, zorder=3, label=c.label)   # over the line
            else:
                ax.plot(c.x, c.y, "-", color=f"C{i}", lw=1.8, alpha=1.0 if i == 0 else 0.55, label=c.label)
        lines = iter(REFERENCE_LINES * len(refs))
        markers = iter(REFERENCE_MARKERS * len(refs))
        for c in refs:
            if c.points:
                ax.plot(c.x, c.y, next(markers), mfc="none", mec="k", ms=6, ls="none", label=c.label)
            else:
                ax.plot(c.x, c.y, next(lines), color="k", lw=1.1, label=c.label)
        if panel.ylog:
            ax.set_yscale("log")
        ax.set(title=panel.title, xlabel=panel.xlabel, ylabel=panel.ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)   # off the data
    fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass(frozen=True)
class Frame:
    """What one particle picture needs of a snapshot: in-plane positions, the colour value, walls."""
    index: int
    t: float
    xy: np.ndarray      # (n, 2) float32
    value: np.ndarray   # (n,) float32: pressure or speed
    wall: np.ndarray    # (n,) bool


class View:
    """How a case is pictured: the two axes shown, the slice across the third (3D), the colour field."""

    def __init__(self, case):
        g = np.asarray(case.fluid.gravity, dtype=float)
        vertical = int(np.argmax(np.abs(g))) if g.any() else None
        self.by_pressure = vertical is not None and not case.periodic[vertical]
        self.dp = case.numerics.dp
        self.across = None
        if case.dim == 3:   # cut across the thinnest horizontal extent: the span of a quasi-2D flow
            extent = np.asarray(case.domain.max, dtype=float) - np.asarray(case.domain.min, dtype=float)
            self.across = min((a for a in range(3) if a != vertical), key=lambda a: extent[a])
        self.shown = tuple(a for a in range(case.dim) if a != self.across)
        self.slice_at = None

    @property
    def quantity(self) -> tuple[str, str]:
        return ("pressure", "Pa") if self.by_pressure else ("speed", "m/s")

    def frame(self, index, t, fields, pressure) -> Frame:
        keep = np.ones(len(fields["gid"]), dtype=bool)
        if len(keep) > MAX_POINTS:
            keep &= fields["gid"] % -(-len(keep) // MAX_POINTS) == 0
        if self.across is not None:
            c = fields["pos"][:, self.across]
            if self.slice_at is None:   # the lattice layer nearest the middle, fixed from the first frame on
                self.slice_at = float(c[np.argmin(np.abs(c - 0.5 * (c.min() + c.max())))])
            keep &= np.abs(c - self.slice_at) < 0.5 * self.dp
        value = pressure[keep] if self.by_pressure else np.linalg.norm(fields["vel"][keep], axis=1)
        return Frame(index, t, fields["pos"][keep][:, self.shown].astype(np.float32), value.astype(np.float32),
                     fields["kind"][keep] != 0)


def si_scale(value: float, unit: str) -> tuple[float, str]:
    """(factor, unit with its prefix) that show numbers up to `value` as 0.1 to 100: 1.3e-3 m is 1.3 mm."""
    if value == 0:
        return 1.0, unit
    for factor, prefix in ((1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "µ")):
        if abs(value) >= 0.1 * factor:
            return factor, prefix + unit
    return 1e-9, "n" + unit


def colour_range(values, by_pressure: bool) -> tuple[float, float]:
    """The colour scale of one picture: percentiles, so that a wall impact's pressure spike does not wash out
    the rest; speeds from 0."""
    if not values.size:
        return 0.0, 1.0
    lo, hi = np.percentile(values, [0.5, 99.5]) if by_pressure else (0.0, np.percentile(values, 99.5))
    return float(lo), (float(hi) if hi > lo else float(lo) + max(abs(lo), 1e-30) * 1e-6)


def draw_particles(frames: list[Frame], view: View, folder, name: str) -> None:
    """One PNG per frame, all on the same axes; each its own colour scale (a flow decays, or starts from rest)."""
    plt = pyplot()
    xy = np.concatenate([f.xy for f in frames])
    lo, hi = xy.min(axis=0) - view.dp, xy.max(axis=0) + view.dp
    span = np.maximum(hi - lo, 1e-30)
    ax_w = 7.0   # inches: the axes keep the domain's aspect, within 7 x 6
    ax_h = ax_w * span[1] / span[0]
    if ax_h > 6.0:
        ax_w, ax_h = ax_w * 6.0 / ax_h, 6.0
    ax_h = max(ax_h, 1.2)
    width, height = 0.85 + ax_w + 1.45, 0.6 + ax_h + 0.45
    points_per_metre = min(ax_w / span[0], ax_h / span[1]) * 72.0
    size = (0.9 * view.dp * points_per_metre) ** 2   # marker area in points^2: a particle nearly dp wide
    length, metres = si_scale(span.max(), "m")
    names = ["xyz"[a] for a in view.shown]
    where = "" if view.across is None else f", slice {'xyz'[view.across]} = {view.slice_at / length:.3g} {metres}"
    quantity, unit = view.quantity
    for f in frames:
        fig = plt.figure(figsize=(width, height))
        ax = fig.add_axes((0.85 / width, 0.6 / height, ax_w / width, ax_h / height))
        cax = fig.add_axes(((0.85 + ax_w + 0.15) / width, 0.6 / height, 0.18 / width, ax_h / height))
        fluid = ~f.wall
        vmin, vmax = colour_range(f.value[fluid], view.by_pressure)
        factor, units = si_scale(max(abs(vmin), abs(vmax)), unit)
        ax.scatter(f.xy[f.wall, 0] / length, f.xy[f.wall, 1] / length, s=size, c="0.65", linewidths=0)
        sc = ax.scatter(f.xy[fluid, 0] / length, f.xy[fluid, 1] / length, s=size, c=f.value[fluid] / factor,
                        cmap="viridis", vmin=vmin / factor, vmax=vmax / factor, linewidths=0)
        ax.set_xlim(lo[0] / length, hi[0] / length)
        ax.set_ylim(lo[1] / length, hi[1] / length)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set(xlabel=f"{names[0]} ({metres})", ylabel=f"{names[1]} ({metres})",
               title=f"{name}: t = {f.t:.4g} s{where}")
        bar = fig.colorbar(sc, cax=cax, extend="both" if view.by_pressure else "max")
        bar.set_label(f"{quantity} ({units})", labelpad=8)
        fig.savefig(folder / f"particles_{f.index:05d}.png", dpi=110)
        plt.close(fig)


def _guarded(method):
    """A picture that cannot be drawn is a warning, never the end of the run; after one, no more are tried."""
    @functools.wraps(method)
    def guarded(self, *args):
        if not self.enabled:
            return None
        try:
            return method(self, *args)
        except Exception as exc:   # matplotlib, the file system, an observer's panels: none may stop a run
            self.enabled = False
            reason = " ".join(str(exc).split())[:200]
            print(f"psph: warning: pictures not drawn ({type(exc).__name__}: {reason}); the rest of the output "
                  f"is written", file=sys.stderr, flush=True)
        return None
    return guarded


class RunPictures:
    """A fluid run's pictures: `keep` each snapshot (all particles, rank 0), `compare` at the end with the
    observer, then `draw`. Disabled (every call a no-op) off rank 0 or with run.pictures = false."""

    def __init__(self, case, folder, enabled: bool):
        self.case, self.folder, self.enabled = case, folder, enabled
        self.frames, self.latest, self.panels, self.headline = [], None, [], None
        self.spacing = case.run.t_end / (FRAMES - 1)
        self.next_time = 0.0
        self.view = View(case) if enabled else None

    @_guarded
    def keep(self, index, t, fields, pressure):
        """A snapshot: kept if it is the first at or past the next of FRAMES times spread over t_end; the
        latest one is held too, to be the last picture however the run ends."""
        if self.frames and t <= self.frames[-1].t:   # the end of a run may write its last state again
            return
        frame = self.view.frame(index, t, fields, pressure)
        if t >= self.next_time * (1 - 1e-9):
            self.frames.append(frame)
            self.latest = None
            while self.next_time <= t * (1 + 1e-9):
                self.next_time += self.spacing
        else:
            self.latest = frame

    @_guarded
    def compare(self, observer, t, fields):
        self.panels = observer.comparison(t, fields)
        self.headline = getattr(observer, "headline", None)

    @_guarded
    def draw(self):
        frames = self.frames + ([self.latest] if self.latest is not None else [])
        if not (frames or self.panels):
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        name = self.case.case.name
        if self.panels:
            draw_comparison(self.panels, self.folder / "comparison.png", f"{name}: psph against the reference")
        if self.panels and self.headline:   # the case's main result, beside the time series in the run's folder
            draw_comparison(self.panels, self.folder.parent / self.headline[0], f"{name}: {self.headline[1]}")
        if frames:
            draw_particles(frames, self.view, self.folder, name)
