"""Noise-free closed loops of each law on the core model, Lyapunov decrease and errata."""

import functools

import numpy as np
import pytest

from quad_controllers import backstepping
from quad_controllers.backstepping import Backstepping
from quad_controllers.base import measurement_from_odometry, measurement_from_state
from quad_controllers.laws import LAWS
from quad_controllers.lyapunov import Lyapunov
from quad_plant import model
from quad_contract.vehicle import QuadParams
from quad_contract.references import Reference, StepSchedule
from quad_contract import frames
from quadsil.engines.closed_loop import simulate
from quad_contract.params import resolve

V = QuadParams()
STEPS = StepSchedule([0.0, 1.0], [0.0, 0.1], [0.0, 0.1], [0.0, 0.1], [0.0, 1.0])
AXES = {"roll": 6, "pitch": 7, "yaw": 8, "altitude": 2}


def make(name, **gains):
    cls = LAWS[name]
    return cls(resolve(cls.PARAMS, gains), V)


@functools.cache
def noise_free(name, duration):
    """A law's closed loop with its default gains (Tables 2-4) on STEPS, simulated once
    for every test that reads it (they only read the trajectory)."""
    return simulate(make(name), STEPS, V, duration)


def final_errors(traj, tail=1.0):
    """Largest |reference - response| per axis over the last `tail` seconds."""
    keep = traj.t >= traj.t[-1] - tail
    ref = {"roll": 0.1, "pitch": 0.1, "yaw": 0.1, "altitude": 1.0}
    return {axis: float(np.max(np.abs(traj.states[keep, i] - ref[axis])))
            for axis, i in AXES.items()}


def test_backstepping_tracks_all_four_steps_within_the_run():
    errors = final_errors(noise_free("backstepping", 20.0))
    assert all(e < 1e-3 for e in errors.values()), errors


def test_pid_tracks_the_attitude_steps_and_stays_bounded_in_altitude():
    traj = noise_free("pid", 20.0)
    errors = final_errors(traj)
    assert errors["roll"] < 2e-3 and errors["pitch"] < 2e-3 and errors["yaw"] < 2e-3, errors
    # Table 2's altitude gains through Eq. 24 give a lightly damped third-order loop:
    # it converges, slowly. Check it stays within one step of the reference after the
    # rise, and that the envelope of its error shrinks from one 3 s window to the next.
    z, t = traj.states[:, 2], traj.t
    envelope = [np.max(np.abs(z[(t >= a) & (t < a + 3.0)] - 1.0)) for a in range(2, 20, 3)]
    assert max(envelope) < 1.0, envelope
    assert np.all(np.diff(envelope) < 0), envelope


def test_pid_integrator_removes_a_constant_torque_disturbance():
    bias = np.array([0.0, 0.01, 0.0, 0.0])
    traj = simulate(make("pid"), STEPS, V, 20.0, disturbance=lambda t: bias)
    assert final_errors(traj)["roll"] < 2e-3
    p_only = simulate(make("pid", **{"pid.ki": [1.0, 0.0, 0.07, 0.05]}), STEPS, V, 20.0,
                      disturbance=lambda t: bias)
    assert final_errors(p_only)["roll"] > 0.05


def test_pid_derivative_on_error_kicks_at_the_step():
    on_error = simulate(make("pid", **{"pid.derivative": "error"}), STEPS, V, 2.0)
    on_meas = simulate(make("pid"), STEPS, V, 2.0)
    k = int(round(1.0 / 0.01))
    assert abs(on_error.commands[k, 1]) > 10 * abs(on_meas.commands[k, 1])


def test_lyapunov_converges_toward_all_four_references():
    """Within 1 % of each step over the last second: a noise-free, deterministic run."""
    traj = noise_free("lyapunov", 40.0)
    errors = final_errors(traj)
    steps = {"roll": 0.1, "pitch": 0.1, "yaw": 0.1, "altitude": 1.0}
    assert all(errors[axis] < 0.01 * steps[axis] for axis in steps), errors


def test_backstepping_lyapunov_function_decreases_along_the_trajectory():
    gains = resolve(Backstepping.PARAMS, {})
    traj = simulate(Backstepping(gains, V), STEPS, V, 6.0)
    after = traj.t >= 1.0
    values = np.array([backstepping.lyapunov_value(measurement_from_state(t, s), r, gains)
                       for t, s, r in zip(traj.t[after], traj.states[after],
                                          np.array(traj.references, dtype=object)[after])])
    assert values[0] > 0.5
    assert np.all(np.diff(values) <= 1e-12)
    assert values[-1] < 1e-6 * values[0]


class PrintedZ7Backstepping(Backstepping):
    """Eq. 57 as printed: z7 = z - z_d."""

    def compute(self, m, r):
        mirrored = Reference(r.roll, r.pitch, r.yaw, 2 * m.position[2] - r.altitude)
        return super().compute(m, mirrored)


def test_erratum_eq57_printed_z7_diverges_mended_converges():
    gains = resolve(Backstepping.PARAMS, {})
    printed = simulate(PrintedZ7Backstepping(gains, V), STEPS, V, 5.0)
    mended = simulate(Backstepping(gains, V), STEPS, V, 5.0)
    assert abs(printed.states[-1, 2] - 1.0) > 10.0
    assert abs(mended.states[-1, 2] - 1.0) < 1e-2


class PrintedEq39Lyapunov(Lyapunov):
    """Eq. 39 as printed: U1 = -m/(c c) (z_d - z - g) - kz dz."""

    def compute(self, m, r):
        u = super().compute(m, r)
        c = np.cos(m.euler[0]) * np.cos(m.euler[1])
        u[0] = -self.v.mass / c * (r.altitude - m.position[2] - self.v.gravity) \
            - self.kz * m.velocity[2]
        return u


def test_erratum_eq39_printed_sign_diverges_mended_converges():
    gains = resolve(Lyapunov.PARAMS, {})
    printed = simulate(PrintedEq39Lyapunov(gains, V), STEPS, V, 10.0)
    mended = noise_free("lyapunov", 40.0)
    assert abs(printed.states[-1, 2] - 1.0) > 10.0
    assert abs(mended.states[-1, 2] - 1.0) < 0.02


def test_erratum_eq50_cancellation_needs_model_coefficients_not_gains():
    """At z1 = z2 = 0 Eq. 50 must leave zero roll acceleration in Eq. 20.

    With l = 1 the printed factor Ix/l equals Ix, so the law inverts Eq. 20 exactly when
    its coupling terms use (Iy - Iz)/Ix and J_R/Ix; with Table 4's gains a1, a2 in their
    place (the printed reading) a residual acceleration remains.
    """
    unit_arm = QuadParams(arm_length=1.0)
    gains = resolve(Backstepping.PARAMS, {})
    state = np.zeros(12)
    state[10:12] = [2.0, 3.0]  # dpitch, dyaw: a Coriolis term in Eq. 20, z1 = z2 = 0
    u = Backstepping(gains, unit_arm).compute(measurement_from_state(0.0, state), Reference())
    accel = model.derivative(state, u, 0.0, unit_arm)  # w_r = 0: the law's hover estimate
    assert accel[9] == pytest.approx(0.0, abs=1e-9)

    a1 = gains["backstepping.roll"][0]
    ix, iy, iz = unit_arm.inertia_x, unit_arm.inertia_y, unit_arm.inertia_z
    printed_u2 = u[1] + ix * ((iy - iz) / ix - a1) * 2.0 * 3.0
    residual = printed_u2 / ix + (iy - iz) / ix * 2.0 * 3.0
    assert abs(residual) > 10.0


def test_measurement_from_odometry_inverts_the_plant_conversions():
    euler, rates = (0.1, -0.2, 0.3), (0.4, 0.5, -0.6)
    q = frames.euler_to_quaternion(*euler)
    pqr = frames.euler_rates_to_body_rates(euler[0], euler[1], *rates)
    v_body = frames.world_to_body((1.0, 2.0, 3.0), *euler)
    m = measurement_from_odometry(1.5, (4.0, 5.0, 6.0), q, v_body, pqr)
    assert m.euler == pytest.approx(euler)
    assert m.euler_rates == pytest.approx(rates)
    assert m.velocity == pytest.approx((1.0, 2.0, 3.0))


def test_the_built_in_laws_are_the_papers_in_its_order():
    from quad_contract.paper import PAPER_LAWS

    assert tuple(LAWS) == PAPER_LAWS
