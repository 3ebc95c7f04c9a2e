"""Slab decomposition of the fluid domain: ownership, halo ghosts, migration, balance and reductions.

This is the only layer (with io) that talks MPI. Rank r owns the particles whose coordinate along
the slab axis lies in [bounds[r], bounds[r+1]); ghosts are copies of particles within the halo reach
(kernel support and skin) of its slab faces, from the neighbour ranks or, across a periodic axis, from
the wrapped image, in whole cells of the neighbour grid. One rank is the degenerate case of the same path: with no periodic axis it has no ghosts and
sends nothing. Messages (halos and migration alike) go to the two neighbour slabs only, as numpy
buffers, one per field after the row counts: no pickling.

Results do not depend on the decomposition: the pair kernels order particles canonically (global
cell, then global id), a ghost is a bit-exact copy of its owner (a periodic image adds the period
once per component), and the reductions used by the physics (min, max) are exact.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from psph.decomposition.faces import face_cell, near_faces, wrap_axis
from psph.errors import SimulationDiverged
from psph.particles import ParticleSet, gather as gather_rows

SHIFTED = ("pos", "pos_ref")  # fields that move with a periodic image


def timed(method):
    """Accumulate a method's wall seconds in self.seconds[name] (for the phase profile)."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return method(self, *args, **kwargs)
        finally:
            self.seconds[method.__name__] = self.seconds.get(method.__name__, 0.0) + time.perf_counter() - t0
    return wrapper


class DecompositionError(Exception):
    """The domain cannot be split this way (e.g. slabs thinner than a kernel support)."""


class Decomposition:
    def __init__(self, comm, lo, hi, periodic, support, axis: int = -1, cell: float | None = None,
                 origin=None):
        """`support`: the halo reach, one for every axis or one per axis (an open boundary's buffers reach
        farther along their zone's axis only)."""
        self.comm = comm
        self.rank = 0 if comm is None else comm.Get_rank()
        self.size = 1 if comm is None else comm.Get_size()
        self.lo = np.asarray(lo, float)
        self.hi = np.asarray(hi, float)
        self.length = self.hi - self.lo
        self.periodic = tuple(bool(p) for p in periodic)
        self.reach = np.broadcast_to(np.asarray(support, float), self.lo.shape).copy()
        self.axis = int(np.argmax(self.length)) if axis < 0 else int(axis)
        self.support = float(self.reach[self.axis])   # across the slab faces
        self.cell = float(cell or self.reach.min())  # slab bounds sit on multiples of this (the neighbour grid)
        # the neighbour grid's lower corner: halos and images carry whole cells of that grid
        self.origin = self.lo.copy() if origin is None else np.asarray(origin, float)
        self.bounds = np.array([-np.inf, np.inf]) if self.size == 1 else None
        self._plan = None
        self._recut = False  # bounds moved since the last migration: owners may be several slabs away
        self.rebalances = 0
        self.seconds = {}  # wall seconds per operation: halo, refresh, migrate, balance
        self.ghost_ratio_sum = 0.0  # sum over halos of ghosts / owned, for the mean halo fraction
        self.halos = 0

    @property
    def has_ghosts(self) -> bool:
        return self.size > 1 or any(self.periodic)

    @property
    def slab(self) -> tuple[float, float]:
        return float(self.bounds[self.rank]), float(self.bounds[self.rank + 1])

    # ---- ownership --------------------------------------------------------------------------
    @timed
    def balance(self, coords: np.ndarray, weights: np.ndarray | None = None) -> None:
        """Choose slab bounds so each rank owns about as much work, cut on the neighbour grid, with every
        slab at least a support wide (crowded particles may leave a rank none: it still runs, on ghosts).

        coords: this rank's particle coordinates along the slab axis; weights: each particle's share of the
        work (the caller's cost model; equal if None)."""
        if self.size == 1:
            return
        a = self.axis
        edges = self.lo[a] + self.cell * np.arange(int(np.ceil(self.length[a] / self.cell)) + 1)
        local = np.histogram(np.clip(coords, edges[0], edges[-1]), bins=edges, weights=weights)[0]
        cum = np.concatenate([[0], np.cumsum(self.comm.allreduce(local))])
        cuts = np.searchsorted(cum, cum[-1] * np.arange(1, self.size) / self.size)
        outer = (self.lo[a], self.hi[a]) if self.periodic[a] else (-np.inf, np.inf)
        bounds = np.concatenate([[outer[0]], edges[self._spaced(cuts)], [outer[1]]])
        if self.bounds is not None and not np.array_equal(bounds, self.bounds):
            self.rebalances += 1
            self._recut = True
        self.bounds = bounds

    def _spaced(self, cuts: np.ndarray) -> np.ndarray:
        """The balanced cuts (grid edge indices from lo) pushed apart to the halo reach and two cells at least, so a
        crowd of particles cannot make a slab too thin for its halo, mid-run included; refused only if the domain
        is short."""
        a = self.axis
        # cells per slab at least: the halo reach, the cell its edge cuts, and one more, so that a particle
        # straying up to the skin past its face scans only cells its neighbour holds whole (a periodic copy of
        # a cut sits off the grid: the top slab must be as thick)
        m = int(np.floor(self.support / self.cell)) + 2
        top = int(np.floor(self.length[a] / self.cell)) - m  # highest cut with m whole cells above it
        room = max(top // m + 1, 1)
        if self.size > room:
            raise DecompositionError(
                f"{self.size} ranks give slabs thinner than the halo reach {self.support:.4g} m (kernel support "
                f"and skin) and two cells along axis {'xyz'[a]}: its {self.length[a]:.4g} m have room for {room}; run on fewer "
                f"ranks, or choose domain.slab_axis along a longer side")
        r = np.arange(1, self.size)
        low, high = r * m, top - (self.size - 1 - r) * m
        return np.maximum.accumulate(np.clip(cuts, low, high) - low) + low  # cut r at least m cells above r - 1

    def imbalance(self, load: float) -> float:
        """max / mean over the ranks of `load` (the owned work, as balance weighs it), minus 1."""
        if self.size == 1:
            return 0.0
        counts = self.comm.allgather(float(load))
        return max(counts) / max(np.mean(counts), 1e-300) - 1.0

    def owner(self, pos: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.bounds, pos[:, self.axis], side="right") - 1

    def select_own(self, ps: ParticleSet, weights: np.ndarray | None = None) -> ParticleSet:
        """From a set every rank holds in full (a fresh build or a checkpoint), keep this rank's part."""
        if self.size == 1:
            return ps
        root = self.rank == 0
        self.balance(ps["pos"][:, self.axis] if root else np.zeros(0),
                     None if weights is None else (weights if root else np.zeros(0)))
        return ParticleSet(ps.take(self.owner(ps["pos"]) == self.rank))

    @timed
    def migrate(self, ps: ParticleSet) -> None:
        """Wrap positions across periodic axes and hand the particles that left the slab to their new owner.

        Only to the neighbour slabs: a step moves a particle far less than a slab (a support at least), so an
        owner farther away means a broken step. After a re-cut (balance) owners may be several slabs away,
        and particles are relayed slab by slab."""
        self._wrap(ps)
        if self.size == 1:
            return
        relay = self._recut
        self._recut = False
        for _ in range(self.size - 1 if relay else 1):
            dest = self.owner(ps["pos"])
            sends, far = self._hop_sends(dest, relay)
            moving = any(len(idx) for _, _, idx, _ in sends)
            # on every rank: 0 nobody moves, 1 some go to a neighbour, 2 one is farther
            status = self.comm.allreduce(2 if len(far) else int(moving), op=_mpi().MAX)
            if status == 2:
                self._refuse_far(ps, dest, far)
            if status == 0:
                return
            self._hand_over(ps, sends)

    def _wrap(self, ps):
        ref = ps["pos_ref"] if "pos_ref" in ps else ps["pos"][:0]
        for a, per in enumerate(self.periodic):
            if per:
                wrap_axis(ps["pos"], ref, a, self.lo[a], self.hi[a], self.length[a])

    def _hop_sends(self, dest, relay):
        """Sends (dest, source, index, 0) handing particles one slab down and up towards their owners,
        and the particles whose owner is farther than a neighbour (none when relaying)."""
        (_, down, up, _), _ = self._neighbours()  # what goes down arrives from up
        to_up = dest == up  # first: on two periodic slabs the one neighbour is both up and down
        to_down = (dest == down) & ~to_up
        far = (dest != self.rank) & ~to_up & ~to_down
        if relay:
            to_up |= far & (dest > self.rank)
            to_down |= far & (dest < self.rank)
            far[:] = False
        return [(down, up, np.flatnonzero(to_down), 0.0), (up, down, np.flatnonzero(to_up), 0.0)], np.flatnonzero(far)

    def _refuse_far(self, ps, dest, far):
        """Raise on every rank (so none waits for a message that will not come) the first rank's report."""
        text = ""
        if len(far):
            i = far[0]
            text = (f"particle {int(ps['gid'][i])} went from slab {self.rank} to slab {int(dest[i])} in one step, "
                    f"past the neighbour slab ({'xyz'[self.axis]} = {ps['pos'][i, self.axis]:.6g} m; likely cause: "
                    f"a time step too large for the flow, lower numerics.cfl or numerics.dt_fixed)")
        raise SimulationDiverged(next(t for t in self.comm.allgather(text) if t))

    def _hand_over(self, ps, sends):
        """Drop the particles of `sends` and append, with all their fields, those the neighbours hand over."""
        stay = np.ones(len(ps), np.bool_)
        for _, _, idx, _ in sends:
            stay[idx] = False
        ps.fields = self._exchange(ps, sorted(ps.fields), sends, keep=np.flatnonzero(stay))[0]

    # ---- halo -------------------------------------------------------------------------------
    @timed
    def halo(self, ps: ParticleSet, names) -> dict[str, np.ndarray] | None:
        """Ghost copies of `names` for every particle within a support of this rank's slab faces
        (from the neighbour ranks) or of a periodic face (wrapped images), in whole cells of the neighbour
        grid: every cell a particle's support reaches holds the same particles on any number of ranks."""
        if not self.has_ghosts:
            self._plan = None
            return None
        names = tuple(names)
        sends = self._slab_sends(ps["pos"]) if self.size > 1 else []
        slab, counts = self._exchange(ps, names, sends) if sends else (None, None)
        images = self._image_plan(ps["pos"], slab["pos"] if slab else None)
        self._plan = (sends, counts, images)
        ghosts = self._assemble(ps, names, slab, images)
        self.halos += 1
        self.ghost_ratio_sum += len(ghosts["pos"]) / max(len(ps), 1)
        return ghosts

    @timed
    def refresh(self, ps: ParticleSet, names) -> dict[str, np.ndarray] | None:
        """New values of `names` for the ghosts of the last halo (same particles, same order)."""
        if self._plan is None:
            return None
        sends, counts, images = self._plan
        names = tuple(names)
        slab = self._exchange(ps, names, sends, counts)[0] if sends else None
        return self._assemble(ps, names, slab, images)

    def _neighbours(self):
        """Per direction (-1: down the slab axis, +1: up): (direction, dest, source, shift), the rank this one
        sends to and the one it hears from (MPI.PROC_NULL: none), and the shift of a copy sent across the
        domain's face (only a periodic axis wraps, by one period)."""
        wrap, null = self.periodic[self.axis], _mpi().PROC_NULL
        out = []
        for direction in (-1, +1):
            dest, source, shift = self.rank + direction, self.rank - direction, 0.0
            if not 0 <= dest < self.size:
                dest, shift = (dest % self.size, -direction * self.length[self.axis]) if wrap else (null, 0.0)
            if not 0 <= source < self.size:
                source = source % self.size if wrap else null
            out.append((direction, dest, source, shift))
        return out

    def _slab_sends(self, pos):
        """Per direction: (dest, source, index, shift) of the particles in the cells within a support of the
        slab face (cells in the receiver's frame, which `shift` moves them into across a periodic face)."""
        x, (lo, hi) = pos[:, self.axis], self.slab
        (_, dest_d, source_d, shift_d), (_, dest_u, source_u, shift_u) = self._neighbours()  # down, then up
        low, high = self._near(x, self.axis, lo, shift_d, hi, shift_u)  # one pass for both faces
        return [(dest_d, source_d, low, shift_d), (dest_u, source_u, high, shift_u)]

    def _near(self, x, a, lo, low_shift, hi, high_shift):
        """near_faces along axis a: the particles in the cells within a support above face `lo` and below
        face `hi`, in the frames their shifts move them into."""
        o, c, reach = self.origin[a], self.cell, self.reach[a]
        none = 2 ** 62  # a cell index no particle has: for an infinite face (the domain's outer slabs)
        low_last = face_cell(lo, reach, low_shift, o, c) if np.isfinite(lo) else -none
        high_first = face_cell(hi, -reach, high_shift, o, c) if np.isfinite(hi) else none
        return near_faces(x, o, c, low_shift, low_last, high_shift, high_first)

    def _exchange(self, ps, names, sends, counts=None, keep=None):
        """Send the rows `index` of fields `names` to each send's dest and receive its source's, one buffer
        message per field after the row counts (unless `counts` repeats a plan's). Returns, per field, the rows
        `keep` of ps (if given) followed by the arrivals in the order of `sends`, each written once; and the counts."""
        null = _mpi().PROC_NULL
        sends = [(dest, source, idx if dest != null else idx[:0], shift) for dest, source, idx, shift in sends]
        if counts is None:
            counts = [self._count(len(idx), dest, source) for dest, source, idx, _ in sends]
        head = 0 if keep is None else len(keep)
        starts = head + np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])
        out = {}
        for k in names:
            v = out[k] = np.empty((starts[-1],) + ps[k].shape[1:], ps[k].dtype)
            if keep is not None:
                np.take(ps[k], keep, axis=0, out=v[:head], mode="clip")  # not "raise": that copies via a buffer
            for (dest, source, idx, shift), lo, hi in zip(sends, starts, starts[1:]):
                rows = ps[k][idx]
                if shift and k in SHIFTED:
                    rows[:, self.axis] += shift
                self.comm.Sendrecv(rows, dest=dest, recvbuf=v[lo:hi], source=source)
        return out, counts

    def _count(self, n: int, dest: int, source: int) -> int:
        got = np.zeros(1, np.int64)
        self.comm.Sendrecv(np.array([n], np.int64), dest=dest, recvbuf=got, source=source)
        return int(got[0])

    def _image_plan(self, own_pos, slab_pos):
        """Periodic images within one rank, axis by axis, images of images included (corners):
        (index into owned + slab ghosts + earlier images, axis, shift)."""
        batches = []
        for a, per in enumerate(self.periodic):
            if not per or (a == self.axis and self.size > 1):
                continue
            x = own_pos[:, a] if slab_pos is None else np.concatenate([own_pos[:, a], slab_pos[:, a]])
            for idx, _, _ in batches:
                x = np.concatenate([x, x[idx]])  # an image keeps its source's coordinates off its own axis
            low, high = self._near(x, a, self.lo[a], self.length[a], self.hi[a], -self.length[a])
            batches += [(low, a, self.length[a]), (high, a, -self.length[a])]
        return batches

    def _assemble(self, ps, names, slab, images):
        """The ghosts: the slab copies, then the periodic images batch by batch (each batch indexes the owned
        particles followed by the ghosts so far, so the owned arrays are read in place, never copied)."""
        n_slab = len(next(iter(slab.values()))) if slab else 0
        if not images:
            return dict(slab) if slab else {k: ps[k][:0] for k in names}
        ghosts = {}
        for k in names:
            out = np.empty((n_slab + sum(len(idx) for idx, _, _ in images),) + ps[k].shape[1:], ps[k].dtype)
            if slab:
                out[:n_slab] = slab[k]
            filled = n_slab
            for idx, a, shift in images:  # each batch writes past the rows it reads
                img = gather_rows(ps[k], idx, out[:filled], out=out[filled:filled + len(idx)])
                if k in SHIFTED:
                    img[:, a] += shift
                filled += len(idx)
            ghosts[k] = out
        return ghosts

    # ---- gathering and reductions -----------------------------------------------------------
    def gather(self, fields: dict) -> dict | None:
        """All particles on rank 0 (None elsewhere)."""
        if self.size == 1:
            return fields
        parts = self.comm.gather(fields, root=0)
        if self.rank != 0:
            return None
        return {k: np.concatenate([p[k] for p in parts]) for k in fields}

    def allgather(self, x) -> list:
        """Every rank's x, in rank order, on every rank."""
        return [x] if self.size == 1 else self.comm.allgather(x)

    def broadcast(self, x):
        """Rank 0's x, on every rank."""
        return x if self.size == 1 else self.comm.bcast(x, root=0)

    def maxima(self, *values: int) -> tuple[int, ...]:
        """The largest of each whole number over the ranks, on every rank, in one collective."""
        if self.size == 1:
            return tuple(int(v) for v in values)
        got = np.zeros(len(values), np.int64)
        self.comm.Allreduce(np.array(values, np.int64), got, op=_mpi().MAX)
        return tuple(int(v) for v in got)

    def min(self, x):
        return x if self.size == 1 else self.comm.allreduce(x, op=_mpi().MIN)

    def max(self, x):
        return x if self.size == 1 else self.comm.allreduce(x, op=_mpi().MAX)

    def sum(self, x):
        return x if self.size == 1 else self.comm.allreduce(x, op=_mpi().SUM)


def _mpi():
    from mpi4py import MPI

    return MPI

