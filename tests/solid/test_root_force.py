"""The force on a driven wing's root (psph.solid.build.FEModel.support_force, the root_f* columns of a flapping
wing's time history): what a force balance at the root measures in vacuo, the wing's inertia.

Two checks: on the FE wing as it flaps (flexible), the root force is minus the rate of the wing's momentum, sum m a
over every node, at each step (the elements' internal forces sum to zero: the drive is the only external force);
and a wing made a thousand times stiffer loads its root with its mass times the acceleration the rigid drive gives
its centre of mass, -M (phi'' K + phi'^2 K^2) R (X_cm - pivot), K the stroke axis' cross-product matrix."""

import math

import numpy as np
import pytest

from psph.cases import builtin_cases
from psph.config import load_toml, parse_case
from psph.solid.build import build_model, drive_of, newton_settings

FLAP = builtin_cases()["wing-flap-dry"].read_text()


def flapping_wing(**wing):
    doc = load_toml(FLAP)
    doc["wing"].update(wing)
    doc["wing"]["element_size"] = 0.02   # coarse: the checks hold on any mesh
    return parse_case(doc)


def momentum_rate(model, nm) -> np.ndarray:
    s = model.structure
    return (s.mass * nm.a).reshape(-1, s.dofs_per_node)[:, :3].sum(axis=0)


def test_the_root_force_is_minus_the_rate_of_the_wings_momentum():
    case = flapping_wing()
    model = build_model(case)
    nm = model.integrator(case.solid_numerics, newton_settings(case.solid_numerics))
    peak = 0.0
    for _ in range(40):
        nm.step()
        force, rate = model.support_force(nm), momentum_rate(model, nm)
        peak = max(peak, float(np.abs(rate).max()))
        np.testing.assert_allclose(force, -rate, rtol=0, atol=1e-6 * max(peak, 1e-3))   # Newton stops at 1e-6
    assert peak > 0.02   # N: the wing's 1.1 g swung at 12 Hz


def test_a_stiff_wing_loads_its_root_with_its_mass_times_the_rigid_drives_acceleration():
    """E of film and rods times 1000, dt = 5e-5 s, a quarter period (0.021 s), HHT alpha = -0.1 (damps the start's
    ringing: the wing starts in the drive's pose and velocity but unstressed, without the centripetal acceleration).
    After the first millisecond the difference, measured, is 1.6 % of the peak force in rms and 7.2 % at most (the
    stiff wing's ringing); asserted 3 % and 10 %."""
    case = flapping_wing(film_youngs_modulus=6.9e10, rod_youngs_modulus=1.4e14, rod_shear_modulus=5.4e13)
    numerics = case.solid_numerics.__class__(**{**vars(case.solid_numerics), "dt": 5e-5, "hht_alpha": -0.1})
    model = build_model(case)
    s = model.structure
    m = s.mass.reshape(-1, s.dofs_per_node)[:, 0]
    centre = (m[:, None] * s.X).sum(axis=0) / m.sum()
    drive = drive_of(case.flapping)
    axis = np.asarray(drive.stroke_axis, float) / np.linalg.norm(drive.stroke_axis)
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    w = 2 * math.pi * drive.frequency

    def rigid(t):
        rate = drive.angular_rate(t)
        accel = -0.5 * drive.amplitude * w * w * math.sin(w * t + drive.phase)
        return -m.sum() * (accel * K + rate * rate * K @ K) @ drive.rotation(t) @ (centre - np.asarray(drive.pivot))

    nm = model.integrator(numerics, newton_settings(numerics))
    errors, peak = [], 0.0
    while nm.t < 0.25 / drive.frequency:
        nm.step()
        ref = rigid(nm.t)
        peak = max(peak, float(np.linalg.norm(ref)))
        if nm.t > 1e-3:
            errors.append(float(np.linalg.norm(model.support_force(nm) - ref)))
    assert peak == pytest.approx(m.sum() * 0.5 * drive.amplitude * w * w * np.linalg.norm(
        np.cross(axis, centre - np.asarray(drive.pivot))), rel=0.2)   # about M (A/2) w^2 r at the stroke's ends
    errors = np.array(errors)
    assert np.sqrt(np.mean(errors ** 2)) < 0.03 * peak and errors.max() < 0.1 * peak, (errors.max(), peak)
