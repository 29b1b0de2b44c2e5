"""The message-passing floor: Odometry -> WrenchStamped -> WrenchStamped around 3 processes.

Same message types, QoS and spin loop as the real graph, no work in the callbacks.
FORM is how the callbacks handle messages: "objects" (rclpy message objects, what a
plain rclpy relay does) or "bytes" (raw subscriptions and serialized publishing, as the
graph's lockstep nodes do; the stricter floor).

python benchmarks/relay.py {source,relay1,relay2,sink} EXECUTOR FORM STEPS   (run by bench.py)
"""

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import rclpy  # noqa: E402
import rclpy.executors  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.node import Node  # noqa: E402

from quad_contract import cdr  # noqa: E402
from quad_contract.ros import LOCKSTEP_QOS, _executor  # noqa: E402

WARMUP = 100
ZERO3, UNIT_Q = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)


def state(k: int, raw: bool):
    """The source's Odometry for step k (the step number rides in stamp.nanosec)."""
    if raw:
        return cdr.encode_odometry(0, k, b"world", b"base_link", ZERO3, UNIT_Q, ZERO3, ZERO3)
    out = Odometry()
    out.header.stamp.nanosec = k
    return out


def step_of(msg, raw: bool) -> int:
    return cdr.message_stamp_ns(msg) if raw else msg.header.stamp.nanosec


def main() -> None:
    role, executor_name, form, steps = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    raw = form == "bytes"
    rclpy.init()
    node = Node(f"relay_{role}")
    done = []
    if role == "relay1":
        pub = node.create_publisher(WrenchStamped, "/relay/command", LOCKSTEP_QOS)
        if raw:
            def answer(data):
                pub.publish(cdr.encode_wrench(0, cdr.message_stamp_ns(data), b"base_link",
                                              (0.0, 0.0, 0.0, 0.0)))
        else:
            def answer(msg):
                pub.publish(WrenchStamped(header=msg.header))
        node.create_subscription(Odometry, "/relay/state", answer, LOCKSTEP_QOS, raw=raw)
    elif role == "sink":  # a recorder stand-in: reads every topic, raw
        for topic, kind in (("/relay/state", Odometry), ("/relay/command", WrenchStamped),
                            ("/relay/applied", WrenchStamped)):
            node.create_subscription(kind, topic, lambda data: None, LOCKSTEP_QOS, raw=True)
    elif role == "relay2":
        pub = node.create_publisher(WrenchStamped, "/relay/applied", LOCKSTEP_QOS)
        node.create_subscription(WrenchStamped, "/relay/command", pub.publish, LOCKSTEP_QOS,
                                 raw=raw)
    else:
        pub = node.create_publisher(Odometry, "/relay/state", LOCKSTEP_QOS)
        marks = {}

        def on_applied(msg):
            k = step_of(msg, raw) + 1
            if k == WARMUP:
                marks["t0"] = time.perf_counter()
            if k == WARMUP + steps:
                marks["t1"] = time.perf_counter()
                done.append(True)
                return
            pub.publish(state(k, raw))

        sub = node.create_subscription(WrenchStamped, "/relay/applied", on_applied,
                                       LOCKSTEP_QOS, raw=raw)
    executor = _executor(executor_name)
    executor.add_node(node)
    started = False
    try:
        while rclpy.ok() and not done:
            if role == "source" and not started and pub.get_subscription_count() and \
                    sub.get_publisher_count():
                started = True
                pub.publish(state(0, raw))
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return
    if role == "source":
        print(json.dumps({"steps_per_s": steps / (marks["t1"] - marks["t0"])}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
