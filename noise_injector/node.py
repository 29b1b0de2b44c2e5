"""Noise injector node: on the command path, and on the state path if asked.

Actuator noise (injection actuator or both): each /quad/wrench_command stamped t is
answered with /quad/wrench_noise (the noise alone) and /quad/wrench_applied (command +
noise), both stamped t. Sensor noise (sensor or both): each /quad/state stamped t is
republished as /quad/state_measured with noise on roll, pitch, yaw and z, and the noise
itself goes out on /quad/state_noise; the orchestrator points the controller at
/quad/state_measured. Sensor errors (bias, random walk, delay, quantisation;
sensor_errors.py) are applied there too, and what the state is off by is recorded beside
the noise. Every noise value comes from the seeded generator and the stamp
only, so runs are reproducible. In the stepped and wallclock clock modes a command's
stamp is the controller's own (possibly its wall clock), so the noise, and the stamp of
what goes out, is that of the newest /clock instead: the period the command will act in.
"""

from __future__ import annotations

import copy

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from noise_injector.colored import HeldNoise, rms_from_power
from noise_injector.config import NOISE_PARAMS, SENSOR_CHANNEL_OFFSET
from noise_injector.sensor_errors import DelayLine, SensorErrors
from quad_contract.stepping import CLOCK_MODE_PARAM, LOCKSTEP
from quad_contract import cdr, frames, topics
from quad_contract.messages import wrench_bytes, wrench_from_bytes
from quad_contract.params import EXECUTOR_PARAM
from quad_contract.ros import (LOCKSTEP_QOS, READER_QOS, DeferredSubscription, Heartbeat, declare, run)


def noisy_state(msg: Odometry, noise: np.ndarray) -> Odometry:
    """The state with noise added to roll, pitch, yaw (rad) and z (m); rates untouched."""
    out = copy.deepcopy(msg)
    q = msg.pose.pose.orientation
    roll, pitch, yaw = frames.quaternion_to_euler(q.x, q.y, q.z, q.w)
    o = out.pose.pose.orientation
    o.x, o.y, o.z, o.w = frames.euler_to_quaternion(roll + noise[0], pitch + noise[1],
                                                    yaw + noise[2])
    out.pose.pose.position.z = msg.pose.pose.position.z + float(noise[3])
    return out


def channels(msg: Odometry) -> np.ndarray:
    """roll, pitch, yaw (rad) and z (m) of a state."""
    q = msg.pose.pose.orientation
    return np.array([*frames.quaternion_to_euler(q.x, q.y, q.z, q.w), msg.pose.pose.position.z])


def erred_state(msg: Odometry, source: Odometry, offset: np.ndarray, errors: SensorErrors
                ) -> tuple[Odometry, np.ndarray]:
    """The state stamped as msg that a sensor with errors gives: source (msg, or an older
    state for a delay) with offset (noise, bias and walk) on roll, pitch, yaw and z, each
    channel quantised; and its error against msg, measured - true (rad, m)."""
    measured = errors.quantised(channels(source) + offset)
    out = copy.deepcopy(source)
    out.header = copy.deepcopy(msg.header)
    o = out.pose.pose.orientation
    o.x, o.y, o.z, o.w = frames.euler_to_quaternion(*measured[:3])
    out.pose.pose.position.z = float(measured[3])
    error = measured - channels(msg)
    error[:3] = [frames.wrap_angle(e) for e in error[:3]]
    return out, error


class NoiseInjectorNode(Node):
    SPECS = NOISE_PARAMS + [CLOCK_MODE_PARAM, EXECUTOR_PARAM]

    def __init__(self) -> None:
        super().__init__(topics.NOISE_NODE)
        cfg = declare(self, self.SPECS)
        on = cfg["color"] != "none"
        where = cfg["injection"]
        self.actuator_noise = self.sensor_noise = None
        if on and where in ("actuator", "both"):
            self.actuator_noise = self._generator(cfg, cfg["power"], 0)
        if on and where in ("sensor", "both"):
            self.sensor_noise = self._generator(cfg, cfg["sensor_power"], SENSOR_CHANNEL_OFFSET)
        self.sensor_errors = SensorErrors(cfg["sensor_bias"], cfg["sensor_random_walk"],
                                          cfg["sensor_delay"], cfg["sensor_quantum"], cfg["seed"])
        self.delay_line = DelayLine(cfg["sensor_delay"])
        self.heartbeat = Heartbeat(self)
        self.noise_pub = self._publisher(WrenchStamped, topics.WRENCH_NOISE)
        self.applied_pub = self._publisher(WrenchStamped, topics.WRENCH_APPLIED)
        self.clock_ns: int | None = None
        if cfg["clock_mode"] != LOCKSTEP:
            self.clock_ns = 0
            self.heartbeat.watch("sub", topics.CLOCK, self.create_subscription(
                ClockMsg, topics.CLOCK, self.on_clock, READER_QOS, raw=True))
        # Serialized in and out on the critical path (quad_contract.cdr: same bytes, less time).
        # The command may come from outside: its reader is made once it has a publisher.
        self.command_reader = DeferredSubscription(self, WrenchStamped, topics.WRENCH_COMMAND,
                                                   self.on_command, raw=True)
        self._until_command_reader = self.create_timer(
            0.005, self.make_command_reader, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if where in ("sensor", "both"):
            self.state_noise_pub = self._publisher(JointState, topics.STATE_NOISE)
            self.measured_pub = self._publisher(Odometry, topics.STATE_MEASURED)
            self.heartbeat.watch("sub", topics.STATE, self.create_subscription(
                Odometry, topics.STATE, self.on_state, READER_QOS))

    def _publisher(self, msg_type: type, topic: str):
        return self.heartbeat.watch("pub", topic, self.create_publisher(msg_type, topic,
                                                                        LOCKSTEP_QOS))

    def make_command_reader(self) -> None:
        reader = self.command_reader.poll()
        if reader is not None:
            self.heartbeat.watch("sub", topics.WRENCH_COMMAND, reader)
            self._until_command_reader.cancel()

    def on_clock(self, data: bytes) -> None:
        self.clock_ns = cdr.message_stamp_ns(data)

    @staticmethod
    def _generator(cfg: dict, power: list[float], first_channel: int) -> HeldNoise:
        rms = [rms_from_power(p, cfg["sample_time"]) for p in power]
        return HeldNoise(cfg["color"], cfg["sample_time"], rms, cfg["seed"],
                         cfg["corner_frequency"], first_channel)

    def on_command(self, data: bytes) -> None:
        self.heartbeat.stepping()  # a no-op after the first command
        sec, nanosec, frame, u = wrench_from_bytes(data)
        if self.clock_ns is None:
            t_ns = cdr.stamp_ns(sec, nanosec)
        else:
            t_ns = self.clock_ns
            sec, nanosec = divmod(t_ns, 1_000_000_000)
        if self.actuator_noise is not None and not self.actuator_noise.reaches(t_ns):
            # A command for the past (another node's: a second controller, another run's)
            # answers no state of this run; the recorder names its writer.
            self.get_logger().warn(f"ignoring a command stamped t = {t_ns * 1e-9:.3f} s, behind "
                                   f"the noise's current sample", throttle_duration_sec=1.0)
            return
        noise = np.zeros(4) if self.actuator_noise is None else self.actuator_noise.at(t_ns)
        # The applied wrench first: the plant is waiting for it.
        self.applied_pub.publish(wrench_bytes(sec, nanosec, np.array(u) + noise, frame))
        self.noise_pub.publish(wrench_bytes(sec, nanosec, noise, frame))
        if self.actuator_noise is not None:
            self.actuator_noise.draw_ahead()

    def on_state(self, msg: Odometry) -> None:
        t_ns = cdr.stamp_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        noise = np.zeros(4) if self.sensor_noise is None else self.sensor_noise.at(t_ns)
        names, values = list(topics.SENSOR_NOISE_NAMES), [float(v) for v in noise]
        if self.sensor_errors.active:
            source = self.delay_line.delayed(t_ns, msg)
            measured, error = erred_state(msg, source, noise + self.sensor_errors.offset_at(t_ns),
                                          self.sensor_errors)
            # recorded beside the noise: what the controller's state is off by, in all
            names += [f"{n}{topics.SENSOR_ERROR_SUFFIX}" for n in topics.SENSOR_NOISE_NAMES]
            values += [float(v) for v in error]
        else:
            measured = noisy_state(msg, noise)
        self.state_noise_pub.publish(JointState(header=msg.header, name=names, position=values))
        self.measured_pub.publish(measured)
        if self.sensor_noise is not None:
            self.sensor_noise.draw_ahead()


def main(args: list[str] | None = None) -> int:
    return run(NoiseInjectorNode, args)
