"""Room for a structure in the fluid's starting lattice (psph.coupling.clearance): points over the surface within
half the thickness and half a spacing of its mid-surface are left out, points beyond its edges and points exactly
half a spacing off an aligned face stay."""

import math

import numpy as np

from psph.cases.build import lattice
from psph.coupling.clearance import too_close

DP = 0.01


def test_a_tilted_strip_carves_a_slab_over_its_length_only():
    angle = math.radians(15.0)
    line = np.array([[0.0, 0.0], [0.05 * math.cos(angle), 0.05 * math.sin(angle)],
                     [0.1 * math.cos(angle), 0.1 * math.sin(angle)]])
    pts = lattice([-0.05, -0.05], [0.15, 0.1], DP)
    half = 0.001
    out = too_close(pts, line, half, DP)
    e = line[-1] - line[0]
    along = (pts - line[0]) @ e / (e @ e)
    across = np.abs((pts - line[0]) @ np.array([-e[1], e[0]])) / np.linalg.norm(e)
    np.testing.assert_array_equal(out, (along >= 0) & (along <= 1) & (across < half + 0.5 * DP))
    assert out.sum() == 12   # 10 spacings long, 1.2 across


def test_an_aligned_face_keeps_the_row_half_a_spacing_off_it():
    line = np.array([[0.0, -0.002], [0.2, -0.002]])   # a 4 mm strip, its top face at y = 0
    pts = lattice([0.0, 0.0], [0.2, 0.1], DP)        # first row at y = dp / 2
    assert not too_close(pts, line, 0.002, DP).any()
    pts = lattice([0.0, -0.002], [0.2, 0.1], DP)     # from the mid-line: first row 0.3 dp off the face
    assert too_close(pts, line, 0.002, DP).sum() == 20


def test_a_tilted_triangle_carves_the_prism_over_it():
    nodes = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.02], [0.0, 0.1, 0.0]])
    tri = np.array([[0, 1, 2]])
    pts = lattice([-0.05, -0.05, -0.05], [0.15, 0.15, 0.07], DP)
    out = too_close(pts, (nodes, tri), 0.0, DP)
    n = np.cross(nodes[1] - nodes[0], nodes[2] - nodes[0])
    n /= np.linalg.norm(n)
    off = (pts - nodes[0]) @ n
    flat = pts - np.outer(off, n)
    # inside the triangle: its barycentric coordinates by least squares on the two edges
    m = np.column_stack([nodes[1] - nodes[0], nodes[2] - nodes[0]])
    uv = np.linalg.lstsq(m, (flat - nodes[0]).T, rcond=None)[0].T
    inside = (uv[:, 0] >= -1e-9) & (uv[:, 1] >= -1e-9) & (uv.sum(axis=1) <= 1 + 1e-9)
    np.testing.assert_array_equal(out, inside & (np.abs(off) < 0.5 * DP))
    assert out.sum() > 20
