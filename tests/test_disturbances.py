"""Wind, turbulence, gusts, forces and torques (quad_plant.disturbances, model.step_disturbed)
against closed forms."""

import math

import numpy as np
import pytest

from quad_contract.params import resolve
from quad_contract.vehicle import VEHICLE_PARAMS, quad_params
from quad_plant import model
from quad_plant.disturbances import (DISTURBANCE_PARAMS, KNOT, FOOT, dryden_filter,
                                     TURBULENCE_STREAM, dryden_samples, dryden_scales, gusts,
                                     make_disturbances)

VEHICLE = quad_params({p.name: p.default for p in VEHICLE_PARAMS})
HOVER = np.array([VEHICLE.mass * VEHICLE.gravity, 0.0, 0.0, 0.0])
ZERO = np.zeros(3)
PERIOD_NS = 10_000_000


def cfg(**given):
    return {p.name: p.default for p in DISTURBANCE_PARAMS} | resolve(DISTURBANCE_PARAMS, given)


def fly(seconds, drag=ZERO, air=ZERO, force=ZERO, torque=ZERO, u=HOVER):
    s = np.zeros(12)
    s, _ = model.step_disturbed(s, u, VEHICLE, 0.001, round(seconds / 0.001), drag, air,
                                force, torque)
    return s


def test_no_disturbance_is_the_paper_s_model_to_the_bit():
    assert make_disturbances(cfg(), PERIOD_NS, 100, seed=0) is None
    s = np.array([0.1, -0.2, 1.0, 0.3, 0.1, -0.2, 0.05, -0.04, 0.2, 0.3, -0.1, 0.2])
    u = np.array([6.0, 0.01, -0.02, 0.003])
    paper, _ = model.step(s, u, VEHICLE, 0.001, 10)
    disturbed, _ = model.step_disturbed(s, u, VEHICLE, 0.001, 10, ZERO, ZERO, ZERO, ZERO)
    assert np.array_equal(paper, disturbed)


def test_a_constant_force_at_hover_accelerates_the_vehicle_as_f_over_m():
    s = fly(2.0, force=np.array([0.0, 0.0, 1.0]))
    a = 1.0 / VEHICLE.mass
    assert s[2] == pytest.approx(0.5 * a * 4.0, rel=1e-12) and s[5] == pytest.approx(2 * a)


def test_a_constant_torque_spins_roll_as_tau_over_ix():
    s = fly(0.5, torque=np.array([1e-3, 0.0, 0.0]))
    alpha = 1e-3 / VEHICLE.inertia_x
    assert s[6] == pytest.approx(0.5 * alpha * 0.25, rel=1e-9)
    assert s[9] == pytest.approx(alpha * 0.5, rel=1e-9)


def test_a_steady_wind_drags_a_level_vehicle_to_its_speed_exponentially():
    c, wind = 0.4, np.array([3.0, 0.0, 0.0])
    s = fly(2.0, drag=np.full(3, c), air=wind)
    tau = VEHICLE.mass / c
    assert s[3] == pytest.approx(3.0 * (1 - math.exp(-2.0 / tau)), rel=1e-9)
    assert s[0] == pytest.approx(3.0 * (2.0 - tau * (1 - math.exp(-2.0 / tau))), rel=1e-9)


def test_the_dryden_scales_are_mil_f_8785c_s_low_altitude_ones():
    sigma, length = dryden_scales("moderate", 10.0)
    h = 10.0 / FOOT
    sigma_w = 0.1 * 30 * KNOT
    assert sigma[2] == pytest.approx(sigma_w) and length[2] == pytest.approx(10.0)
    assert sigma[0] == sigma[1] == pytest.approx(sigma_w / (0.177 + 0.000823 * h) ** 0.4)
    assert length[0] == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * FOOT)


@pytest.mark.parametrize("order", [1, 2])
def test_a_dryden_filter_s_stationary_variance_is_sigma_squared(order):
    f = dryden_filter(1.7, 30.0, 5.0, order, 0.01)
    assert float((f.C @ f.P @ f.C.T)[0, 0]) == pytest.approx(1.7 ** 2, rel=1e-12)
    # The discrete covariance is a fixed point of the recursion: stationary from t = 0.
    assert np.allclose(f.A @ f.P @ f.A.T + f.Q, f.P, rtol=1e-10, atol=1e-12)


def test_dryden_u_has_its_variance_and_the_correlation_of_a_first_order_filter():
    speed, dt = 5.0, 0.01
    sigma, length = dryden_scales("severe", 10.0)
    u = dryden_samples("severe", 10.0, speed, dt, 400_000, np.random.default_rng(1))[:, 0]
    assert np.var(u) == pytest.approx(sigma[0] ** 2, rel=0.05)
    lag = round(length[0] / speed / dt)   # one correlation time, L / V
    r = np.mean(u[:-lag] * u[lag:]) / np.var(u)
    assert r == pytest.approx(math.exp(-lag * dt * speed / length[0]), abs=0.05)


def test_a_gust_is_one_minus_cos_up_and_back_down():
    t = np.array([0.99, 1.0, 1.5, 2.0, 2.01])
    g = gusts(t, [1.0], 1.0, np.array([0.0, 2.0, 0.0]))
    assert g[:, 1] == pytest.approx([0.0, 0.0, 2.0, 0.0, 0.0], abs=1e-12)


def test_force_events_are_steps_to_the_end_or_pulses_held_per_step():
    d = make_disturbances(cfg(disturbance_times=[0.5, 1.0], disturbance_durations=[0.0, 0.01],
                              disturbance_force=[1.0, 0, 0, 0, 0, 0],
                              disturbance_torque=[0, 0, 0, 0, 0, 0.02]), PERIOD_NS, 200, 0)
    assert d.force[49, 0] == 0.0 and np.all(d.force[50:, 0] == 1.0)
    assert np.flatnonzero(d.torque[:, 2]).tolist() == [100]


def test_the_turbulence_is_the_seed_s_and_blows_along_the_mean_wind():
    windy = cfg(drag_translational=[0.3] * 3, wind_velocity=[0.0, 4.0, 0.0],
                turbulence="light")
    a, b, c = (make_disturbances(windy, PERIOD_NS, 500, seed) for seed in (3, 3, 4))
    assert np.array_equal(a.air, b.air) and not np.array_equal(a.air, c.air)
    # u along the mean wind (y), v to its left (-x), w up.
    uvw = dryden_samples("light", 10.0, 4.0, 0.01, 501,
                         np.random.default_rng([3, TURBULENCE_STREAM]))
    assert np.allclose(a.air - [0.0, 4.0, 0.0], uvw[:, [1, 0, 2]] * [-1, 1, 1], atol=1e-15)


@pytest.mark.parametrize("given, says", [
    ({"wind_velocity": [2.0, 0, 0]}, "through drag: set quad_plant drag_translational"),
    ({"drag_translational": [0.3] * 3, "turbulence": "moderate"}, "give at least 1 m/s"),
    ({"disturbance_times": [1.0, 2.0]}, "disturbance_durations needs 2 values"),
    ({"disturbance_durations": [0.005], "disturbance_force": [1.0, 0, 0]},
     "under one control period"),
])
def test_a_disturbance_that_cannot_act_as_it_says_is_refused(given, says):
    with pytest.raises(ValueError, match=says):
        make_disturbances(cfg(**given), PERIOD_NS, 100, 0)
