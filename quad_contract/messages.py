"""The contract's wrench message, built and read in one place (U1..U4 <-> WrenchStamped).

force.z = U1 (N), torque = (U2, U3, U4) (N m), body frame. The lockstep nodes use the
serialized form (quad_contract.cdr); a node that works with message objects uses wrench_msg.
"""

from __future__ import annotations

from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped

from quad_contract import cdr, topics

BODY_FRAME = topics.BODY_FRAME.encode()


def wrench_msg(stamp: Time, u: Sequence[float], frame_id: str = topics.BODY_FRAME
               ) -> WrenchStamped:
    """A WrenchStamped carrying (U1, U2, U3, U4)."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.z = float(u[0])
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(v) for v in u[1:4])
    return msg


def wrench_bytes(sec: int, nanosec: int, u: Sequence[float], frame: bytes = BODY_FRAME) -> bytes:
    """Serialized WrenchStamped carrying (U1, U2, U3, U4); every other field 0."""
    return cdr.encode_wrench(sec, nanosec, frame, u)


def wrench_from_bytes(data: bytes) -> tuple[int, int, bytes, tuple[float, float, float, float]]:
    """(sec, nanosec, frame_id, (U1, U2, U3, U4)) of a serialized WrenchStamped."""
    sec, nanosec, frame, (_, _, u1, u2, u3, u4) = cdr.decode_wrench(data)
    return sec, nanosec, frame, (u1, u2, u3, u4)
