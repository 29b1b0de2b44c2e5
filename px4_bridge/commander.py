"""PX4's commander, as far as an offboard controller meets it (pure, no rclpy).

It keeps the arming state and the navigation state, answers VehicleCommand as PX4 v1.16
does for the two commands of the offboard sequence, and watches the OffboardControlMode
heartbeat: arming and the switch to offboard are refused without a fresh one, and a
heartbeat lost for COM_OF_LOSS_T while armed in offboard fails safe. Only the two
offboard modes in which the user's node is the controller exist here: there is no
estimator, no position or attitude loop, and no other flight mode.

Times are seconds on one monotonic clock chosen by the caller (the adapter's wall clock:
users' heartbeat timers run on it); in lockstep flight a heartbeat also carries the
simulated time it came at, and ``late`` judges its loss on that clock, as PX4 would.
"""

from __future__ import annotations

from dataclasses import dataclass

COM_OF_LOSS_T = 1.0              # s, PX4's default offboard-signal timeout
VEHICLE_CMD_DO_SET_MODE = 176
VEHICLE_CMD_COMPONENT_ARM_DISARM = 400
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
ARMING_STATE_DISARMED, ARMING_STATE_ARMED = 1, 2
NAVIGATION_STATE_POSCTL, NAVIGATION_STATE_OFFBOARD = 2, 14
RESULT_ACCEPTED, RESULT_TEMPORARILY_REJECTED, RESULT_DENIED, RESULT_UNSUPPORTED = 0, 1, 2, 3

THRUST_AND_TORQUE, DIRECT_ACTUATOR = "thrust_and_torque", "direct_actuator"
CONTROL_MODES = (THRUST_AND_TORQUE, DIRECT_ACTUATOR)
# OffboardControlMode's flags, highest priority first: PX4 takes the first one set.
OFFBOARD_FLAGS = ("position", "velocity", "acceleration", "attitude", "body_rate",
                  THRUST_AND_TORQUE, DIRECT_ACTUATOR)


def offboard_mode(flags: dict[str, bool]) -> str | None:
    """The mode an OffboardControlMode asks for: its first flag set, in PX4's order."""
    return next((name for name in OFFBOARD_FLAGS if flags.get(name)), None)


@dataclass
class Answer:
    """A VehicleCommandAck's result, and why (for the log)."""
    result: int
    reason: str = ""


class Commander:
    """Arming, navigation state and the offboard heartbeat of one vehicle."""

    def __init__(self, loss_timeout: float = COM_OF_LOSS_T) -> None:
        self.loss_timeout = loss_timeout
        self.armed = False
        self.nav_state = NAVIGATION_STATE_POSCTL
        self.mode: str | None = None       # the newest heartbeat's mode
        self.last_heartbeat: float | None = None
        self.last_heartbeat_sim: float | None = None   # s of simulated time it came at
        self.failsafe = ""                 # why it failed safe ('' while it has not)

    def heartbeat(self, now: float, flags: dict[str, bool], sim_now: float | None = None) -> None:
        """A heartbeat at now (the caller's clock), and at sim_now s of simulated time."""
        self.mode, self.last_heartbeat = offboard_mode(flags), now
        self.last_heartbeat_sim = sim_now

    def late(self, sim_now: float) -> float | None:
        """In offboard flight, how old the heartbeat is in simulated time when it is older
        than loss_timeout (PX4 judges COM_OF_LOSS_T on its own clock, in lockstep the
        simulated one); None while it is fresh or nothing flies."""
        if self.applies() is None or self.last_heartbeat_sim is None:
            return None
        age = sim_now - self.last_heartbeat_sim
        return age if age > self.loss_timeout else None

    def fail_safe(self, reason: str) -> str:
        """Fail safe now, for reason (the first reason stays); the reason kept."""
        self.failsafe = self.failsafe or reason
        return self.failsafe

    def signal_fresh(self, now: float) -> bool:
        """A heartbeat within loss_timeout that asks for a mode this bench has."""
        return (self.last_heartbeat is not None and now - self.last_heartbeat <= self.loss_timeout
                and self.mode in CONTROL_MODES)

    def command(self, now: float, command: int, param1: float, param2: float) -> Answer:
        """VehicleCommand: DO_SET_MODE (offboard only) and COMPONENT_ARM_DISARM."""
        if command == VEHICLE_CMD_DO_SET_MODE:
            return self._set_mode(now, param1, param2)
        if command == VEHICLE_CMD_COMPONENT_ARM_DISARM:
            return self._arm(now, param1)
        return Answer(RESULT_UNSUPPORTED, f"command {command} is not simulated here")

    def _set_mode(self, now: float, param1: float, param2: float) -> Answer:
        if int(param1) != MAV_MODE_FLAG_CUSTOM_MODE_ENABLED or int(param2) != \
                PX4_CUSTOM_MAIN_MODE_OFFBOARD:
            return Answer(RESULT_UNSUPPORTED, f"mode ({param1:g}, {param2:g}): only offboard "
                                              f"(1, 6) is simulated")
        if not self.signal_fresh(now):
            return Answer(RESULT_TEMPORARILY_REJECTED, self._why_no_signal(now))
        self.nav_state = NAVIGATION_STATE_OFFBOARD
        return Answer(RESULT_ACCEPTED)

    def _arm(self, now: float, param1: float) -> Answer:
        if param1 == 0.0:
            self.armed = False
            return Answer(RESULT_ACCEPTED)
        if param1 != 1.0:
            return Answer(RESULT_DENIED, f"arm param1 {param1:g}: 1 arms, 0 disarms")
        if not self.signal_fresh(now):
            return Answer(RESULT_TEMPORARILY_REJECTED, "arming refused: " + self._why_no_signal(now))
        self.armed = True
        return Answer(RESULT_ACCEPTED)

    def _why_no_signal(self, now: float) -> str:
        if self.last_heartbeat is None:
            return "no OffboardControlMode heartbeat yet"
        if self.mode not in CONTROL_MODES:
            return (f"the heartbeat asks for {self.mode or 'no mode'}; this bench has "
                    f"{' and '.join(CONTROL_MODES)} only")
        return f"the last OffboardControlMode heartbeat is {now - self.last_heartbeat:.2f} s old"

    def check(self, now: float) -> str:
        """Fail safe once the heartbeat is lost while armed in offboard; the reason, or ''."""
        if (not self.failsafe and self.armed and self.nav_state == NAVIGATION_STATE_OFFBOARD
                and not self.signal_fresh(now)):
            age = now - self.last_heartbeat if self.last_heartbeat is not None else float("inf")
            self.failsafe = (f"offboard signal lost: no OffboardControlMode for {age:.2f} s "
                             f"(COM_OF_LOSS_T {self.loss_timeout:g} s)")
        return self.failsafe

    def applies(self) -> str | None:
        """The mode whose setpoints drive the vehicle now; None: nothing is applied."""
        if self.armed and self.nav_state == NAVIGATION_STATE_OFFBOARD and not self.failsafe:
            return self.mode if self.mode in CONTROL_MODES else None
        return None

    def waiting_for(self, now: float) -> str:
        """Before the run: why the vehicle is not armed in offboard yet ('' once it is),
        as the orchestrator's wait for the graph names it."""
        if self.applies() is not None:
            return ""
        if self.failsafe:
            return f"failed safe: {self.failsafe}"
        if not self.signal_fresh(now):
            return f"waiting to be armed in offboard: {self._why_no_signal(now)}"
        if self.nav_state != NAVIGATION_STATE_OFFBOARD:
            return ("waiting to be armed in offboard: the heartbeat streams; no VehicleCommand "
                    "176 (offboard: 1, 6) accepted yet")
        return ("waiting to be armed in offboard: in offboard; no VehicleCommand 400 (arm: "
                "param1 1) accepted yet")

    def not_flying(self) -> str:
        """Why no setpoint drives the vehicle ('' while one does), failsafe aside: that
        has its own reason (check)."""
        if self.failsafe or self.applies() is not None:
            return ""
        if not self.armed:
            return "disarmed (VehicleCommand 400, param1 0)"
        if self.nav_state != NAVIGATION_STATE_OFFBOARD:
            return "not in offboard"
        return (f"the OffboardControlMode heartbeat asks for {self.mode or 'no mode'}; this "
                f"bench has {' and '.join(CONTROL_MODES)} only")

    @property
    def arming_state(self) -> int:
        return ARMING_STATE_ARMED if self.armed else ARMING_STATE_DISARMED
