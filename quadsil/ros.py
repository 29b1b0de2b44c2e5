"""rclpy helpers shared by every node: QoS, parameters, stamps and the main loop."""

from __future__ import annotations

import cProfile
import importlib
import os
import resource
from typing import Any, Callable, Sequence

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from quadsil import processes
from quadsil.params import EXECUTOR_PARAM, Param, ParamError

__all__ = ["EXECUTOR_PARAM", "LOCKSTEP_QOS", "declare", "from_time", "run", "to_time"]

# Reliable so no step is lost; transient-local so a reader that matches a moment late
# still gets what was published before; the depth bounds what a writer keeps for it.
LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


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


def to_time(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def from_time(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _executor(name: str):
    if name == "events":
        return importlib.import_module("rclpy.experimental").EventsExecutor()
    return SingleThreadedExecutor()


def run(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create a node, spin it until it is done or SIGINT/SIGTERM, always clean up.

    A node may expose ``done`` (an rclpy Future) to end the spin by itself and
    ``close()`` to release what it holds (the recorder closes its bag there).
    Returns the process exit code: 0, 2 for bad parameters, 1 for other failures.

    SIGINT and SIGTERM end the loop between two callbacks, never inside one: rclpy's
    own handlers shut the context down and have Python raise KeyboardInterrupt at
    whatever line runs. In the recorder that line could be the one after a take, and
    the message already taken from DDS was lost (a gap in an interrupted bag).
    """
    processes.handle_interrupts()
    try:
        with processes.interrupts_deferred():
            return _spin_until_done(make_node, args)
    except KeyboardInterrupt:  # arrived before the deferral began: nothing to clean up yet
        return 0


def _spin_until_done(make_node: Callable[[], Node], args: list[str] | None) -> int:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    print(network_settings(), flush=True)
    node = None
    code = 0
    profile_dir = os.environ.get("QUADSIL_PROFILE_DIR")  # benchmarks/: where the time goes
    profiler = cProfile.Profile() if profile_dir else None
    name = "node"
    try:
        if profiler:
            profiler.enable()
        node = make_node()
        name = node.get_name()
        executor = _executor(node.get_parameter("executor").value)
        executor.add_node(node)
        done = getattr(node, "done", None)
        # spin_once in a loop, not spin(): this EventsExecutor build never returns from
        # spin(), while spin_once works for both executors.
        while (rclpy.ok() and not processes.interrupt_requested()
               and not (done is not None and done.done())):
            executor.spin_once(timeout_sec=SIGNAL_LATENCY)
        if done is not None and done.done():
            code = int(done.result() or 0)
    except ExternalShutdownException:
        pass
    except ParamError as err:
        print(f"error: {err}", flush=True)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
        if profiler:
            profiler.disable()
            profiler.dump_stats(os.path.join(profile_dir, f"{name}.prof"))
        # For benchmarks/: the process's peak memory and CPU time, the last line of its log.
        usage = resource.getrusage(resource.RUSAGE_SELF)
        print(f"peak_rss_kib={usage.ru_maxrss} cpu_s={usage.ru_utime + usage.ru_stime:.3f}",
              flush=True)
    return code


def network_settings() -> str:
    """The first line of every node's log: the domain rcl joined and the discovery settings.

    A forked node's /proc/PID/environ still shows the environment it was forked with,
    so this line is where to check them.
    """
    domain = rclpy.get_default_context().get_domain_id()
    return (f"network: ROS_DOMAIN_ID={domain} "
            f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '')} "
            f"ROS_STATIC_PEERS={os.environ.get('ROS_STATIC_PEERS', '')}")
