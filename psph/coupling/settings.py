"""The [coupling] table of a fluid case with a structure ([solid] and [solid_numerics], as in a structure-only
case): which body reports the fluid's loads on the structure, and which faces of it the fluid wets."""

from __future__ import annotations

from dataclasses import dataclass

from psph.errors import CaseError
from psph.schema import spec

# the structure sections a fluid case may hold, and the sections of a structure-only case they become: one
# structure (a 2D strip, a 3D membrane or wing) and its settings
STRUCTURE_KINDS = ("solid", "membrane", "wing")
STRUCTURE_SECTIONS = STRUCTURE_KINDS + ("springs", "flapping", "contact", "solid_numerics")


@dataclass(frozen=True, kw_only=True)
class Coupling:
    body: str = spec(doc="the [[bodies]] name under which the fluid's loads on the structure are reported")
    faces: str = spec("both", choices=("both", "top", "bottom"),
                      doc="which faces the fluid wets: both, or only the top or bottom one (a 2D strip: left or "
                          "right of its direction; a 3D surface: the side its rest normal points up, or down)")
    layers: int = spec(3, minimum=1, doc="wall layers on each wetted face (at least a kernel support's)")


def has_structure(doc: dict) -> bool:
    return any(k in doc for k in STRUCTURE_KINDS)


def parse_structure(doc: dict, case_info: dict, t_end: float):
    """The structure of a fluid case as the SolidCase a structure-only case of its [solid] and [solid_numerics]
    would be. Its time step is the fluid's (set at every step); until then solid_numerics.dt defaults to t_end.
    solid_numerics.reuse_tangent defaults to true: modified Newton keeps its factorisation over the small changes of
    the fluid's step."""
    from psph.solid.config import parse_solid_case

    if "fluid" in doc and not has_structure(doc):
        extra = [k for k in STRUCTURE_SECTIONS + ("coupling",) if k in doc]
        if extra:
            raise CaseError(f"[{extra[0]}]", "belongs to a structure in the fluid, and the case has none",
                            "add a [solid] (2D) or [membrane] / [wing] (3D) table, or remove it")
        return None
    numerics = dict(doc.get("solid_numerics", {}))
    numerics.setdefault("dt", t_end)
    numerics.setdefault("reuse_tangent", True)   # the fluid's step changes a little every step (psph.solid.integrate)
    sub = {"case": {"name": case_info.get("name", "structure"), "dim": case_info.get("dim", 2)},
           **{k: doc[k] for k in STRUCTURE_SECTIONS if k in doc and k != "solid_numerics"},
           "solid_numerics": numerics, "run": {"t_end": t_end}}
    return parse_solid_case(sub, in_fluid=True)
