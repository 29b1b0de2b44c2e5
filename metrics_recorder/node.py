"""Recorder node: writes every contract topic into the run's bag, closes it on every path.

Subscriptions are raw (serialized bytes), so nothing is deserialized on the way to
disk. The lockstep topics are not read one callback per message: their readers belong
to a second node that no executor spins, and a timer takes whatever has queued every
TAKE_PERIOD s (KEEP_ALL, so nothing queued is dropped). That turns seven wake-ups per
step of this process, which competes for the same cores as the lockstep chain, into
one per TAKE_PERIOD. When the plant reports the end on /quad/run_status, the recorder
waits until every lockstep topic holds all the steps (bounded by drain_timeout),
closes the bag, writes manifest.json and exits. SIGINT/SIGTERM close the bag too.
"""

from __future__ import annotations

import importlib
import json
import time
from datetime import datetime, timezone
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.subscription import Subscription
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from metrics_recorder.bag import BAG_DIR, BagRecorder, write_manifest
from metrics_recorder.config import RECORDER_PARAMS
from quadsil import topics
from quadsil.cdr import message_stamp_ns
from quadsil.params import ParamError
from quadsil.ros import EXECUTOR_PARAM, LOCKSTEP_QOS, declare, run


STATUS_INTERRUPTED = "interrupted"
STATUS_INCOMPLETE = "incomplete"
TAKE_PERIOD = 0.01  # s of wall time between takes of the queued lockstep messages
# Same as the writers' QoS, but a reader that keeps all it has not taken yet.
RECORDER_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=LOCKSTEP_QOS.reliability,
                          durability=LOCKSTEP_QOS.durability)


def message_class(msgtype: str):
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.RECORDER_NODE)
        cfg = declare(self, RECORDER_PARAMS + [EXECUTOR_PARAM])
        if not cfg["run_dir"]:
            raise ParamError("metrics_recorder: run_dir: expected a folder path, got ''")
        self.run_dir = Path(cfg["run_dir"])
        self.run_info = json.loads(cfg["run_info"])
        self.drain_timeout = cfg["drain_timeout"]
        self.done = Future()
        self.bag: BagRecorder | None = None
        self.started_at = datetime.now(timezone.utc).isoformat()
        recorded = {t: topics.TYPES[t] for t in cfg["topics"]}
        recorded[topics.RUN_STATUS] = topics.TYPES[topics.RUN_STATUS]
        self.lockstep = [t for t in recorded if t != topics.RUN_STATUS]
        self.end: dict | None = None
        self.end_seen_at = 0.0
        self.status = STATUS_INTERRUPTED
        self.reader: Node | None = None
        self.readers: list[tuple[str, Subscription]] = []
        self.bag = BagRecorder(self.run_dir / BAG_DIR, recorded)
        try:
            self._subscribe(recorded)
        except BaseException:  # e.g. an unknown message type: run() never gets the node
            self.close()
            raise

    def _subscribe(self, recorded: dict[str, str]) -> None:
        self.reader = Node(f"{topics.RECORDER_NODE}_reader")  # never spun: see the docstring
        for topic, msgtype in recorded.items():
            if topic == topics.RUN_STATUS:
                self.create_subscription(message_class(msgtype), topic, self.on_status,
                                         LOCKSTEP_QOS, raw=True)
            else:
                sub = self.reader.create_subscription(message_class(msgtype), topic,
                                                      lambda data: None, RECORDER_QOS, raw=True)
                self.readers.append((topic, sub))
        self.create_timer(TAKE_PERIOD, self.on_take_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def take_queued(self) -> None:
        """Write every lockstep message that has arrived and not been written yet."""
        for topic, sub in self.readers:
            with sub.handle:
                # What rclpy's own executor does to take one message (Executor._take_subscription).
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    data = taken[0]
                    self.bag.write(topic, message_stamp_ns(data), data)

    def on_take_timer(self) -> None:
        self.take_queued()
        self.check_drained()

    def on_status(self, data: bytes) -> None:
        msg = deserialize_message(data, DiagnosticStatus)
        values = {kv.key: kv.value for kv in msg.values}
        sim_time_ns = int(values.get("sim_time_ns", 0))
        self.bag.write(topics.RUN_STATUS, sim_time_ns, data)
        self.end = {"ok": msg.level == DiagnosticStatus.OK, "message": msg.message, "steps": int(values.get("steps", 0)),
                    "sim_time_ns": sim_time_ns}
        self.end_seen_at = time.monotonic()

    def check_drained(self) -> None:
        if self.end is None or self.done.done():
            return
        complete = all(self.bag.counts[t] >= self.end["steps"] for t in self.lockstep)
        timed_out = time.monotonic() - self.end_seen_at > self.drain_timeout
        if not (complete or timed_out):
            return
        message = self.end["message"]
        if message.startswith(topics.STATUS_DIVERGED):
            self.status = topics.STATUS_DIVERGED
        elif not self.end["ok"]:
            self.status = topics.STATUS_FAILED
        else:
            self.status = topics.STATUS_FINISHED if complete else STATUS_INCOMPLETE
        self.close()
        self.done.set_result(0 if self.status == topics.STATUS_FINISHED else 1)

    def silent_node(self) -> str:
        """Which node's step is missing: the first link of the chain behind the state."""
        states = self.bag.counts.get(topics.STATE, 0)
        for topic, node in topics.CHAIN:
            if topic in self.bag.counts and self.bag.counts[topic] < states:
                return (f"silent: {node} (no {topic} for the state at "
                        f"t = {self.bag.last_ns[topics.STATE] * 1e-9:.3f} s)")
        return ""

    def close(self) -> None:
        if self.bag is None or self.bag.closed:
            return
        try:
            self.take_queued()  # what arrived since the last take still goes into the bag
        finally:
            self.bag.close()
            if self.reader is not None:
                self.reader.destroy_node()
        write_manifest(self.run_dir, {
            **self.run_info,
            "status": self.status,
            "plant_report": self.end,
            "message_counts": self.bag.counts,
            "silent": self.silent_node() if self.status != topics.STATUS_FINISHED else "",
            "ended_at_s": self.end["sim_time_ns"] * 1e-9 if self.end else None,
            "bag": BAG_DIR,
            "recorder_started_at": self.started_at,
            "recorder_closed_at": datetime.now(timezone.utc).isoformat(),
        })


def main(args: list[str] | None = None) -> int:
    return run(RecorderNode, args)
