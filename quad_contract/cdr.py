"""CDR bytes of the lockstep chain's hot messages, written and read with ``struct`` (pure).

The plant, the controller and the noise injector publish and subscribe the messages
on the lockstep's critical path as serialized bytes (rclpy accepts bytes in
``publish`` and hands bytes to ``raw=True`` subscriptions). Filling and reading
rclpy's Python message objects costs more than the whole control law; one
``struct.pack`` into the standard layout does not. The wire format is unchanged:
plain CDR, little endian, the bytes rclpy's publish path writes for the same message
(alignment padding zero; tests/test_cdr.py checks every type here, against
serialize_message or, for JointState, whose serialize_message buffer ends with a few
bytes of slack, against what a publisher sends), so any ROS 2 node reads them as the
standard types they are.

Layout (XCDR1 as ROS 2 uses it): a 4-byte encapsulation header (00 01 00 00, CDR
little endian), then the fields, each aligned to its own size counted from the end of
that header; a string is a uint32 length that counts a trailing NUL, then the bytes.
Stamps are (sec, nanosec) of builtin_interfaces/Time.
"""

from __future__ import annotations

import struct
from functools import lru_cache
from typing import Sequence

ENCAPSULATION = b"\x00\x01\x00\x00"
_HEADER = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length
_ZEROS_36 = (0.0,) * 36          # a covariance left at zero


def stamp_ns(sec: int, nanosec: int) -> int:
    """A stamp's (sec, nanosec) as integer nanoseconds."""
    return sec * 1_000_000_000 + nanosec


def message_stamp_ns(data: bytes | memoryview) -> int:
    """Stamp (ns) of any serialized message whose first field is a Time, either byte order.

    True for every lockstep topic: std_msgs/Header.stamp opens Odometry, PoseStamped,
    WrenchStamped and JointState, and Clock.clock opens rosgraph_msgs/Clock. Byte 1 of
    the encapsulation header is odd for little endian.
    """
    order = "<" if data[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", data, 4)
    return stamp_ns(sec, nanosec)


def _pad(offset: int, alignment: int) -> int:
    return -offset % alignment


def _string(offset: int, text: bytes) -> tuple[str, int]:
    """struct code for a string field starting at a 4-aligned offset, and the offset after it."""
    size = len(text) + 1
    return f"I{size}s", offset + 4 + size


@lru_cache(maxsize=None)
def _wrench_struct(frame: bytes) -> struct.Struct:
    code, end = _string(8, frame)
    return struct.Struct(f"<4siI{code}{_pad(end, 8)}x6d")


@lru_cache(maxsize=None)
def _pose_stamped_struct(frame: bytes) -> struct.Struct:
    code, end = _string(8, frame)
    return struct.Struct(f"<4siI{code}{_pad(end, 8)}x7d")


@lru_cache(maxsize=None)
def _vector3_stamped_struct(frame: bytes) -> struct.Struct:
    code, end = _string(8, frame)
    return struct.Struct(f"<4siI{code}{_pad(end, 8)}x3d")


@lru_cache(maxsize=None)
def _odometry_struct(frame: bytes, child: bytes) -> struct.Struct:
    code1, end = _string(8, frame)
    pad1 = _pad(end, 4)
    code2, end = _string(end + pad1, child)
    return struct.Struct(f"<4siI{code1}{pad1}x{code2}{_pad(end, 8)}x85d")


def _body_offset(data: bytes, strings: int) -> tuple[int, int, bytes, int]:
    """(sec, nanosec, frame_id, offset of the first field after the header's strings)."""
    sec, nanosec, size = _HEADER.unpack_from(data, 4)
    frame = bytes(data[16:16 + size - 1])
    offset = 12 + size  # payload offset, counted after the encapsulation header
    for _ in range(strings - 1):
        offset += _pad(offset, 4)
        (size,) = struct.unpack_from("<I", data, 4 + offset)
        offset += 4 + size
    return sec, nanosec, frame, 4 + offset + _pad(offset, 8)


def _check(data: bytes) -> None:
    if data[:2] != ENCAPSULATION[:2]:
        raise ValueError(f"not little-endian plain CDR: encapsulation {bytes(data[:4]).hex()}")


_CLOCK = struct.Struct("<4siI")


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _CLOCK.pack(ENCAPSULATION, sec, nanosec)


def encode_wrench(sec: int, nanosec: int, frame: bytes, u: Sequence[float]) -> bytes:
    """geometry_msgs/WrenchStamped with force.z = u[0], torque = u[1:4], the rest 0."""
    s = _wrench_struct(frame)
    return s.pack(ENCAPSULATION, sec, nanosec, len(frame) + 1, frame,
                  0.0, 0.0, float(u[0]), float(u[1]), float(u[2]), float(u[3]))


def decode_wrench(data: bytes) -> tuple[int, int, bytes, tuple[float, ...]]:
    """(sec, nanosec, frame_id, (force x, y, z, torque x, y, z)) of a WrenchStamped."""
    _check(data)
    sec, nanosec, frame, offset = _body_offset(data, 1)
    return sec, nanosec, frame, struct.unpack_from("<6d", data, offset)


def encode_pose_stamped(sec: int, nanosec: int, frame: bytes, position: Sequence[float],
                        orientation: Sequence[float]) -> bytes:
    """geometry_msgs/PoseStamped; orientation is the quaternion (x, y, z, w)."""
    s = _pose_stamped_struct(frame)
    return s.pack(ENCAPSULATION, sec, nanosec, len(frame) + 1, frame, *position, *orientation)


def decode_pose_stamped(data: bytes) -> tuple[int, int, bytes, tuple[float, ...]]:
    """(sec, nanosec, frame_id, (px, py, pz, qx, qy, qz, qw)) of a PoseStamped."""
    _check(data)
    sec, nanosec, frame, offset = _body_offset(data, 1)
    return sec, nanosec, frame, struct.unpack_from("<7d", data, offset)


def encode_vector3_stamped(sec: int, nanosec: int, frame: bytes, xyz: Sequence[float]) -> bytes:
    """geometry_msgs/Vector3Stamped."""
    s = _vector3_stamped_struct(frame)
    return s.pack(ENCAPSULATION, sec, nanosec, len(frame) + 1, frame, *map(float, xyz))


def decode_vector3_stamped(data: bytes) -> tuple[int, int, bytes, tuple[float, ...]]:
    """(sec, nanosec, frame_id, (x, y, z)) of a Vector3Stamped."""
    _check(data)
    sec, nanosec, frame, offset = _body_offset(data, 1)
    return sec, nanosec, frame, struct.unpack_from("<3d", data, offset)


def encode_odometry(sec: int, nanosec: int, frame: bytes, child: bytes,
                    position: Sequence[float], orientation: Sequence[float],
                    linear: Sequence[float], angular: Sequence[float]) -> bytes:
    """nav_msgs/Odometry with zero covariances."""
    s = _odometry_struct(frame, child)
    return s.pack(ENCAPSULATION, sec, nanosec, len(frame) + 1, frame, len(child) + 1, child,
                  *position, *orientation, *_ZEROS_36, *linear, *angular, *_ZEROS_36)


def decode_odometry(data: bytes) -> tuple[int, int, tuple[float, ...], tuple[float, ...]]:
    """(sec, nanosec, pose (px, py, pz, qx, qy, qz, qw), twist (vx, vy, vz, wx, wy, wz))."""
    _check(data)
    sec, nanosec, _, offset = _body_offset(data, 2)
    pose = struct.unpack_from("<7d", data, offset)
    twist = struct.unpack_from("<6d", data, offset + 8 * (7 + 36))
    return sec, nanosec, pose, twist


@lru_cache(maxsize=None)
def _joint_state_struct(frame: bytes, names: tuple[bytes, ...], positions: int,
                        velocities: int) -> struct.Struct:
    """JointState with these names, positions and velocities of these counts, no efforts."""
    code, end = _string(8, frame)
    codes = ["<4siI", code]
    for field in ("names", *names):
        pad = _pad(end, 4)
        codes.append(f"{pad}x")
        end += pad
        if field == "names":
            codes.append("I")
            end += 4
        else:
            code, end = _string(end, field)
            codes.append(code)
    for count in (positions, velocities):  # sequence<float64>: 4-aligned count, 8-aligned values
        pad = _pad(end, 4)
        end += pad + 4
        pad8 = _pad(end, 8) if count else 0
        end += pad8 + 8 * count
        codes.append(f"{pad}xI{pad8}x{count}d")
    codes.append(f"{_pad(end, 4)}xI")  # no efforts
    return struct.Struct("".join(codes))


def encode_joint_state(sec: int, nanosec: int, frame: bytes, names: tuple[bytes, ...],
                       velocity: Sequence[float], position: Sequence[float] = ()) -> bytes:
    """sensor_msgs/JointState with names, positions (none by default) and velocities."""
    s = _joint_state_struct(frame, names, len(position), len(velocity))
    strings = [item for name in names for item in (len(name) + 1, name)]
    return s.pack(ENCAPSULATION, sec, nanosec, len(frame) + 1, frame, len(names), *strings,
                  len(position), *map(float, position), len(velocity), *map(float, velocity), 0)


def _doubles(data: bytes, offset: int) -> tuple[tuple[float, ...], int]:
    """A sequence<float64> at data offset (4-aligned count, 8-aligned values), and the end."""
    offset += _pad(offset - 4, 4)
    (count,) = struct.unpack_from("<I", data, offset)
    offset += 4
    offset += _pad(offset - 4, 8) if count else 0
    return struct.unpack_from(f"<{count}d", data, offset), offset + 8 * count


def decode_joint_state(data: bytes) -> tuple[int, int, tuple[str, ...], tuple[float, ...],
                                             tuple[float, ...], tuple[float, ...]]:
    """(sec, nanosec, names, position, velocity, effort) of a sensor_msgs/JointState."""
    _check(data)
    sec, nanosec, size = _HEADER.unpack_from(data, 4)
    offset = 16 + size  # data offset after the frame_id
    offset += _pad(offset - 4, 4)
    (count,) = struct.unpack_from("<I", data, offset)
    offset += 4
    names = []
    for _ in range(count):
        offset += _pad(offset - 4, 4)
        (size,) = struct.unpack_from("<I", data, offset)
        names.append(bytes(data[offset + 4:offset + 3 + size]).decode())
        offset += 4 + size
    position, offset = _doubles(data, offset)
    velocity, offset = _doubles(data, offset)
    effort, _ = _doubles(data, offset)
    return sec, nanosec, tuple(names), position, velocity, effort
