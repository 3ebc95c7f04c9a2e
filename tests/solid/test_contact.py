"""The clap's contact (psph.solid.contact): Hertz's law and its tangent, the restitution it was built for at any
approach speed, the sub-stepping that resolves it inside a long step, and no node through the mirror plane."""

import math

import numpy as np
import pytest

from psph.solid.contact import MirrorContact, damping_ratio
from psph.solid.integrate import Newmark, NewtonSettings
from psph.solid.structure import Structure

RADIUS, E, NU = 5e-4, 69e6, 0.3


class PointMass:
    """One node of mass m and no stiffness (three translation dofs)."""

    def __init__(self, m):
        self.m, self.dofs = m, np.arange(3)[None]

    def mass_vector(self, n):
        return np.full(n, self.m)

    def evaluate(self, u, want_tangent):
        return np.zeros((1, 3)), (np.zeros((1, 3, 3)) if want_tangent else None), 0.0


def falling_node(restitution, height=0.01, mass=1e-5, normal=(0.0, 0.0, 1.0)):
    """A node at `height` above its mirror plane (through the origin) and its structure."""
    n = np.asarray(normal) / np.linalg.norm(normal)
    X = height * n[None]
    contact = MirrorContact(X, [mass], 3, (0.0, 0.0, 0.0), n, RADIUS, E, NU, restitution)
    s = Structure(X, [PointMass(mass), contact], np.zeros(0, dtype=np.int64), dofs_per_node=3)
    s.size = 0.1   # the step tolerance's length scale (a lone node has no size)
    return s, contact, n


def bounce(restitution, speed, dt=1e-4):
    """(rebound speed / approach speed, deepest overlap) of a node thrown at its mirror image, stepped by
    Newmark.advance at dt (sub-stepped through the contact)."""
    s, contact, n = falling_node(restitution)
    nm = Newmark(s, dt, newton=NewtonSettings(tolerance=1e-8, step_tolerance=1e-12), v0=-speed * n)
    deepest = 0.0
    for _ in range(100000):
        nm.advance(dt)
        deepest = max(deepest, float(contact.overlaps(nm.u)[0]))
        if contact.distances(nm.u)[0] > RADIUS and nm.v @ n > 0:
            return float(nm.v @ n) / speed, deepest
    raise AssertionError("the node never came back")


def test_hertz_force_tangent_and_energy():
    s, contact, n = falling_node(0.5)
    delta = 2e-5
    u = np.zeros(3)
    u[:] = -(0.01 - RADIUS + 0.5 * delta) * n          # overlap delta = 2 (R - d)
    assert contact.overlaps(u)[0] == pytest.approx(delta, rel=1e-9)
    f, k, energy = contact.evaluate(u, True)
    e_star, r_star = E / (2 * (1 - NU ** 2)), 0.5 * RADIUS
    force = 4 / 3 * e_star * math.sqrt(r_star) * delta ** 1.5
    np.testing.assert_allclose(-f[0], force * n, rtol=1e-12)
    assert energy == pytest.approx(4 / 15 * e_star * math.sqrt(r_star) * delta ** 2.5, rel=1e-12)
    h = 1e-9   # the tangent against central differences of the force
    for a in range(3):
        du = np.zeros(3)
        du[a] = h
        fd = (contact.evaluate(u + du, False)[0][0].copy() - contact.evaluate(u - du, False)[0][0].copy()) / (2 * h)
        np.testing.assert_allclose(k[0][:, a], fd, rtol=1e-5, atol=1e-6 * abs(k).max())


def test_no_force_apart_and_no_pull():
    s, contact, n = falling_node(0.001)
    u = np.zeros(3)
    f, _, energy = contact.evaluate(u, False)
    assert not f.any() and energy == 0.0
    # separating fast while barely touching: the damping would pull, and is clamped so the force stays >= 0
    u[:] = -(0.01 - RADIUS + 1e-7) * n
    f_el = -contact.evaluate(u, False)[0][0] @ n
    damp = -contact.damping(u, 10.0 * n, 3) @ n
    assert f_el > 0 and f_el + damp >= -1e-15 * f_el


@pytest.mark.parametrize("restitution", [0.5, 0.001])
@pytest.mark.parametrize("speed", [0.1, 1.0, 5.0])
def test_restitution_at_any_speed(restitution, speed):
    """The rebound speed over the approach speed is the restitution asked for at speeds 50 times apart, the contact
    resolved by sub-steps of a 0.1 ms step: within 1 % at e = 0.5; at e = 0.001 within 2e-4 of the approach speed
    (the sub-steps converge to it at first order: +17 % at 30 steps per contact time scale, +0.9 % at 300); the
    overlap stays a small part of the radius."""
    ratio, deepest = bounce(restitution, speed)
    assert ratio == pytest.approx(restitution, rel=0.01, abs=2e-4)
    assert deepest < 0.5 * RADIUS


def test_elastic_contact_keeps_the_speed():
    assert damping_ratio(1.0) == 0.0
    ratio, _ = bounce(1.0, 1.0)
    assert ratio == pytest.approx(1.0, rel=1e-3)


def test_chrono_closed_form_would_miss_the_low_restitution():
    """Why damping_ratio integrates: the closed form zeta = -sqrt(5) beta gives 0.15, not 0.001."""
    beta = math.log(0.001) / math.sqrt(math.log(0.001) ** 2 + math.pi ** 2)
    assert damping_ratio(0.001) > 10 * (-math.sqrt(5) * beta)
