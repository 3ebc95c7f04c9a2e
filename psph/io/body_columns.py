"""The bodies' loads as time-series columns, and their mean and last values for summary.json.

Per body NAME, in this order: NAME_fx, NAME_fy (NAME_fz) the force; NAME_fx_p, ... its pressure part;
NAME_fx_v, ... its viscous part; NAME_mz (3D: NAME_mx, NAME_my, NAME_mz) the moment about its moment_centre;
NAME_cd, NAME_cl where the body gives the references (psph.forces).
"""

from __future__ import annotations

import math

from psph.forces import AXES, BodyLoad


def body_suffixes(dim: int, coefficients: bool) -> tuple:
    axes = AXES[:dim]
    moment = ("mz",) if dim == 2 else tuple(f"m{a}" for a in AXES)
    return (tuple(f"f{a}" for a in axes) + tuple(f"f{a}_p" for a in axes) + tuple(f"f{a}_v" for a in axes)
            + moment + (("cd", "cl") if coefficients else ()))


def body_columns(case) -> tuple:
    """The time-series columns of the case's bodies."""
    return tuple(f"{b.name}_{s}" for b in case.bodies for s in body_suffixes(case.dim, b.coefficients))


def load_values(load: BodyLoad) -> dict:
    """A load by column suffix."""
    dim = len(load.force)
    values = {}
    for a in range(dim):
        values[f"f{AXES[a]}"] = load.force[a]
        values[f"f{AXES[a]}_p"] = load.pressure[a]
        values[f"f{AXES[a]}_v"] = load.viscous[a]
    for a in (range(2, 3) if dim == 2 else range(3)):
        values[f"m{AXES[a]}"] = load.moment[a]
    if load.cd is not None:
        values["cd"], values["cl"] = load.cd, load.cl
    return {s: values[s] for s in body_suffixes(dim, load.cd is not None)}


def body_row(loads: dict) -> dict:
    """The columns of one time-series row."""
    return {f"{name}_{s}": v for name, load in loads.items() for s, v in load_values(load).items()}


class LoadLog:
    """Each body's loads over the time-series rows, for summary.json: their mean and the last."""

    def __init__(self, case):
        self.suffixes = {b.name: body_suffixes(case.dim, b.coefficients) for b in case.bodies}
        self.sums = {name: dict.fromkeys(s, 0.0) for name, s in self.suffixes.items()}
        self.last = {name: None for name in self.suffixes}
        self.rows = 0

    def add(self, row: dict, time: float) -> None:
        """One row of body columns (as body_row makes them, or as read back from the CSV) at `time`."""
        for name, suffixes in self.suffixes.items():
            values = {s: float(row[f"{name}_{s}"]) for s in suffixes}
            for s, v in values.items():
                self.sums[name][s] += v
            self.last[name] = {"time": time, **values}
        self.rows += 1

    def resume(self, rows: list[dict]) -> None:
        """The rows of an earlier run (CSV rows after a restart); rows without loads (t = 0) are skipped."""
        first = next(iter(self.suffixes), None)
        for r in rows:
            if first is not None and r.get(f"{first}_{self.suffixes[first][0]}", "") != "":
                self.add(r, float(r["time"]))

    def summary(self) -> dict:
        return {name: {"rows": self.rows,
                       "mean": {s: v / self.rows if self.rows else math.nan for s, v in self.sums[name].items()},
                       "last": self.last[name]} for name in self.suffixes}
