"""Betaflight bridge node: a real flight firmware (Betaflight 4.6 SITL) in the controller's place.

It takes the controller node's name and topics, so the run's graph is the usual one:

  /quad/state (Odometry) -> fdm_packet, UDP 9003     (state, every sample)
  /quad/reference (PoseStamped) -> rc_packet, UDP 9004 (the pilot's sticks, betaflight_bridge.pilot)
  servo_packet, UDP 9002 -> rotor speeds -> Eq. 12 -> /quad/wrench_command (WrenchStamped)

so the colored noise is still added to the controller's output. It records what the
firmware saw and did: /betaflight/motor_outputs and /betaflight/rc_channels
(sensor_msgs/JointState), and says on /quad/controller_status when the firmware
disarms or fails safe, which ends the run diverged.

Before the plant starts, the bridge starts the firmware as its own child (working folder
RUN/betaflight, output in RUN/logs/betaflight.log), configures it through its CLI (the
lines and ``diff all`` in RUN/betaflight/cli.txt), feeds it a vehicle at rest until it
has calibrated, arms it and brings the throttle to hover; only then does it join the
run, so the plant's first state meets an armed firmware.

In the ``lockstep`` clock mode (the default) the firmware is the lockstep build
(betaflight_bridge.lockstep): each state goes out stamped with simulated time and the
one answer to it is the command, so a run is reproducible per seed and runs as fast as
the firmware computes. The firmware's own view (its attitude estimate, rcCommand, debug)
is recorded per state. In ``wallclock`` the stock firmware keeps its own time (see
packets.StateClock).
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState

from betaflight_bridge import config, firmware, lockstep, packets, pilot, session, uart
from betaflight_bridge.report import flight_report
from betaflight_bridge.link import StateLink
from quad_contract.vehicle import VEHICLE_PARAMS, quad_params
from quad_contract.vehicle import wrench_from_rotor_speeds
from quad_contract import cdr, frames, topics
from quad_contract.messages import wrench_bytes
from quad_contract.params import EXECUTOR_PARAM
from quad_contract.ros import LOCKSTEP_QOS, READER_QOS, Heartbeat, NodeFailure, declare, run
from quad_contract.stepping import CLOCK_MODE_PARAM, LOCKSTEP

SPECS = config.BRIDGE_PARAMS + VEHICLE_PARAMS + [CLOCK_MODE_PARAM, EXECUTOR_PARAM]
FIRMWARE_NAMES = tuple(n.encode() for n in lockstep.RC_COMMAND_NAMES + lockstep.DEBUG_NAMES)
FEED_PERIOD = 0.001   # s: the at-rest state's rate before the plant starts (the plant's own later)
POLL_PERIOD = 0.1     # s between two MSP status polls
BODY, ROTORS = topics.BODY_FRAME.encode(), tuple(n.encode() for n in topics.ROTOR_NAMES)
WORLD = topics.WORLD_FRAME.encode()
RC_NAMES = tuple(n.encode() for n in pilot.CHANNEL_NAMES)
HOVER_SETTLE = 0.5    # s at hover throttle after arming, before joining the run
BOOT_HANG = 1.5       # s after boot with no PID cycle: hung (a good boot shows one within 0.3 s)
BOOT_ATTEMPTS = 10    # under load a boot can hang or never bind its serial port, several
                      # in a row: enough attempts that a loaded machine still gets one


class BridgeNode(Node):
    SPECS = SPECS

    def __init__(self) -> None:
        super().__init__(topics.CONTROLLER_NODE)
        cfg = declare(self, self.SPECS)
        self.cfg = cfg
        self.vehicle = quad_params(cfg)
        self.lockstep = cfg[CLOCK_MODE_PARAM.name] == LOCKSTEP
        self.clock = lockstep.PacketClock()
        run_dir = Path(cfg[config.RUN_DIR] or ".")
        self.work = run_dir / "betaflight"
        self.fw = firmware.Firmware(firmware.resolve_binary(cfg[config.BINARY], self.lockstep),
                                    self.work,
                                    run_dir / "logs" / "betaflight.log",
                                    nice=cfg[config.P + "nice"],
                                    isolated=config.isolated(cfg[config.NETWORK_NAMESPACE]))
        self.pilot = pilot.Pilot(cfg[config.P + "angle_limit"], cfg[config.P + "yaw_rate_max"],
                                 cfg[config.P + "yaw_gain"],
                                 tuple(cfg[config.P + "altitude_gains"]),
                                 {k: cfg[k] for k in ("mass", "gravity", "thrust_coeff",
                                                      "max_rotor_speed")})
        self.link = StateLink(self.pilot, cfg[config.P + "origin"], self.vehicle.gravity)
        self.done = Future()
        self.stop = threading.Event()
        self.ready = threading.Event()   # armed and at hover: join the run
        self.live = threading.Event()    # the plant's first state has come
        self.feeding = threading.Event()  # a booted firmware takes the state at rest
        self.failure = ""
        self.report: dict = {"axis_loops": pilot.AXIS_LOOPS, "firmware": str(self.fw.binary),
                             "own_network_namespace": self.fw.isolated,
                             "clock": "lockstep" if self.lockstep else "wallclock"}
        self.reference = (0.0, 0.0, 0.0, 0.0)
        self.last_t = 0.0   # s, the newest state's simulated time
        self.outputs: tuple[float, ...] | None = None  # the newest motor packet, OS4 rotor order
        self.answer_delay = cfg[config.P + "answer_delay"]
        # motor: every motor packet; flight_motor: those while the plant steps
        self.counts = {"state": 0, "motor": 0, "flight_motor": 0, "commands": 0, "answered": 0}
        self.first_state_wall = self.last_state_wall = 0.0  # time.monotonic() of the states
        self.rtc: list[tuple[float, float, float]] = []  # (wall, sim, firmware) s, in flight
        self.command_pub = None
        self.waiting_for = ""   # why it is not ready yet, as the heartbeat says it
        self.heartbeat = Heartbeat(self, lambda: {topics.WAITING_FOR: self.waiting_for}
                                   if self.waiting_for else {})
        self._firmware_thread = threading.Thread(target=self.run_firmware, daemon=True)
        self._firmware_thread.start()
        self._until_ready = self.create_timer(0.01, self.join_when_ready,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    # --- the firmware's thread: bring-up, the vehicle at rest, then the status watch ---

    def run_firmware(self) -> None:
        try:
            if self.lockstep:
                self.bring_up_in_lockstep()
                # The firmware dies with the thread that started it (PR_SET_PDEATHSIG
                # follows the thread, not the process): this one waits for the end.
                self.stop.wait()
                return
            self.bring_up()
            self.watch()
        except (firmware.FirmwareError, OSError) as err:
            if not self.stop.is_set():
                # A firmware killed in the middle of an MSP request closes its port before
                # it is reaped: say what ended it, whichever of the two came first.
                ended = self.fw.ended_within(1.0) if self.live.is_set() else ""
                self.failure = (f"betaflight: the firmware {ended} in flight, at t = "
                                f"{self.last_t:.3f} s" if ended else f"betaflight: {err}")

    def bring_up(self) -> None:
        """Configure, boot and arm the firmware; a boot that hangs is tried again.

        The SITL build hangs now and then as it starts (its CLI does not answer, or its
        PID task never runs), more often on a loaded machine: each stage is retried with
        a fresh process, BOOT_ATTEMPTS times, and every retry is logged.
        """
        lines = config.cli_lines(self.cfg)
        for attempt in range(1, BOOT_ATTEMPTS + 1):
            try:
                self.configure(lines)
                if self.boot_and_arm():
                    break
                why = f"its PID loop did not start within {BOOT_HANG:g} s of its boot"
            except firmware.FirmwareError as err:
                if attempt == BOOT_ATTEMPTS or isinstance(err, firmware.FirmwareRefused):
                    raise
                why = str(err)
            self.retrying(f"{why} (attempt {attempt} of {BOOT_ATTEMPTS})")
            self.feeding.clear()
            if getattr(self, "msp", None):
                self.msp.close()
            self.fw.stop()
        else:
            raise firmware.FirmwareError(f"its PID loop did not start in {BOOT_ATTEMPTS} boots")
        armed_at = time.monotonic()
        self.pilot.flying = True   # throttle to hover, still at rest
        self.msp.ask(uart.MSP_SET_RTC, uart.rtc_payload(uart.RTC_EPOCH))
        self.report["armed_after_s"] = round(armed_at - self.fw.started_at, 3)
        if not self.stop.wait(HOVER_SETTLE):
            self.ready.set()

    def bring_up_in_lockstep(self) -> None:
        """Configure, then boot the lockstep build and arm it at rest: the same firmware
        arms at the same state every time (lockstep.ArmingSequence)."""
        lines = config.cli_lines(self.cfg)
        for attempt in range(1, BOOT_ATTEMPTS + 1):
            try:
                self.configure(lines)
                break
            except firmware.FirmwareError as err:
                if attempt == BOOT_ATTEMPTS or isinstance(err, firmware.FirmwareRefused):
                    raise
                self.retrying(f"{err} (attempt {attempt} of {BOOT_ATTEMPTS})")
                self.fw.stop()
        sequence = session.arm(self.fw, self.link, self.clock,
                               self.cfg[config.P + "answer_timeout"], self.stop)
        if sequence is None:
            return
        self.report.update(armed_at_firmware_s=sequence.armed_at, rest_states=sequence.states,
                           armed_after_s=round(time.monotonic() - self.fw.started_at, 3))
        self.ready.set()

    def retrying(self, why: str) -> None:
        """A boot failed and is tried again: logged, and said in the heartbeat."""
        self.waiting_for = f"betaflight: {why}"
        self.get_logger().warn(f"{self.waiting_for}; starting it again")

    def configure(self, lines: list[str]) -> None:
        self.report["settings"] = session.configure(self.fw, self.link, lines, self.lockstep,
                                                    self.work)

    def boot_and_arm(self) -> bool:
        """Start the configured firmware, feed it a vehicle at rest, arm it; False when it
        hung at boot (its PID task never ran: pid_cycle_us stays 0)."""
        self.fw.start()
        # States from the end of its init (its serial port is bound then): one that came
        # 0.9 s later (behind the MSP connection) left a firmware whose PID task never
        # ran; one that came during init crashed it (SIGSEGV).
        self.feeding.set()
        if not getattr(self, "feeder", None):
            self.feeder = threading.Thread(target=self.feed_at_rest, daemon=True)
            self.feeder.start()
        self.msp = self.fw.msp()
        deadline = time.monotonic() + self.cfg[config.P + "arm_timeout"]
        while not self.stop.wait(POLL_PERIOD):
            status = uart.parse_status_ex(self.msp.ask(uart.MSP_STATUS_EX))
            since_boot = time.monotonic() - self.fw.started_at
            if status.pid_cycle_us == 0 and since_boot > BOOT_HANG:
                return False
            if not status.arming_disabled:
                self.pilot.arm_switch = True
            if status.armed:
                return True
            if time.monotonic() > deadline:
                flags = ", ".join(status.arming_disabled) or "nothing"
                raise firmware.FirmwareError(f"did not arm within "
                                             f"{self.cfg[config.P + 'arm_timeout']:g} s "
                                             f"(arming disabled by: {flags})")
        return True

    def feed_at_rest(self) -> None:
        """The state at rest at FEED_PERIOD, from boot until the plant's first state."""
        next_feed = time.monotonic()
        while not self.live.is_set() and not self.stop.is_set():
            if self.feeding.is_set():
                self.send_at_rest()
                self.take_motors()
            next_feed += FEED_PERIOD
            time.sleep(max(next_feed - time.monotonic(), 0.0))

    def send_at_rest(self) -> None:
        self.send(*self.link.at_rest()[:2])

    def watch(self) -> None:
        """Poll the firmware's status; a disarm or failsafe in flight ends the run
        diverged, a firmware gone or mute (its MSP port) ends it failed (on_state)."""
        while not self.stop.wait(POLL_PERIOD):
            if self.fw.ended():
                raise firmware.FirmwareError("the firmware ended")   # run_firmware says how
            status = uart.parse_status_ex(self.msp.ask(uart.MSP_STATUS_EX))
            if self.live.is_set():  # flight only: sim time moves
                self.sample_clocks()
            if not status.armed and "disarmed" not in self.report and self.live.is_set():
                why = ", ".join(status.arming_disabled) or "no arming-disable flag"
                self.report["disarmed"] = f"t = {self.last_t:.3f} s ({why})"
                self.give_up(f"betaflight disarmed in flight at t = {self.last_t:.3f} s "
                             f"(arming disabled by: {why})")

    def sample_clocks(self) -> None:
        sim, asked = self.last_t, time.monotonic()
        firmware_s = uart.parse_rtc(self.msp.ask(uart.MSP_RTC))
        self.rtc.append(((asked + time.monotonic()) / 2, sim, firmware_s))

    def give_up(self, message: str) -> None:
        msg = DiagnosticStatus(level=DiagnosticStatus.ERROR, name="betaflight", message=message)
        self.status_pub.publish(msg)

    # --- the ROS side ----------------------------------------------------------------

    def join_when_ready(self) -> None:
        """Join the run (its contract endpoints) once the firmware is armed at hover."""
        if self.failure:   # the run's end says it: "controller exited with code 1: betaflight: ..."
            self._until_ready.cancel()
            raise NodeFailure(self.failure)
        if not self.ready.is_set():
            return
        self._until_ready.cancel()
        hb, qos = self.heartbeat, LOCKSTEP_QOS
        self.status_pub = self.create_publisher(DiagnosticStatus, topics.CONTROLLER_STATUS, qos)
        self.motors_pub = self.create_publisher(JointState, topics.FLIGHT_STACK_MOTORS, qos)
        self.rc_pub = self.create_publisher(JointState, topics.FLIGHT_STACK_RC, qos)
        if self.lockstep:
            self.attitude_pub = self.create_publisher(Vector3Stamped,
                                                      topics.FLIGHT_STACK_ATTITUDE, qos)
            self.firmware_pub = self.create_publisher(JointState, topics.FLIGHT_STACK_STATE, qos)
        self.command_pub = hb.watch("pub", topics.WRENCH_COMMAND, self.create_publisher(
            WrenchStamped, topics.WRENCH_COMMAND, qos))
        hb.watch("sub", topics.STATE, self.create_subscription(
            Odometry, topics.STATE, self.on_state_in_lockstep if self.lockstep else self.on_state,
            READER_QOS, raw=True))
        hb.watch("sub", topics.REFERENCE, self.create_subscription(
            PoseStamped, topics.REFERENCE, self.on_reference, READER_QOS, raw=True))
        self.create_subscription(DiagnosticStatus, topics.RUN_STATUS, self.on_end, READER_QOS)
        self.get_logger().info(f"betaflight armed at hover ({self.report['armed_after_s']} s "
                               f"after its start); joining the run")

    def on_reference(self, data: bytes) -> None:
        _, _, _, pose = cdr.decode_pose_stamped(data)
        self.reference = (*frames.quaternion_to_euler(*pose[3:7]), pose[2])

    def on_state(self, data: bytes) -> None:
        if self.stop.is_set():   # the run has ended: the firmware is gone
            return
        if self.failure:   # the watch found the firmware gone: no outputs held until a flip
            raise NodeFailure(self.failure)
        self.heartbeat.stepping()
        sec, nanosec, pose, twist = cdr.decode_odometry(data)
        self.last_t = cdr.stamp_ns(sec, nanosec) * 1e-9
        state, rc, channels = self.link.sample(self.last_t, pose, twist, self.reference)
        self.live.set()
        self.take_motors()   # what came before this state
        self.send(state, rc)
        # The answer to this state, not to the one before: a period less of delay.
        if self.take_motors(self.answer_delay):
            self.counts["answered"] += 1
        self.answer(sec, nanosec)
        self.last_state_wall = time.monotonic()
        self.first_state_wall = self.first_state_wall or self.last_state_wall
        self.counts["state"] += 1
        self.rc_pub.publish(cdr.encode_joint_state(sec, nanosec, b"", RC_NAMES, (), channels))

    def on_state_in_lockstep(self, data: bytes) -> None:
        """Send the state stamped with its simulated time; the firmware's one answer to it
        is the command. A firmware that dies or stops answering fails the run."""
        if self.stop.is_set():
            return
        self.heartbeat.stepping()
        sec, nanosec, pose, twist = cdr.decode_odometry(data)
        self.last_t = cdr.stamp_ns(sec, nanosec) * 1e-9
        self.live.set()
        try:
            answer, channels = session.fly_state(self.fw, self.link, self.clock, self.last_t,
                                                 pose, twist, self.reference,
                                                 self.cfg[config.P + "answer_timeout"])
        except firmware.FirmwareError as err:
            self.failure = f"betaflight: {err} (t = {self.last_t:.3f} s)"
            raise NodeFailure(self.failure) from None
        self.counts["state"] += 1
        self.counts["motor"] += 1
        self.counts["flight_motor"] += 1
        self.counts["answered"] += 1
        self.outputs = answer.outputs
        self.answer(sec, nanosec)
        self.rc_pub.publish(cdr.encode_joint_state(sec, nanosec, b"", RC_NAMES, (), channels))
        self.publish_firmware_view(sec, nanosec, answer)
        if not answer.armed and "disarmed" not in self.report:
            why = ", ".join(answer.arming_disabled) or "no arming-disable flag"
            self.report["disarmed"] = f"t = {self.last_t:.3f} s ({why})"
            self.give_up(f"betaflight disarmed in flight at t = {self.last_t:.3f} s "
                         f"(arming disabled by: {why})")

    def publish_firmware_view(self, sec: int, nanosec: int, answer: lockstep.Answer) -> None:
        """What the firmware believed at this state: its attitude, rcCommand and debug."""
        self.attitude_pub.publish(cdr.encode_vector3_stamped(sec, nanosec, WORLD,
                                                             answer.attitude))
        values = tuple(float(v) for v in answer.rc_command + answer.debug)
        self.firmware_pub.publish(cdr.encode_joint_state(sec, nanosec, b"", FIRMWARE_NAMES,
                                                         (), values))

    def take_motors(self, for_s: float = 0.0) -> bool:
        """Take the motor packets that come within for_s s (0: those already there);
        True when one came. self.outputs keeps the newest."""
        deadline = time.monotonic() + for_s
        came = False
        while (sock := self.fw.motors) is not None:   # None while the firmware restarts
            try:
                sock.settimeout(max(deadline - time.monotonic(), 0.0))
                self.outputs = packets.motor_outputs(sock.recv(64))
            except (BlockingIOError, TimeoutError):
                return came
            except OSError:   # closed at the end
                return came
            self.counts["motor"] += 1
            self.counts["flight_motor"] += self.live.is_set()
            came = True
        return came

    def answer(self, sec: int, nanosec: int) -> None:
        """The command for this state: the newest motor outputs the firmware sent (its
        answer to this state, or, when none came within answer_delay, the one before: an
        ESC holds its last value). flight_stack.states_answered counts the first kind."""
        outputs = self.outputs
        if outputs is None:
            return
        w = packets.outputs_to_rotor_speeds(outputs, self.vehicle.max_rotor_speed)
        u = wrench_from_rotor_speeds(np.array(w), self.vehicle)
        self.command_pub.publish(wrench_bytes(sec, nanosec, tuple(float(v) for v in u)))
        self.motors_pub.publish(cdr.encode_joint_state(sec, nanosec, BODY, ROTORS, w, outputs))
        self.counts["commands"] += 1

    def send(self, state: bytes, rc: bytes) -> None:
        self.fw.send(state, rc)

    def on_end(self, msg: DiagnosticStatus) -> None:
        """The run has ended: the firmware stops, the report is written. The node itself
        waits to be stopped, as every node but the recorder does (one that exits first
        fails the run)."""
        self.finish()

    def outcome(self) -> str:
        return self.failure or (f"{self.counts['state']} states sent, {self.counts['motor']} "
                                f"motor packets, {self.counts['commands']} commands")

    def close(self) -> None:
        self.finish()

    def finish(self) -> None:
        """Stop the threads and the firmware; write what the run's manifest keeps of it."""
        if self.stop.is_set():
            return
        self.stop.set()
        self._firmware_thread.join(timeout=2.0)
        self.fw.stop()   # its sockets too
        self.report.update(flight_report(self.counts, self.last_state_wall - self.first_state_wall,
                                         self.rtc))
        if self.failure:
            self.report["failure"] = self.failure
        try:
            (self.work / "bridge.json").write_text(json.dumps(self.report, indent=2) + "\n")
        except OSError:
            pass


def main(args: list[str] | None = None) -> int:
    return run(BridgeNode, args)
