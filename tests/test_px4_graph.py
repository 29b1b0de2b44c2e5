"""A PX4 offboard node, written against PX4's own interface, flies the plant.

examples/px4_offboard_control.py imports only rclpy and px4_msgs, spins forever as PX4's
example does, and joins a `px4` run from outside it (the run waits for it). Skipped
where px4_msgs is not built (python -m quadsil install-px4-msgs, which the README's test
command runs).
"""

import json
import re
import math
import signal

import numpy as np
import pytest

from helpers.cli import Run
from helpers.processes import processes_mentioning, start_in_domain, stop
from px4_bridge import commander
from quadsil import load
from run_analysis.reader import raw_messages
from quad_contract import px4_types, topics

pytestmark = [pytest.mark.graph,
              pytest.mark.skipif(not px4_types.installed(),
                                 reason="px4_msgs not built (python -m quadsil install-px4-msgs)")]

NODE = "examples/px4_offboard_control.py"
DURATION = "3"


def fly(out, node_args=(), *run_args, until_stepping=None, node_script=NODE):
    """A px4 run with the example node (or node_script) joining from outside; (exit code,
    stderr)."""
    run = Run(out, "none", "px4", "--duration", DURATION, "--wait", "60", *run_args)
    run.wait_for("waiting up to")
    node = start_in_domain(out, node_script, "--ros-args", *node_args)
    try:
        if until_stepping:
            run.wait_for("stepping (")
            until_stepping(node)
        code, err = run.finish(timeout=120)
    finally:
        if node.poll() is None:
            node.send_signal(signal.SIGCONT)
        stop(node)   # it spins forever, as PX4's example does
    assert not processes_mentioning(str(out))
    return code, err


def manifest(out):
    return json.loads((out / "manifest.json").read_text())


@pytest.fixture(scope="module")
def lockstep(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4") / "lockstep"
    return out, fly(out)


@pytest.fixture(scope="module")
def lockstep_again(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4") / "lockstep_again"
    return out, fly(out)


@pytest.fixture(scope="module")
def direct_actuator(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4") / "direct"
    return out, fly(out, ("-p", "control_mode:=direct_actuator"))


@pytest.fixture(scope="module")
def wallclock(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4") / "wallclock"
    return out, fly(out, ("-p", "answer:=timer"), "--clock", "wallclock")


def assert_flew_level_to_its_own_altitude(out):
    """Its own setpoints: level at 1 m (it never reads /quad/reference)."""
    data = load(out)
    assert len(data.t) == int(float(DURATION) * 100) + 1
    assert np.max(np.abs(data.euler[:, :2])) < 0.02
    assert abs(data.position[-1, 2] - 1.0) < 0.15, data.position[-1, 2]


def assert_armed_by_the_node(m, mode):
    report = m["flight_stack"]
    assert m["controller"] == "px4:offboard_control"    # named after the node
    assert report["offboard_node"] == "offboard_control" and report["offboard_mode"] == mode
    sent = [(c["command"], c["result"]) for c in report["commands"]]
    assert sent == [(176, 0), (400, 0)]                  # offboard, then arm: both accepted
    assert report["armed_after_s"] > 0 and "failsafe" not in report


def test_a_thrust_and_torque_node_answering_each_odometry_runs_in_lockstep(lockstep):
    out, (code, err) = lockstep
    assert code == 0, err
    m = manifest(out)
    assert m["status"] == "finished"
    assert m["timing"] == {"clock_mode": "lockstep", "steps": 301, "commands_received": 301,
                           "stale_steps": 0, "commands_refused": 0, "commands_ignored": 0}
    assert_armed_by_the_node(m, "thrust_and_torque")
    assert m["flight_stack"]["zero_answers"] == 0
    assert_flew_level_to_its_own_altitude(out)


def test_a_px4_node_in_lockstep_gives_the_same_bag_twice(lockstep, lockstep_again):
    """Its altitude bound above is the example's own controller's; what lockstep itself
    promises is exact: the bench's topics are the same payloads twice. PX4's are not
    compared: the node stamps its setpoints with its own wall clock (as PX4's example
    does), and its arming handshake before the first step takes as long as it takes."""
    bags = [raw_messages(out / "bag") for out, _ in (lockstep, lockstep_again)]
    ours = [sorted(t for t in bag if not t.startswith("/fmu/")) for bag in bags]
    assert ours[0] == ours[1] and {topics.STATE, topics.WRENCH_APPLIED} <= set(ours[0])
    assert [t for t in ours[0] if bags[0][t] != bags[1][t]] == []


def test_the_bag_holds_px4_topics_in_px4_msgs_types_that_rosbags_reads(lockstep):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out, _ = lockstep
    with AnyReader([out / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        kinds = {c.topic: c.msgtype for c in reader.connections}
        for topic in topics.PX4_RECORDED:
            assert kinds[topic] == topics.PX4_TYPES[topic]
        odometry = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                    reader.messages([c for c in reader.connections
                                     if c.topic == topics.PX4_ODOMETRY])]
        state = [reader.deserialize(raw, c.msgtype) for c, _, raw in
                 reader.messages([c for c in reader.connections if c.topic == topics.STATE])]
    last, end = odometry[-1], state[-1]
    # microseconds of simulated time, NED: the last state's, seen from PX4's side
    assert last.timestamp == last.timestamp_sample == 3_000_000
    assert last.position[2] == pytest.approx(-end.pose.pose.position.z, abs=1e-6)
    assert last.pose_frame == 1 and last.velocity_frame == 1   # NED
    assert math.isclose(math.hypot(*last.q), 1.0, abs_tol=1e-6)


def test_a_direct_actuator_node_flies_through_the_os4_rotors(direct_actuator):
    out, (code, err) = direct_actuator
    assert code == 0, err
    m = manifest(out)
    assert_armed_by_the_node(m, "direct_actuator")
    assert m["message_counts"][topics.PX4_ACTUATOR_MOTORS] >= 301
    assert m["message_counts"][topics.PX4_THRUST_SETPOINT] == 0
    assert_flew_level_to_its_own_altitude(out)


def test_a_node_on_its_own_timer_flies_on_the_wall_clock(wallclock):
    out, (code, err) = wallclock
    assert code == 0, err
    m = manifest(out)
    assert m["timing"]["clock_mode"] == "wallclock"
    assert_armed_by_the_node(m, "thrust_and_torque")
    assert_flew_level_to_its_own_altitude(out)


def test_a_px4_node_flies_on_the_noisy_state_of_sensor_injection(tmp_path):
    """The adapter subscribes to /quad/state_measured (remapped) and reported /quad/state:
    the orchestrator waited 60 s for the endpoint it expected."""
    out = tmp_path / "sensor"
    code, err = fly(out, (), "-p", "noise_injector:injection=sensor")
    assert code == 0, err
    m = manifest(out)
    assert m["status"] == "finished"
    assert m["message_counts"]["/quad/state_measured"] == int(float(DURATION) * 100) + 1


def test_a_frozen_offboard_node_fails_safe_and_the_run_ends_failed(tmp_path):
    out = tmp_path / "frozen"
    code, err = fly(out, (), until_stepping=lambda node: node.send_signal(signal.SIGSTOP))
    assert code == 1
    m = manifest(out)
    assert m["status"] == "failed"
    assert "offboard signal lost" in m["plant_report"]["message"]
    assert "COM_OF_LOSS_T 1 s" in m["plant_report"]["message"]
    assert "offboard signal lost" in err
    assert "failsafe" in m["flight_stack"]


FAULTY = "tests/px4_faulty_node.py"


def failed_by(out, fault):
    """The manifest of a px4 run whose node does fault at its 100th odometry: the CLI
    exited 1 and the run ended failed."""
    code, err = fly(out, ("-p", f"fault:={fault}", "-p", "at:=100"), node_script=FAULTY)
    assert code == 1, err
    m = manifest(out)
    assert m["status"] == "failed", m["status"]
    return m


def test_a_disarm_in_flight_fails_the_run_naming_it(tmp_path):
    """Its stopped rotors were scored: the vehicle fell 41.7 m and the run said finished."""
    out = tmp_path / "disarm"
    m = failed_by(out, "disarm")
    message = m["plant_report"]["message"]
    assert "px4 stopped flying at t = " in message and "disarmed (VehicleCommand 400" in message
    assert m["flight_stack"]["stopped_flying"].startswith("t = ")


def test_a_heartbeat_that_stops_fails_the_run_on_the_simulated_clock(tmp_path):
    """A node that stopped its heartbeat at t = 1 s flew the rest of a short lockstep run
    without an offboard signal and ended finished: the loss was judged on the wall clock,
    which lockstep outruns. PX4 judges COM_OF_LOSS_T on its own, simulated, clock."""
    out = tmp_path / "silent"
    m = failed_by(out, "silent")
    failsafe = m["flight_stack"]["failsafe"]
    t, age = (float(v) for v in re.fullmatch(
        r"t = ([\d.]+) s: offboard signal lost: no OffboardControlMode for ([\d.]+) s of "
        r"simulated time, nor in the 1 s of wall time the state at t = [\d.]+ s waited for "
        r"one \(COM_OF_LOSS_T 1 s\)", failsafe).groups())
    # The first state a second of simulated time after the last heartbeat (its node's
    # timer runs at 10 Hz of wall time). The node counts the odometry at rest before the
    # run too, so when arming takes long its heartbeat stops before t = 0 (the last one
    # then came at t = 0, and age == t): age <= t, not <.
    assert 1.0 < age <= 1.02 and age <= t < float(DURATION) - 1.0, failsafe
    assert m["ended_at_s"] == pytest.approx(t, abs=0.011)
    assert m["flight_stack"]["clock_of_heartbeat"].startswith("simulated in flight")


def test_a_thrust_beyond_px4s_range_is_saturated_and_counted(tmp_path):
    """-1e30 flew U1 = 1.25e32 N to 753 m and scored it; PX4 saturates at full thrust."""
    out = tmp_path / "huge"
    code, _ = fly(out, ("-p", "fault:=huge_thrust", "-p", "at:=100"), node_script=FAULTY)
    m = manifest(out)
    report = m["flight_stack"]
    assert "thrust z -1e+30 (range -1 to 0)" in report["first_saturated"]
    thrust = load(out).command[:, 0]
    full = 4 * 3.13e-5 * 1000.0 ** 2   # px4.max_thrust's default, 4 b w_max^2
    assert thrust.max() == pytest.approx(full)
    # every command from the fault on is full thrust, and each one was counted
    assert report["saturated_setpoints"] == int(np.sum(np.isclose(thrust, full))) > 100


def test_a_non_finite_setpoint_fails_the_run_naming_its_values(tmp_path):
    """It ended 'silent: controller' after the lockstep timeout, naming no value."""
    out = tmp_path / "nan"
    m = failed_by(out, "nan_thrust")
    assert "px4: a non-finite setpoint at t = " in m["plant_report"]["message"]
    assert "thrust z nan" in m["plant_report"]["message"]


def test_a_command_flood_is_counted_not_kept_one_by_one(tmp_path):
    """199,902 commands kept made manifest.json 17.5 MB and the run 5 times slower."""
    out = tmp_path / "flood"
    code, err = fly(out, ("-p", "fault:=command_flood", "-p", "at:=100"), node_script=FAULTY)
    assert code == 0, err
    report = manifest(out)["flight_stack"]
    unsupported = report["command_counts"][f"179: {commander.RESULT_UNSUPPORTED}"]
    assert unsupported > 1000   # 20 per odometry, from the 100th on
    assert len(report["commands"]) == 50   # the arming pair first, then the first flood
    assert (out / "manifest.json").stat().st_size < 100_000


def test_a_node_that_never_arms_is_named_by_the_graph_s_timeout(tmp_path):
    """It ended 'graph not connected after 60 s: /quad/state missing', naming no cause."""
    out = tmp_path / "unarmed"
    code, err = fly(out, ("-p", "fault:=never_arm"), "--wait", "8", node_script=FAULTY)
    assert code == 1, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("error: graph not connected after 8 s: "), line
    assert ("; controller: px4: waiting to be armed in offboard: in offboard; no VehicleCommand "
            "400 (arm: param1 1) accepted yet (logs: ") in line, line
