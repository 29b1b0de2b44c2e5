"""Plant node: owns /clock and steps the OS4 model by the rule of its clock mode.

At step k the node publishes the state and /clock for t_k = k * control_period. Its
clock mode (quad_contract/stepping.py) decides when step k ends and which command it
applies: in lockstep the /quad/wrench_applied stamped t_k, held for one control period
(physics_step RK4 substeps); in the stepped and wallclock modes the newest command
(zero-order hold), with each step's timing on /quad/step_timing. The reference stamped
t_k is published one step ahead, since the schedule is known, so a controller already
holds it when the state arrives. After the state at t = duration has been answered it
publishes the end on /quad/run_status. A heartbeat on /diagnostics (wall time, not
recorded) tells the orchestrator what the plant matched, that it is alive and how far it is.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from quad_plant import model
from quad_plant.disturbances import make_disturbances

from quad_contract import vehicle
from quad_plant.config import PLANT_PARAMS, lockstep_counts
from quad_contract.vehicle import quad_params
from quad_contract.references import reference_signal
from quad_contract.stepping import (IGNORED, LOCKSTEP, REFUSED, STEPPED, WALLCLOCK, RecorderWindow,
                                 StepRow, make_rule)
from quad_contract import cdr, frames, topics
from quad_contract.messages import wrench_from_bytes
from quad_contract.params import EXECUTOR_PARAM
from quad_contract.ros import LOCKSTEP_QOS, READER_QOS, Heartbeat, declare, run

SPECS = PLANT_PARAMS + [EXECUTOR_PARAM]
STEADY = ClockType.STEADY_TIME


class PlantNode(Node):
    SPECS = SPECS

    def __init__(self) -> None:
        super().__init__(topics.PLANT_NODE)
        cfg = declare(self, self.SPECS)
        self.vehicle = quad_params(cfg)
        self.period_ns, self.steps, self.substeps = lockstep_counts(
            cfg["duration"], cfg["control_period"], cfg["physics_step"])
        self.physics_step = cfg["physics_step"]
        self.schedule = reference_signal(cfg)
        self.disturbances = make_disturbances(cfg, self.period_ns, self.steps, cfg["seed"])
        self.state = np.array(cfg["initial_position"] + cfg["initial_velocity"]
                              + cfg["initial_euler"] + cfg["initial_euler_rates"])
        self.rule = make_rule(cfg["clock_mode"], self.period_ns,
                              cfg["lockstep_timeout"], cfg["real_time_factor"],
                              cfg["command_wait"])
        self.max_stale_fraction = cfg["max_stale_fraction"]
        # The modes that may wait keep the recorder within a window (see RecorderWindow).
        self.window = None if self.rule.mode == WALLCLOCK else RecorderWindow(
            topics.RECORDER_WINDOW_STEPS, self.period_ns, cfg["lockstep_timeout"])
        self.limits = (cfg["divergence_tilt"], cfg["divergence_min_altitude"])
        self.diverged = ""
        self.controller_failure = ""   # a controller that ended the run failed (its words)
        self.end_message = ""
        self.k = 0  # the step of the newest state published
        self.running = False
        self.started = False

        # Every per-step message goes out serialized (quad_contract.cdr: the same bytes rclpy
        # would write, in a fraction of the time).
        self._world, self._body = topics.WORLD_FRAME.encode(), topics.BODY_FRAME.encode()
        self._rotor_names = tuple(name.encode() for name in topics.ROTOR_NAMES)
        self.heartbeat = Heartbeat(self, self.progress_values, self.progress_message,
                                   keep_alive=True)
        pub = self._publisher
        self.clock_pub = pub(ClockMsg, topics.CLOCK)
        self.reference_pub = pub(PoseStamped, topics.REFERENCE)
        self.state_pub = pub(Odometry, topics.STATE)
        self.rotor_pub = pub(JointState, topics.ROTOR_SPEEDS)
        self.status_pub = pub(DiagnosticStatus, topics.RUN_STATUS)
        self.timing_pub = None if self.rule.mode == LOCKSTEP else pub(JointState,
                                                                      topics.STEP_TIMING)
        if self.disturbances is not None:
            self.wind_pub = pub(Vector3Stamped, topics.WIND)
            self.external_pub = pub(WrenchStamped, topics.EXTERNAL_WRENCH)
        # Lockstep sends each reference one step ahead (a controller matching stamps holds
        # it before the state). A controller that takes the newest reference instead would
        # race the early one at a reference change, so the other modes send it with the state.
        self.reference_ahead = self.rule.mode == LOCKSTEP
        self.heartbeat.watch("sub", topics.WRENCH_APPLIED, self.create_subscription(
            WrenchStamped, topics.WRENCH_APPLIED, self.on_command, READER_QOS, raw=True))
        if self.window is not None:
            self.heartbeat.watch("sub", topics.RECORDED, self.create_subscription(
                ClockMsg, topics.RECORDED, self.on_recorded, READER_QOS, raw=True))
        self.create_subscription(DiagnosticStatus, topics.CONTROLLER_STATUS,
                                 self.on_controller_status, READER_QOS)
        self.create_service(Trigger, topics.PLANT_START_SERVICE, self.on_start)
        self.create_timer(0.1, self.check_silence, clock=Clock(clock_type=STEADY))

    def _publisher(self, msg_type: type, topic: str):
        return self.heartbeat.watch("pub", topic, self.create_publisher(msg_type, topic,
                                                                        LOCKSTEP_QOS))

    def on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = not self.started
        response.message = "started" if response.success else "already started"
        if response.success:
            self.started = self.running = True
            self.heartbeat.stepping()
            if self.reference_ahead:
                self.publish_reference(0)
            self.publish_state()
            self.publish_next_reference()
            self.rule.start(time.monotonic())
            if self.rule.mode != LOCKSTEP:
                # Made now, so that a wallclock tick falls on the schedule (rcl timers keep
                # a fixed rate from their creation); stepped polls for its bounded wait.
                tick = (self.rule.period_wall if self.rule.mode != STEPPED
                        else min(0.005, self.rule.command_wait / 4))
                self.create_timer(tick, self.on_tick, clock=Clock(clock_type=STEADY))
        return response

    def on_command(self, data: bytes) -> None:
        if not self.running:
            return
        sec, nanosec, _, u = wrench_from_bytes(data)
        stamp_ns = cdr.stamp_ns(sec, nanosec)
        now = time.monotonic()
        verdict = self.rule.offer(stamp_ns, u, now)
        if verdict == IGNORED:
            self.get_logger().warn(f"ignoring a command stamped {stamp_ns} ns "
                                   f"while waiting for {self.rule.k * self.period_ns} ns")
        elif verdict == REFUSED:
            self.get_logger().warn(f"refusing a command with a non-finite field: {u}",
                                   throttle_duration_sec=1.0)
        self.step_while_due(now)

    def on_controller_status(self, msg: DiagnosticStatus) -> None:
        """A controller that gave up (a flight stack disarmed or failed safe): the run ends
        diverged, or failed when the status says so."""
        if not self.running or msg.level != DiagnosticStatus.ERROR or self.ending():
            return
        ends = {kv.key: kv.value for kv in msg.values}.get(topics.CONTROLLER_STATUS_ENDS)
        if ends == topics.STATUS_FAILED:
            self.controller_failure = msg.message
        else:
            self.diverged = msg.message

    def ending(self) -> str:
        return self.diverged or self.controller_failure

    def on_recorded(self, data: bytes) -> None:
        self.window.record(cdr.message_stamp_ns(data))
        if self.running:
            self.step_while_due(time.monotonic())

    def on_tick(self) -> None:
        if self.running:
            self.step_while_due(time.monotonic())

    def step_while_due(self, now: float) -> None:
        for _ in range(self.rule.due(now)):
            if self.window is not None and not self.window.allows(self.rule.k + 1, now):
                return  # on_recorded steps on once the recorder has caught up
            self.advance(now)
            if not self.running:
                return

    def advance(self, now: float) -> None:
        """End step k with the rule's command: integrate it, or end the run after the last."""
        t_ns = self.rule.k * self.period_ns
        last = self.rule.k == self.steps or self.ending()
        u, row = self.rule.apply(now)
        if last:
            # The last state is answered like any other, so the bag ends deterministically.
            self.publish_rotor_speeds(t_ns, vehicle.rotor_speeds(u, self.vehicle))
            self.publish_timing(t_ns, row)
            self.finish(*self.verdict(t_ns))
            return
        if self.disturbances is None:   # the paper's model, exactly
            self.state, w = model.step(self.state, u, self.vehicle, self.physics_step,
                                       self.substeps)
        else:
            self.state, w = model.step_disturbed(
                self.state, u, self.vehicle, self.physics_step, self.substeps,
                *self.disturbances.at(t_ns // self.period_ns))
        self.publish_state()
        # Off the critical path from here: the state is on its way to the controller.
        self.diverged = model.divergence(self.state, *self.limits)
        self.publish_next_reference()
        self.publish_rotor_speeds(t_ns, w)
        self.publish_timing(t_ns, row)

    def verdict(self, t_ns: int) -> tuple[bytes, str]:
        """(level, message) of the end report."""
        if self.controller_failure:
            return DiagnosticStatus.ERROR, (f"{topics.STATUS_FAILED} at "
                                            f"t = {t_ns * 1e-9:.3f} s: {self.controller_failure}")
        if self.diverged:
            return DiagnosticStatus.ERROR, (f"{topics.STATUS_DIVERGED} at "
                                            f"t = {t_ns * 1e-9:.3f} s: {self.diverged}")
        stale = self.rule.end_message(self.max_stale_fraction)
        if stale:
            return DiagnosticStatus.ERROR, stale
        return DiagnosticStatus.OK, topics.STATUS_FINISHED

    def publish_state(self) -> None:
        """The state first (the controller waits for it), then /clock."""
        self.k = self.rule.k
        if not self.reference_ahead:
            self.publish_reference(self.k * self.period_ns)
        sec, nanosec = divmod(self.k * self.period_ns, 1_000_000_000)
        self.state_pub.publish(self.state_bytes(sec, nanosec))
        self.clock_pub.publish(cdr.encode_clock(sec, nanosec))
        if self.disturbances is not None:
            self.publish_disturbance(self.k, sec, nanosec)

    def publish_disturbance(self, k: int, sec: int, nanosec: int) -> None:
        """Step k's air velocity (world) and the wrench from outside at its state (body)."""
        drag, air, force, torque = self.disturbances.at(k)
        roll, pitch, yaw = (float(v) for v in self.state[6:9])
        body_force = frames.world_to_body(
            tuple(float(v) for v in model.external_force(self.state, drag, air, force)),
            roll, pitch, yaw)
        wind = Vector3Stamped()
        wind.header.stamp.sec, wind.header.stamp.nanosec = sec, nanosec
        wind.header.frame_id = topics.WORLD_FRAME
        wind.vector.x, wind.vector.y, wind.vector.z = (float(v) for v in air)
        self.wind_pub.publish(wind)
        wrench = WrenchStamped()
        wrench.header.stamp.sec, wrench.header.stamp.nanosec = sec, nanosec
        wrench.header.frame_id = topics.BODY_FRAME
        wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.force.z = body_force
        wrench.wrench.torque.x, wrench.wrench.torque.y, wrench.wrench.torque.z = (
            float(v) for v in torque)
        self.external_pub.publish(wrench)

    def publish_next_reference(self) -> None:
        """The reference for step k + 1 (lockstep only), unless the run ends at step k."""
        if self.reference_ahead and self.k < self.steps and not self.ending():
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

    def publish_timing(self, t_ns: int, row: StepRow) -> None:
        """Step k's timing quality (the held modes only; lockstep bags stay as they were)."""
        if self.timing_pub is None:
            return
        msg = JointState(name=list(topics.STEP_TIMING_NAMES),
                         position=[float(row.commands_received), row.command_age,
                                   float(row.stale), row.lateness])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        msg.header.frame_id = topics.BODY_FRAME
        self.timing_pub.publish(msg)

    def check_silence(self) -> None:
        if not self.running:
            return
        now = time.monotonic()
        if self.window is not None and self.window.blocked_since is not None:
            # Waiting for the recorder, not for a command: say so, and name it.
            failure = self.window.stalled(now)
            if failure:
                self.finish(DiagnosticStatus.ERROR, failure, stalled_node=topics.RECORDER_NODE)
            return
        failure = self.rule.silence(now)
        if failure:
            self.finish(DiagnosticStatus.ERROR, failure)

    def progress_message(self) -> str:
        return "stepping" if self.running else ("ended" if self.started else "waiting")

    def progress_values(self) -> dict[str, str]:
        return {"steps": str(self.k + 1), "sim_time_ns": str(self.k * self.period_ns)}

    def report_values(self) -> list[KeyValue]:
        """The end report's values: progress, and the timing quality outside lockstep."""
        values = self.progress_values()
        totals = self.rule.totals
        if self.rule.mode != LOCKSTEP:
            values.update(clock_mode=self.rule.mode, **totals.as_values())
        elif totals.commands_refused or totals.commands_ignored:
            # Only when it happened, so that a clean lockstep bag stays as it always was.
            values.update(commands_refused=str(totals.commands_refused),
                          commands_ignored=str(totals.commands_ignored))
        return [KeyValue(key=k, value=v) for k, v in values.items()]

    def outcome(self) -> str:
        """The end report's message (or why there was none), for the last lines of the log."""
        return f"reported {self.end_message!r} after {self.k + 1} states" if self.end_message \
            else f"no end report ({self.k + 1} states published)"

    def finish(self, level: bytes, message: str, stalled_node: str = "") -> None:
        msg = DiagnosticStatus(level=level, name=self.get_name(), message=message)
        self.end_message = message
        msg.values = self.report_values()
        if stalled_node:  # the orchestrator stops at once: that node will not close the run
            msg.values.append(KeyValue(key="stalled_node", value=stalled_node))
        self.status_pub.publish(msg)
        self.running = False


def main(args: list[str] | None = None) -> int:
    return run(PlantNode, args)
