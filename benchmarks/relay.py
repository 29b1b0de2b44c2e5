"""The message-passing floor: Odometry -> WrenchStamped -> WrenchStamped around 3 processes.

Same message types, QoS and spin loop as the real graph, no work in the callbacks.
python benchmarks/relay.py {source,relay1,relay2} EXECUTOR STEPS   (run by bench.py)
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

from quadsil.ros import LOCKSTEP_QOS, _executor  # noqa: E402

WARMUP = 100


def main() -> None:
    role, executor_name, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
    rclpy.init()
    node = Node(f"relay_{role}")
    done = []
    if role == "relay1":
        pub = node.create_publisher(WrenchStamped, "/relay/command", LOCKSTEP_QOS)
        node.create_subscription(Odometry, "/relay/state",
                                 lambda m: pub.publish(WrenchStamped(header=m.header)), LOCKSTEP_QOS)
    elif role == "sink":  # a recorder stand-in: reads every topic, raw
        for topic, kind in (("/relay/state", Odometry), ("/relay/command", WrenchStamped),
                            ("/relay/applied", WrenchStamped)):
            node.create_subscription(kind, topic, lambda data: None, LOCKSTEP_QOS, raw=True)
    elif role == "relay2":
        pub = node.create_publisher(WrenchStamped, "/relay/applied", LOCKSTEP_QOS)
        node.create_subscription(WrenchStamped, "/relay/command", pub.publish, LOCKSTEP_QOS)
    else:
        pub = node.create_publisher(Odometry, "/relay/state", LOCKSTEP_QOS)
        marks = {}

        def on_applied(msg):
            k = msg.header.stamp.nanosec + 1
            if k == WARMUP:
                marks["t0"] = time.perf_counter()
            if k == WARMUP + steps:
                marks["t1"] = time.perf_counter()
                done.append(True)
                return
            out = Odometry()
            out.header.stamp.nanosec = k
            pub.publish(out)

        sub = node.create_subscription(WrenchStamped, "/relay/applied", on_applied, LOCKSTEP_QOS)
    executor = _executor(executor_name)
    executor.add_node(node)
    started = False
    try:
        while rclpy.ok() and not done:
            if role == "source" and not started and pub.get_subscription_count() and \
                    sub.get_publisher_count():
                started = True
                pub.publish(Odometry())
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return
    if role == "source":
        print(json.dumps({"steps_per_s": steps / (marks["t1"] - marks["t0"])}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
