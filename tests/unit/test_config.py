"""Case validation (psph.config): every bad input raises CaseError naming the key and the fix."""

import copy
import math
import re

import pytest

from psph.cases import builtin_cases
from psph.config import Case, apply_overrides, load_toml, parse_case
from psph.errors import CaseError
from psph.solid.config import SolidCase

BUILTINS = ("dam-break-2d", "poiseuille-2d", "taylor-green-2d", "hydrostatic-2d", "hydrostatic-3d")
SHIPPED = sorted(builtin_cases())  # the five above and any added since


def builtin_doc(name="hydrostatic-2d") -> dict:
    """A fresh, mutable TOML document of a built-in case."""
    return load_toml(builtin_cases()[name].read_text(), name)


def edited(edit, name="hydrostatic-2d") -> dict:
    """A built-in case document after `edit(doc)` mutated it in place."""
    doc = builtin_doc(name)
    edit(doc)
    return doc


def dotted(path) -> str:
    """The key path as CaseError spells it: ("walls", 0, "layers") -> "walls[0].layers"."""
    return "".join(f"[{k}]" if isinstance(k, int) else ("." if i else "") + k for i, k in enumerate(path))


def rejected(doc) -> CaseError:
    with pytest.raises(CaseError) as info:
        parse_case(doc)
    return info.value


# ---- the built-in cases -------------------------------------------------------------------

def test_the_five_builtins_are_shipped():
    assert set(BUILTINS) <= set(builtin_cases())


@pytest.mark.parametrize("name", SHIPPED)
def test_builtin_case_parses(name):
    case = parse_case(builtin_doc(name))
    assert case.case.name == name
    if isinstance(case, SolidCase):
        assert case.dim == (2 if case.structure == "solid" else 3)
        return
    assert isinstance(case, Case)
    dim = re.search(r"-([23])d$", name)
    assert case.dim == (int(dim.group(1)) if dim else case.dim)
    assert case.numerics.dp > 0 and case.h > case.numerics.dp
    assert len(case.fluid.blocks) >= 1


def test_parsed_case_is_frozen():
    case = parse_case(builtin_doc())
    with pytest.raises(AttributeError):
        case.numerics.dp = 1.0


# ---- unknown and missing keys -------------------------------------------------------------

def _set(path, value):
    """An edit that sets doc[a][b]... = value; integer parts index lists ([[fluid.blocks]], [[walls]])."""
    def edit(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return edit


def _delete(path):
    def edit(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
    return edit


@pytest.mark.parametrize("path, key_in_message, suggestion", [
    (("numeric",), "numeric", "numerics"),
    (("numerics", "sound_sped"), "numerics.sound_sped", "sound_speed"),
    (("numerics", "kernal"), "numerics.kernal", "kernel"),
    (("fluid", "blocks", 0, "mx"), "fluid.blocks[0].mx", "max"),
    (("walls", 0, "layer"), "walls[0].layer", "layers"),
    (("run", "t_ned"), "run.t_ned", "t_end"),
], ids=["section", "numerics", "numerics-kernel", "fluid-block", "wall", "run"])
def test_misspelt_key_is_named_with_a_suggestion(path, key_in_message, suggestion):
    value = {} if len(path) == 1 else 1.0
    exc = rejected(edited(_set(path, value)))
    msg = str(exc)
    assert key_in_message in msg
    assert "unknown" in msg
    assert f"did you mean '{suggestion}'?" in msg


def test_unrelated_unknown_key_lists_the_known_keys():
    msg = str(rejected(edited(_set(("run", "zzzzzz"), 1))))
    assert "run.zzzzzz" in msg and "unknown key" in msg
    assert "t_end" in msg and "output_interval" in msg


@pytest.mark.parametrize("path, key_in_message", [
    (("numerics", "dp"), "numerics.dp"),
    (("numerics", "sound_speed"), "numerics.sound_speed"),
    (("case", "dim"), "case.dim"),
    (("case", "name"), "case.name"),
    (("run", "t_end"), "run.t_end"),
    (("fluid", "rho0"), "fluid.rho0"),
    (("fluid", "blocks"), "fluid.blocks"),
    (("domain", "max"), "domain.max"),
    (("fluid", "blocks", 0, "min"), "fluid.blocks[0].min"),
    (("walls", 0, "type"), "walls[0].type"),
])
def test_missing_required_key(path, key_in_message):
    msg = str(rejected(edited(_delete(path))))
    assert key_in_message in msg
    assert "missing" in msg
    assert f"{path[-1]} = ..." in msg  # the fix says what to add


@pytest.mark.parametrize("section", ["case", "domain", "fluid", "numerics", "run"])
def test_missing_section(section):
    msg = str(rejected(edited(_delete((section,)))))
    assert f"[{section}]" in msg
    assert "missing section" in msg


def test_walls_are_optional():
    case = parse_case(edited(_delete(("walls",))))
    assert case.walls == ()


# ---- types, ranges and choices ------------------------------------------------------------

@pytest.mark.parametrize("path, value, expected", [
    (("numerics", "dp"), "4 mm", "expected a number"),
    (("numerics", "sound_speed"), "44.3", "expected a number"),
    (("numerics", "dp"), True, "expected a number"),
    (("run", "t_end"), False, "expected a number"),
    (("fluid", "hydrostatic_start"), [True], "expected true or false"),
    (("numerics", "sps"), "yes", "expected true or false"),
    (("numerics", "sps"), 1, "expected true or false"),
    (("case", "dim"), 2.0, "expected a whole number"),
    (("case", "dim"), True, "expected a whole number"),
    (("run", "steps"), "10", "expected a whole number"),
    (("case", "name"), 3, "expected a string"),
    (("domain", "min"), 0.0, "expected a list"),
    (("fluid", "blocks"), {"min": [0.0, 0.0], "max": [1.0, 1.0]}, "[[fluid.blocks]]"),
    (("numerics",), [1, 2], "expected a table"),
    (("numerics", "dp"), math.inf, "finite"),
    (("numerics", "dp"), math.nan, "finite"),
], ids=["dp-with-unit", "quoted-number", "bool-for-float", "bool-for-t_end", "list-for-bool",
        "string-for-bool", "int-for-bool", "float-for-int", "bool-for-int", "string-for-int",
        "int-for-string", "scalar-for-list", "table-for-blocks", "list-for-section", "inf", "nan"])
def test_wrong_type(path, value, expected):
    msg = str(rejected(edited(_set(path, value))))
    assert dotted(path) in msg
    assert expected in msg


def test_number_with_unit_says_how_to_write_it():
    msg = str(rejected(edited(_set(("numerics", "dp"), "4 mm"))))
    assert "'4 mm'" in msg
    assert "without quotes or units" in msg


@pytest.mark.parametrize("path, value, expected", [
    (("numerics", "dp"), 0.0, "must be positive"),
    (("numerics", "dp"), -0.01, "must be positive"),
    (("numerics", "sound_speed"), 0, "must be positive"),
    (("fluid", "rho0"), -1000.0, "must be positive"),
    (("run", "t_end"), 0.0, "must be positive"),
    (("fluid", "nu"), -1e-6, "must be at least 0"),
    (("numerics", "cfl"), 1.5, "must be at most 1"),
    (("run", "steps"), -1, "must be at least 0"),
    (("walls", 0, "layers"), 0, "must be at least 1"),
])
def test_out_of_range(path, value, expected):
    msg = str(rejected(edited(_set(path, value))))
    assert dotted(path) in msg
    assert expected in msg


@pytest.mark.parametrize("path, value, allowed", [
    (("numerics", "kernel"), "gauss", "wendland"),
    (("numerics", "viscosity"), "laminer", "laminar"),
    (("numerics", "integrator"), "euler", "symplectic"),
    (("case", "dim"), 1, "2"),
    (("walls", 0, "type"), "tank", "box"),
])
def test_invalid_choice(path, value, allowed):
    msg = str(rejected(edited(_set(path, value))))
    assert dotted(path) in msg
    assert "is not one of" in msg
    assert allowed in msg


def test_near_miss_choice_is_suggested():
    msg = str(rejected(edited(_set(("numerics", "viscosity"), "laminer"))))
    assert "did you mean 'laminar'?" in msg


# ---- geometry and vectors -----------------------------------------------------------------

@pytest.mark.parametrize("path, lo, hi, key", [
    (("domain",), [0.0, 0.0], [1.0, 0.0], "domain.max"),
    (("domain",), [0.0, 0.0], [-1.0, 1.0], "domain.max"),
    (("fluid", "blocks", 0), [0.0, 0.5], [1.0, 0.5], "fluid.blocks[0].max"),
    (("walls", 0), [1.0, 0.0], [0.0, 1.5], "walls[0].max"),
], ids=["domain-flat", "domain-inverted", "block-flat", "wall-inverted"])
def test_empty_region(path, lo, hi, key):
    def edit(doc):
        node = doc
        for k in path:
            node = node[k]
        node["min"], node["max"] = lo, hi
    msg = str(rejected(edited(edit)))
    assert key in msg
    assert "is not above min" in msg


def test_overlapping_fluid_blocks():
    def edit(doc):
        doc["fluid"]["blocks"].append({"min": [0.5, 0.5], "max": [1.0, 1.2]})
    msg = str(rejected(edited(edit)))
    assert "fluid.blocks[1]" in msg
    assert "overlaps fluid.blocks[0]" in msg


def test_touching_fluid_blocks_are_allowed():
    def edit(doc):
        doc["fluid"]["blocks"][0]["max"] = [0.5, 1.0]
        doc["fluid"]["blocks"].append({"min": [0.5, 0.0], "max": [1.0, 1.0]})
    assert len(parse_case(edited(edit)).fluid.blocks) == 2


@pytest.mark.parametrize("lo, hi, axis", [
    ([0.0, 0.0], [1.0, 2.0], 1),
    ([-0.5, 0.0], [1.0, 1.0], 0),
])
def test_fluid_block_outside_domain(lo, hi, axis):
    msg = str(rejected(edited(_set(("fluid", "blocks", 0), {"min": lo, "max": hi}))))
    assert "fluid.blocks[0]" in msg
    assert f"outside the domain along axis {axis}" in msg


@pytest.mark.parametrize("path, value, key", [
    (("fluid", "gravity"), [0.0, -9.81, 0.0], "fluid.gravity"),
    (("fluid", "gravity"), [-9.81], "fluid.gravity"),
    (("domain", "min"), [-0.3, -0.3, -0.3], "domain.min"),
    (("fluid", "blocks", 0, "velocity"), [1.0], "fluid.blocks[0].velocity"),
], ids=["gravity-3-in-2d", "gravity-1-in-2d", "domain-3-in-2d", "velocity-1-in-2d"])
def test_vector_of_wrong_length(path, value, key):
    msg = str(rejected(edited(_set(path, value))))
    assert key in msg
    assert "expected 2 finite numbers" in msg


@pytest.mark.parametrize("path, value, fragment", [
    (("fluid", "gravity"), [0.0, "down"], "expected a list of finite numbers, got 'down'"),
    (("domain", "min"), [0.0, [1.0]], "expected a list of finite numbers, got [1.0]"),
    (("domain", "periodic"), [1, 0], "expected a list of true/false values, got 1"),
    (("walls", 0, "open_sides"), [1], "expected a list of strings, got 1"),
    (("fluid", "gravity"), "down", "expected a list of numbers, got 'down'"),
], ids=["number-list-with-text", "number-list-with-list", "bool-list-with-number", "str-list-with-number",
        "text-for-list"])
def test_list_items_of_the_wrong_kind(path, value, fragment):
    msg = str(rejected(edited(_set(path, value))))
    assert ".".join(str(p) for p in path if not isinstance(p, int)).split(".")[-1] in msg
    assert fragment in msg


def test_gravity_of_length_two_in_3d_is_rejected():
    msg = str(rejected(edited(_set(("fluid", "gravity"), [0.0, -9.81]), name="hydrostatic-3d")))
    assert "fluid.gravity" in msg and "expected 3 finite numbers" in msg


# ---- stability and physical consistency ---------------------------------------------------

def test_sound_speed_too_low_names_a_value_that_works():
    # hydrostatic-2d: H = 1 m, free fall sqrt(2 g H) = 4.43 m/s, so c0 must be at least 13.3 m/s
    doc = edited(_set(("numerics", "sound_speed"), 10.0))
    msg = str(rejected(copy.deepcopy(doc)))
    assert "numerics.sound_speed" in msg
    assert "below 3x the expected flow speed" in msg
    found = re.search(r"at least ([0-9.eE+-]+) m/s", msg)
    assert found, msg
    doc["numerics"]["sound_speed"] = float(found.group(1))
    assert parse_case(doc).numerics.sound_speed == float(found.group(1))


def test_sound_speed_just_above_three_times_free_fall_passes():
    vmax = math.sqrt(2 * 9.81 * 1.0)
    assert parse_case(edited(_set(("numerics", "sound_speed"), 3.01 * vmax)))
    rejected(edited(_set(("numerics", "sound_speed"), 2.99 * vmax)))


def test_sound_speed_checked_against_declared_max_speed():
    doc = builtin_doc("taylor-green-2d")  # max_speed = 1 m/s
    doc["numerics"]["sound_speed"] = 2.0
    assert "numerics.sound_speed" in str(rejected(doc))


def test_dt_fixed_above_stability_limit_names_a_value_that_works():
    doc = edited(_set(("numerics", "dt_fixed"), 0.01))  # h / c0 = 0.0849 / 44.3 = 1.9e-3 s
    msg = str(rejected(copy.deepcopy(doc)))
    assert "numerics.dt_fixed" in msg
    assert "exceeds the stability limit" in msg
    found = re.search(r"use at most ([0-9.eE+-]+) s", msg)
    assert found, msg
    doc["numerics"]["dt_fixed"] = float(found.group(1))
    assert parse_case(doc).numerics.dt_fixed == float(found.group(1))


def test_dt_fixed_checked_against_the_viscous_limit():
    # poiseuille-2d: acoustic h / c0 = 0.5 s, viscous 0.125 h^2 / nu = 4.9e-4 s; 1e-2 s is between them
    doc = builtin_doc("poiseuille-2d")
    doc["numerics"]["dt_fixed"] = 1e-2
    case = parse_case(builtin_doc("poiseuille-2d"))
    assert case.h / case.numerics.sound_speed > 1e-2
    msg = str(rejected(doc))
    assert "numerics.dt_fixed" in msg
    found = re.search(r"stability limit ([0-9.eE+-]+) s", msg)
    assert found, msg
    assert float(found.group(1)) == pytest.approx(0.125 * case.h ** 2 / case.fluid.nu, rel=1e-2)


def test_laminar_viscosity_needs_positive_nu():
    doc = edited(_set(("numerics", "viscosity"), "laminar"))
    doc["fluid"]["nu"] = 0.0
    msg = str(rejected(doc))
    assert "fluid.nu" in msg
    assert "positive kinematic viscosity" in msg


def test_sps_needs_laminar_viscosity():
    msg = str(rejected(edited(_set(("numerics", "sps"), True))))
    assert "numerics.sps" in msg
    assert "numerics.viscosity = 'laminar'" in msg


def test_sps_with_laminar_viscosity_passes():
    doc = builtin_doc("poiseuille-2d")
    doc["numerics"]["sps"] = True
    assert parse_case(doc).numerics.sps is True


def test_hydrostatic_start_needs_gravity():
    msg = str(rejected(edited(_delete(("fluid", "gravity")))))
    assert "fluid.hydrostatic_start" in msg and "gravity" in msg


@pytest.mark.parametrize("band", [[1.1, 1.25], [0.8, 0.9], [0.0, 1.2]])
def test_density_band_must_bracket_one(band):
    assert "numerics.density_band" in str(rejected(edited(_set(("numerics", "density_band"), band))))


def test_density_band_needs_two_values():
    msg = str(rejected(edited(_set(("numerics", "density_band"), [0.8, 1.0, 1.25]))))
    assert "numerics.density_band" in msg and "expected 2 values" in msg


# ---- TOML text ----------------------------------------------------------------------------

@pytest.mark.parametrize("text", [
    "[numerics\ndp = 0.05\n",
    "[numerics]\ndp = 0.05\ndp = 0.06\n",
    "[numerics]\ndp = 4 mm\n",
    "[numerics]\ndp =\n",
], ids=["unclosed-table", "duplicate-key", "bare-unit", "no-value"])
def test_malformed_toml(text):
    with pytest.raises(CaseError) as info:
        load_toml(text, "my-case.toml")
    msg = str(info.value)
    assert msg.startswith("my-case.toml: is not valid TOML")
    assert "line" in msg
    assert "\n" not in msg


def test_document_that_is_not_a_table_is_rejected():
    with pytest.raises(CaseError):
        parse_case(["not", "a", "table"])


# ---- command-line overrides ---------------------------------------------------------------

@pytest.mark.parametrize("item, path, value", [
    ("numerics.cfl=0.1", ("numerics", "cfl"), 0.1),
    ("numerics.dp = 0.025", ("numerics", "dp"), 0.025),
    ("run.steps=7", ("run", "steps"), 7),
    ("numerics.sps=true", ("numerics", "sps"), True),
    ("fluid.hydrostatic_start=false", ("fluid", "hydrostatic_start"), False),
    ("fluid.gravity=[0.0, -9.8]", ("fluid", "gravity"), [0.0, -9.8]),
    ("numerics.kernel=cubic", ("numerics", "kernel"), "cubic"),
    ('numerics.kernel="cubic"', ("numerics", "kernel"), "cubic"),
    ("case.description=a b=c", ("case", "description"), "a b=c"),
    ("numerics.new_key=1e-3", ("numerics", "new_key"), 1e-3),
], ids=["float", "spaces", "int", "true", "false", "list", "bare-string", "quoted-string",
        "string-with-equals", "new-key"])
def test_apply_overrides_sets_and_coerces(item, path, value):
    doc = apply_overrides(builtin_doc(), [item])
    got = doc
    for k in path:
        got = got[k]
    assert got == value
    assert type(got) is type(value)


def test_apply_overrides_reaches_nested_tables():
    doc = {"a": {"b": {}}}
    assert apply_overrides(doc, ["a.b.c=2"]) == {"a": {"b": {"c": 2}}}


def test_apply_overrides_applies_in_order_and_validates_afterwards():
    doc = apply_overrides(builtin_doc(), ["numerics.dp=0.1", "numerics.dp=0.025", "run.t_end=0.5"])
    case = parse_case(doc)
    assert case.numerics.dp == 0.025
    assert case.run.t_end == 0.5


def test_override_of_unknown_key_is_caught_by_parse_case():
    doc = apply_overrides(builtin_doc(), ["numerics.sound_sped=50"])
    msg = str(rejected(doc))
    assert "numerics.sound_sped" in msg and "sound_speed" in msg


def test_override_with_wrong_type_is_caught_by_parse_case():
    msg = str(rejected(apply_overrides(builtin_doc(), ["numerics.cfl=abc"])))
    assert "numerics.cfl" in msg and "expected a number" in msg


@pytest.mark.parametrize("item, expected", [
    ("numerics.cfl", "section.key=value"),
    ("cfl=0.1", "section.key"),
    ("numerics.=0.1", "section.key"),
    ("nmerics.cfl=0.1", "unknown section 'nmerics'"),
    ("numerics.dp.x=1", "'dp' is not a table"),
    ("fluid.blocks.min=[0, 0]", "'blocks' is not a table"),
], ids=["no-equals", "no-section", "empty-key", "unknown-section", "into-a-number", "into-a-list"])
def test_apply_overrides_rejects_bad_path(item, expected):
    with pytest.raises(CaseError) as info:
        apply_overrides(builtin_doc(), [item])
    assert expected in str(info.value)


def test_unknown_override_section_gets_a_suggestion():
    with pytest.raises(CaseError) as info:
        apply_overrides(builtin_doc(), ["nmerics.cfl=0.1"])
    assert "nmerics.cfl" in str(info.value)
    assert "did you mean 'numerics'?" in str(info.value)
