"""Plant node: owns /clock and steps the OS4 model in lockstep with the command path.

Lockstep rule: at step k the node publishes the state and /clock for t_k = k *
control_period, then waits for /quad/wrench_applied stamped t_k, holds it for one
control period (physics_step RK4 substeps) and moves to k + 1. The reference stamped
t_k is published one step ahead, since the schedule is known, so a controller already
holds it when the state arrives. After the state at t = duration has been answered it
publishes "finished" on /quad/run_status. A heartbeat on /diagnostics (wall time, not
recorded) tells the orchestrator the plant is alive and how far it is.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from quad_plant import model
from quad_plant.config import PLANT_PARAMS, lockstep_counts, quad_params
from quad_plant.references import StepSchedule
from quadsil import cdr, frames, topics
from quadsil.messages import wrench_from_bytes
from quadsil.ros import EXECUTOR_PARAM, LOCKSTEP_QOS, declare, run

SPECS = PLANT_PARAMS + [EXECUTOR_PARAM]


class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.PLANT_NODE)
        cfg = declare(self, SPECS)
        self.vehicle = quad_params(cfg)
        self.period_ns, self.steps, self.substeps = lockstep_counts(
            cfg["duration"], cfg["control_period"], cfg["physics_step"])
        self.physics_step = cfg["physics_step"]
        self.schedule = StepSchedule(cfg["reference_times"], cfg["reference_roll"],
                                     cfg["reference_pitch"], cfg["reference_yaw"],
                                     cfg["reference_altitude"])
        self.state = np.array(cfg["initial_position"] + cfg["initial_velocity"]
                              + cfg["initial_euler"] + cfg["initial_euler_rates"])
        self.timeout = cfg["lockstep_timeout"]
        self.limits = (cfg["divergence_tilt"], cfg["divergence_min_altitude"])
        self.diverged = ""
        self.k = 0
        self.running = False
        self.started = False
        self._last_progress = time.monotonic()

        # Every per-step message goes out serialized (quadsil.cdr: the same bytes rclpy
        # would write, in a fraction of the time).
        self._world, self._body = topics.WORLD_FRAME.encode(), topics.BODY_FRAME.encode()
        self._rotor_names = tuple(name.encode() for name in topics.ROTOR_NAMES)
        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, LOCKSTEP_QOS)
        self.reference_pub = self.create_publisher(PoseStamped, topics.REFERENCE, LOCKSTEP_QOS)
        self.state_pub = self.create_publisher(Odometry, topics.STATE, LOCKSTEP_QOS)
        self.rotor_pub = self.create_publisher(JointState, topics.ROTOR_SPEEDS, LOCKSTEP_QOS)
        self.status_pub = self.create_publisher(DiagnosticStatus, topics.RUN_STATUS, LOCKSTEP_QOS)
        self.heartbeat_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.create_subscription(WrenchStamped, topics.WRENCH_APPLIED, self.on_command,
                                 LOCKSTEP_QOS, raw=True)
        self.create_service(Trigger, topics.PLANT_START_SERVICE, self.on_start)
        self.create_timer(0.1, self.check_lockstep, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = not self.started
        response.message = "started" if response.success else "already started"
        if response.success:
            self.started = self.running = True
            self.publish_reference(0)
            self.publish_state()
            self.publish_next_reference()
        return response

    def on_command(self, data: bytes) -> None:
        if not self.running:
            return
        t_ns = self.k * self.period_ns
        sec, nanosec, _, u = wrench_from_bytes(data)
        stamp_ns = cdr.stamp_ns(sec, nanosec)
        if stamp_ns != t_ns:
            self.get_logger().warn(f"ignoring a command stamped {stamp_ns} ns "
                                   f"while waiting for {t_ns} ns")
            return
        if self.k == self.steps or self.diverged:
            # The last state is answered like any other, so the bag ends deterministically.
            self.publish_rotor_speeds(t_ns, model.rotor_speeds(u, self.vehicle))
            if self.diverged:
                self.finish(DiagnosticStatus.ERROR, f"{topics.STATUS_DIVERGED} at "
                            f"t = {t_ns * 1e-9:.3f} s: {self.diverged}")
            else:
                self.finish(DiagnosticStatus.OK, topics.STATUS_FINISHED)
            return
        self.state, w = model.step(self.state, u, self.vehicle, self.physics_step, self.substeps)
        self.k += 1
        self.publish_state()
        # Off the critical path from here: the state is on its way to the controller.
        self.diverged = model.divergence(self.state, *self.limits)
        self.publish_next_reference()
        self.publish_rotor_speeds(t_ns, w)

    def publish_state(self) -> None:
        """The state first (the controller waits for it), then /clock."""
        self._last_progress = time.monotonic()
        sec, nanosec = divmod(self.k * self.period_ns, 1_000_000_000)
        self.state_pub.publish(self.state_bytes(sec, nanosec))
        self.clock_pub.publish(cdr.encode_clock(sec, nanosec))

    def publish_next_reference(self) -> None:
        """The reference for step k + 1, unless the run ends at step k."""
        if self.k < self.steps and not self.diverged:
            self.publish_reference((self.k + 1) * self.period_ns)

    def publish_reference(self, t_ns: int) -> None:
        ref = self.schedule.at(t_ns)
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        self.reference_pub.publish(cdr.encode_pose_stamped(
            sec, nanosec, self._world, (0.0, 0.0, ref.altitude),
            frames.euler_to_quaternion(ref.roll, ref.pitch, ref.yaw)))

    def state_bytes(self, sec: int, nanosec: int) -> bytes:
        """Odometry: world pose, body-frame twist (REP 103), zero covariances."""
        x, y, z, vx, vy, vz, roll, pitch, yaw, droll, dpitch, dyaw = (float(v) for v in self.state)
        return cdr.encode_odometry(
            sec, nanosec, self._world, self._body, (x, y, z),
            frames.euler_to_quaternion(roll, pitch, yaw),
            frames.world_to_body((vx, vy, vz), roll, pitch, yaw),
            frames.euler_rates_to_body_rates(roll, pitch, droll, dpitch, dyaw))

    def publish_rotor_speeds(self, t_ns: int, w: np.ndarray) -> None:
        sec, nanosec = divmod(t_ns, 1_000_000_000)
        self.rotor_pub.publish(cdr.encode_joint_state(sec, nanosec, self._body,
                                                      self._rotor_names, w))

    def check_lockstep(self) -> None:
        self.publish_heartbeat()
        waited = time.monotonic() - self._last_progress
        if self.running and waited > self.timeout:
            t = self.k * self.period_ns * 1e-9
            self.finish(DiagnosticStatus.ERROR, f"{topics.STATUS_FAILED}: no command for "
                        f"t = {t:.3f} s within {self.timeout:g} s")

    def publish_heartbeat(self) -> None:
        state = "stepping" if self.running else ("ended" if self.started else "waiting")
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_name(), message=state,
                                  values=self.progress())
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.heartbeat_pub.publish(msg)

    def progress(self) -> list[KeyValue]:
        return [KeyValue(key="steps", value=str(self.k + 1)),
                KeyValue(key="sim_time_ns", value=str(self.k * self.period_ns))]

    def finish(self, level: bytes, message: str) -> None:
        msg = DiagnosticStatus(level=level, name=self.get_name(), message=message)
        msg.values = self.progress()
        self.status_pub.publish(msg)
        self.running = False


def main(args: list[str] | None = None) -> int:
    return run(PlantNode, args)
