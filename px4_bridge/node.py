"""PX4 adapter node: the plant behind PX4 v1.16's own ROS 2 interface (controller `px4`).

It takes the controller node's name and contract topics, and speaks to a user's PX4
offboard node (from outside the run) in px4_msgs types, on PX4's topics and QoS:

  /quad/state (Odometry, ENU/FLU)  ->  /fmu/out/vehicle_odometry (VehicleOdometry, NED/FRD,
                                       microseconds of simulated time)
  /fmu/in/vehicle_thrust_setpoint + vehicle_torque_setpoint (offboard thrust_and_torque)
  or /fmu/in/actuator_motors (offboard direct_actuator, through the OS4's rotors)
                                   ->  /quad/wrench_command (WrenchStamped, N and N m, FLU)
  /fmu/in/offboard_control_mode, /fmu/in/vehicle_command  ->  the commander
                                       (px4_bridge.commander), which answers on
                                       /fmu/out/vehicle_command_ack and reports on
                                       /fmu/out/vehicle_status_v1

Before the run it publishes the vehicle at rest, so the node can stream its heartbeat,
switch to offboard and arm; it joins the run once armed in offboard, so the plant's
first state meets an armed vehicle. Disarmed, out of offboard or failed safe, it answers
each state with zero (stopped rotors); a heartbeat lost for COM_OF_LOSS_T ends the run
failed (/quad/controller_status). In lockstep one command answers each state, made of
the setpoints that came after it; on the wall clock the newest setpoints go out as they come.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from px4_msgs.msg import (ActuatorMotors, OffboardControlMode, TimesyncStatus,
                          VehicleCommand, VehicleCommandAck, VehicleOdometry, VehicleStatus,
                          VehicleThrustSetpoint, VehicleTorqueSetpoint)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from px4_bridge import frames as px4
from px4_bridge import commander
from px4_bridge.config import P, PX4_PARAMS, RUN_DIR
from quad_contract.vehicle import VEHICLE_PARAMS, quad_params
from quad_contract.vehicle import wrench_from_rotor_speeds
from quad_contract.stepping import CLOCK_MODE_PARAM, LOCKSTEP
from quad_contract import cdr, topics
from quad_contract.messages import wrench_bytes
from quad_contract.params import EXECUTOR_PARAM
from quad_contract.ros import LOCKSTEP_QOS, READER_QOS, Heartbeat, declare, run

SPECS = PX4_PARAMS + VEHICLE_PARAMS + [CLOCK_MODE_PARAM, EXECUTOR_PARAM]
# uxrce_dds_client's QoS: its writers BEST_EFFORT + TRANSIENT_LOCAL, its readers BEST_EFFORT.
PX4_WRITER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
PX4_READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
STATUS_PERIOD = 0.2      # s: vehicle_status at 5 Hz, as PX4's bridge sends it
TIMESYNC_PERIOD = 1.0    # s
WATCH_PERIOD = 0.02      # s between two heartbeat checks
ZERO = (0.0, 0.0, 0.0, 0.0)
COMMANDS_KEPT = 50   # VehicleCommands kept one by one in the report; all are counted
PX4_SYSTEM_ID = 1


def wall() -> float:
    return time.monotonic()


class Px4AdapterNode(Node):
    SPECS = SPECS

    def __init__(self) -> None:
        super().__init__(topics.CONTROLLER_NODE)
        cfg = declare(self, self.SPECS)
        self.vehicle = quad_params(cfg)
        self.max_thrust, self.max_torque = cfg[P + "max_thrust"], cfg[P + "max_torque"]
        self.lockstep = cfg[CLOCK_MODE_PARAM.name] == LOCKSTEP
        self.run_dir = Path(cfg[RUN_DIR]) if cfg[RUN_DIR] else None
        self.commander = commander.Commander(cfg[P + "offboard_loss_timeout"])
        self.done = Future()
        self.started = wall()
        self.t_us = 0            # the newest state's simulated time, microseconds
        self.stamp = (0, 0)      # its header stamp
        self.answered = True     # the newest state has its command
        self.thrust: VehicleThrustSetpoint | None = None   # unused since the last command
        self.torque: VehicleTorqueSetpoint | None = None
        self.motors: ActuatorMotors | None = None
        self.holding_since: float | None = None  # wall time a state began to wait for a heartbeat
        self.state_arrived = wall()              # wall time the newest state came
        self.report: dict = {"clock_of_heartbeat": (
                                 "simulated in flight: a state waits up to COM_OF_LOSS_T of "
                                 "wall time for a heartbeat that is late on it; wall before"
                                 if self.lockstep else "wall (the adapter's steady clock)"),
                             "commands": [], "command_counts": {}, "states": 0,
                             "answers": 0, "zero_answers": 0}
        self.command_pub = None
        self.heartbeat = Heartbeat(self, self.waiting_for)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.odometry_pub = self.heartbeat.watch("pub", topics.PX4_ODOMETRY, self.create_publisher(
            VehicleOdometry, topics.PX4_ODOMETRY, PX4_WRITER_QOS))
        self.status_pub = self.create_publisher(VehicleStatus, topics.PX4_STATUS, PX4_WRITER_QOS)
        self.ack_pub = self.create_publisher(VehicleCommandAck, topics.PX4_COMMAND_ACK,
                                             PX4_WRITER_QOS)
        self.timesync_pub = self.create_publisher(TimesyncStatus, topics.PX4_TIMESYNC,
                                                  PX4_WRITER_QOS)
        self.controller_status_pub = self.create_publisher(
            DiagnosticStatus, topics.CONTROLLER_STATUS, LOCKSTEP_QOS)
        self.create_subscription(OffboardControlMode, topics.PX4_OFFBOARD_MODE,
                                 self.on_offboard_mode, PX4_READER_QOS)
        self.create_subscription(VehicleCommand, topics.PX4_COMMAND, self.on_command,
                                 PX4_READER_QOS)
        self.create_subscription(VehicleThrustSetpoint, topics.PX4_THRUST_SETPOINT,
                                 lambda m: self.on_setpoint("thrust", m), PX4_READER_QOS)
        self.create_subscription(VehicleTorqueSetpoint, topics.PX4_TORQUE_SETPOINT,
                                 lambda m: self.on_setpoint("torque", m), PX4_READER_QOS)
        self.create_subscription(ActuatorMotors, topics.PX4_ACTUATOR_MOTORS,
                                 lambda m: self.on_setpoint("motors", m), PX4_READER_QOS)
        self.create_timer(STATUS_PERIOD, self.publish_status, clock=steady)
        self.create_timer(TIMESYNC_PERIOD, self.publish_timesync, clock=steady)
        self.create_timer(WATCH_PERIOD, self.watch_heartbeat, clock=steady)
        self._pre_run = self.create_timer(1.0 / cfg[P + "pre_run_rate"],
                                          self.publish_at_rest, clock=steady)

    # --- PX4's side --------------------------------------------------------------------

    def publish_at_rest(self) -> None:
        """The vehicle at rest, level, at t = 0, until the run starts."""
        self.odometry_pub.publish(self.odometry((0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                                                (0.0,) * 6))

    def odometry(self, pose, twist) -> VehicleOdometry:
        position, q, velocity, rates = px4.odometry_fields(pose, twist)
        msg = VehicleOdometry(timestamp=self.t_us, timestamp_sample=self.t_us,
                              pose_frame=VehicleOdometry.POSE_FRAME_NED,
                              velocity_frame=VehicleOdometry.VELOCITY_FRAME_NED)
        msg.position, msg.q, msg.velocity, msg.angular_velocity = position, q, velocity, rates
        msg.position_variance = msg.orientation_variance = msg.velocity_variance = [0.0] * 3
        msg.quality = 100
        return msg

    def publish_status(self) -> None:
        c = self.commander
        msg = VehicleStatus(timestamp=self.t_us, arming_state=c.arming_state,
                            nav_state=c.nav_state, nav_state_user_intention=c.nav_state,
                            failsafe=bool(c.failsafe), pre_flight_checks_pass=True,
                            vehicle_type=VehicleStatus.VEHICLE_TYPE_ROTARY_WING,
                            system_type=2, system_id=PX4_SYSTEM_ID, component_id=1)
        self.status_pub.publish(msg)

    def publish_timesync(self) -> None:
        self.timesync_pub.publish(TimesyncStatus(
            timestamp=self.t_us, source_protocol=TimesyncStatus.SOURCE_PROTOCOL_DDS))

    def on_offboard_mode(self, msg: OffboardControlMode) -> None:
        self.commander.heartbeat(wall(), {name: getattr(msg, name)
                                          for name in commander.OFFBOARD_FLAGS}, self.t_us * 1e-6)
        self.join_when_armed()
        self.end_if_not_flying()
        if self.holding_since is not None:   # a state that waited for this heartbeat
            self.answer_if_ready()

    def on_command(self, msg: VehicleCommand) -> None:
        if msg.target_system not in (0, PX4_SYSTEM_ID):
            return   # for another vehicle: PX4 stays silent
        answer = self.commander.command(wall(), msg.command, msg.param1, msg.param2)
        self.ack_pub.publish(VehicleCommandAck(
            timestamp=self.t_us, command=msg.command, result=answer.result,
            target_system=msg.source_system, target_component=msg.source_component))
        counts = self.report["command_counts"]
        key = f"{msg.command}: {answer.result}"   # command: VehicleCommandAck result
        counts[key] = counts.get(key, 0) + 1
        if len(self.report["commands"]) < COMMANDS_KEPT:   # a flood made the manifest 17.5 MB
            self.report["commands"].append({
                "command": msg.command, "result": answer.result,
                "after_s": round(wall() - self.started, 3),
                **({"reason": answer.reason} if answer.reason else {})})
            if answer.reason:
                self.get_logger().warn(f"vehicle_command {msg.command}: {answer.reason}")
        self.join_when_armed()
        self.end_if_not_flying()

    def end_if_not_flying(self) -> None:
        """A vehicle that stops flying once the run has begun (a disarm, a heartbeat for
        a mode this bench has no controller for) fails the run, named: its stopped rotors
        were scored as the controller's free fall, and the run said finished."""
        why = self.commander.not_flying()
        if self.command_pub is None or not why or "stopped_flying" in self.report:
            return
        self.report["stopped_flying"] = f"t = {self.t_us * 1e-6:.3f} s: {why}"
        self.get_logger().error(why)
        self.controller_status_pub.publish(DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name="px4",
            message=f"px4 stopped flying at t = {self.t_us * 1e-6:.3f} s: {why}",
            values=[KeyValue(key=topics.CONTROLLER_STATUS_ENDS, value=topics.STATUS_FAILED)]))

    def on_setpoint(self, kind: str, msg) -> None:
        setattr(self, kind, msg)
        self.answer_if_ready()

    def watch_heartbeat(self) -> None:
        before = self.commander.failsafe
        if self.lockstep and self.command_pub is not None:
            reason = self.lost_in_simulated_time()
        else:
            reason = self.commander.check(wall())
        if reason and not before:
            self.report["failsafe"] = f"t = {self.t_us * 1e-6:.3f} s: {reason}"
            self.get_logger().error(reason)
            self.controller_status_pub.publish(DiagnosticStatus(
                level=DiagnosticStatus.ERROR, name="px4", message=f"px4 failed safe: {reason}",
                values=[KeyValue(key=topics.CONTROLLER_STATUS_ENDS, value=topics.STATUS_FAILED)]))
            self.answer_if_ready()

    def lost_in_simulated_time(self) -> str:
        """Lockstep flight: a state whose heartbeat is older than COM_OF_LOSS_T in simulated
        time waits that long in wall time for one (a node's heartbeat timer runs on the wall
        clock, and lockstep may run faster); none came: the signal is lost at that state.
        While a state waits for its setpoints longer than that, simulated time stands
        still: then the wall clock judges, as before."""
        timeout = self.commander.loss_timeout
        if self.holding_since is None:
            if not self.answered and wall() - self.state_arrived > timeout:
                return self.commander.check(wall())   # nothing moves (a frozen node)
            return self.commander.failsafe
        if wall() - self.holding_since <= timeout:
            return self.commander.failsafe
        age = self.commander.late(self.t_us * 1e-6) or 0.0
        return self.commander.fail_safe(
            f"offboard signal lost: no OffboardControlMode for {age:.2f} s of simulated time, "
            f"nor in the {timeout:g} s of wall time the state at t = {self.t_us * 1e-6:.3f} s "
            f"waited for one (COM_OF_LOSS_T {timeout:g} s)")

    # --- the run's side ----------------------------------------------------------------

    def waiting_for(self) -> dict[str, str]:
        """The heartbeat's word on why it has not joined yet (none once it has)."""
        if self.command_pub is not None:
            return {}
        return {topics.WAITING_FOR: "px4: " + self.commander.waiting_for(wall())}

    def join_when_armed(self) -> None:
        """Join the run (its contract endpoints) once armed in an offboard mode."""
        if self.command_pub is not None or self.commander.applies() is None:
            return
        self._pre_run.cancel()
        self.report["armed_after_s"] = round(wall() - self.started, 3)
        self.report["offboard_mode"] = self.commander.mode
        self.report["offboard_node"] = self.offboard_node()
        hb = self.heartbeat
        self.command_pub = hb.watch("pub", topics.WRENCH_COMMAND, self.create_publisher(
            WrenchStamped, topics.WRENCH_COMMAND, LOCKSTEP_QOS))
        hb.watch("sub", topics.STATE, self.create_subscription(
            Odometry, topics.STATE, self.on_state, READER_QOS, raw=True))
        self.get_logger().info(f"armed in offboard {self.commander.mode} by "
                               f"{self.report['offboard_node'] or 'an unnamed node'}; "
                               f"joining the run")

    def offboard_node(self) -> str:
        """The node that streams the heartbeat: the controller this run is named after."""
        names = {e.node_name for e in self.get_publishers_info_by_topic(topics.PX4_OFFBOARD_MODE)}
        return ",".join(sorted(n for n in names if n and n != "_NODE_NAME_UNKNOWN_"))

    def on_state(self, data: bytes) -> None:
        self.heartbeat.stepping()
        sec, nanosec, pose, twist = cdr.decode_odometry(data)
        self.stamp, self.t_us = (sec, nanosec), px4.to_microseconds(cdr.stamp_ns(sec, nanosec))
        self.report["states"] += 1
        self.state_arrived = wall()
        if self.lockstep:   # the answer to this state is made of setpoints that come after it
            self.thrust = self.torque = self.motors = None
        self.answered = False
        self.odometry_pub.publish(self.odometry(pose, twist))
        self.answer_if_ready()

    def answer_if_ready(self) -> None:
        """Send a command once the applied mode's setpoints are there; zero (stopped
        rotors) when nothing is applied: disarmed, not in offboard, or failed safe."""
        if self.command_pub is None or (self.answered and self.lockstep):
            return
        if self.lockstep and self.commander.late(self.t_us * 1e-6) is not None:
            self.holding_since = self.holding_since or wall()   # until one comes, or lost
            return
        self.holding_since = None
        mode = self.commander.applies()
        if mode is None:
            u = ZERO
            self.report["zero_answers"] += 1
        elif mode == commander.THRUST_AND_TORQUE and self.thrust and self.torque:
            thrust, torque = tuple(self.thrust.xyz), tuple(self.torque.xyz)
            self.thrust = self.torque = None
            if not all(math.isfinite(v) for v in thrust[2:] + torque):
                self.refuse_setpoint(f"thrust z {thrust[2]:g}, torque "
                                     f"({', '.join(f'{v:g}' for v in torque)})")
                u = ZERO   # stopped rotors answer the state, so the plant takes the run's end
            else:
                self.note_saturation(px4.setpoint_saturation(thrust, torque))
                u = px4.setpoints_to_wrench(thrust, torque, self.max_thrust, self.max_torque)
        elif mode == commander.DIRECT_ACTUATOR and self.motors:
            w = px4.motors_to_rotor_speeds(self.motors.control, self.vehicle.max_rotor_speed)
            u = tuple(float(v) for v in wrench_from_rotor_speeds(np.array(w), self.vehicle))
            self.motors = None
        else:
            return
        if not all(math.isfinite(v) for v in u):
            return   # the plant would refuse it; PX4 ignores a non-finite setpoint too
        self.command_pub.publish(wrench_bytes(*self.stamp, u))
        self.answered = True
        self.report["answers"] += 1

    def note_saturation(self, what: str) -> None:
        """Count setpoints cut to PX4's ranges; the first is kept with its values."""
        if what:
            self.report["saturated_setpoints"] = self.report.get("saturated_setpoints", 0) + 1
            self.report.setdefault("first_saturated", f"t = {self.t_us * 1e-6:.3f} s: {what}")

    def refuse_setpoint(self, values: str) -> None:
        """A non-finite setpoint: PX4 would not fly it, and the plant would wait for an
        answer that never comes (the run ended 'silent: controller'); the run fails,
        naming the values."""
        if "refused_setpoint" in self.report:
            return
        self.report["refused_setpoint"] = f"t = {self.t_us * 1e-6:.3f} s: {values}"
        self.controller_status_pub.publish(DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name="px4",
            message=f"px4: a non-finite setpoint at t = {self.t_us * 1e-6:.3f} s: {values}",
            values=[KeyValue(key=topics.CONTROLLER_STATUS_ENDS, value=topics.STATUS_FAILED)]))

    def close(self) -> None:
        """Write what the run's manifest keeps of the flight (flight_stack)."""
        if self.run_dir is None:
            return
        try:
            out = self.run_dir / "px4"
            out.mkdir(exist_ok=True)
            (out / "adapter.json").write_text(json.dumps(self.report, indent=2) + "\n")
        except OSError:
            pass


def main(args: list[str] | None = None) -> int:
    return run(Px4AdapterNode, args)


if __name__ == "__main__":
    sys.exit(main())
