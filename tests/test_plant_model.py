"""Analytic checks of the OS4 model core (no ROS)."""

import math

import numpy as np
import pytest

from quad_plant import model

from quad_contract import vehicle
from quad_contract.vehicle import QuadParams

P = QuadParams()


def test_hover_rotor_speed_is_sqrt_mg_over_4b():
    w = vehicle.rotor_speeds(vehicle.hover_input(P), P)
    expected = math.sqrt(P.mass * P.gravity / (4 * P.thrust_coeff))
    assert w == pytest.approx([expected] * 4, rel=1e-12)
    assert 220 < expected < 230  # the 3.13e-5 reading of Table 1, not 3.13


def test_hover_is_an_equilibrium():
    s0 = np.zeros(model.STATE_SIZE)
    s0[2] = 1.0
    s, _ = model.step(s0, vehicle.hover_input(P), P, 1e-3, 1000)
    assert np.max(np.abs(s - s0)) < 1e-9


def test_free_fall_at_zero_thrust():
    t = 0.5
    s, w = model.step(np.zeros(model.STATE_SIZE), np.zeros(4), P, 1e-3, 500)
    assert np.all(w == 0.0)
    assert s[2] == pytest.approx(-0.5 * P.gravity * t**2, rel=1e-9)
    assert s[5] == pytest.approx(-P.gravity * t, rel=1e-9)
    assert s[[0, 1, 3, 4, 6, 7, 8]] == pytest.approx(np.zeros(7), abs=1e-12)


def test_pure_roll_torque_gives_roll_acceleration_tau_over_ix():
    tau = 0.05
    u = vehicle.hover_input(P) + np.array([0.0, tau, 0.0, 0.0])
    w = vehicle.rotor_speeds(u, P)
    ds = model.derivative(np.zeros(model.STATE_SIZE), vehicle.wrench_from_rotor_speeds(w, P),
                          vehicle.relative_rotor_speed(w), P)
    assert ds[9] == pytest.approx(tau / P.inertia_x, rel=1e-9)
    assert ds[10] == pytest.approx(0.0, abs=1e-9)
    assert ds[11] == pytest.approx(0.0, abs=1e-9)


def test_mixing_inverts_eq12_inside_the_limits():
    u = np.array([7.0, 0.03, -0.02, 0.01])
    w = vehicle.rotor_speeds(u, P)
    assert vehicle.wrench_from_rotor_speeds(w, P) == pytest.approx(u, rel=1e-9)


def test_rotor_speeds_saturate_at_zero_and_w_max():
    assert np.all(vehicle.rotor_speeds(np.array([-5.0, 0, 0, 0]), P) == 0.0)
    huge = np.array([1e4, 0, 0, 0])
    assert np.all(vehicle.rotor_speeds(huge, P) == P.max_rotor_speed)
    thrust = vehicle.wrench_from_rotor_speeds(vehicle.rotor_speeds(huge, P), P)[0]
    assert thrust == pytest.approx(4 * P.thrust_coeff * P.max_rotor_speed**2)


def test_torque_limit_applies_before_mixing():
    u = vehicle.hover_input(P) + np.array([0.0, 1.0, 0.0, 0.0])
    w = vehicle.rotor_speeds(u, P)
    assert vehicle.wrench_from_rotor_speeds(w, P)[1] == pytest.approx(P.max_torque, rel=1e-9)


def test_gyroscopic_rotor_speed_uses_eq11():
    assert vehicle.relative_rotor_speed(np.array([1.0, 2.0, 3.0, 5.0])) == pytest.approx(3.0)


def _rotational_energy(s):
    return 0.5 * (P.inertia_x * s[9] ** 2 + P.inertia_y * s[10] ** 2 + P.inertia_z * s[11] ** 2)


def _printed_attitude_accel(s, w_r):
    """Eqs. 20-21 exactly as printed (dpitch*dyaw in Eq. 21, same-sign gyro terms)."""
    ix, iy, iz, jr = P.inertia_x, P.inertia_y, P.inertia_z, P.rotor_inertia
    _, _, _, _, _, _, _, _, _, dr, dp, dy = s
    return np.array([
        (iy - iz) / ix * dy * dp + w_r * jr / ix * dp,
        (iz - ix) / iy * dp * dy + w_r * jr / iy * dr,
        (ix - iy) / iz * dp * dr,
    ])


@pytest.mark.parametrize("w_r", [0.0, 300.0])
def test_torque_free_rotation_conserves_energy_only_with_mended_eqs_20_21(w_r):
    """Euler's equations and gyroscopic coupling do no work: dE/dt must be zero."""
    s = np.zeros(model.STATE_SIZE)
    s[9:12] = [0.4, -0.3, 0.7]
    inertia = np.array([P.inertia_x, P.inertia_y, P.inertia_z])
    mended = model._derivative(list(s), (0.0, 0.0, 0.0, 0.0), w_r, P)
    d_energy = float(np.dot(inertia * s[9:12], mended[9:12]))
    assert d_energy == pytest.approx(0.0, abs=1e-12)
    printed = _printed_attitude_accel(s, w_r)
    assert abs(float(np.dot(inertia * s[9:12], printed))) > 1e-4


def test_torque_free_energy_stays_constant_over_a_long_integration():
    s0 = np.zeros(model.STATE_SIZE)
    s0[9:12] = [0.2, 0.1, 0.3]
    s0[2] = 100.0
    s, _ = model.step(s0, np.zeros(4), P, 1e-3, 2000)
    assert _rotational_energy(s) == pytest.approx(_rotational_energy(s0), rel=1e-6)


def test_tilt_drives_horizontal_drift_along_eq17():
    s0 = np.zeros(model.STATE_SIZE)
    s0[7] = 0.1  # pitch forward, FLU: +x acceleration
    ds = model.derivative(s0, vehicle.hover_input(P), 0.0, P)
    assert ds[3] == pytest.approx(P.gravity * math.sin(0.1))
    assert ds[4] == pytest.approx(0.0, abs=1e-12)


def test_the_fast_step_equals_the_reference_step_bit_for_bit():
    """model.step is an unrolled rewrite for speed; the bag payloads must not move by an ulp."""
    rng = np.random.default_rng(7)
    for _ in range(500):
        s = rng.normal(size=model.STATE_SIZE) * rng.choice([1e-3, 0.3, 3.0])
        # Around hover, and far outside the rotor and torque limits (clipping paths).
        u = vehicle.hover_input(P) + rng.normal(size=4) * rng.choice([0.1, 10.0]) * [10, 0.1, 0.1, 0.1]
        substeps = int(rng.integers(1, 12))
        fast, w_fast = model.step(s, u, P, 1e-3, substeps)
        slow, w_slow = model.step_reference(s, u, P, 1e-3, substeps)
        assert np.array_equal(fast, slow) and np.array_equal(w_fast, w_slow)
