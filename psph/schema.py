"""How a case's tables are declared and read, for psph.config and psph.solid.config alike: a table is a
frozen dataclass whose fields `spec` declares (default, meaning and validation rules side by side), and
`build_table` turns one TOML table into it, raising a one-line `CaseError` that names the first offending key
and the fix. The [case] and output tables that fluid and structure-only cases share live here too.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import get_origin, get_type_hints

from psph.errors import CaseError

ITEM_KINDS = {"number": "numbers", "bool": "true/false values", "str": "strings",
              "point": "points (each a list of numbers)"}
# No quantity of a case is meaningful beyond these; past them the derived quantities (c0^2 rho0, cell counts,
# step counts) overflow or stop the run in ways that look like physics.
MAX_MAGNITUDE = 1e100
MAX_COUNT = 10 ** 12


def spec(default=dataclasses.MISSING, *, doc="", choices=None, positive=False, minimum=None,
         maximum=None, length=None, items="number", direction=False, tables=None):
    """A field with its validation rules kept next to its default. A list field's `items` are numbers, bools
    or strs; a `direction` is a list of numbers that must not be all zero; a field of `tables` (a dataclass)
    is a list of one or more sub-tables, [[section.key]] in TOML."""
    meta = dict(doc=doc, choices=choices, positive=positive, minimum=minimum, maximum=maximum,
                length=length, items=items, direction=direction, tables=tables)
    if isinstance(default, list):
        return field(default_factory=lambda d=tuple(default): d, metadata=meta)
    return field(default=default, metadata=meta)


def _nearest(value, known) -> str | None:
    near = difflib.get_close_matches(str(value), [str(k) for k in known], n=1)
    return near[0] if near else None


def suggest(key, known) -> str:
    """The fix for an unknown key or section: the nearest known one, else the list of them all."""
    known = [str(k) for k in known]
    near = _nearest(key, known)
    return f"did you mean '{near}'?" if near is not None else "known keys: " + ", ".join(sorted(known))


def did_you_mean(value, choices) -> str:
    """The fix for a value that is not one of `choices`: the nearest choice, or nothing."""
    near = _nearest(value, choices)
    return f"did you mean {near!r}?" if near is not None else ""


def build_table(cls, table, path):
    """Turn one TOML table into a frozen dataclass, naming the first offending key."""
    if not isinstance(table, dict):
        raise CaseError(path, f"expected a table, got {table!r}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in table:
        if key not in fields:
            raise CaseError(f"{path}.{key}", "unknown key", suggest(key, fields))
    values = {}
    for name, f in fields.items():
        key = f"{path}.{name}"
        if name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise CaseError(key, "missing", f"add '{name} = ...' to [{path}]: {f.metadata.get('doc', '')}")
            continue
        if f.metadata.get("tables"):
            values[name] = _build_tables(f.metadata["tables"], table[name], key)
        else:
            values[name] = _check_value(key, table[name], hints[name], f.metadata)
    return cls(**values)


def _build_tables(cls, items, key) -> tuple:
    if not isinstance(items, list) or not items:
        raise CaseError(key, "expected one or more [[" + key + "]] tables")
    return tuple(build_table(cls, t, f"{key}[{i}]") for i, t in enumerate(items))


def _check_value(path, value, hint, meta):
    origin = get_origin(hint) or hint
    if origin is bool:
        if not isinstance(value, bool):
            raise CaseError(path, f"expected true or false, got {value!r}")
    elif origin is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(path, f"expected a whole number, got {value!r}")
        if abs(value) > MAX_COUNT:
            raise CaseError(path, f"a number of {len(str(abs(value)))} digits is beyond any count a run can reach "
                                  f"(at most {MAX_COUNT:.0e})")
    elif origin is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(path, f"expected a number, got {value!r}",
                            "write numbers without quotes or units, in SI units")
        value = _finite(path, value)
    elif origin is str:
        if not isinstance(value, str):
            raise CaseError(path, f"expected a string, got {value!r}")
    elif origin is tuple:
        value = _check_list(path, value, meta)
    _check_range(path, value, meta)
    return value


def _check_range(path, value, meta) -> None:
    """The field's choices, sign, bounds and length."""
    if meta.get("choices") and value not in meta["choices"]:
        raise CaseError(path, f"{value!r} is not one of {', '.join(map(repr, meta['choices']))}",
                        did_you_mean(value, meta["choices"]))
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if meta.get("positive") and not value > 0:
            raise CaseError(path, f"must be positive, got {value!r}")
        if meta.get("minimum") is not None and value < meta["minimum"]:
            raise CaseError(path, f"must be at least {meta['minimum']}, got {value!r}")
        if meta.get("maximum") is not None and value > meta["maximum"]:
            raise CaseError(path, f"must be at most {meta['maximum']}, got {value!r}")
    if meta.get("length") and len(value) != meta["length"]:
        raise CaseError(path, f"expected {meta['length']} values, got {len(value)}")


def _finite(path, value) -> float:
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise CaseError(path, f"expected a finite number, got {value!r}" if not isinstance(value, int)
                        else "expected a finite number, got a number too large for a float")
    if abs(x) > MAX_MAGNITUDE:
        raise CaseError(path, f"{x:g} is beyond any meaningful value (|x| <= {MAX_MAGNITUDE:g})",
                        "write it in SI units")
    return x


def _is_item(x, kind) -> bool:
    if kind == "bool":
        return isinstance(x, bool)
    if kind == "str":
        return isinstance(x, str)
    if kind == "point":
        return isinstance(x, list) and all(_is_item(c, "number") for c in x)
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_list(path, value, meta) -> tuple:
    """A list of the field's item kind (finite numbers unless told otherwise); a direction is not all zeros."""
    kind = meta.get("items", "number")
    if not isinstance(value, list):
        raise CaseError(path, f"expected a list of {ITEM_KINDS[kind]}, got {value!r}")
    bad = [x for x in value if not _is_item(x, kind)]
    if kind == "number" and not bad:
        value = [_finite(path, x) for x in value]
    if kind == "point" and not bad:
        value = [tuple(_finite(path, c) for c in x) for x in value]
    if bad:
        raise CaseError(path, f"expected a list of {'finite ' if kind == 'number' else ''}{ITEM_KINDS[kind]}, "
                              f"got {bad[0]!r} in {value!r}")
    if meta.get("direction") and value and not any(value):
        raise CaseError(path, f"is a direction and cannot be all zeros, got {value!r}",
                        "give a non-zero vector, e.g. [1.0, 0.0, 0.0]")
    return tuple(value)


def check_vector(path, v, dim, allow_empty=True):
    """`v` holds `dim` finite numbers, one per axis (or nothing, if `allow_empty`)."""
    if allow_empty and len(v) == 0:
        return
    if len(v) != dim or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                and math.isfinite(x) for x in v):
        raise CaseError(path, f"expected {dim} finite numbers (one per axis), got {list(v)!r}")


def changed_keys(obj, keys) -> list:
    """The keys of a case section (a dataclass) set away from their defaults; required keys never count."""
    fields = {f.name: f for f in dataclasses.fields(obj)}
    changed = []
    for k in keys:
        f = fields[k]
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            continue   # a key every case sets
        if getattr(obj, k) != default:
            changed.append(k)
    return changed


# ---- the tables fluid and structure-only cases share --------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class CaseInfo:
    name: str = spec(doc="case name, used in output")
    dim: int = spec(choices=(2, 3), doc="2 or 3 space dimensions")
    description: str = spec("", doc="one line shown by psph --list")
    validation: str = spec("none", choices=("none", "hydrostatic", "poiseuille", "taylor_green", "dam_break",
                                            "cavity", "channel", "wind_tunnel", "turek_hron_cfd", "thin_plate",
                                            "elastic_plate", "membrane_column", "elastic_gate", "turek_hron_fsi",
                                            "clapping_wing", "turek_hron_csm1", "turek_hron_csm2", "turek_hron_csm3",
                                            "cantilever_elastica", "hencky_membrane", "quasi_flexible_static",
                                            "energy_balance"),
                           doc="which reference the run is checked against")


@dataclass(frozen=True, kw_only=True)
class RunOutput:
    """What a run writes and how often: shared by fluid and structure-only cases."""
    steps: int = spec(0, minimum=0, doc="run exactly this many steps instead (0 = until t_end)")
    output_interval: float = spec(0.0, minimum=0.0, doc="simulated seconds between snapshots "
                                                       "(0 = t_end / 10)")
    series_interval: float = spec(0.0, minimum=0.0, doc="simulated seconds between time-series rows "
                                                       "(0 = every step)")
    vtu: bool = spec(True, doc="write ParaView .vtu snapshots")
    progress_interval: float = spec(5.0, positive=True, doc="wall seconds between progress lines")
