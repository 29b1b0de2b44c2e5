"""Betaflight SITL's UDP packets and the frame changes between them and the bench (pure).

Layouts (Betaflight 4.6, ``src/platform/SIMULATOR/target/SITL/target.h``), little-endian:

- ``fdm_packet`` to UDP 9003, 18 doubles: timestamp (s), body rates (3, rad/s),
  linear acceleration (3, m/s^2), attitude quaternion (w, x, y, z), velocity (3, m/s),
  position (3), pressure (Pa).
- ``rc_packet`` to UDP 9004: a double timestamp (s) and 16 uint16 channels (1000-2000 us).
- ``servo_packet`` from the firmware to UDP 9002: 4 floats in [0, 1].

What ``sitl.c`` does with each field fixes the frames (tests/test_betaflight_packets.py
checks every one with known vectors):

- Rates: the gyro is set to (x, -y, -z) of the packet; Betaflight's body axes are x
  forward, y left, z up (its mixer rolls right for +x, pitches nose down for +y and
  yaws counter-clockwise for +z). So the packet carries the rates in FRD:
  ``flu_to_frd(p, q, r)`` of the bench's FLU body rates.
- Acceleration: the accelerometer is set to minus each field, and reads +1 g on z when
  level. So the packet carries minus the specific force in the body (FLU) frame: level
  and at rest it is (0, 0, -g).
- Attitude: set as it is (``imuSetAttitudeQuat``; this build has no attitude estimator,
  USE_IMU_CALC is off), but the SIMULATOR branch of ``imuComputeRotationMatrix``
  negates the matrix's r10 and r20, so the firmware's Euler angles of a quaternion
  q(roll, pitch, yaw) are (roll, -pitch, yaw). Its gyro says pitch up is nose down
  (+y left, as the bench's FLU), so the packet carries q(roll, -pitch, yaw) of the
  bench's Z-Y-X angles: then the firmware's roll, pitch and yaw are the bench's, and
  agree with its gyro (a q sent unchanged made ANGLE mode push the pitch away).
- Velocity and position feed only the virtual GPS (off unless the GPS feature is on):
  velocity in ENU (the bench's world axes: x east, y north, z up), position as
  longitude, latitude (degrees) and altitude (m), around ``origin``.
- Pressure drives the virtual barometer: the ISA pressure at the altitude.
- Motors: ``motor_speed[3]`` is Betaflight's motor 1, ``[0]`` motor 2, ``[1]`` motor 3,
  ``[2]`` motor 4. With mixer QUADP (motor 1 rear, 2 right, 3 left, 4 front) these
  are the OS4 rotors 2, 4, 3, 1 (Eq. 12: rotor 1 rear, 2 right, 3 front, 4 left).
"""

from __future__ import annotations

import math
import socket
import struct
from typing import Sequence

from quad_contract import frames
from quad_contract.frames import flu_to_frd

STATE_PORT, RC_PORT, MOTOR_PORT = 9003, 9004, 9002  # fixed in sitl.c
FDM = struct.Struct("<18d")
RC = struct.Struct("<d16H")
SERVO = struct.Struct("<4f")
RC_CHANNELS = 16
RC_MIN, RC_MID, RC_MAX = 1000, 1500, 2000

# The OS4 rotor (1 to 4) that each servo_packet field drives, under mixer QUADP.
ROTOR_OF_SERVO_FIELD = (2, 4, 3, 1)
# servo_packet field of OS4 rotor i (index i - 1).
SERVO_FIELD_OF_ROTOR = tuple(ROTOR_OF_SERVO_FIELD.index(r) for r in (1, 2, 3, 4))

SEA_LEVEL_PA = 101325.0
EARTH_RADIUS_M = 6_378_137.0  # WGS-84 equatorial, for the virtual GPS's local tangent plane

Vec3 = tuple[float, float, float]


def specific_force_body(accel_world: Sequence[float], roll: float, pitch: float, yaw: float,
                        gravity: float) -> Vec3:
    """What an accelerometer in the body measures (m/s^2, FLU): R^T (a + g e_z)."""
    return frames.world_to_body((accel_world[0], accel_world[1], accel_world[2] + gravity),
                                roll, pitch, yaw)


def isa_pressure(altitude_m: float) -> float:
    """Pa at an altitude above mean sea level (ISA troposphere), the barometer's input."""
    return SEA_LEVEL_PA * (1.0 - 2.25577e-5 * altitude_m) ** 5.25588


def geodetic(position_enu: Sequence[float], origin: Sequence[float]) -> Vec3:
    """(longitude deg, latitude deg, altitude m) of a local ENU position around origin
    (latitude deg, longitude deg, altitude m), flat earth: the virtual GPS's input."""
    lat0, lon0, alt0 = origin
    lat = lat0 + math.degrees(position_enu[1] / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(position_enu[0] / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return (lon, lat, alt0 + position_enu[2])


def firmware_attitude(q_xyzw: Sequence[float]) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) whose attitude the firmware reads as the bench's q
    (base_link into world, x y z w): q(roll, -pitch, yaw) (see above)."""
    roll, pitch, yaw = frames.quaternion_to_euler(*q_xyzw)
    x, y, z, w = frames.euler_to_quaternion(roll, -pitch, yaw)
    return (w, x, y, z)


def fdm_packet(timestamp: float, rates_flu: Sequence[float], specific_force_flu: Sequence[float],
               q_xyzw: Sequence[float], velocity_enu: Sequence[float],
               position_enu: Sequence[float], origin: Sequence[float]) -> bytes:
    """The state packet for one sample of the bench's state (units and frames above)."""
    f = specific_force_flu
    lon, lat, alt = geodetic(position_enu, origin)
    return FDM.pack(timestamp, *flu_to_frd(rates_flu), -f[0], -f[1], -f[2],
                    *firmware_attitude(q_xyzw),
                    *velocity_enu, lon, lat, alt, isa_pressure(alt))


def unpack_fdm(data: bytes) -> dict[str, tuple[float, ...]]:
    """The fields of a state packet by name (for tests and logs)."""
    v = FDM.unpack(data)
    return {"timestamp": v[0:1], "rates": v[1:4], "acceleration": v[4:7], "quaternion": v[7:11],
            "velocity": v[11:14], "position": v[14:17], "pressure": v[17:18]}


def rc_packet(timestamp: float, channels: Sequence[int]) -> bytes:
    """16 channels (missing ones at RC_MIN), each clipped to [RC_MIN, RC_MAX]."""
    padded = [min(max(int(c), RC_MIN), RC_MAX) for c in channels][:RC_CHANNELS]
    padded += [RC_MIN] * (RC_CHANNELS - len(padded))
    return RC.pack(timestamp, *padded)


def motor_outputs(data: bytes) -> tuple[float, float, float, float]:
    """A servo_packet as the outputs of OS4 rotors 1 to 4, each clipped to [0, 1]."""
    fields = SERVO.unpack(data[:SERVO.size])
    return tuple(min(max(fields[i], 0.0), 1.0) for i in SERVO_FIELD_OF_ROTOR)  # type: ignore


def outputs_to_rotor_speeds(outputs: Sequence[float], max_rotor_speed: float) -> tuple[float, ...]:
    """rad/s of each rotor for motor outputs in [0, 1]: an ESC that holds speed in
    proportion to its command (w = output * w_max), so thrust goes as output squared."""
    return tuple(u * max_rotor_speed for u in outputs)


def stick(deflection: float) -> int:
    """An RC channel (us) for a stick deflection in [-1, 1] (clipped)."""
    return round(RC_MID + 500 * min(max(deflection, -1.0), 1.0))


def throttle_channel(fraction: float) -> int:
    """An RC channel (us) for a throttle stick in [0, 1] (clipped)."""
    return round(RC_MIN + 1000 * min(max(fraction, 0.0), 1.0))


class StateClock:
    """The timestamps of the state packets: the firmware's clock follows them (sitl.c).

    sitl.c sets its clock rate (simRate) to (t_n - t_(n-1)) / (its receive time of n minus
    that of n - 1) for every step under 20 ms, one packet pair at a time. Its UDP thread
    takes queued packets in bursts when the CPU is busy, so 1 ms of stamps arriving in
    20 us made the firmware's clock run many times too fast (its PID loop reported 20-60
    ms cycles, then RXLOSS and a failsafe disarm). Stamps that advance 1 s a packet are
    never taken for a rate: simRate stays at its start value 1.0 and the firmware runs on
    the wall clock, as the plant does in the wallclock clock mode at real-time factor 1.
    """

    STEP = 1.0  # s per packet: > the 20 ms below which sitl.c estimates a rate

    def __init__(self) -> None:
        self.t = 0.0

    def next(self) -> float:
        self.t += self.STEP
        return self.t


def bind_motor_socket() -> socket.socket:
    """The UDP socket the firmware sends its motors to; one bridge per machine (its port
    is fixed), so a second one is a one-line error."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", MOTOR_PORT))
    except OSError as err:
        sock.close()
        raise OSError(err.errno, f"UDP port {MOTOR_PORT} (Betaflight's motor output) is in "
                                 f"use: another Betaflight simulation runs on this machine") from None
    return sock
