"""Watches the plant's heartbeat while a test keeps the recorder stopped.

Prints ``listening`` once subscribed (a test then starts the run in its domain, so the
watcher is there before the plant steps), ``seen K`` at the first heartbeat of a stepping
plant (step K), then one verdict:
``held at K`` (two heartbeats in a row at the same step: the plant waits for the recorder),
``ran to K`` (AHEAD steps past the first: with nothing holding it, the writers' histories
would fill), or ``ended at K``. Usage: python tests/plant_watch.py AHEAD
"""
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray

from quad_contract import topics

AHEAD = int(sys.argv[1])
seen: dict[str, int] = {}  # "first": the step of the first heartbeat seen stepping; "last"


def verdict(status) -> str | None:
    steps = int({kv.key: kv.value for kv in status.values}["steps"])
    if status.message != "stepping":
        return f"ended at {steps}" if seen else None
    said = None
    if not seen:
        seen["first"] = steps
        print(f"seen {steps}", flush=True)
    elif steps >= seen["first"] + AHEAD:
        said = f"ran to {steps}"
    elif steps == seen["last"]:
        said = f"held at {steps}"
    seen["last"] = steps
    return said


def on_heartbeat(msg: DiagnosticArray) -> None:
    for status in msg.status:
        said = verdict(status) if status.name == topics.PLANT_NODE else None
        if said:
            print(said, flush=True)
            raise SystemExit(0)


rclpy.init()
node = rclpy.create_node("plant_watch")
node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_heartbeat, 10)
print("listening", flush=True)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, SystemExit):
    pass
