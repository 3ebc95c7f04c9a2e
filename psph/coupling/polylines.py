"""2D films: polylines, the wall particles laid along them, and the fluid's side labels.

A 2D film is a polyline; each segment's normal is the right-hand normal of its direction, and the +side is the one
it points to. Its two ends are open: a fluid particle whose nearest film point is an end is beyond the film's edge
(psph.coupling.films).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


def film_normals(points: np.ndarray) -> np.ndarray:
    """Each segment's unit normal (t_y, -t_x), the right-hand normal of its direction t (as psph.solid.body's
    line facets): +side is the side it points to."""
    t = np.diff(points, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return np.column_stack([t[:, 1], -t[:, 0]])


@njit(inline="always", cache=True)
def flipped(before, after):
    """1 if a label went from a face to the other one (not from or to beyond an edge, where the faces meet)."""
    return 1 if before != 0.0 and abs(before) % 1.0 == 0.0 and after == -before else 0


@dataclass(frozen=True)
class Layout:
    """Wall particles laid along a polyline, each by its place on it (so that they follow it when it moves):
    segment index, fraction along the segment, signed distance from the mid-surface along the segment's normal,
    the face it serves (+-1) and the distance from it to its ghost node (its mirror image across that face)."""
    seg: np.ndarray
    frac: np.ndarray
    depth: np.ndarray
    face: np.ndarray
    mirror: np.ndarray

    def __len__(self):
        return len(self.seg)

    def place(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(positions, mDBC offsets) on the polyline `points` ((k, 2), its current shape)."""
        n = film_normals(points)[self.seg]
        a, b = points[self.seg], points[self.seg + 1]
        pos = a + self.frac[:, None] * (b - a) + self.depth[:, None] * n
        return pos, (self.face * self.mirror)[:, None] * n


def lay_out(points, dp: float, layers: int, faces=(-1.0, 1.0), half_thickness: float = 0.0) -> Layout:
    """The layers of wall particles of a film along the polyline `points`: at spacings of about dp along its whole
    length (centred in them), and for each face s in `faces`, `layers` layers from that face inwards, at
    s (half_thickness - (m + 1/2) dp) along the normal: the first half a spacing inside the face, the deeper ones
    past the mid-surface into the other face's water. Each mirrors into its own face's water."""
    points = np.asarray(points, float)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    ends = np.concatenate([[0.0], np.cumsum(lengths)])
    count = max(int(round(ends[-1] / dp)), 1)
    arc = (np.arange(count) + 0.5) * (ends[-1] / count)
    seg = np.clip(np.searchsorted(ends, arc, side="right") - 1, 0, len(lengths) - 1)
    frac = (arc - ends[seg]) / lengths[seg]
    rows = [(s, m) for s in faces for m in range(layers)]
    face = np.repeat([s for s, _ in rows], count).astype(float)
    inward = np.repeat([(m + 0.5) * dp for _, m in rows], count)
    return Layout(seg=np.tile(seg, len(rows)), frac=np.tile(frac, len(rows)),
                  depth=face * (half_thickness - inward), face=face, mirror=2.0 * inward)


BLOCK = 8   # segments per bounding box of the labels' search


@njit(cache=True, error_model="numpy")
def _polyline_sides(pos, fluid, seg_a, seg_n, seg_len, seg_film, open_start, open_end, film_segs, film_box, block0,
                    block_box, reach, side):
    """side[i] for the particles with fluid[i]: the label of the nearest film point within reach (0 where there is
    none), +-(f + 1.5) where that point is an open end of film f's polyline. Film f's segments are film_segs[f, 0] ..
    film_segs[f, 1] - 1, and only particles inside its box film_box[f] (x_lo, y_lo, x_hi, y_hi: the segments' within
    reach) look at them, by blocks of BLOCK consecutive segments (film f's are blocks block0[f] .. block0[f + 1] - 1):
    a block whose box (block_box, the same layout) is no nearer than the nearest point found so far is passed over
    (none of its segments could be nearer, and the first nearest in segment order is kept: the labels are those of
    a search of every segment). Returns how many labels went from one face to the other (psph.coupling.films)."""
    flips = 0
    for i in range(pos.shape[0]):
        if not fluid[i]:
            continue
        best, label = reach * reach, 0.0
        px, py = pos[i, 0], pos[i, 1]
        for f in range(film_segs.shape[0]):
            if px < film_box[f, 0] or py < film_box[f, 1] or px > film_box[f, 2] or py > film_box[f, 3]:
                continue
            for k in range(block0[f], block0[f + 1]):
                b0 = film_segs[f, 0] + (k - block0[f]) * BLOCK
                gx = max(block_box[k, 0] - px, 0.0, px - block_box[k, 2])
                gy = max(block_box[k, 1] - py, 0.0, py - block_box[k, 3])
                if gx * gx + gy * gy >= best:
                    continue
                for s in range(b0, min(b0 + BLOCK, film_segs[f, 1])):
                    # the segment's direction t = (-n_y, n_x): n = (t_y, -t_x)
                    tx, ty = -seg_n[s, 1], seg_n[s, 0]
                    rx, ry = px - seg_a[s, 0], py - seg_a[s, 1]
                    u = rx * tx + ry * ty
                    at_edge = (u <= 0.0 and open_start[s]) or (u >= seg_len[s] and open_end[s])
                    u = min(max(u, 0.0), seg_len[s])
                    dx, dy = rx - u * tx, ry - u * ty
                    d2 = dx * dx + dy * dy
                    if d2 < best:
                        best = d2
                        film = seg_film[s] + 0.5 if at_edge else seg_film[s]
                        label = film if rx * seg_n[s, 0] + ry * seg_n[s, 1] >= 0.0 else -film
        flips += flipped(side[i], label)
        side[i] = label
    return flips


class PolylineFilms:
    """Polylines of several films, film f labelled f + 1 (the last one's shape may change: `move`): their
    segments, normals, open ends and boxes, and the fluid's labels from them."""

    def __init__(self, lines):
        a, n, length, film, first, last = [], [], [], [], [], []
        for f, pts in enumerate(lines):
            k = len(pts) - 1
            a.append(pts[:-1])
            n.append(film_normals(pts))
            length.append(np.linalg.norm(np.diff(pts, axis=0), axis=1))
            film.append(np.full(k, f + 1.0))
            first.append(np.arange(k) == 0)
            last.append(np.arange(k) == k - 1)
        self.seg_a, self.seg_n, self.seg_len = np.concatenate(a), np.concatenate(n), np.concatenate(length)
        self.seg_film = np.concatenate(film)
        self.open_start, self.open_end = np.concatenate(first), np.concatenate(last)
        counts = np.cumsum([0] + [len(p) - 1 for p in lines])
        self.film_segs = np.column_stack([counts[:-1], counts[1:]]).astype(np.int64)
        self.block0 = np.cumsum([0] + [-(-(len(p) - 1) // BLOCK) for p in lines]).astype(np.int64)
        self.block_starts = np.concatenate([np.arange(lo, hi, BLOCK) for lo, hi in self.film_segs])
        self.last = slice(int(counts[-2]), None)

    def move_last(self, points: np.ndarray) -> None:
        """The last film's current polyline."""
        seg = self.last
        self.seg_a[seg] = points[:-1]
        self.seg_n[seg] = film_normals(points)
        self.seg_len[seg] = np.linalg.norm(np.diff(points, axis=0), axis=1)

    def labels(self, pos, fluid, reach: float, side) -> int:
        films, blocks = self._boxes(reach)
        return _polyline_sides(pos, fluid, self.seg_a, self.seg_n, self.seg_len, self.seg_film, self.open_start,
                               self.open_end, self.film_segs, films, self.block0, blocks, reach, side)

    def _boxes(self, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """Each film's box (x_lo, y_lo, x_hi, y_hi) around its segments, grown by the reach, and the boxes of their
        blocks of BLOCK consecutive segments (each film's first segment starts one)."""
        tip = self.seg_a + self.seg_len[:, None] * np.column_stack([-self.seg_n[:, 1], self.seg_n[:, 0]])
        lo, hi = np.minimum(self.seg_a, tip), np.maximum(self.seg_a, tip)
        films = np.hstack([np.minimum.reduceat(lo, self.film_segs[:, 0]) - reach,
                           np.maximum.reduceat(hi, self.film_segs[:, 0]) + reach])
        blocks = np.hstack([np.minimum.reduceat(lo, self.block_starts), np.maximum.reduceat(hi, self.block_starts)])
        return films, blocks
