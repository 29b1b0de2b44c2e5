"""Run one scenario: start the graph, wait until it is connected, step it, shut it down.

Only the orchestrator talks to the process table; the nodes only talk ROS. The run
ends when the recorder has closed the bag (it exits by itself once the plant reports
the end and every step is on disk); any other node exiting first is a failure.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import time
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any, Callable

from quad_contract.runfolder import BAG_DIR, MANIFEST_RESERVE, hold_run, read_manifest, write_manifest
from quad_contract.status import STATUS_INTERRUPTED, end_reason
from quad_contract.stepping import LOCKSTEP, STEPPED, WALLCLOCK
from quadsil.errors import RunError
from quadsil.version import __version__
from quad_contract import signals, topics
from quadsil.orchestration import children, domains, forking, labels, run_keys, shm
from quad_contract.ros import UNKNOWN_NODE, endpoint_key
from quadsil.orchestration.scenario import EXTERNAL, Scenario

NODE_MODULES = {
    topics.RECORDER_NODE: "metrics_recorder",
    topics.PLANT_NODE: "quad_plant",
    topics.CONTROLLER_NODE: "quad_controllers",
    topics.NOISE_NODE: "noise_injector",
}

REPO = Path(__file__).resolve().parents[2]  # the checkout, where git_commit asks


def sensor_noise_on(scenario: Scenario) -> bool:
    return scenario.value(topics.NOISE_NODE, "injection") in ("sensor", "both")


def clock_mode(scenario: Scenario) -> str:
    return scenario.named(run_keys.CLOCK_MODE)


STATUS_RUNNING = "running"  # the early manifest's status, until the recorder writes its own

OUTSIDE = "external"  # an endpoint of a node the run did not start
# s of wall time a run stays ready before its first step when a node from outside
# publishes into it. Our readers report their side of every match, but the outside
# writer's side is out of sight, and a volatile writer (rclpy's default) drops what it
# publishes before it has matched a reader. Its side follows ours by one discovery
# message: milliseconds, and well under this with two CPU hogs on two cores.
OUTSIDE_WRITER_GRACE = 0.5


@dataclass(frozen=True)
class Edge:
    """A topic of the run and the nodes that must publish and subscribe it."""

    topic: str
    publishers: tuple[str, ...]
    subscribers: tuple[str, ...]


def graph(scenario: Scenario) -> list[Edge]:
    """Every topic the run needs matched before its first step, and by whom.

    An external controller must read the state and publish commands; /quad/reference is
    the recorder's only, since a flight stack may bring its own setpoints.
    """
    external = scenario.controller == EXTERNAL
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    joined = stack is not None and bool(stack.outside)   # an offboard node: its own setpoints
    controller = OUTSIDE if external else topics.CONTROLLER_NODE
    plant, noise, recorder = topics.PLANT_NODE, topics.NOISE_NODE, topics.RECORDER_NODE
    sensor = sensor_noise_on(scenario)
    lockstep = clock_mode(scenario) == LOCKSTEP
    edges = [
        Edge(topics.STATE, (plant,), (noise, recorder) if sensor else (controller, recorder)),
        Edge(topics.REFERENCE, (plant,),
             (recorder,) if external or joined else (controller, recorder)),
        Edge(topics.CLOCK, (plant,), (recorder,) if lockstep else (noise, recorder)),
        Edge(topics.WRENCH_COMMAND, (controller,), (noise, recorder)),
        Edge(topics.WRENCH_NOISE, (noise,), (recorder,)),
        Edge(topics.WRENCH_APPLIED, (noise,), (plant, recorder)),
        Edge(topics.ROTOR_SPEEDS, (plant,), (recorder,)),
        Edge(topics.RUN_STATUS, (plant,), (recorder,)),
    ]
    if sensor:
        edges += [Edge(topics.STATE_MEASURED, (noise,), (controller, recorder)),
                  Edge(topics.STATE_NOISE, (noise,), (recorder,))]
    if not lockstep:
        edges.append(Edge(topics.STEP_TIMING, (plant,), (recorder,)))
    if joined:
        edges += [Edge(topics.PX4_ODOMETRY, (controller,), (recorder,)),
                  Edge(topics.PX4_OFFBOARD_MODE, (OUTSIDE,), (recorder,))]
    if clock_mode(scenario) != WALLCLOCK:
        edges.append(Edge(topics.RECORDED, (recorder,), (plant,)))
    return edges


def node_arguments(scenario: Scenario) -> dict[str, list[str]]:
    """Extra ROS arguments per node: with sensor noise the controller reads the noisy state."""
    if sensor_noise_on(scenario):
        return {topics.CONTROLLER_NODE: ["-r", f"{topics.STATE}:={topics.STATE_MEASURED}"]}
    return {}


@dataclass
class RunResult:
    run_dir: Path
    manifest: dict[str, Any]
    wall_time: float       # s, command to closed bag
    stepping_time: float   # s, first step to the plant's end report


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "describe", "--always", "--dirty",
                              "--abbrev=40"], capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "quadsil": __version__}
    for dist in ("ros-jazzy-rclpy", "numpy", "scipy", "rosbags"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def run_info(scenario: Scenario, domain_id: int, tags: dict[str, Any] | None = None
             ) -> dict[str, Any]:
    return {
        "tags": dict(tags or {}),
        run_keys.COLOR.label: scenario.noise,
        run_keys.LAW.label: scenario.controller,
        run_keys.SEED.label: scenario.named(run_keys.SEED),
        run_keys.DURATION.label: scenario.named(run_keys.DURATION),
        run_keys.CLOCK_MODE.label: clock_mode(scenario),
        "control_period_s": scenario.value(topics.PLANT_NODE, "control_period"),
        "scenario_files": [str(f) for f in scenario.files],
        "params_file": "params.yaml",
        "ros_domain_id": domain_id,
        "git_commit": git_commit(),
        "versions": versions(),
        "started_at": datetime.now(timezone.utc).isoformat(),
    }


EXTERNAL_HELP = (
    "waiting up to {wait:g} s for an external controller on ROS_DOMAIN_ID={domain} with "
    "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, clock mode {mode}: it must subscribe to "
    "/quad/state (nav_msgs/Odometry) and publish /quad/wrench_command "
    "(geometry_msgs/WrenchStamped); /quad/reference (geometry_msgs/PoseStamped) is there if "
    "it wants it. Any QoS is accepted: rclpy's default (RELIABLE, VOLATILE, depth 10), "
    "sensor data (BEST_EFFORT) or RELIABLE + TRANSIENT_LOCAL. {rule} (docs/interfaces.md, "
    "'Which clock mode for which controller'), e.g. ROS_DOMAIN_ID={domain} "
    "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python {example}")

PX4_HELP = (
    "waiting up to {wait:g} s for a PX4 offboard node on ROS_DOMAIN_ID={domain} with "
    "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, clock mode {mode}: PX4 v1.16's topics and "
    "px4_msgs types (/fmu/out/vehicle_odometry, /fmu/in/offboard_control_mode, "
    "vehicle_command, vehicle_thrust_setpoint + vehicle_torque_setpoint or actuator_motors); "
    "the run starts once it has armed in offboard (docs/flight_stacks.md, 'PX4'), e.g. "
    "ROS_DOMAIN_ID={domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python "
    "examples/px4_offboard_control.py")

MODE_RULES = {
    LOCKSTEP: ("Lockstep: answer every state with one command carrying the state's stamp; a "
               "timer-driven node needs --clock stepped (timer on /clock) or --clock wallclock "
               "(its own clock)", "examples/external_controller.py"),
    STEPPED: ("Stepped: /clock moves one control period once a command follows each state; "
              "compute from a timer with use_sim_time true", "examples/timer_controller.py"),
    "wallclock": ("Wallclock: the plant steps at {rtf:g}x real time and applies the newest "
                  "command, whatever its stamp", "examples/timer_controller.py --ros-args "
                  "-p use_sim_time:=false"),
}


def external_help(scenario: Scenario, wait: float, domain_id: int) -> str:
    mode = clock_mode(scenario)
    rule, example = MODE_RULES[mode]
    rule = rule.format(rtf=scenario.named(run_keys.REAL_TIME_FACTOR))
    return EXTERNAL_HELP.format(wait=wait, domain=domain_id, mode=mode, rule=rule,
                                example=example)


def execute(scenario: Scenario, run_dir: Path, connect_timeout: float = 60.0,
            progress: Callable[[str], None] | None = None,
            domain_id_wanted: int | None = None, tags: dict[str, Any] | None = None) -> RunResult:
    """Run the scenario into run_dir (which must not exist yet).

    With scenario.controller == "external" no controller node is started: the run waits
    up to connect_timeout s for one to connect from outside, then steps it. tags go into
    the manifest as they are (labels, such as a campaign's coordinates).
    """
    with signals.interrupts_deferred(), flight_stack_turn(scenario, progress):
        try:
            return _execute(scenario, run_dir, connect_timeout, progress, domain_id_wanted, tags)
        except RunError as err:
            err.run_dir = Path(run_dir)
            raise


FLIGHT_STACK_LEASE = "quadsil-flight-stack-{}"  # abstract socket: one firmware per machine
FLIGHT_STACK_WAIT = ("waiting for another {} run to end: its firmware's ports are fixed "
                     "(UDP 9002-9004, TCP 5761), so its runs take turns on this machine")


def takes_turns(scenario: Scenario) -> bool:
    """A run whose flight firmware shares this machine's network (its fixed ports): not
    when it gets a namespace of its own (betaflight_bridge.netns)."""
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    if stack is None or not stack.fixed_ports:
        return False
    from betaflight_bridge import config as bridge_config

    mode = scenario.value(topics.CONTROLLER_NODE, bridge_config.NETWORK_NAMESPACE)
    return not bridge_config.isolated(mode)


def flight_stack_turn(scenario: Scenario, progress: Callable[[str], None] | None):
    """The machine's one turn at a flight stack's fixed ports, for a run that needs one;
    held from before the run folder exists until every node of the run has been reaped."""
    stack = scenario.controller
    if not takes_turns(scenario):
        return contextlib.nullcontext()
    return domains.turn(FLIGHT_STACK_LEASE.format(stack),
                        (lambda: progress(FLIGHT_STACK_WAIT.format(stack))) if progress else None)


def _execute(scenario: Scenario, run_dir: Path, connect_timeout: float,
             progress: Callable[[str], None] | None, domain_id_wanted: int | None,
             tags: dict[str, Any] | None) -> RunResult:
    began = time.monotonic()
    run_dir.mkdir(parents=True)
    live = hold_run(run_dir)  # until we return: recover refuses a live run
    segments_before = shm.segments()
    node_procs: list[children.Child] = []
    try:
        (run_dir / "logs").mkdir()
        with domains.DomainLease(domain_id_wanted) as domain_id:
            info = run_info(scenario, domain_id, tags)
            params = _write_params(scenario, run_dir, info)
            # The recorder writes the full manifest at the end; this one says what the run
            # is even if it never gets there (a full disk, a killed recorder).
            write_manifest(run_dir, {**info, "status": STATUS_RUNNING, "bag": BAG_DIR},
                           reserve=MANIFEST_RESERVE)
            ros_logs = run_dir / "logs" / "ros"
            env = domains.ros_env(domain_id, log_dir=ros_logs)
            extra = node_arguments(scenario)
            external = scenario.controller == EXTERNAL
            nodes = {name: module for name, module in NODE_MODULES.items()
                     if not (external and name == topics.CONTROLLER_NODE)}
            stack = topics.FLIGHT_STACKS.get(scenario.controller)
            if stack:  # its bridge in the controller's place
                nodes[topics.CONTROLLER_NODE] = stack.program
            forking.preload(nodes.values())
            for name, module in nodes.items():
                node_procs.append(children.Child(name, module, params, run_dir / "logs",
                                                env, extra.get(name, [])))
            signals.check_interrupt()
            if external and progress:
                progress(external_help(scenario, connect_timeout, domain_id))
            if stack and stack.outside and progress:
                progress(PX4_HELP.format(wait=connect_timeout, domain=domain_id,
                                         mode=clock_mode(scenario)))
            spawned = time.monotonic()
            # The orchestrator's own participant follows the run's network rule too.
            with (domains.ros_env_here(domain_id, ros_logs),
                  Monitor(domain_id, node_procs) as monitor):
                monitor.connect(graph(scenario), connect_timeout)
                started = time.monotonic()
                if progress:
                    progress(f"stepping (ROS_DOMAIN_ID {domain_id})")
                monitor.wait_for_end(
                    stall_timeout=scenario.value(topics.PLANT_NODE, "lockstep_timeout") + 5.0,
                    drain_timeout=scenario.value(topics.RECORDER_NODE, "drain_timeout") + 10.0)
                closed = time.monotonic()
                ended = monitor.ended_at or closed
            _fail_if_recorder_did_not_end_the_run(run_dir, node_procs)
            _note_exits_after_the_end(run_dir, node_procs)
            children.stop(node_procs)
    except (RuntimeError, OSError) as err:
        children.stop(node_procs)
        _record_failure(run_dir, err)
        raise err if isinstance(err, RunError) else RunError(_one_line(err)) from None
    except BaseException as err:
        children.stop(node_procs)
        _record_failure(run_dir, err)
        raise
    finally:
        os.close(live)
        _end_strays(run_dir)
        shm.remove_dead(segments_before)  # every child has been reaped by now
        _merge_flight_stack_report(run_dir, scenario)
    manifest = _labels_checked(run_dir, read_manifest(run_dir))
    if manifest["status"] != "finished":
        raise RunError(failure_text(manifest))
    now = time.monotonic()
    # Stepping ends when the plant's end report reaches the orchestrator; the recorder
    # then takes the last messages, closes the bag and exits (drain_and_close).
    timing = {"setup_s": spawned - began, "startup_and_discovery_s": started - spawned,
              "stepping_s": ended - started, "drain_and_close_s": closed - ended,
              "shutdown_s": now - closed, "total_s": now - began,
              "steps": (manifest.get("plant_report") or {}).get("steps")}
    (run_dir / "timing.json").write_text(json.dumps(timing, indent=2) + "\n")
    return RunResult(run_dir, manifest, now - began, ended - started)


def _write_params(scenario: Scenario, run_dir: Path, info: dict[str, Any]) -> Path:
    """params.yaml of the run: the checked scenario plus what the recorder must know."""
    recorded = list(topics.BASE_TOPICS)
    if sensor_noise_on(scenario):
        recorded += topics.SENSOR_TOPICS
    if clock_mode(scenario) != LOCKSTEP:
        recorded += topics.TIMING_TOPICS
    sections = {name: dict(values) for name, values in scenario.sections.items()}
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    if stack:
        recorded += stack.recorded
        sections.setdefault(topics.CONTROLLER_NODE, {})[stack.run_dir_param] = str(
            run_dir.resolve())
    sections.setdefault(topics.RECORDER_NODE, {}).update(
        run_dir=str(run_dir.resolve()), run_info=json.dumps(info), topics=recorded)
    params = run_dir / "params.yaml"
    params.write_text(replace(scenario, sections=sections).to_yaml())
    return params


def _labels_checked(run_dir: Path, manifest: dict[str, Any]) -> dict[str, Any]:
    """A finished run whose labels differ from what its nodes loaded ends failed."""
    wrong = labels.mismatch(manifest, labels.loaded(run_dir / "logs"))
    if wrong and manifest.get("status") == "finished":
        manifest.update(status=topics.STATUS_FAILED, failure=wrong)
        write_manifest(run_dir, manifest)
    return manifest


def _merge_flight_stack_report(run_dir: Path, scenario: Scenario) -> None:
    """The bridge's own figures (packet rates, the firmware's clock, who closes which
    loop, a disarm) into the manifest as ``flight_stack``, once every node has ended."""
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    report = run_dir / stack.report if stack else None
    if report is None or not report.is_file():
        return
    try:
        manifest = read_manifest(run_dir)
        manifest["flight_stack"] = json.loads(report.read_text())
        node = manifest["flight_stack"].get("offboard_node")
        if node:   # a PX4 run is the user's node's: its rows are named after it
            manifest["controller"] = f"{scenario.controller}:{node}"
        write_manifest(run_dir, manifest)
    except (OSError, ValueError):
        pass  # the manifest says how the run ended; the report stays beside it


def failure_text(manifest: dict[str, Any]) -> str:
    """One line: how the run ended and why, from its manifest."""
    status = manifest["status"]
    why = end_reason(manifest)
    text = f"run {why}" if why.startswith(status) else f"run {status}: {why or 'see the logs'}"
    return text + (f"; {manifest['silent']}" if manifest.get("silent") else "")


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
            missing = (_missing(self.node, edges) or self._unmatched(edges)
                       or ("" if client.service_is_ready() else "plant start service"))
            now = time.monotonic()
            ready_since = None if missing else (ready_since or now)
            if ready_since is not None and now - ready_since >= grace:
                break
            if time.monotonic() > deadline:
                if not any(c.name == topics.CONTROLLER_NODE for c in self.children):
                    raise RunError(f"no external controller connected within {timeout:g} s: "
                                   f"{missing} missing")
                raise RunError(f"graph not connected after {timeout:g} s: {missing} missing")
            self.executor.spin_once(timeout_sec=0.01)
        future = client.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=10.0)
        if not future.done() or not future.result().success:
            raise RunError("the plant did not accept the start request")
        self.last_progress = time.monotonic()

    def _unmatched(self, edges: list[Edge]) -> str:
        def peers(kind: str, topic: str) -> int:
            return (self.node.count_subscribers(topic) if kind == "pub"
                    else self.node.count_publishers(topic))
        return unmatched(edges, self.reports, peers)

    def wait_for_end(self, stall_timeout: float, drain_timeout: float) -> None:
        """Until the recorder exits; raise RunError if a node dies or the run stalls."""
        [recorder] = [c for c in self.children if c.name == topics.RECORDER_NODE]
        while not recorder.exited():
            self.executor.spin_once(timeout_sec=0.1)
            signals.check_interrupt()
            if self.ended_at is None:  # after the plant's end, the recorder's count decides
                _fail_if_exited([c for c in self.children if c is not recorder])
            now = time.monotonic()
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


def _missing(node, edges: list[Edge]) -> str:
    """The first endpoint not yet in the graph, or '' when all are."""
    for edge in edges:
        have_pubs, have_subs = node.count_publishers(edge.topic), node.count_subscribers(edge.topic)
        pubs, subs = len(edge.publishers), len(edge.subscribers)
        if have_pubs < pubs or have_subs < subs:
            return f"{edge.topic} ({have_pubs}/{pubs} publishers, {have_subs}/{subs} subscribers)"
    return ""


def unmatched(edges: list[Edge], reports: dict[str, dict[str, str]],
              peers: Callable[[str, str], int]) -> str:
    """The first endpoint of ours not matched with all its peers, or '' (pure).

    reports: each node's newest heartbeat values ('pub TOPIC' / 'sub TOPIC': matched
    count); peers(kind, topic): how many endpoints of the other kind the graph shows.
    """
    for edge in edges:
        for kind, owners, other in (("pub", edge.publishers, edge.subscribers),
                                    ("sub", edge.subscribers, edge.publishers)):
            need = max(len(other), peers(kind, edge.topic))
            for owner in owners:
                if owner == OUTSIDE:
                    continue
                have = int(reports.get(owner, {}).get(endpoint_key(kind, edge.topic), 0))
                if have < need:
                    side = "subscribers" if kind == "pub" else "publishers"
                    return f"{owner}'s {kind} {edge.topic} (matched {have}/{need} {side})"
    return ""


def qos_mismatch(node, edges: list[Edge]) -> str:
    """A one-line report of the first publisher/subscriber pair whose QoS never matches."""
    from rclpy.qos import QoSCompatibility, qos_check_compatible

    for edge in edges:
        for pub in node.get_publishers_info_by_topic(edge.topic):
            for sub in node.get_subscriptions_info_by_topic(edge.topic):
                if UNKNOWN_NODE in (pub.node_name, sub.node_name):
                    continue  # rmw learns an endpoint before its node's name: report once named
                verdict, reason = qos_check_compatible(pub.qos_profile, sub.qos_profile)
                if verdict == QoSCompatibility.ERROR:
                    return (f"QoS mismatch on {edge.topic}: {pub.node_name} publishes "
                            f"{_qos_text(pub.qos_profile)} and {sub.node_name} subscribes "
                            f"{_qos_text(sub.qos_profile)}; they never match "
                            f"({reason.strip(' ;')})")
    return ""




def _qos_text(qos) -> str:
    return f"{qos.reliability.name} + {qos.durability.name}"


def _fail_if_exited(node_procs: list[children.Child]) -> None:
    for child in node_procs:
        if child.exited():
            raise RunError(children.exit_text(child))


def _fail_if_recorder_did_not_end_the_run(run_dir: Path, node_procs: list[children.Child]) -> None:
    """The recorder exited, but the manifest is still the early one, or it was stopped."""
    [recorder] = [c for c in node_procs if c.name == topics.RECORDER_NODE]
    manifest_status = read_manifest(run_dir).get("status")
    if manifest_status == STATUS_RUNNING:
        said = recorder.last_log_line()
        raise RunError(said.removeprefix("error: ") if said.startswith("error: ")
                       else f"{children.exit_text(recorder)} before it wrote the manifest")
    if manifest_status == STATUS_INTERRUPTED:  # the recorder was, not us (we would not be here)
        raise RunError(f"{topics.RECORDER_NODE} stopped before the run ended "
                       f"(SIGINT or SIGTERM to its process?); the bag holds what came before")


def _note_exits_after_the_end(run_dir: Path, node_procs: list[children.Child]) -> None:
    """A node that left after the plant's end spoiled nothing the recorder then verified
    (a controller stopped after its last command); the manifest still says so."""
    left = [children.exit_text(c) for c in node_procs
            if c.name != topics.RECORDER_NODE and c.exited()]
    if left:
        manifest = read_manifest(run_dir)
        manifest[EXITED_AFTER_END] = left
        write_manifest(run_dir, manifest)


EXITED_AFTER_END = "exited_after_end"
STRAYS_KILLED = "strays_killed"


def _end_strays(run_dir: Path) -> None:
    """Kill what the run's nodes left running (a law's fork); the manifest names each."""
    killed = children.end_strays(run_dir)
    if not killed:
        return
    try:
        manifest = read_manifest(run_dir)
        manifest[STRAYS_KILLED] = killed
        write_manifest(run_dir, manifest)
    except (OSError, ValueError):
        pass  # no manifest to tell (a full disk): they are gone all the same


def _record_failure(run_dir: Path, err: BaseException) -> None:
    """Put the cause of an abnormal end into the manifest the recorder left (or a new one)."""
    interrupted = isinstance(err, KeyboardInterrupt)
    try:
        manifest = read_manifest(run_dir)
    except (OSError, ValueError):
        manifest = {"status": "failed", "bag": None}
    manifest["status"] = "interrupted" if interrupted else "failed"
    manifest["failure"] = "interrupted (SIGINT or SIGTERM)" if interrupted else _one_line(err)
    try:
        write_manifest(run_dir, manifest)
    except OSError:
        pass  # e.g. the disk is full: the early manifest stays, the CLI prints why


def _one_line(err: BaseException) -> str:
    """An error as one line; an OSError names its path and the system's reason."""
    if isinstance(err, OSError) and err.strerror:
        where = f": {err.filename}" if err.filename else ""
        return f"{err.strerror.lower()}{where}"
    return str(err)


