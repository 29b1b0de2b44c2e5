"""PX4's commander as an offboard node meets it: arming, offboard, the heartbeat (core)."""

import math

import pytest

from px4_bridge import frames as px4
from px4_bridge import commander as pc
from quad_contract.vehicle import QuadParams, wrench_from_rotor_speeds

TT = {"thrust_and_torque": True}


def armed_in_offboard(t=0.0):
    c = pc.Commander()
    c.heartbeat(t, TT)
    assert c.command(t, pc.VEHICLE_CMD_DO_SET_MODE, 1.0, 6.0).result == pc.RESULT_ACCEPTED
    assert c.command(t, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0).result == pc.RESULT_ACCEPTED
    return c


def test_the_offboard_sequence_arms_and_applies_thrust_and_torque():
    c = armed_in_offboard()
    assert c.armed and c.nav_state == pc.NAVIGATION_STATE_OFFBOARD
    assert c.arming_state == pc.ARMING_STATE_ARMED
    assert c.applies() == "thrust_and_torque"


def test_arming_and_offboard_are_refused_without_a_fresh_heartbeat():
    c = pc.Commander()
    answer = c.command(0.0, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
    assert answer.result == pc.RESULT_TEMPORARILY_REJECTED and "no OffboardControlMode" in answer.reason
    c.heartbeat(0.0, TT)
    stale = c.command(1.5, pc.VEHICLE_CMD_DO_SET_MODE, 1.0, 6.0)
    assert stale.result == pc.RESULT_TEMPORARILY_REJECTED and "1.50 s old" in stale.reason
    assert not c.armed and c.applies() is None


def test_a_heartbeat_for_a_mode_without_an_inner_loop_here_does_not_count():
    c = pc.Commander()
    c.heartbeat(0.0, {"position": True, "thrust_and_torque": True})   # PX4 takes position first
    answer = c.command(0.0, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
    assert answer.result == pc.RESULT_TEMPORARILY_REJECTED and "position" in answer.reason


def test_disarmed_or_not_in_offboard_nothing_is_applied():
    c = pc.Commander()
    c.heartbeat(0.0, TT)
    c.command(0.0, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
    assert c.armed and c.applies() is None          # armed, still in position mode
    c = armed_in_offboard()
    c.command(0.1, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0)
    assert not c.armed and c.applies() is None


def test_a_lost_heartbeat_fails_safe_after_com_of_loss_t_and_stays_failed():
    c = armed_in_offboard()
    c.heartbeat(0.5, TT)
    assert c.check(0.5 + pc.COM_OF_LOSS_T) == ""
    reason = c.check(0.5 + pc.COM_OF_LOSS_T + 0.01)
    assert "offboard signal lost" in reason and "COM_OF_LOSS_T 1 s" in reason
    c.heartbeat(2.0, TT)                             # a late heartbeat does not undo it
    assert c.check(2.0) == reason and c.applies() is None


def test_other_commands_and_modes_are_unsupported():
    c = pc.Commander()
    c.heartbeat(0.0, TT)
    assert c.command(0.0, 22, 0.0, 0.0).result == pc.RESULT_UNSUPPORTED          # takeoff
    assert c.command(0.0, pc.VEHICLE_CMD_DO_SET_MODE, 1.0, 4.0).result == pc.RESULT_UNSUPPORTED
    assert c.command(0.0, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 0.5, 0.0).result == pc.RESULT_DENIED


def test_offboard_mode_takes_the_first_flag_in_px4_s_order():
    assert pc.offboard_mode({"direct_actuator": True, "thrust_and_torque": True}) == \
        "thrust_and_torque"
    assert pc.offboard_mode({}) is None


# --- ActuatorMotors -> the plant's rotors ------------------------------------------------

def test_full_motor_outputs_are_full_rotor_speed_and_nan_is_a_stopped_motor():
    w = px4.motors_to_rotor_speeds([1.0, 0.25, math.nan, 2.0] + [math.nan] * 8, 1000.0)
    assert w == pytest.approx((1000.0, 500.0, 0.0, 1000.0))
    assert px4.motors_to_rotor_speeds([-0.5] * 4, 1000.0) == (0.0, 0.0, 0.0, 0.0)


def test_equal_motor_outputs_give_thrust_linear_in_the_output_and_no_torque():
    p = QuadParams()
    for c in (0.2, 0.6):
        u = wrench_from_rotor_speeds(px4.motors_to_rotor_speeds([c] * 4, p.max_rotor_speed), p)
        assert u[0] == pytest.approx(c * p.max_thrust) and u[1:] == pytest.approx([0, 0, 0])


@pytest.mark.parametrize("motor", range(4))
def test_motor_geometry_says_where_each_rotor_is_and_which_way_it_turns(motor):
    """More thrust on motor n rolls and pitches toward its side (FRD), and yaws against
    its turning direction: as MOTOR_GEOMETRY's PX, PY and KM say."""
    p = QuadParams()
    base = [0.3] * 4
    more = list(base)
    more[motor] += 0.1
    u0, u1 = (wrench_from_rotor_speeds(px4.motors_to_rotor_speeds(c, p.max_rotor_speed), p)
              for c in (base, more))
    roll_frd, pitch_frd, yaw_frd = px4.flu_to_frd(u1[1:] - u0[1:])
    px, py, km = px4.MOTOR_GEOMETRY[motor]
    # torque = r x F with F = -T z (FRD): roll = -y T, pitch = x T; a CCW rotor yaws +FRD
    assert math.copysign(1, roll_frd) == -py if py else abs(roll_frd) < 1e-12
    assert math.copysign(1, pitch_frd) == px if px else abs(pitch_frd) < 1e-12
    assert math.copysign(1, yaw_frd) == km


def test_the_report_says_a_px4_row_is_the_user_s_node_on_its_own_setpoints(tmp_path):
    from run_analysis.report import flight_stack_disclosures
    from run_analysis.runs import FoundRun

    manifest = {"noise": "brown", "controller": "px4:offboard_control",
                "flight_stack": {"offboard_node": "offboard_control",
                                 "offboard_mode": "direct_actuator"}}
    [line] = flight_stack_disclosures([FoundRun(tmp_path, manifest, {})])
    assert line.startswith("- **px4:offboard_control** is a PX4 offboard node")
    assert "direct_actuator" in line and "own setpoints" in line


def test_a_vehicle_that_stops_flying_says_why_and_a_failsafe_has_its_own_reason():
    c = armed_in_offboard()
    assert c.not_flying() == ""
    c.heartbeat(0.5, {"position": True})
    assert "asks for position" in c.not_flying()
    c.heartbeat(0.6, TT)
    assert c.command(0.7, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0).result == \
        pc.RESULT_ACCEPTED
    assert c.not_flying() == "disarmed (VehicleCommand 400, param1 0)"
    lost = armed_in_offboard()
    assert lost.check(5.0) and lost.not_flying() == ""


def test_before_the_run_the_commander_says_what_it_still_waits_for():
    # The orchestrator's wait for the graph quotes it: a node that never arms ended
    # 'graph not connected after 60 s: /quad/state missing', naming no cause (issue 42).
    c = pc.Commander()
    assert c.waiting_for(0.0) == ("waiting to be armed in offboard: no OffboardControlMode "
                                  "heartbeat yet")
    c.heartbeat(0.0, {"position": True})
    assert "the heartbeat asks for position" in c.waiting_for(0.0)
    c.heartbeat(0.0, TT)
    assert c.waiting_for(1.5).endswith("the last OffboardControlMode heartbeat is 1.50 s old")
    assert c.waiting_for(0.0).endswith("the heartbeat streams; no VehicleCommand 176 (offboard: "
                                       "1, 6) accepted yet")
    c.command(0.0, pc.VEHICLE_CMD_DO_SET_MODE, 1.0, 6.0)
    assert c.waiting_for(0.0).endswith("in offboard; no VehicleCommand 400 (arm: param1 1) "
                                       "accepted yet")
    c.command(0.0, pc.VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)
    assert c.waiting_for(0.0) == ""
