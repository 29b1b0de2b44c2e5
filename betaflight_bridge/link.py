"""One state sample of the bench as the firmware's two packets (pure, no sockets, no rclpy).

The bridge node and benchmarks/betaflight_tune.py both go through StateLink, so what the
firmware sees is made in one place: the state packet (packets.fdm_packet, with the
acceleration from the change of world velocity between samples) and the pilot's sticks.
"""

from __future__ import annotations

from typing import Sequence

from betaflight_bridge import packets
from betaflight_bridge.pilot import Pilot
from quad_contract import frames


class StateLink:
    """The packets for each state sample, in order; origin (lat, lon, alt) for the
    virtual GPS and barometer, gravity in m/s^2."""

    def __init__(self, pilot: Pilot, origin: Sequence[float], gravity: float) -> None:
        self.pilot, self.origin, self.gravity = pilot, tuple(origin), gravity
        self.clock = packets.StateClock()
        self.last_velocity: tuple[float, ...] | None = None
        self.last_t = 0.0

    def sample(self, t: float, pose: Sequence[float], twist: Sequence[float],
               reference: tuple[float, float, float, float], stamp: float | None = None
               ) -> tuple[bytes, bytes, list[int]]:
        """(state packet, RC packet, RC channels) for the state at t s of simulated time:
        pose (x, y, z m; qx, qy, qz, qw), twist (body velocity m/s; body rates rad/s, FLU),
        reference (roll, pitch, yaw rad; altitude m). stamp: the packets' timestamp (s;
        lockstep.PacketClock's), None for the wall-clock firmware's (packets.StateClock)."""
        roll, pitch, yaw = frames.quaternion_to_euler(*pose[3:7])
        velocity = frames.body_to_world(twist[0:3], roll, pitch, yaw)
        dt = t - self.last_t
        accel = ((0.0, 0.0, 0.0) if self.last_velocity is None or dt <= 0 else
                 tuple((v - v0) / dt for v, v0 in zip(velocity, self.last_velocity)))
        self.last_velocity, self.last_t = velocity, t
        force = packets.specific_force_body(accel, roll, pitch, yaw, self.gravity)
        channels = self.pilot.channels(t, reference, (roll, pitch, yaw, pose[2], velocity[2]))
        return self.packets(twist[3:6], force, pose[3:7], velocity, pose[0:3], channels, stamp)

    def at_rest(self, stamp: float | None = None) -> tuple[bytes, bytes, list[int]]:
        """The packets of the vehicle at rest, level, before the run (1 g up: the ground)."""
        channels = self.pilot.channels(0.0, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0))
        return self.packets((0.0, 0.0, 0.0), (0.0, 0.0, self.gravity), (0.0, 0.0, 0.0, 1.0),
                            (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), channels, stamp)

    def packets(self, rates, force, q, velocity, position, channels, stamp: float | None
                ) -> tuple[bytes, bytes, list[int]]:
        stamp = self.clock.next() if stamp is None else stamp
        return (packets.fdm_packet(stamp, rates, force, q, velocity, position, self.origin),
                packets.rc_packet(stamp, channels), channels)
