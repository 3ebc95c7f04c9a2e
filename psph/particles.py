"""Particle state as a structure of arrays, all of one length (the particles a rank owns)."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from psph.kinds import Kind


@njit(parallel=True, cache=True)
def _gather(own, ghost, index, out):
    """out[i] = own[index[i]], or ghost[index[i] - len(own)] past the owned rows (exact copies), 1-D fields."""
    n_own = own.shape[0]
    for i in prange(index.shape[0]):
        j = index[i]
        if j < n_own:
            out[i] = own[j]
        else:
            out[i] = ghost[j - n_own]


@njit(parallel=True, cache=True)
def _gather_rows(own, ghost, index, out_t):
    """_gather for (n, d) fields into out_t[:, i], element by element (a row assignment per particle was
    slower: benchmarks/results/implementation-choices-2026-12-15-intel.md). out_t is a (d, n) array
    (the layout the pair kernels read) or the transpose of an (n, d) one."""
    n_own, d = own.shape[0], own.shape[1]
    for i in prange(index.shape[0]):
        j = index[i]
        if j < n_own:
            for k in range(d):
                out_t[k, i] = own[j, k]
        else:
            for k in range(d):
                out_t[k, i] = ghost[j - n_own, k]


def gather(own: np.ndarray, index: np.ndarray, ghost: np.ndarray | None = None, out: np.ndarray | None = None,
           transposed: bool = False):
    """Rows of `own` (followed by `ghost`) in the order `index`: a parallel numpy take (into `out` if given,
    which must not overlap what it reads). `transposed` (for (n, d) fields): as a C-contiguous (d, n) array."""
    shape = (len(index),) + own.shape[1:]
    if transposed:
        if own.ndim != 2:
            raise ValueError(f"a transposed gather needs an (n, d) field, not {own.shape}")
        shape = shape[::-1]
    if out is None:
        out = np.empty(shape, own.dtype)
    elif out.shape != shape or out.dtype != own.dtype:  # the kernel checks no bounds
        raise ValueError(f"gather into {out.dtype} {out.shape}: needs {own.dtype} {shape}")
    ghost = own[:0] if ghost is None else ghost
    if own.ndim == 1:
        _gather(own, ghost, index, out)
    else:
        _gather_rows(own, ghost, index, out if transposed else out.T)
    return out


@njit(parallel=True, cache=True)
def is_identity(order):
    """order[i] == i for every i (a sort that moved nothing), in parallel (the serial check was slower)."""
    moved = 0
    for i in prange(order.shape[0]):
        if order[i] != i:
            moved += 1
    return moved == 0


@njit(parallel=True, cache=True)
def _copy(a, out):
    for i in prange(a.shape[0]):
        out[i] = a[i]


def copy_of(a: np.ndarray) -> np.ndarray:
    """A C-contiguous copy of a state field, element by element in parallel (a state field is C-contiguous
    already; any other array is first made so)."""
    out = np.empty(a.shape, a.dtype)
    _copy(np.ascontiguousarray(a).reshape(-1), out.reshape(-1))
    return out


@njit(parallel=True, cache=True)
def _transpose(a, out):
    for i in prange(a.shape[0]):
        for k in range(a.shape[1]):
            out[k, i] = a[i, k]


def rows_of(a: np.ndarray) -> np.ndarray:
    """An (n, d) field as a C-contiguous (d, n) array, the layout the pair kernels read: a parallel copy."""
    out = np.empty((a.shape[1], a.shape[0]), a.dtype)
    _transpose(a, out)
    return out

# Fields: pos, vel (n, dim); rho, mass; kind (int8, psph.kinds.Kind); gid (int64, global id fixed for
# the run). Where a case needs them: group (int16 wall motion group, 0 fixed) and pos_ref (wall position
# at t = 0) for moving walls; offset (mDBC ghost node = pos + offset); tau (SPS); vel_prev, rho_prev
# (Verlet); velv (mDBC no-slip viscous velocity); slide (a sliding wall surface's velocity, the particles at rest);
# body (int16: k + 1 on the walls of case.bodies[k], 0 elsewhere).


class ParticleSet:
    """Named arrays of equal length; `permute` and `take` act on all of them together."""

    def __init__(self, fields: dict[str, np.ndarray]):
        lengths = {k: len(v) for k, v in fields.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"fields of unequal length: {lengths}")
        self.fields = dict(fields)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def __setitem__(self, name: str, value: np.ndarray) -> None:
        if self.fields and len(value) != len(self):
            raise ValueError(f"field {name} has {len(value)} entries for {len(self)} particles")
        self.fields[name] = value

    def __contains__(self, name: str) -> bool:
        return name in self.fields

    def __len__(self) -> int:
        return len(next(iter(self.fields.values()))) if self.fields else 0

    @property
    def dim(self) -> int:
        return self.fields["pos"].shape[1]

    def permute(self, order: np.ndarray) -> None:
        for k, v in self.fields.items():
            self.fields[k] = gather(v, order)

    def take(self, index) -> dict[str, np.ndarray]:
        return {k: v[index] for k, v in self.fields.items()}

    def extend(self, other: dict[str, np.ndarray]) -> None:
        for k, v in self.fields.items():
            self.fields[k] = np.concatenate([v, other[k]])

    def copy(self) -> "ParticleSet":
        return ParticleSet({k: v.copy() for k, v in self.fields.items()})

    @property
    def fluid(self) -> np.ndarray:
        return self.fields["kind"] == Kind.FLUID

    def nbytes(self) -> int:
        return sum(v.nbytes for v in self.fields.values())
