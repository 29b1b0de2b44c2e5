"""rclpy helpers shared by every node: QoS, parameters, stamps and the main loop."""

from __future__ import annotations

import importlib
import os
import resource
import sys
import time
from typing import Any, Callable, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from quad_contract import topics

from quad_contract import shm, signals
from quad_contract.params import Param, ParamError

__all__ = ["LOCKSTEP_QOS", "READER_QOS", "DeferredSubscription", "Heartbeat",
           "NodeFailure", "declare", "run"]


class NodeFailure(RuntimeError):
    """A node cannot go on; run() prints the one-line message as ``error: ...`` and exits 1."""


# Every publisher of the contract: the strongest offer (reliable, transient-local), which
# every reader matches, whatever it asks for: rclpy's default profile, sensor data, or this.
# The depth bounds what a writer keeps for a reader that is behind.
LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Every reader of the contract: volatile, so it also matches a volatile writer (rclpy's
# default), reliable so no step is lost. Nothing is published before every reader has
# matched (the orchestrator waits for the nodes' match reports), so volatile loses nothing.
READER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Readers of topics that a node from outside publishes (an external controller, a flight
# stack): the publisher's own reliability, so a BEST_EFFORT one matches too.
ADOPTING_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.BEST_AVAILABLE,
    durability=DurabilityPolicy.VOLATILE,
)
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's node name of an endpoint not yet matched to its node
HEARTBEAT_PERIOD = 0.1  # s of wall time between the plant's /diagnostics reports while stepping
# s between every node's reports until the run steps: at 0.01 s, four nodes sent the
# orchestrator 400 reports a second, which took most of a core while they started.
CONNECT_PERIOD = 0.05


# s: the longest an idle node waits in its executor before it sees a signal's flag (a
# Python handler runs only once the main thread is back from the executor's wait). The
# orchestrator stops the idle nodes at every run's end: 0.1 s made that stop 0.11 s
# instead of 0.03 s; during stepping the executor returns at every message anyway.
SIGNAL_LATENCY = 0.02


def declare(node: Node, specs: Sequence[Param]) -> dict[str, Any]:
    """Declare each spec as a ROS parameter and return the checked values."""
    values = {}
    for spec in specs:
        descriptor = ParameterDescriptor(description=f"{spec.description} [{spec.unit}]"
                                         if spec.unit else spec.description)
        value = node.declare_parameter(spec.name, spec.default, descriptor).value
        try:
            values[spec.name] = spec.check(list(value) if isinstance(spec.default, list)
                                           else value)
        except ParamError as err:
            raise ParamError(f"{node.get_name()}: {spec.name}: {err}") from None
    return values


class DeferredSubscription:
    """A subscription made once its topic has a publisher, with the publisher's reliability.

    rmw resolves BEST_AVAILABLE when the subscription is created: with no publisher yet
    it becomes RELIABLE and would never match a BEST_EFFORT publisher that comes later.
    ``poll()`` (from a timer) creates it as soon as the graph shows a publisher.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, callback: Callable,
                 raw: bool = False, qos: QoSProfile = ADOPTING_QOS) -> None:
        self.node, self.msg_type, self.topic = node, msg_type, topic
        self.callback, self.raw, self.qos = callback, raw, qos
        self.subscription: Subscription | None = None

    def poll(self) -> Subscription | None:
        if self.subscription is None and self.node.count_publishers(self.topic) > 0:
            self.subscription = self.node.create_subscription(
                self.msg_type, self.topic, self.callback, self.qos, raw=self.raw)
        return self.subscription


def endpoint_key(kind: str, topic: str) -> str:
    """How a heartbeat names an endpoint: 'pub /quad/state', 'sub /quad/wrench_command'."""
    return f"{kind} {topic}"


class Heartbeat:
    """A node's wall-clock report on /diagnostics (not recorded).

    It carries how many peers each of the node's contract endpoints has matched (DDS
    matching, not mere discovery): the orchestrator starts stepping only once every
    endpoint of the run is matched from its side, so a volatile reader misses nothing.
    ``values()`` of the owner adds its own keys (the plant: steps and simulated time).
    It reports every CONNECT_PERIOD s until ``stepping()``, so readiness is seen at once;
    then the plant goes on every HEARTBEAT_PERIOD s (its liveness) and the others report
    only when a match count changes (looked at every HEARTBEAT_PERIOD s): 40 wake-ups a
    second of the orchestrator cost the lockstep chain 10 % of its speed. A node calls
    ``stepping()`` at its first sample, which may come from outside the run before it
    starts: its later matches must still reach the orchestrator, or the run never starts.
    """

    def __init__(self, node: Node, values: Callable[[], dict[str, str]] | None = None,
                 message: Callable[[], str] | None = None, keep_alive: bool = False) -> None:
        self.node = node
        self.endpoints: dict[str, object] = {}
        self._values, self._message, self._keep_alive = values, message, keep_alive
        self._pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._published: dict[str, str] = {}
        self._listeners = 0
        self._timer = self._every(CONNECT_PERIOD, self.publish)
        self._slow = False

    def _every(self, period: float, callback: Callable[[], None]):
        return self.node.create_timer(period, callback,
                                      clock=Clock(clock_type=ClockType.STEADY_TIME))

    def stepping(self) -> None:
        """The run is under way: slow down (keep_alive) or report changes only. Safe to call again."""
        if not self._slow:
            self._slow = True
            self._timer.cancel()
            self.node.destroy_timer(self._timer)
            self._timer = self._every(HEARTBEAT_PERIOD, self.publish if self._keep_alive
                                      else self.publish_if_changed)

    def publish_if_changed(self) -> None:
        """Report again when a match changed or a new listener (the orchestrator) joined."""
        if self.matched() != self._published or self._pub.get_subscription_count() != self._listeners:
            self.publish()

    def watch(self, kind: str, topic: str, endpoint: object) -> object:
        """Report endpoint (a publisher for kind 'pub', a subscription for 'sub') under the
        name it resolved to: a remapped one (sensor noise's /quad/state_measured) was
        reported as topic, and the orchestrator waited 60 s for the endpoint it expected."""
        self.endpoints[endpoint_key(kind, getattr(endpoint, "topic_name", topic))] = endpoint
        return endpoint

    def matched(self) -> dict[str, str]:
        return {key: str(e.get_subscription_count() if key.startswith("pub") else
                         e.get_publisher_count()) for key, e in self.endpoints.items()}

    def publish(self) -> None:
        self._published, self._listeners = self.matched(), self._pub.get_subscription_count()
        values = {**self._published, **(self._values() if self._values else {})}
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.node.get_name(),
                                  message=self._message() if self._message else "alive",
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)


def _executor(name: str):
    if name == "events":
        return importlib.import_module("rclpy.experimental").EventsExecutor()
    return SingleThreadedExecutor()


HELP_FLAGS = ("-h", "--help")


def wants_help(argv: Sequence[str]) -> bool:
    """-h or --help among the program's own arguments (before any --ros-args)."""
    own = list(argv)[: list(argv).index("--ros-args")] if "--ros-args" in argv else list(argv)
    return any(flag in own for flag in HELP_FLAGS)


def node_help(node_class: type) -> str:
    """Usage of a node: how to start it and every parameter it declares (its SPECS)."""
    module = node_class.__module__
    doc = (sys.modules[module].__doc__ or "").strip().split("\n\n")[0]
    if module == "__main__":  # python -m package.module: its own name is in its spec
        module = getattr(sys.modules[module].__spec__, "name", module)
    program = "python -m " + (module[: -len(".node")] if module.endswith(".node") else module)
    lines = [f"usage: {program} [--ros-args --params-file FILE] [--ros-args -p NAME:=VALUE ...]",
             "", doc, "", "parameters (in a --params-file, or -p NAME:=VALUE):"]
    for spec in getattr(node_class, "SPECS", ()):
        unit = f" [{spec.unit}]" if spec.unit else ""
        lines.append(f"  {spec.name:24s} {spec.kind:5s} default {spec.default!r}: "
                     f"{spec.description}{unit}")
    lines += ["", "It joins the ROS_DOMAIN_ID of its environment (0 if unset); python -m quadsil "
              "starts every node of a run in a domain of the run's own."]
    return "\n".join(lines)


def run(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create a node, spin it until it is done or SIGINT/SIGTERM, always clean up.

    With -h or --help it prints the node's usage and parameters and returns 0 before
    rclpy starts, so it joins no domain.

    A node may expose ``done`` (an rclpy Future) to end the spin by itself and
    ``close()`` to release what it holds (the recorder closes its bag there).
    Returns the process exit code: 0, 2 for bad parameters, 1 for other failures.

    SIGINT and SIGTERM end the loop between two callbacks, never inside one: rclpy's
    own handlers shut the context down and have Python raise KeyboardInterrupt at
    whatever line runs. In the recorder that line could be the one after a take, and
    the message already taken from DDS was lost (a gap in an interrupted bag).
    """
    if wants_help(sys.argv[1:] if args is None else args):
        print(node_help(make_node))
        return 0
    signals.handle_interrupts()
    parent = os.getppid()
    try:
        with signals.interrupts_deferred():
            return _spin_until_done(make_node, args)
    except KeyboardInterrupt:  # arrived before the deferral began: nothing to clean up yet
        return 0
    finally:
        if os.getppid() != parent:   # the orchestrator died: nobody else removes its segments
            shm.remove_dead()


def _spin_until_done(make_node: Callable[[], Node], args: list[str] | None) -> int:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    print(network_settings(), flush=True)
    node = None
    code = 0
    try:
        node = make_node()
        print(parameter_line(node), flush=True)
        executor = _executor(node.get_parameter("executor").value)
        executor.add_node(node)
        done = getattr(node, "done", None)
        # spin_once in a loop, not spin(): this EventsExecutor build never returns from
        # spin(), while spin_once works for both executors.
        while (rclpy.ok() and not signals.interrupt_requested()
               and not (done is not None and done.done())):
            executor.spin_once(timeout_sec=SIGNAL_LATENCY)
        if done is not None and done.done():
            code = int(done.result() or 0)
    except ExternalShutdownException:
        pass
    except ParamError as err:
        print(f"error: {err}", flush=True)
        code = 2
    except NodeFailure as err:
        print(f"error: {err}", flush=True)
        code = 1
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            outcome = getattr(node, "outcome", None)
            print(f"ended: {outcome() + ', ' if outcome else ''}exit code {code}", flush=True)
            if not signals.interrupt_requested():
                _flush(node)
            node.destroy_node()
        rclpy.try_shutdown()
        # For benchmarks/: the process's peak memory and CPU time, the last line of its log.
        usage = resource.getrusage(resource.RUSAGE_SELF)
        print(f"peak_rss_kib={usage.ru_maxrss} cpu_s={usage.ru_utime + usage.ru_stime:.3f}",
              flush=True)
    return code


FLUSH_S = 1.0  # s a leaving node waits for its readers to acknowledge what it sent


def _flush(node: Node) -> None:
    """Wait, at most FLUSH_S in all, until every reader has acknowledged what node
    published: a controller that left right after its last command, on a loaded machine,
    destroyed its writer before a lost first send of that command was repaired, and the
    plant waited for it (the run ended "incomplete").

    One deadline for every publisher: their readers acknowledge side by side, and a
    reader that was killed never does (the plant of a run whose controller was killed
    waited FLUSH_S for each of /quad/state and /clock). Not for a node stopped by
    SIGINT/SIGTERM: whoever sent it is ending the run, readers and all."""
    from rclpy.duration import Duration

    deadline = time.monotonic() + FLUSH_S
    for publisher in list(node.publishers):
        try:
            publisher.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 0.0)))
        except Exception:  # an rmw that cannot tell: leave as before
            pass


LONG_VALUE = 60  # characters of a parameter value a log line shows (run_info is a whole JSON)


def parameter_line(node: Node) -> str:
    """The second line of every node's log: each parameter it runs with (NAME=VALUE)."""
    values = []
    for name, param in sorted(node.get_parameters_by_prefix("").items()):
        text = repr(param.value)
        values.append(f"{name}={text if len(text) <= LONG_VALUE else text[:LONG_VALUE] + '...'}")
    return f"parameters: {' '.join(values)}"


def network_settings() -> str:
    """The first line of every node's log: the domain rcl joined and the discovery settings.

    A forked node's /proc/PID/environ still shows the environment it was forked with,
    so this line is where to check them.
    """
    domain = rclpy.get_default_context().get_domain_id()
    return (f"network: ROS_DOMAIN_ID={domain} "
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')} "
            f"ROS_STATIC_PEERS={os.environ.get('ROS_STATIC_PEERS', '')}")
