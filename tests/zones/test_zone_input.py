"""Bad [[inlets]] and [[outlets]]: each refused with one message naming the problem and the fix."""

import subprocess

import pytest

from psph.config import load_toml, parse_case
from psph.errors import CaseError
from psph.launch import psph_command
from tunnel import tunnel_toml

WALL = """
[[walls]]
type = "block"
min = [{x0}, 0.1]
max = [{x1}, 0.14]
normal = [0.0, -1.0]
"""


def case_with(*replacements, extra=""):
    text = tunnel_toml()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text + extra


BAD = {
    "inlet on a periodic axis": (case_with(('face = "-x"', 'face = "-y"')), ["inlets[0].face", "periodic axis"]),
    "thinner than the support": (case_with(("min = [-0.05, 0.0]\nmax = [0.0, 0.4]", "min = [-0.02, 0.0]\nmax = [0.0, 0.4]")),
                                 ["inlets[0]", "thinner than the kernel support", "at least 0.04 m"]),
    "out of the inlet": (case_with(("speed = 1.0", "speed = -1.0")), ["inlets[0].speed", "out of the inlet"]),
    "into the outlet": (case_with(('density = "extrapolated"', 'density = "extrapolated"\nvelocity = "uniform"\n'
                                                               'speed = -2.0')),
                        ["outlets[0].speed", "into the outlet"]),
    "overlaps a wall": (case_with(extra=WALL.format(x0=-0.05, x1=0.0)), ["inlets[0]", "overlaps the particles of walls[0]"]),
    "overlaps a fluid block": (case_with(("min = [0.0, 0.0]\nmax = [0.4, 0.4]", "min = [-0.01, 0.0]\nmax = [0.4, 0.4]")),
                               ["inlets[0]", "overlaps fluid.blocks[0]"]),
    "zones overlap": (case_with(("min = [0.4, 0.0]\nmax = [0.45, 0.4]", "min = [-0.05, 0.0]\nmax = [0.0, 0.4]")),
                      ["overlaps inlets[0]"]),
    "verlet": (case_with(("[numerics]", '[numerics]\nintegrator = "verlet"')), ["numerics.integrator", "symplectic"]),
    "parabolic across periodic sides": (case_with(("speed = 1.0", 'speed = 1.0\nvelocity = "parabolic"')),
                                        ["inlets[0].velocity", "'parabolic' needs"]),
    "outside the domain": (case_with(("min = [-0.05, 0.0]\nmax = [0.0, 0.4]", "min = [-0.06, 0.0]\nmax = [0.0, 0.4]")),
                           ["inlets[0]", "outside the domain"]),
    "unknown face": (case_with(('face = "-x"', 'face = "x"')), ["inlets[0].face"]),
    "inlet extrapolating its velocity": (case_with(("speed = 1.0", 'speed = 1.0\nvelocity = "extrapolated"')),
                                         ["inlets[0].velocity", "imposes its velocity"]),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_zone_is_refused_with_its_key_and_fix(name):
    text, fragments = BAD[name]
    with pytest.raises(CaseError) as err:
        parse_case(load_toml(text))
    message = str(err.value)
    for f in fragments:
        assert f in message, (f, message)


def test_the_good_tunnel_parses():
    case = parse_case(load_toml(tunnel_toml()))
    assert len(case.inlets) == len(case.outlets) == 1


def test_bad_zone_from_the_command_line_is_one_line_exit_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD["out of the inlet"][0])
    r = subprocess.run(psph_command(path, "--out", tmp_path / "o"), capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("psph: error: inlets[0].speed")
    assert not (tmp_path / "o").exists()
