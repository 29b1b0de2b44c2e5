"""Timestamps of every publish and subscription callback, for benchmarks/hops.py.

Loaded by Python at start-up when this folder is on PYTHONPATH and QUADSIL_TRACE_DIR is
set (hops.py does both for one run). Each process writes QUADSIL_TRACE_DIR/PID.json:
its command line and (start ns, end ns, "pub" | "cb", topic) per event, CLOCK_MONOTONIC,
which all processes share.
"""

import atexit
import json
import os
import sys
import time

_DIR = os.environ.get("QUADSIL_TRACE_DIR")

if _DIR:
    import rclpy.node
    import rclpy.publisher

    _events: list = []
    _now = time.monotonic_ns
    _publish = rclpy.publisher.Publisher.publish
    _create_subscription = rclpy.node.Node.create_subscription
    _exit = os._exit

    def publish(self, msg):
        t0 = _now()
        _publish(self, msg)
        _events.append((t0, _now(), "pub", self.topic_name))

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        def traced(*msg):
            t0 = _now()
            callback(*msg)
            _events.append((t0, _now(), "cb", topic))
        return _create_subscription(self, msg_type, topic, traced, *args, **kwargs)

    def dump():
        with open(os.path.join(_DIR, f"{os.getpid()}.json"), "w") as f:
            json.dump({"argv": sys.argv, "events": _events}, f)

    def exit_after_dump(code):  # the nodes end with os._exit (quad_contract.signals.exit_now)
        dump()
        _exit(code)

    rclpy.publisher.Publisher.publish = publish
    rclpy.node.Node.create_subscription = create_subscription
    os._exit = exit_after_dump
    atexit.register(dump)
