"""HDF5 snapshots and restart checkpoints (h5py).

Schema (both kinds of file): attributes `time`, `step`, `dim`, `case_name`, `psph_version`; one dataset per
field, one row per particle, rows ordered by global id `id`:
  id (int64), pos (n, dim) m, vel (n, dim) m/s, rho kg/m^3, mass kg, kind (psph.kinds.Kind: 0 fluid, 1 wall,
  2 inlet buffer, 3 outlet buffer).
Snapshots keep them in the group `particles`, with pressure (Pa) added. Checkpoints keep them in the group
`state`, with every other field of the run state (wall reference positions, mDBC offsets, SPS stresses,
Verlet history, body numbers), plus the attributes `case_toml`, `next_output`, `next_series`, `snap_index`
and `pvd`, so that a restart continues bit for bit.
Files are written to a temporary name and renamed, so a crash never leaves a half-written file.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import h5py
import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from psph import __version__
from psph.errors import CheckpointError
from psph.kinds import Kind, describe

SNAPSHOT_FIELDS = ("pos", "vel", "rho", "mass", "kind")
# checkpoint attributes: name -> (type, check, what it must be)
CHECKPOINT_ATTRS = {
    "time": (float, lambda v: 0 <= v < 1e100, "a finite time >= 0"),
    "step": (int, lambda v: v >= 0, "a step count >= 0"),
    "dim": (int, lambda v: v in (2, 3), "2 or 3"),
    "next_output": (float, lambda v: v >= 0, "a finite time >= 0"),
    "next_series": (float, lambda v: v >= 0, "a finite time >= 0"),
    "snap_index": (int, lambda v: 0 <= v < 10 ** 8, "a snapshot count from 0 to 1e8"),
}
TMP_MARK = ".tmp"


def _write_atomic(path, fill):
    tmp = f"{path}{TMP_MARK}{os.getpid()}"
    try:
        with h5py.File(tmp, "w") as f:
            fill(f)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def remove_partial_writes(folder) -> list[str]:
    """Temporary files a killed run left half-written beside its output (the files they were to replace are
    intact: every write goes to a temporary name first)."""
    gone = []
    for p in Path(folder).glob(f"*.h5{TMP_MARK}*"):
        p.unlink(missing_ok=True)
        gone.append(p.name)
    return gone


def write_snapshot(path, fields: dict, attrs: dict, extra: dict | None = None) -> None:
    """fields: global arrays ordered by id (as gathered on rank 0)."""
    def fill(f):
        for k, v in attrs.items():
            f.attrs[k] = v
        f.attrs["psph_version"] = __version__
        g = f.create_group("particles")
        g["id"] = fields["gid"]
        for k in SNAPSHOT_FIELDS:
            g[k] = fields[k]
        for k, v in (extra or {}).items():
            g[k] = v
    _write_atomic(path, fill)


def write_checkpoint(path, fields: dict, attrs: dict, case_toml: str, structure: dict | None = None) -> None:
    """The particles' fields, the run's counters and case, and the state of a structure in the fluid (a
    Body's save_state: arrays and numbers), if any."""
    def fill(f):
        for k, v in attrs.items():
            f.attrs[k] = v
        f.attrs["psph_version"] = __version__
        f.attrs["case_toml"] = case_toml
        g = f.create_group("state")
        for k, v in fields.items():
            g["id" if k == "gid" else k] = v
        if structure is not None:
            s = f.create_group("structure")
            for k, v in structure.items():
                s[k] = v
    _write_atomic(path, fill)


def read_structure_state(path) -> dict | None:
    """The structure's state a checkpoint holds (numbers as Python floats), or None."""
    try:
        with h5py.File(path, "r") as f:
            if "structure" not in f:
                return None
            g = f["structure"]
            return {k: (g[k][()] if g[k].shape else float(g[k][()])) for k in g}
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f"cannot read the structure's state in checkpoint {path}: {exc}") from None


def read_checkpoint(path) -> tuple[dict, dict]:
    """Returns (fields, attrs); raises CheckpointError naming what is wrong with the file."""
    if not os.path.exists(path):
        raise CheckpointError(f"checkpoint {path} does not exist (give the path of a checkpoint.h5 from a run)")
    if os.path.isdir(path):
        raise CheckpointError(f"checkpoint {path} is a directory (give the path of the checkpoint.h5 in it)")
    try:
        with h5py.File(path, "r") as f:
            if "state" not in f or "time" not in f.attrs or "case_toml" not in f.attrs:
                raise CheckpointError(f"{path} is not a psph checkpoint (no state group or attributes)")
            state = f["state"]
            if not isinstance(state, h5py.Group) or any(not isinstance(state[k], h5py.Dataset) for k in state):
                raise CheckpointError(f"{path}: its state group holds something other than datasets "
                                      "(corrupt checkpoint; use an earlier one)")
            fields = {("gid" if k == "id" else k): state[k][()] for k in state}   # older checkpoints: `gid`
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:160]   # HDF5's messages run on
        raise CheckpointError(f"cannot read checkpoint {path}: {reason} (the file is corrupt or truncated; "
                              "use an earlier checkpoint)") from None
    _check_attrs(path, attrs)
    _check_fields(path, fields, attrs["dim"])
    return fields, attrs


def _check_attrs(path, attrs: dict) -> None:
    """The counters a restart continues from, present and sane; `pvd` a JSON list of [time, file] pairs."""
    for name, (kind, ok, what) in CHECKPOINT_ATTRS.items():
        if name not in attrs:
            raise CheckpointError(f"{path}: attribute '{name}' is missing (corrupt checkpoint; use an earlier one)")
        v = attrs[name]
        if isinstance(v, np.ndarray) and v.shape == ():
            v = v[()]
        numeric = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
        if not numeric or not math.isfinite(float(v)) or (kind is int and float(v) != int(v)) or not ok(kind(v)):
            raise CheckpointError(f"{path}: attribute '{name}' is {v!r}, not {what} (corrupt checkpoint; "
                                  "use an earlier one)")
        attrs[name] = kind(v)
    dt_first = attrs.get("dt_first", 0.0)   # absent in older checkpoints: measured anew from the next step
    if not isinstance(dt_first, (float, np.floating)) or not (math.isfinite(dt_first) and dt_first >= 0):
        raise CheckpointError(f"{path}: attribute 'dt_first' is {dt_first!r}, not a time step >= 0 (corrupt "
                              "checkpoint; use an earlier one)")
    attrs["dt_first"] = float(dt_first)
    for name in ("case_toml", "case_name", "pvd"):
        if not isinstance(attrs.get(name), str):
            raise CheckpointError(f"{path}: attribute '{name}' is missing or not text (corrupt checkpoint; use an "
                                  "earlier one)")
    try:
        tomllib.loads(attrs["case_toml"])
    except tomllib.TOMLDecodeError:
        raise CheckpointError(f"{path}: attribute 'case_toml' is not the TOML of a case (corrupt checkpoint; use an "
                              "earlier one)") from None
    try:
        pvd = json.loads(attrs["pvd"])
        if not isinstance(pvd, list) or not all(isinstance(e, list) and len(e) == 2 and isinstance(e[1], str)
                                                for e in pvd):
            raise ValueError("not a list of [time, file] pairs")
        if not all(_snapshot_file(e[1]) for e in pvd):
            raise ValueError("a file outside the run's snapshots folder")
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: attribute 'pvd' is not a JSON list of [time, file] pairs ({exc}; "
                              "corrupt checkpoint, use an earlier one)") from None
    attrs["pvd"] = pvd


def _snapshot_file(name: str) -> bool:
    """A ParaView snapshot a run writes: snapshots/NAME.vtu, no way out of the run's folder."""
    parts = name.split("/")
    return len(parts) == 2 and parts[0] == "snapshots" and parts[1].endswith(".vtu") and ".." not in parts[1]


def _check_fields(path, fields: dict, dim: int) -> None:
    """One row per particle in every dataset, the ids unique, the kinds known, every number finite."""
    for name in ("gid",) + SNAPSHOT_FIELDS:
        if name not in fields:
            raise CheckpointError(f"{path}: dataset '{'id' if name == 'gid' else name}' is missing "
                                  "(corrupt checkpoint; use an earlier one)")
    n = len(fields["gid"])
    for name, v in fields.items():
        label = "id" if name == "gid" else name
        if v.ndim == 0 or len(v) != n:
            raise CheckpointError(f"{path}: dataset '{label}' has {v.shape[0] if v.ndim else 0} rows, the ids {n} "
                                  "(corrupt checkpoint; use an earlier one)")
        if v.dtype.kind not in "biuf":
            raise CheckpointError(f"{path}: dataset '{label}' holds {v.dtype} values, not numbers (corrupt "
                                  "checkpoint)")
        if v.dtype.kind == "f" and not np.isfinite(v).all():
            row = int(np.flatnonzero(~np.isfinite(v.reshape(n, -1)).all(axis=1))[0])
            raise CheckpointError(f"{path}: dataset '{label}' holds NaN or infinite values (first in row {row}, "
                                  f"particle {int(fields['gid'][row])}); restart from an earlier checkpoint")
    for name in ("pos", "vel"):
        if fields[name].shape[1:] != (dim,):
            raise CheckpointError(f"{path}: dataset '{name}' has {fields[name].shape[1:]} columns per row, "
                                  f"the {dim}D case {dim} (corrupt checkpoint)")
    for name in ("rho", "mass", "kind", "gid"):
        if fields[name].ndim != 1:
            raise CheckpointError(f"{path}: dataset '{'id' if name == 'gid' else name}' has "
                                  f"{fields[name].shape[1:]} columns per row, not one value (corrupt checkpoint)")
    if fields["gid"].dtype.kind not in "iu" or fields["kind"].dtype.kind not in "iu":
        raise CheckpointError(f"{path}: ids and kinds must be whole numbers (corrupt checkpoint)")
    ids = np.sort(fields["gid"])
    dup = np.flatnonzero(ids[1:] == ids[:-1])
    if len(dup):
        raise CheckpointError(f"{path}: particle id {int(ids[dup[0]])} appears more than once (corrupt checkpoint)")
    unknown = ~np.isin(fields["kind"], [int(k) for k in Kind])
    if unknown.any():
        i = int(np.flatnonzero(unknown)[0])
        raise CheckpointError(f"{path}: particle {int(fields['gid'][i])} has kind {int(fields['kind'][i])}, not one "
                              f"of {describe(Kind)} (corrupt checkpoint)")
    if not (fields["rho"] > 0).all() or not (fields["mass"] > 0).all():
        raise CheckpointError(f"{path}: a density or mass is not positive (corrupt checkpoint)")
    # two particles serving opposite faces of a film may share a place (a film's faces' layers coincide when its
    # thickness is a whole number of spacings): the side label tells them apart
    place = fields["pos"] if "side" not in fields else np.column_stack([fields["pos"], fields["side"]])
    _, first, counts = np.unique(place, axis=0, return_index=True, return_counts=True)
    if (counts > 1).any():
        i = int(first[np.flatnonzero(counts > 1)[0]])
        raise CheckpointError(f"{path}: particle {int(fields['gid'][i])} shares its position with another "
                              f"(corrupt checkpoint; use an earlier one)")


def check_against(path, fields: dict, expected: dict, constant=(), open_boundaries: bool = False) -> list[str]:
    """The checkpoint holds the particles and fields the case builds: the same ids, every field the case
    needs with the same columns, and the `constant` fields (those no step changes: masses, kinds, ...) equal,
    particle by particle, to the case's. With `open_boundaries` the fluid and buffer particles come and go: the
    walls must be the case's, and every other particle fluid or buffer with the fluid's mass. Returns the fields
    the case does not use."""
    for name, v in expected.items():
        if name not in fields:
            raise CheckpointError(f"checkpoint {path} has no dataset '{name}', which the case needs: restart "
                                  "with the case (and --set) the checkpoint was written with")
        if fields[name].shape[1:] != v.shape[1:]:
            raise CheckpointError(f"checkpoint {path}: dataset '{name}' has {fields[name].shape[1:]} columns, the "
                                  f"case needs {v.shape[1:]}: restart with the case the checkpoint was written with")
    if open_boundaries:
        fields, expected = _walls_and_the_rest(path, fields, expected)
    if len(fields["gid"]) != len(expected["gid"]) or not np.array_equal(np.sort(fields["gid"]),
                                                                       np.sort(expected["gid"])):
        raise CheckpointError(f"checkpoint {path} holds {len(fields['gid'])} particles, the case builds "
                              f"{len(expected['gid'])} (with other ids): restart with the case (and --dp, --set) "
                              "the checkpoint was written with")
    mine, theirs = np.argsort(fields["gid"]), np.argsort(expected["gid"])
    for name in constant:
        if name in expected and not np.array_equal(fields[name][mine], expected[name][theirs]):
            raise CheckpointError(f"checkpoint {path}: its particles' {name} differ from those the case builds "
                                  f"(another density, spacing or wall set?): restart with the case (and --dp, --set) "
                                  f"the checkpoint was written with")
    return sorted(k for k in fields if k not in expected)


def _walls_and_the_rest(path, fields, expected):
    """With open boundaries: the walls of both (to be matched particle by particle), after checking the others."""
    wall_c, wall_e = fields["kind"] == Kind.WALL, expected["kind"] == Kind.WALL
    rest = ~wall_c
    mass = expected["mass"][~wall_e]
    if rest.any() and len(mass) and not (fields["mass"][rest] == mass[0]).all():
        raise CheckpointError(f"checkpoint {path}: its fluid particles' masses differ from those the case builds "
                              f"(another density or spacing?): restart with the case (and --dp, --set) the "
                              f"checkpoint was written with")
    if np.isin(fields["gid"][rest], expected["gid"][wall_e]).any():
        raise CheckpointError(f"checkpoint {path}: a fluid particle has the id of one of the case's wall particles: "
                              f"restart with the case the checkpoint was written with")
    return ({k: v[wall_c] for k, v in fields.items()}, {k: v[wall_e] for k, v in expected.items()})


def ordered_by_id(fields: dict) -> dict:
    order = np.argsort(fields["gid"], kind="stable")
    return {k: v[order] for k, v in fields.items()}
