"""The recordings the recorder derives from recorded messages (pure, no rclpy).

``/quad/euler`` and ``/quad/reference_euler`` (geometry_msgs/Vector3Stamped: x roll,
y pitch, z yaw, rad, Z-Y-X) are the Euler angles of each ``/quad/state`` and
``/quad/reference`` quaternion, with the source message's stamp and frame. They exist
for viewers that plot message fields (the Foxglove layout); analysis reads the
quaternions themselves.
"""

from __future__ import annotations

from quad_contract import cdr, frames, topics

SOURCES = {source: derived for derived, (source, _) in topics.DERIVED.items()}


def _quaternion(source: str, data: bytes) -> tuple[int, int, bytes, tuple[float, ...]]:
    if source == topics.STATE:
        sec, nanosec, pose, _ = cdr.decode_odometry(data)
        return sec, nanosec, topics.WORLD_FRAME.encode(), pose[3:7]
    sec, nanosec, frame, pose = cdr.decode_pose_stamped(data)
    return sec, nanosec, frame, pose[3:7]


def euler_message(source: str, data: bytes) -> bytes:
    """The Vector3Stamped of the Euler angles of a state or reference message."""
    sec, nanosec, frame, quaternion = _quaternion(source, data)
    return cdr.encode_vector3_stamped(sec, nanosec, frame,
                                      frames.quaternion_to_euler(*quaternion))
