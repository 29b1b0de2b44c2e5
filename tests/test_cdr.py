"""The hand-written CDR of the hot messages equals rclpy's serializer, byte for byte.

rclpy's serialize_message leaves alignment padding uninitialised, while its publish
path (what lands in a bag) writes zeros; so every byte must either equal
serialize_message's or be padding, which must be zero, and the bytes must deserialize
to the very same message.
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from helpers.processes import in_forked_child
from quad_contract import cdr

# Every padding case: frame_id lengths 0..8 cover all alignments of what follows.
FRAMES = [b"", b"w", b"ab", b"abc", b"world", b"base_link", b"odom_frame", b"x" * 17]
rng = np.random.default_rng(3)


def assert_same_cdr(data: bytes, msg) -> None:
    reference = serialize_message(msg)
    assert len(data) == len(reference)
    assert deserialize_message(data, type(msg)) == msg
    differing = [i for i, (a, b) in enumerate(zip(data, reference)) if a != b]
    assert all(data[i] == 0 for i in differing), f"non-zero bytes at {differing}"


def _stamp():
    return int(rng.integers(0, 2**31 - 1)), int(rng.integers(0, 10**9))


def _values(n):
    return tuple(float(v) for v in rng.normal(size=n) * 10.0 ** rng.integers(-8, 4, size=n))


@pytest.mark.parametrize("frame", FRAMES)
def test_wrench_bytes_equal_rclpy(frame):
    sec, nanosec = _stamp()
    u = _values(4)
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame.decode()
    msg.wrench.force.z = u[0]
    msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z = u[1:]
    data = cdr.encode_wrench(sec, nanosec, frame, u)
    assert_same_cdr(data, msg)
    assert cdr.decode_wrench(data) == (sec, nanosec, frame, (0.0, 0.0) + u)
    # Decoding reads what others wrote too: force x and y are not assumed to be 0.
    msg.wrench.force.x, msg.wrench.force.y = 1.5, -2.5
    assert cdr.decode_wrench(serialize_message(msg))[3][:2] == (1.5, -2.5)


@pytest.mark.parametrize("frame", FRAMES)
def test_vector3_stamped_bytes_equal_rclpy(frame):
    sec, nanosec = _stamp()
    xyz = _values(3)
    msg = Vector3Stamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame.decode()
    msg.vector.x, msg.vector.y, msg.vector.z = xyz
    data = cdr.encode_vector3_stamped(sec, nanosec, frame, xyz)
    assert_same_cdr(data, msg)
    assert cdr.decode_vector3_stamped(data) == (sec, nanosec, frame, xyz)


@pytest.mark.parametrize("frame", FRAMES)
def test_pose_stamped_bytes_equal_rclpy(frame):
    sec, nanosec = _stamp()
    position, orientation = _values(3), _values(4)
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame.decode()
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = position
    q.x, q.y, q.z, q.w = orientation
    data = cdr.encode_pose_stamped(sec, nanosec, frame, position, orientation)
    assert_same_cdr(data, msg)
    assert cdr.decode_pose_stamped(data) == (sec, nanosec, frame, position + orientation)


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("child", FRAMES[:6])
def test_odometry_bytes_equal_rclpy(frame, child):
    sec, nanosec = _stamp()
    position, orientation, linear, angular = _values(3), _values(4), _values(3), _values(3)
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id, msg.child_frame_id = frame.decode(), child.decode()
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = position
    q.x, q.y, q.z, q.w = orientation
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    v.x, v.y, v.z = linear
    w.x, w.y, w.z = angular
    data = cdr.encode_odometry(sec, nanosec, frame, child, position, orientation, linear, angular)
    assert_same_cdr(data, msg)
    assert cdr.decode_odometry(data) == (sec, nanosec, position + orientation, linear + angular)
    # A state with covariances (another publisher's) decodes the same.
    msg.pose.covariance[0] = msg.twist.covariance[35] = 9.0
    assert cdr.decode_odometry(serialize_message(msg)) == cdr.decode_odometry(data)


def test_clock_bytes_equal_rclpy():
    sec, nanosec = _stamp()
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = sec, nanosec
    assert_same_cdr(cdr.encode_clock(sec, nanosec), msg)


@pytest.mark.parametrize("frame", FRAMES[:5])
@pytest.mark.parametrize("sizes", [(4, 0, 4, 0), (0, 0, 0, 0), (3, 3, 3, 3), (1, 2, 0, 5)])
def test_joint_state_decodes_what_rclpy_writes(frame, sizes):
    names, npos, nvel, neff = sizes
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = _stamp()
    msg.header.frame_id = frame.decode()
    msg.name = [f"rotor_{'x' * i}" for i in range(names)]
    msg.position, msg.velocity, msg.effort = (list(_values(n)) for n in (npos, nvel, neff))
    decoded = cdr.decode_joint_state(serialize_message(msg))
    assert decoded == (msg.header.stamp.sec, msg.header.stamp.nanosec, tuple(msg.name),
                       tuple(msg.position), tuple(msg.velocity), tuple(msg.effort))


def published_bytes(messages: list) -> list[bytes]:
    """What rclpy's publish path writes for each message object (a raw subscription's bytes).

    serialize_message is no reference for JointState: its buffer ends with the slack of
    its size estimate (4-8 bytes past the last field), which the publish path does not send.
    Its participant is made in a forked child (helpers.processes.in_forked_child).
    """
    return in_forked_child(_published_here, messages)


def _published_here(messages: list) -> list[bytes]:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    kind = type(messages[0])
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("cdr_reference", context=context)
        received: list[bytes] = []
        done = rclpy.task.Future()
        qos = QoSProfile(depth=len(messages), reliability=ReliabilityPolicy.RELIABLE)

        def on_data(data: bytes) -> None:
            received.append(data)
            if len(received) == len(messages):
                done.set_result(True)

        node.create_subscription(kind, "/cdr_reference", on_data, qos, raw=True)
        publisher = node.create_publisher(kind, "/cdr_reference", qos)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while publisher.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
        for msg in messages:
            publisher.publish(msg)
        executor.spin_until_future_complete(done, timeout_sec=10.0)
        assert done.done(), f"{len(received)} of {len(messages)} messages came back"
        return received
    finally:
        rclpy.try_shutdown(context=context)


JOINT_CASES = [(frame, names, count) for frame in FRAMES
               for names, count in [((b"rotor_1", b"rotor_2", b"rotor_3", b"rotor_4"), 4),
                                    ((), 0), ((b"a",), 1), ((b"ab", b"abcde", b""), 3),
                                    ((b"abc",), 0)]]


def test_joint_state_bytes_equal_rclpys_publish_path():
    messages, ours = [], []
    for frame, names, count in JOINT_CASES:
        sec, nanosec = _stamp()
        velocity = _values(count)
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id = frame.decode()
        msg.name = [n.decode() for n in names]
        msg.velocity = list(velocity)
        messages.append(msg)
        ours.append(cdr.encode_joint_state(sec, nanosec, frame, names, velocity))
        assert cdr.decode_joint_state(ours[-1]) == (sec, nanosec, tuple(msg.name), (), velocity, ())
        assert deserialize_message(ours[-1], JointState) == msg
    assert published_bytes(messages) == ours


def test_joint_state_with_positions_equals_rclpys_publish_path():
    messages, ours = [], []
    for frame, names, count in JOINT_CASES:
        for positions in (0, 1, count, 4):
            sec, nanosec = _stamp()
            position, velocity = _values(positions), _values(count)
            msg = JointState(name=[n.decode() for n in names], position=list(position),
                             velocity=list(velocity))
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            msg.header.frame_id = frame.decode()
            messages.append(msg)
            ours.append(cdr.encode_joint_state(sec, nanosec, frame, names, velocity, position))
            assert deserialize_message(ours[-1], JointState) == msg
            assert cdr.decode_joint_state(ours[-1])[3:5] == (position, velocity)
    assert published_bytes(messages) == ours


def test_big_endian_or_unknown_encapsulation_is_refused():
    data = bytearray(cdr.encode_wrench(1, 2, b"base_link", (1.0, 2.0, 3.0, 4.0)))
    data[1] = 0x00  # CDR big endian
    with pytest.raises(ValueError, match="encapsulation"):
        cdr.decode_wrench(bytes(data))


def test_the_stamp_of_any_lockstep_message_is_read_in_either_byte_order():
    sec, nanosec = _stamp()
    for data in (cdr.encode_clock(sec, nanosec),
                 cdr.encode_wrench(sec, nanosec, b"base_link", (1.0, 2.0, 3.0, 4.0)),
                 serialize_message(JointState(header=Header(stamp=Time(sec=sec,
                                                                       nanosec=nanosec))))):
        assert cdr.message_stamp_ns(data) == sec * 1_000_000_000 + nanosec
    big_endian = b"\x00\x00\x00\x00" + sec.to_bytes(4, "big") + nanosec.to_bytes(4, "big")
    assert cdr.message_stamp_ns(big_endian) == sec * 1_000_000_000 + nanosec
