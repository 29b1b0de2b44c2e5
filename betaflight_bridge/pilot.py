"""The bridge's pilot: the paper's references as Betaflight's RC channels (pure).

Betaflight in ANGLE mode follows a roll and a pitch angle from the sticks, a yaw *rate*
from the yaw stick, and takes the throttle stick as collective thrust: it has no
heading or altitude reference. So, honestly split (and said so in the metrics output):

- roll and pitch: the firmware's own loop; the stick is reference / angle_limit;
- yaw: the bridge's heading loop, a yaw-rate stick of yaw_gain * heading error;
- altitude: the bridge's loop on the throttle stick (PID on altitude, hover
  feed-forward, tilt compensation).

Channels, AETR (Betaflight's default ``map AETR1234``): 1 roll, 2 pitch, 3 throttle,
4 yaw, 5 AUX1 (ARM), 6 AUX2 (ANGLE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from betaflight_bridge import config
from quad_contract import frames
from betaflight_bridge.packets import RC_MAX, RC_MID, RC_MIN, stick, throttle_channel

CHANNEL_NAMES = ("roll", "pitch", "throttle", "yaw", "aux1_arm", "aux2_angle")

# Who closes each axis's loop: the metrics output and the manifest say it next to the numbers.
AXIS_LOOPS = {
    "roll": "betaflight ANGLE mode (stick = reference / angle_limit)",
    "pitch": "betaflight ANGLE mode (stick = reference / angle_limit)",
    "yaw": "bridge heading loop -> betaflight yaw rate",
    "altitude": "bridge altitude loop -> throttle stick -> betaflight mixer",
}


@dataclass
class Pilot:
    """RC channels from the newest reference and state; one call per state sample.

    angle_limit (deg), yaw_rate_max (deg/s), yaw_gain (1/s), altitude_gains (kp 1/s^2,
    ki 1/s^3, kd 1/s), hover (the throttle stick fraction that carries m g), and the
    vehicle's mass, gravity, thrust_coeff and max_rotor_speed for the thrust to stick map.
    """

    angle_limit: float
    yaw_rate_max: float
    yaw_gain: float
    altitude_gains: tuple[float, float, float]
    vehicle: dict
    arm_switch: bool = False   # AUX1: Betaflight arms only with the throttle low
    flying: bool = False       # the throttle loop runs (once armed)
    integral: float = 0.0
    last_t: float | None = field(default=None, repr=False)

    def hover_stick(self) -> float:
        v = self.vehicle
        return config.hover_throttle(v["mass"], v["gravity"], v["thrust_coeff"],
                                     v["max_rotor_speed"])

    def channels(self, t: float, reference: tuple[float, float, float, float],
                 state: tuple[float, float, float, float, float, float]) -> list[int]:
        """reference (roll, pitch, yaw rad, altitude m); state (roll, pitch, yaw rad,
        altitude m, vertical speed m/s, time s unused); t in s of simulated time."""
        roll_ref, pitch_ref, yaw_ref, z_ref = reference
        roll, pitch, yaw, z, vz = state[:5]
        limit = math.radians(self.angle_limit)
        rate = self.yaw_gain * frames.wrap_angle(yaw_ref - yaw)  # rad/s, counter-clockwise
        # Betaflight's yaw stick right turns clockwise (its yaw is minus the bench's).
        yaw_stick = -math.degrees(rate) / self.yaw_rate_max
        return [stick(roll_ref / limit), stick(pitch_ref / limit),
                throttle_channel(self.throttle(t, z_ref - z, vz, roll, pitch)),
                stick(yaw_stick), RC_MAX if self.arm_switch else RC_MIN, RC_MAX]

    def throttle(self, t: float, error: float, vz: float, roll: float, pitch: float) -> float:
        """Throttle stick fraction for the vertical acceleration the altitude PID asks for."""
        if not self.flying:
            return 0.0
        kp, ki, kd = self.altitude_gains
        dt = 0.0 if self.last_t is None else max(t - self.last_t, 0.0)
        self.last_t = t
        self.integral += error * dt
        v = self.vehicle
        accel = kp * error + ki * self.integral - kd * vz
        tilt = max(math.cos(roll) * math.cos(pitch), 0.5)
        thrust = max(v["mass"] * (v["gravity"] + accel) / tilt, 0.0)
        output = math.sqrt(thrust / (4 * v["thrust_coeff"])) / v["max_rotor_speed"]
        return config.stick_for_output(output)


def idle_channels() -> list[int]:
    """Sticks centred, throttle low, disarmed, ANGLE on: what the firmware sees at boot."""
    return [RC_MID, RC_MID, RC_MIN, RC_MID, RC_MIN, RC_MAX]
