"""The contract's wrench message, built and read in one place (U1..U4 <-> WrenchStamped)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped

from quadsil import topics


def wrench_msg(stamp: Time, u: Sequence[float], frame_id: str = topics.BODY_FRAME
               ) -> WrenchStamped:
    """force.z = U1 (N), torque = (U2, U3, U4) (N m), body frame."""
    return fill_wrench(WrenchStamped(), stamp, u, frame_id)


def fill_wrench(msg: WrenchStamped, stamp: Time, u: Sequence[float],
                frame_id: str = topics.BODY_FRAME) -> WrenchStamped:
    """wrench_msg into an existing message (a node reuses one per topic: publish copies)."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.z = float(u[0])
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = (float(v) for v in u[1:4])
    return msg


def wrench_vector(msg: WrenchStamped) -> np.ndarray:
    """(U1, U2, U3, U4) carried by a WrenchStamped of the contract."""
    w = msg.wrench
    return np.array([w.force.z, w.torque.x, w.torque.y, w.torque.z])
