"""The graph's bag equals, to the bit, what the plain reference forms compute.

The nodes' hot paths are written for speed: an unrolled RK4, messages built and read as
CDR bytes with struct, noise drawn one sample ahead, the reference published a step
early. This test replays a real run through the slow, readable forms instead
(model.step_reference, rclpy message objects, HeldNoise without drawing ahead), node by
node, from the run's own recorded inputs, and requires every lockstep message of the bag
to be exactly what they give. So the optimisations change no payload.
"""

from dataclasses import fields

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from helpers.cli import finished_run
from run_analysis.reader import raw_messages
from noise_injector.colored import HeldNoise, rms_from_power
from quad_controllers.backstepping import Backstepping
from quad_controllers.base import measurement_from_odometry
from quad_plant import model
from quad_plant.config import lockstep_counts
from quad_contract.vehicle import QuadParams, quad_params
from quad_contract.references import Reference, StepSchedule
from quad_contract import frames, topics
from quad_contract.messages import wrench_msg
from quadsil.scenario.files import NODE_SPECS

pytestmark = pytest.mark.graph  # starts ROS processes or the CLI

VEHICLE = [f.name for f in fields(QuadParams)]


def to_time(t_ns: int) -> Time:
    """builtin_interfaces/Time of integer nanoseconds, as the readable replay needs it."""
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def parameters(run_dir):
    """value(node, name) as the node read it from the run's params.yaml."""
    params = yaml.safe_load((run_dir / "params.yaml").read_text())
    shared = params["/**"]["ros__parameters"]

    def value(node, name, default=None):
        own = params.get(node, {}).get("ros__parameters", {})
        spec = NODE_SPECS[node].get(name)
        return own.get(name, shared.get(name, spec.default if spec else default))
    return value


def expected_state(t_ns, s):
    x, y, z, vx, vy, vz, roll, pitch, yaw, droll, dpitch, dyaw = (float(v) for v in s)
    msg = Odometry()
    msg.header.stamp = to_time(t_ns)
    msg.header.frame_id, msg.child_frame_id = topics.WORLD_FRAME, topics.BODY_FRAME
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = x, y, z
    q.x, q.y, q.z, q.w = frames.euler_to_quaternion(roll, pitch, yaw)
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    v.x, v.y, v.z = frames.world_to_body((vx, vy, vz), roll, pitch, yaw)
    w.x, w.y, w.z = frames.euler_rates_to_body_rates(roll, pitch, droll, dpitch, dyaw)
    return msg


def expected_reference(t_ns, ref):
    msg = PoseStamped()
    msg.header.stamp = to_time(t_ns)
    msg.header.frame_id = topics.WORLD_FRAME
    msg.pose.position.z = ref.altitude
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = frames.euler_to_quaternion(ref.roll, ref.pitch, ref.yaw)
    return msg


def expected_rotor_speeds(t_ns, w):
    msg = JointState(name=list(topics.ROTOR_NAMES), velocity=[float(v) for v in w])
    msg.header.stamp = to_time(t_ns)
    msg.header.frame_id = topics.BODY_FRAME
    return msg


def wrench(msg):
    w = msg.wrench
    return np.array([w.force.z, w.torque.x, w.torque.y, w.torque.z])


@pytest.fixture(scope="module")
def replay(runs_dir):
    run = finished_run(runs_dir, "payloads", "brown", "backstepping", "--duration", "3",
                       "--seed", "5")
    bag = raw_messages(run / "bag")
    value = parameters(run)
    kinds = {topics.STATE: Odometry, topics.REFERENCE: PoseStamped, topics.CLOCK: Clock,
             topics.WRENCH_COMMAND: WrenchStamped, topics.WRENCH_NOISE: WrenchStamped,
             topics.WRENCH_APPLIED: WrenchStamped, topics.ROTOR_SPEEDS: JointState}
    recorded = {topic: [deserialize_message(data, kind) for _, data in bag[topic]]
                for topic, kind in kinds.items()}
    return value, recorded


def test_the_replay_covers_every_step(replay):
    value, recorded = replay
    _, steps, _ = lockstep_counts(value("quad_plant", "duration"),
                                  value("quad_plant", "control_period"),
                                  value("quad_plant", "physics_step"))
    steps += 1  # states at t = 0 .. duration
    assert {topic: len(msgs) for topic, msgs in recorded.items()} == \
        {topic: steps for topic in recorded}


def test_plant_messages_equal_the_reference_integration(replay):
    value, recorded = replay
    vehicle = quad_params({name: value("quad_plant", name) for name in VEHICLE})
    dt = value("quad_plant", "physics_step")
    period_ns, _, substeps = lockstep_counts(value("quad_plant", "duration"),
                                             value("quad_plant", "control_period"), dt)
    schedule = StepSchedule(*(value("quad_plant", f"reference_{n}")
                              for n in ("times", "roll", "pitch", "yaw", "altitude")))
    s = np.array(value("quad_plant", "initial_position") + value("quad_plant", "initial_velocity")
                 + value("quad_plant", "initial_euler") + value("quad_plant", "initial_euler_rates"))
    for k, applied in enumerate(recorded[topics.WRENCH_APPLIED]):
        t_ns = k * period_ns
        assert recorded[topics.STATE][k] == expected_state(t_ns, s)
        assert recorded[topics.REFERENCE][k] == expected_reference(t_ns, schedule.at(t_ns))
        assert recorded[topics.CLOCK][k] == Clock(clock=to_time(t_ns))
        s_next, w = model.step_reference(s, wrench(applied), vehicle, dt, substeps)
        assert recorded[topics.ROTOR_SPEEDS][k] == expected_rotor_speeds(t_ns, w)
        s = s_next


def test_controller_commands_equal_the_law_on_message_objects(replay):
    value, recorded = replay
    gains = {p.name: value("controller", p.name, p.default) for p in Backstepping.PARAMS}
    law = Backstepping(gains, quad_params({n: value("controller", n) for n in VEHICLE}))
    for state, ref, command in zip(recorded[topics.STATE], recorded[topics.REFERENCE],
                                   recorded[topics.WRENCH_COMMAND]):
        pose, twist = state.pose.pose, state.twist.twist
        q = ref.pose.orientation
        reference = Reference(*frames.quaternion_to_euler(q.x, q.y, q.z, q.w),
                              ref.pose.position.z)
        t_ns = state.header.stamp.sec * 1_000_000_000 + state.header.stamp.nanosec
        m = measurement_from_odometry(
            t_ns * 1e-9, (pose.position.x, pose.position.y, pose.position.z),
            (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w),
            (twist.linear.x, twist.linear.y, twist.linear.z),
            (twist.angular.x, twist.angular.y, twist.angular.z))
        assert command == wrench_msg(state.header.stamp, law.compute(m, reference))


def test_injector_messages_equal_the_noise_stream_drawn_sample_by_sample(replay):
    value, recorded = replay
    ts = value("noise_injector", "sample_time")
    noise = HeldNoise(value("noise_injector", "color"), ts,
                      [rms_from_power(p, ts) for p in value("noise_injector", "power")],
                      value("noise_injector", "seed"), value("noise_injector", "corner_frequency"))
    for command, added, applied in zip(recorded[topics.WRENCH_COMMAND],
                                       recorded[topics.WRENCH_NOISE],
                                       recorded[topics.WRENCH_APPLIED]):
        stamp = command.header.stamp
        n = noise.at(stamp.sec * 1_000_000_000 + stamp.nanosec)
        assert added == wrench_msg(stamp, n)
        assert applied == wrench_msg(stamp, wrench(command) + n)
