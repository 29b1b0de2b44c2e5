"""PX4 frame, sign and normalisation conversions, both ways, with known vectors."""

import math

import pytest

from px4_bridge import frames as px4
from quad_contract import frames


def test_positions_and_velocities_enu_to_ned():
    assert px4.enu_to_ned((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert px4.ned_to_enu(px4.enu_to_ned((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)


def test_body_rates_flu_to_frd():
    assert px4.flu_to_frd((0.1, 0.2, 0.3)) == (0.1, -0.2, -0.3)


def test_level_vehicle_facing_east_has_ned_heading_of_90_degrees():
    w, x, y, z = px4.attitude_ned_frd((0.0, 0.0, 0.0, 1.0))
    assert (w, x, y, z) == pytest.approx((math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))


def test_bench_yaw_to_the_north_is_ned_heading_zero():
    q = frames.euler_to_quaternion(0.0, 0.0, math.pi / 2)  # FLU x axis points to ENU y (north)
    assert px4.attitude_ned_frd(q) == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12)


def test_nose_down_attitude_points_the_nose_down_in_ned():
    """Frames can flip signs of angles; the direction of the nose must not change."""
    q = frames.euler_to_quaternion(0.0, 0.2, math.pi / 2)  # facing north, FLU pitch: nose down
    w, x, y, z = px4.attitude_ned_frd(q)
    nose_ned = _rotate((x, y, z, w), (1.0, 0.0, 0.0))
    assert nose_ned[0] > 0.9 and nose_ned[2] > 0.19  # north and down (NED z down)


def _rotate(q, v):
    x, y, z, w = q
    qv = px4.quat_multiply(px4.quat_multiply(q, (*v, 0.0)), (-x, -y, -z, w))
    return qv[:3]


@pytest.mark.parametrize("rpy", [(0.1, -0.2, 0.3), (-0.5, 0.4, -2.9), (1.0, 1.2, 3.0)])
def test_attitude_round_trip(rpy):
    q = frames.euler_to_quaternion(*rpy)
    back = px4.attitude_enu_flu(px4.attitude_ned_frd(q))
    same = back if back[3] * q[3] >= 0 else tuple(-c for c in back)
    assert same == pytest.approx(q, abs=1e-12)


def test_frd_vector_equals_flu_vector_rotated_by_the_px4_attitude():
    """The same physical vector, expressed body-side in FRD and world-side in NED."""
    q = frames.euler_to_quaternion(0.3, -0.1, 0.8)
    v_flu = (0.2, -0.4, 1.0)
    v_enu = frames.body_to_world(v_flu, 0.3, -0.1, 0.8)
    w, x, y, z = px4.attitude_ned_frd(q)
    assert _rotate((x, y, z, w), px4.flu_to_frd(v_flu)) == pytest.approx(px4.enu_to_ned(v_enu))


def test_hover_thrust_is_a_negative_normalised_z():
    thrust, torque = px4.wrench_to_setpoints((6.3765, 0.015, -0.03, 0.075), 125.2,
                                             (0.15, 0.15, 0.15))
    assert thrust == pytest.approx((0.0, 0.0, -6.3765 / 125.2))
    assert torque == pytest.approx((0.1, 0.2, -0.5))


def test_setpoints_round_trip_to_the_same_wrench():
    u = (7.0, 0.01, -0.02, 0.003)
    thrust, torque = px4.wrench_to_setpoints(u, 100.0, (0.15, 0.15, 0.1))
    assert px4.setpoints_to_wrench(thrust, torque, 100.0, (0.15, 0.15, 0.1)) == pytest.approx(u)


def test_timestamps_are_microseconds():
    assert px4.to_microseconds(1_230_000_000) == 1_230_000
    assert px4.from_microseconds(px4.to_microseconds(10_000_000)) == 10_000_000


def test_vehicle_odometry_fields_are_ned_frd_from_the_bench_state():
    pose = (1.0, 2.0, 3.0, *frames.euler_to_quaternion(0.0, 0.0, 0.0))
    twist = (0.5, 0.0, 0.0, 0.0, 0.0, 0.2)   # body forward = east when level, yaw 0; FLU rates
    position, q, velocity, rates = px4.odometry_fields(pose, twist)
    assert position == (2.0, 1.0, -3.0)
    assert q == pytest.approx(px4.attitude_ned_frd(pose[3:7]))
    assert velocity == pytest.approx((0.0, 0.5, 0.0))   # east is NED y
    assert rates == pytest.approx((0.0, 0.0, -0.2))     # FRD z down


def test_setpoints_beyond_px4s_ranges_are_saturated_and_said():
    """A thrust of -1e30 flew U1 = 1.25e32 N to 753 m, and the run said finished."""
    torque_max = (0.15, 0.15, 0.1)
    u = px4.setpoints_to_wrench((0.0, 0.0, -1e30), (5.0, -5.0, 0.5), 100.0, torque_max)
    assert u == pytest.approx((100.0, 0.15, 0.15, -0.05))   # FRD -> FLU: y and z flip
    assert px4.setpoints_to_wrench((0.0, 0.0, 0.4), (0.0, 0.0, 0.0), 100.0, torque_max)[0] == 0.0
    said = px4.setpoint_saturation((0.0, 0.0, -1e30), (5.0, -5.0, 0.5))
    assert said == "thrust z -1e+30 (range -1 to 0), torque x 5 (range -1 to 1), " \
                   "torque y -5 (range -1 to 1)"
    assert px4.setpoint_saturation((0.0, 0.0, -0.5), (1.0, -1.0, 0.0)) == ""
