"""Watching a live run from the orchestrator's own ROS participant: connection, the
plant's heartbeat, the end report, and the nodes' processes."""

from __future__ import annotations

import time
from quadsil.errors import RunError
from quad_contract import signals, topics
from quad_contract.status import FAILED, early_exit
from quadsil.graph import children
from quadsil.graph.topology import (OUTSIDE, OUTSIDE_WRITER_GRACE, Edge, first_missing,
                                         qos_mismatch, unmatched)


# Between two looks at the graph while the nodes connect. One look asks rmw for every
# edge's endpoints (about 10 ms of CPU); looking every 10 ms took most of a core from the
# nodes starting up, and from a flight firmware booting on the wall clock.
GRAPH_POLL_S = 0.05


class Monitor:
    """The orchestrator's own node: graph checks, the start call, and run health.

    It watches the plant's heartbeat on /diagnostics to see it advance (a few messages
    a second, where following /clock would cost every step a delivery),
    /quad/run_status to see the end, and the child processes to see one exit; it is
    the only thing that can notice a plant that stopped (e.g. SIGSTOP) or a recorder
    that never finishes.
    """

    def __init__(self, domain_id: int, node_procs: list[children.Child]) -> None:
        self.domain_id = domain_id
        self.children = node_procs
        self.last_sim_time_ns = -1
        self.last_progress = time.monotonic()
        self.ended_at: float | None = None
        self.end_ok: bool | None = None  # the end report's level: OK, or a failed end
        self.end_message = ""
        self.stalled_node = ""  # the node the plant's end report says stopped the run
        self.reports: dict[str, dict[str, str]] = {}  # node name: its newest heartbeat values

    def __enter__(self) -> "Monitor":
        import rclpy  # here, so that a bad scenario fails before rclpy's start-up cost
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from rclpy.qos import QoSProfile
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("orchestrator", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        # Deep: a node that reports only changes sends its report once, and it must not be
        # pushed out by the others' reports before this process takes it (a loaded machine).
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_heartbeat,
                                      QoSProfile(depth=1000))
        self.node.create_subscription(DiagnosticStatus, topics.RUN_STATUS, self._on_status,
                                      QoSProfile(depth=1))
        return self

    def __exit__(self, *exc) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)

    def _on_heartbeat(self, msg) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.reports[status.name] = values
            if status.name == topics.PLANT_NODE:
                t_ns = int(values.get("sim_time_ns", -1))
                if t_ns != self.last_sim_time_ns:
                    self.last_sim_time_ns, self.last_progress = t_ns, time.monotonic()

    def _on_status(self, msg) -> None:
        if self.ended_at is None:
            self.ended_at = time.monotonic()
            self.end_ok = msg.level == msg.OK
            self.end_message = msg.message
            self.stalled_node = next((kv.value for kv in msg.values
                                      if kv.key == "stalled_node"), "")

    def connect(self, edges: list[Edge], timeout: float) -> None:
        """Wait until every edge is matched from both sides, then call the plant's start.

        Ready means: every endpoint is in the graph, every one of our nodes reports each
        of its endpoints matched with every peer the graph shows (DDS matching, so the
        first sample reaches every reader), and the start service is up. A pair of
        endpoints whose QoS can never match ends the wait at once, naming both.
        """
        from std_srvs.srv import Trigger

        deadline = time.monotonic() + timeout
        client = self.node.create_client(Trigger, topics.PLANT_START_SERVICE)
        grace = OUTSIDE_WRITER_GRACE if any(OUTSIDE in e.publishers for e in edges) else 0.0
        ready_since = None
        while True:
            signals.check_interrupt()
            _fail_if_exited(self.children)
            mismatch = qos_mismatch(self.node, edges)
            if mismatch:
                raise RunError(mismatch)
            missing = (first_missing(self.node, edges) or self._unmatched(edges)
                       or ("" if client.service_is_ready() else "plant start service"))
            now = time.monotonic()
            ready_since = None if missing else (ready_since or now)
            if ready_since is not None and now - ready_since >= grace:
                break
            if time.monotonic() > deadline:
                if not any(c.name == topics.CONTROLLER_NODE for c in self.children):
                    raise RunError(f"no external controller connected within {timeout:g} s: "
                                   f"{missing} missing{self._waiting_for()}")
                raise RunError(f"graph not connected after {timeout:g} s: {missing} "
                               f"missing{self._waiting_for()}")
            self._spin_for(GRAPH_POLL_S)
        future = client.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=10.0)
        if not future.done() or not future.result().success:
            raise RunError("the plant did not accept the start request")
        self.last_progress = time.monotonic()

    def _waiting_for(self) -> str:
        """'; NODE: why' for each node whose heartbeat says why it is not ready yet."""
        return "".join(f"; {name}: {values[topics.WAITING_FOR]}" for name, values in
                       sorted(self.reports.items()) if values.get(topics.WAITING_FOR))

    def _spin_for(self, seconds: float) -> None:
        """Take callbacks (the nodes' matched reports) for seconds, then return."""
        until = time.monotonic() + seconds
        while (left := until - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=left)

    def _unmatched(self, edges: list[Edge]) -> str:
        def peers(kind: str, topic: str) -> int:
            return (self.node.count_subscribers(topic) if kind == "pub"
                    else self.node.count_publishers(topic))
        return unmatched(edges, self.reports, peers)

    def wait_for_end(self, stall_timeout: float, drain_timeout: float) -> None:
        """Until the recorder exits; raise RunError if a node dies or the run stalls."""
        [recorder] = [c for c in self.children if c.name == topics.RECORDER_NODE]
        exit_seen: tuple[float, children.Child] | None = None
        while not recorder.exited():
            self.executor.spin_once(timeout_sec=0.1)
            signals.check_interrupt()
            now = time.monotonic()
            if self.ended_at is None and exit_seen is None:
                # After the plant's end, the recorder's count decides; before it, an exit
                # fails the run unless the end report follows it (status.early_exit).
                left = [c for c in self.children if c is not recorder and c.exited()]
                exit_seen = (now, left[0]) if left else None
            if exit_seen and early_exit(now - exit_seen[0], self.end_ok) == FAILED:
                raise RunError(children.exit_text(exit_seen[1]))
            if self.ended_at is None and now - self.last_progress > stall_timeout:
                raise RunError(f"{topics.PLANT_NODE} stopped stepping at "
                               f"t = {max(self.last_sim_time_ns, 0) * 1e-9:.3f} s "
                               f"for {stall_timeout:g} s (no progress on {topics.DIAGNOSTICS})")
            if self.stalled_node == topics.RECORDER_NODE:  # it will not close the bag: why wait
                raise RunError(self.end_message)
            if self.ended_at is not None and now - self.ended_at > drain_timeout:
                raise RunError(f"{topics.RECORDER_NODE} did not close the bag within "
                               f"{drain_timeout:g} s of the end")
        if recorder.proc.returncode < 0:  # killed: the bag was never closed
            raise RunError(f"{children.exit_text(recorder)}; rebuild the bag with "
                           f"python -m metrics_recorder recover RUN_DIR")


def _fail_if_exited(node_procs: list[children.Child]) -> None:
    """Before the run starts, any exit ends it."""
    for child in node_procs:
        if child.exited():
            raise RunError(children.exit_text(child))
