"""Recorder node: writes every contract topic into the run's bag, closes it on every path.

Subscriptions are raw (serialized bytes), so nothing is deserialized on the way to
disk. The lockstep topics are not read one callback per message: their readers belong
to a second node that no executor spins, and a timer takes whatever has queued every
TAKE_PERIOD s (KEEP_ALL, so nothing queued is dropped). That turns seven wake-ups per
step of this process, which competes for the same cores as the lockstep chain, into
one per TAKE_PERIOD. When the plant reports the end on /quad/run_status, the recorder
waits until every topic holds what the report says was sent (bounded by
drain_timeout), closes the bag, writes manifest.json and exits. SIGINT/SIGTERM close
the bag too. How the run ended is decided in quad_contract/status.py.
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
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.task import Future
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosgraph_msgs.msg import Clock as ClockMsg

from metrics_recorder import derived
from quad_contract import integrity, status
from metrics_recorder.bag import BagRecorder
from quad_contract.runfolder import BAG_DIGEST, BAG_DIR, hold_run, write_manifest
from metrics_recorder.config import RECORDER_PARAMS
from quad_contract.stepping import CLOCK_MODE_PARAM, LOCKSTEP, recorder_report
from quad_contract import topics
from quad_contract.cdr import encode_clock, message_stamp_ns
from quad_contract.params import EXECUTOR_PARAM, ParamError
from quad_contract.ros import (ADOPTING_QOS, LOCKSTEP_QOS, READER_QOS, UNKNOWN_NODE,
                               DeferredSubscription, Heartbeat, declare, run)

TAKE_PERIOD = 0.01  # s of wall time between takes of the queued lockstep messages
GRAPH_LOOK_EVERY = 10  # takes between two looks at the publishers of the recorded topics
# A command stamped this far past the newest /clock taken is on another clock: a
# sim-time stamp is at most a few periods ahead of a /clock still in the queue, while a
# wall-clock or boot-time stamp is years or hours ahead.
FOREIGN_STAMP_NS = 1_000_000_000


# What every publisher of the contract offers (quad_contract.ros.LOCKSTEP_QOS), as
# rosbag2 writes it into metadata.yaml; the durations are rmw's defaults (infinite).
OFFERED_QOS = Qos(QosHistory.KEEP_LAST, LOCKSTEP_QOS.depth, QosReliability.RELIABLE,
                  QosDurability.TRANSIENT_LOCAL, QosTime(0, 0), QosTime(0, 0),
                  QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


def keep_all(qos: QoSProfile) -> QoSProfile:
    """The same reader QoS, keeping everything it has not taken yet."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=qos.reliability,
                      durability=qos.durability)


def message_class(msgtype: str):
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RecorderNode(Node):
    SPECS = RECORDER_PARAMS + [CLOCK_MODE_PARAM, EXECUTOR_PARAM]

    def __init__(self) -> None:
        super().__init__(topics.RECORDER_NODE)
        cfg = declare(self, self.SPECS)
        if not cfg["run_dir"]:
            raise ParamError("metrics_recorder: run_dir: expected a folder path, got ''")
        self.run_dir = Path(cfg["run_dir"])
        self.run_info = json.loads(cfg["run_info"])
        self.drain_timeout = cfg["drain_timeout"]
        self.clock_mode = cfg["clock_mode"]
        self.done = Future()
        self.bag: BagRecorder | None = None
        self.bag_digest: str | None = None  # of the closed bag, once it read back whole
        self.started_at = datetime.now(timezone.utc).isoformat()
        recorded = {t: topics.TYPES[t] for t in cfg["topics"]}
        recorded[topics.RUN_STATUS] = topics.TYPES[topics.RUN_STATUS]
        self.recorded = list(recorded)
        external = self.run_info.get("controller") == topics.EXTERNAL_CONTROLLER
        expected = {t: topics.PUBLISHER_OF[t] for t in recorded}
        if external:
            expected[topics.WRENCH_COMMAND] = ""  # whichever node joins, but only one
        self.sources = status.SourceCheck(expected)
        self.takes = 0
        self.end: status.EndReport | None = None
        self.end_seen_at = 0.0
        self.status = status.STATUS_INTERRUPTED
        self.contamination: list[str] = []
        self.failure = ""  # why the recorder could not go on (a full disk)
        self.clock_ns = 0  # the newest /clock taken: the bag time of a foreign-stamped command
        self.reader: Node | None = None
        self.readers: list[tuple[str, Subscription]] = []
        self.deferred: list[DeferredSubscription] = []
        self.live = hold_run(self.run_dir)  # recover refuses the run while this is open
        offered = {t: OFFERED_QOS for t in recorded if t not in topics.PX4_TYPES}
        if external:
            del offered[topics.WRENCH_COMMAND]  # the outside node's own, unknown here
        derived_types = {topic: msgtype for topic, (source, msgtype) in topics.DERIVED.items()
                         if source in recorded}
        self.bag = BagRecorder(self.run_dir / BAG_DIR, {**recorded, **derived_types}, offered)
        try:
            self._subscribe(recorded)
        except BaseException:  # e.g. an unknown message type: run() never gets the node
            self.close()
            raise

    def _subscribe(self, recorded: dict[str, str]) -> None:
        self.heartbeat = Heartbeat(self)
        self.recorded_pub = self.heartbeat.watch("pub", topics.RECORDED, self.create_publisher(
            ClockMsg, topics.RECORDED, LOCKSTEP_QOS))
        self.recorded_ns = -1  # the last /quad/recorded sent
        self.report_every_ns = topics.RECORDED_EVERY * round(
            float(self.run_info.get("control_period_s", 0.01)) * 1e9)
        self.reader = Node(f"{topics.RECORDER_NODE}_reader")  # never spun: see the docstring
        for topic, msgtype in recorded.items():
            kind = message_class(msgtype)
            if topic == topics.RUN_STATUS:
                self.heartbeat.watch("sub", topic, self.create_subscription(
                    kind, topic, self.on_status, READER_QOS, raw=True))
            elif topic in topics.OPEN_TOPICS or topic in topics.PX4_TYPES:
                # PX4's writers are BEST_EFFORT, and its inputs come from the user's node
                self.deferred.append(DeferredSubscription(
                    self.reader, kind, topic, lambda data: None, True, keep_all(ADOPTING_QOS)))
            else:
                self._add_reader(topic, self.reader.create_subscription(
                    kind, topic, lambda data: None, keep_all(READER_QOS), raw=True))
        self.create_timer(TAKE_PERIOD, self.on_take_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _add_reader(self, topic: str, sub: Subscription) -> None:
        self.readers.append((topic, sub))
        self.heartbeat.watch("sub", topic, sub)

    def make_deferred_readers(self) -> None:
        for pending in list(self.deferred):
            sub = pending.poll()
            if sub is not None:
                self._add_reader(pending.topic, sub)
                self.deferred.remove(pending)

    def take_queued(self) -> None:
        """Write every lockstep message that has arrived and not been written yet."""
        for topic, sub in self.readers:
            with sub.handle:
                # What rclpy's own executor does to take one message (Executor._take_subscription).
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    data, info = taken
                    t_ns = self.bag_time(topic, data)
                    self.bag.write(topic, t_ns, data)
                    if topic in derived.SOURCES:
                        self.bag.write(derived.SOURCES[topic], t_ns,
                                       derived.euler_message(topic, data))
                    self.sources.saw_sample(topic, info["publication_sequence_number"])

    def look_at_publishers(self) -> None:
        """Note every publisher the graph shows on each recorded topic (SourceCheck)."""
        for topic in self.recorded:
            self.sources.saw_publishers(topic, [
                (bytes(e.endpoint_gid).hex(), "" if e.node_name == UNKNOWN_NODE else e.node_name)
                for e in self.get_publishers_info_by_topic(topic)])

    def bag_time(self, topic: str, data: bytes) -> int:
        """A message's simulated stamp; outside lockstep a command may carry its sender's
        own clock (wall time), and is then filed at the newest /clock taken instead."""
        if topic in topics.PX4_TYPES:   # no header; their own clock is microseconds, any source
            return self.clock_ns
        t_ns = message_stamp_ns(data)
        if topic == topics.CLOCK:
            self.clock_ns = t_ns
        elif (topic in topics.OPEN_TOPICS and self.clock_mode != LOCKSTEP
              and t_ns > self.clock_ns + FOREIGN_STAMP_NS):
            return self.clock_ns
        return t_ns

    def on_take_timer(self) -> None:
        if self.deferred:
            self.make_deferred_readers()
        try:
            self.take_queued()
        except OSError as err:  # e.g. a full disk: end the run and say where and why
            self.fail(err)
            return
        self.takes += 1
        if self.takes % GRAPH_LOOK_EVERY == 0:
            self.look_at_publishers()
        if self.bag.counts.get(topics.STATE):
            self.heartbeat.stepping()
            self.report_recorded()
        self.check_drained()

    def report_recorded(self) -> None:
        """Tell the plant how far the bag is (its flow control, RecorderWindow)."""
        # The newest stamps, not the last: a foreign sample stamped 0 must not hold the plant.
        t_ns = recorder_report(self.bag.newest_ns.get(topics.CLOCK, -1),
                               self.bag.newest_ns[topics.STATE], self.recorded_ns,
                               self.report_every_ns)
        if t_ns is not None:
            self.recorded_ns = t_ns
            self.recorded_pub.publish(encode_clock(*divmod(t_ns, 1_000_000_000)))

    def on_status(self, data: bytes) -> None:
        msg = deserialize_message(data, DiagnosticStatus)
        self.end = status.EndReport.from_values(msg.level == DiagnosticStatus.OK, msg.message,
                                                {kv.key: kv.value for kv in msg.values})
        self.bag.write(topics.RUN_STATUS, self.end.sim_time_ns, data)
        self.end_seen_at = time.monotonic()

    def check_drained(self) -> None:
        if self.end is None or self.done.done():
            return
        expected = status.expected_counts(self.end, self.recorded, self.clock_mode)
        is_complete = status.complete(self.bag.counts, expected)
        timed_out = time.monotonic() - self.end_seen_at > self.drain_timeout
        if not (is_complete or timed_out):
            return
        self.look_at_publishers()
        self.contamination = self.sources.reasons(
            self.bag.counts, status.exact_counts(expected, self.clock_mode, self.end))
        self.status = status.run_status(self.end, is_complete, self.contamination)
        self.close()
        self.done.set_result(0 if self.status == topics.STATUS_FINISHED else 1)

    def outcome(self) -> str:
        """How the run ended, for the last lines of the log."""
        return f"run {self.status}" + (f" ({self.failure})" if self.failure else "")

    def failed_to_write(self, err: OSError) -> None:
        """The run failed because the bag could not be written: say where and why."""
        self.failure = (f"{topics.RECORDER_NODE} could not write "
                        f"{err.filename or self.bag.mcap_path}: "
                        f"{(err.strerror or str(err)).lower()}")
        self.status = topics.STATUS_FAILED

    def fail(self, err: OSError) -> None:
        """The recorder cannot go on: close what it can, say why, end the run."""
        self.failed_to_write(err)
        self.close()
        print(f"error: {self.failure}", flush=True)
        if not self.done.done():
            self.done.set_result(1)

    def close_and_read_back(self) -> None:
        """Close the bag; a run is finished only if the closed file then reads back with
        its CRCs and every message written (a full disk at the last flush, a deleted file,
        a file-size limit: each once said finished over a broken bag)."""
        try:
            self.bag.close()
        except OSError as err:   # the complete chunks on disk stay readable for recover
            problem = (f"{topics.RECORDER_NODE} could not close {err.filename or self.bag.mcap_path}"
                       f": {(err.strerror or str(err)).lower()}")
        else:
            problem = integrity.read_back_problem(self.bag.mcap_path, self.bag.written())
            if not problem:  # binds the bag to this run: a swapped bag.mcap is refused
                self.bag_digest = integrity.digest(integrity.read_mcap(self.bag.mcap_path))
        if problem:
            self.failure = self.failure or problem
            if self.status == topics.STATUS_FINISHED:
                self.status = topics.STATUS_FAILED

    def close(self) -> None:
        if self.bag is None or self.bag.closed:
            return
        try:
            if not self.failure:
                self.take_queued()  # what arrived since the last take still goes into the bag
        except OSError as err:
            self.failed_to_write(err)
        finally:
            self.close_and_read_back()
            if self.reader is not None:
                self.reader.destroy_node()
        finished = self.status == topics.STATUS_FINISHED
        manifest = {
            **self.run_info,
            "status": self.status,
            "plant_report": self.end.as_dict() if self.end else None,
            "message_counts": self.bag.counts,
            # Which node the plant waited for when it ended the run early: not for a run with
            # foreign samples, nor one the plant did not end (the recorder itself stopped:
            # what it did not take is its own loss, it named the controller).
            "silent": "" if (finished or self.contamination or self.failure or self.end is None
                             or self.clock_mode != LOCKSTEP)
            else status.silent_node(self.bag.counts, self.bag.last_ns.get(topics.STATE)),
            "ended_at_s": self.end.sim_time_ns * 1e-9 if self.end else None,
            "publishers": {t: sorted(set(seen.values()))
                           for t, seen in sorted(self.sources.publishers.items())},
            "contamination": self.contamination,
            "bag": BAG_DIR,
            BAG_DIGEST: self.bag_digest,
            "recorder_started_at": self.started_at,
            "recorder_closed_at": datetime.now(timezone.utc).isoformat(),
        }
        timing = status.timing_summary(self.end, self.clock_mode)
        if timing is not None:
            manifest["timing"] = timing
        if self.failure:
            manifest["failure"] = self.failure
        try:
            write_manifest(self.run_dir, manifest)
        except OSError as err:  # the orchestrator's early manifest stays
            print(f"error: {topics.RECORDER_NODE} could not write the manifest: {err}", flush=True)


def main(args: list[str] | None = None) -> int:
    return run(RecorderNode, args)
