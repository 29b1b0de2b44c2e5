"""Betaflight in lockstep with the plant: the answer packet, the packet clock, the arming
sequence and the watchdog (pure: no rclpy; the watchdog takes its socket and process as
callables).

The lockstep build (``python -m quadsil install-betaflight-lockstep``, the patch in
``betaflight_bridge/patches/``) runs on a virtual clock that moves only with the state
packets: for a state stamped tau it runs its scheduler in 25 us steps up to tau, then
sends exactly one answer (``ANSWER``) and waits, time frozen, for the next state. So the
bridge sends a state and its RC packet, takes the one answer, and sends the next.
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass
from typing import Callable

from betaflight_bridge import packets
from betaflight_bridge.firmware import FirmwareError
from betaflight_bridge.uart import arming_flags
# The answer (patch: lockstepAnswer_t), little-endian: the servo_packet's 4 floats, the
# answered state's stamp (s), armingFlags (bit 0 ARMED), the arming-disable flags,
# attitude roll, pitch, yaw (0.1 deg, as MSP_ATTITUDE), debug[8], rcCommand roll, pitch,
# yaw, throttle.
ANSWER = struct.Struct("<4fdII3h8h4f")
REST_PERIOD = 0.01      # s of firmware time between two states before the run
HOVER_SETTLE = 0.5      # s of firmware time at hover throttle after arming, before the run
ARM_TIMEOUT = 30.0      # s of firmware time from the first state to armed
DEBUG_NAMES = tuple(f"debug_{i}" for i in range(8))
RC_COMMAND_NAMES = ("rc_command_roll", "rc_command_pitch", "rc_command_yaw",
                    "rc_command_throttle")


@dataclass(frozen=True)
class Answer:
    """One answer: OS4 rotor outputs 1 to 4 in [0, 1] and what the firmware believed."""

    outputs: tuple[float, float, float, float]
    stamp: float                       # s, the answered state's
    armed: bool
    arming_disabled: tuple[str, ...]
    attitude: tuple[float, float, float]   # rad, the firmware's roll, pitch, yaw (bench frame)
    debug: tuple[int, ...]
    rc_command: tuple[float, float, float, float]


def parse_answer(data: bytes) -> Answer:
    """An answer packet (FirmwareError when it is not one: a stock build's 16 bytes)."""
    if len(data) != ANSWER.size:
        raise FirmwareError(f"a {len(data)}-byte motor packet where the lockstep build "
                            f"answers {ANSWER.size} bytes: is this the lockstep binary?")
    v = ANSWER.unpack(data)
    roll, pitch, heading = (math.radians(a / 10) for a in v[7:10])
    # The packet's attitude (packets.firmware_attitude) makes the firmware's angles the
    # bench's; its heading is in [0, 360) deg: yaw wrapped to [-pi, pi].
    yaw = math.remainder(heading, 2 * math.pi)
    return Answer(packets.motor_outputs(data), v[4], bool(v[5] & 1), tuple(arming_flags(v[6])),
                  (roll, pitch, yaw), tuple(v[10:18]), tuple(v[18:22]))


class PacketClock:
    """The stamps of the states sent to the firmware, strictly increasing (s).

    Before the run, rest states REST_PERIOD apart from REST_PERIOD; the plant's state at
    simulated time t then goes out at offset + t, with offset one rest period after the
    last rest state, so the firmware's clock runs with simulated time.
    """

    def __init__(self) -> None:
        self.last = 0.0
        self.offset: float | None = None

    def rest(self) -> float:
        if self.offset is not None:
            raise ValueError("rest states come before the run's first state")
        self.last = round(self.last + REST_PERIOD, 9)
        return self.last

    def flight(self, t: float) -> float:
        """The stamp of the plant's state at simulated time t s."""
        if self.offset is None:
            self.offset = self.last + REST_PERIOD
        stamp = self.offset + t
        if stamp <= self.last:
            raise ValueError(f"state at t = {t:.6f} s is not after the one before")
        self.last = stamp
        return stamp


@dataclass
class ArmingSequence:
    """Rest states until the firmware allows arming, then the arm switch on, then hover
    throttle for HOVER_SETTLE s of firmware time; all decided from its answers, so the
    same firmware arms at the same state every time.

    ``update`` takes each answer and says (arm switch, throttle loop on); ``ready`` once
    done. FirmwareError when it has not armed within ARM_TIMEOUT s.
    """

    states: int = 0
    armed_at: float | None = None       # s of firmware time
    switch_on_at: float | None = None
    ready: bool = False
    flags: tuple[str, ...] = ()

    def update(self, answer: Answer) -> tuple[bool, bool]:
        self.states += 1
        self.flags = answer.arming_disabled
        if self.armed_at is None:
            if answer.armed:
                self.armed_at = answer.stamp
            elif not answer.arming_disabled and self.switch_on_at is None:
                self.switch_on_at = answer.stamp
            elif answer.stamp > ARM_TIMEOUT:
                flags = ", ".join(answer.arming_disabled) or "nothing"
                raise FirmwareError(f"did not arm within {ARM_TIMEOUT:g} s of firmware time "
                                    f"(arming disabled by: {flags})")
        elif answer.stamp >= self.armed_at + HOVER_SETTLE - 1e-9:
            self.ready = True
        elif not answer.armed:
            raise FirmwareError(f"disarmed at {answer.stamp:.2f} s of firmware time, before "
                                f"the run (arming disabled by: {', '.join(self.flags) or 'nothing'})")
        return self.switch_on_at is not None, self.armed_at is not None


def await_answer(recv: Callable[[float], bytes | None], alive: Callable[[], str],
                 stamp: float, timeout: float, slice_s: float = 0.05,
                 now: Callable[[], float] | None = None) -> Answer:
    """The firmware's answer to the state stamped ``stamp``, within timeout s of wall time.

    recv(seconds) gives a packet or None when none came in that time; alive() is '' while
    the firmware runs, else what ended it ("exited with code -9"). A firmware that exits
    is named at once, one that stops answering after timeout s; an answer to another
    stamp is an error (the lockstep build answers each state once, in order).
    """
    clock = now or time.monotonic
    deadline = clock() + timeout
    while True:
        data = recv(min(slice_s, max(deadline - clock(), 0.0)))
        if data is not None:
            answer = parse_answer(data)
            if answer.stamp != stamp:
                raise FirmwareError(f"answered the state stamped {answer.stamp:.6f} s when "
                                    f"{stamp:.6f} s was due")
            return answer
        ended = alive()
        if ended:
            raise FirmwareError(f"the firmware {ended} before it answered the state "
                                f"stamped {stamp:.3f} s")
        if clock() >= deadline:
            raise FirmwareError(f"the firmware did not answer the state stamped "
                                f"{stamp:.3f} s within {timeout:g} s (wall clock)")
