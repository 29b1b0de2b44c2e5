"""Run one scenario: start the graph, wait until it is connected, step it, shut it down.

Only the orchestrator talks to the process table; the nodes only talk ROS. The run
ends when the recorder has closed the bag (it exits by itself once the plant reports
the end and every step is on disk); any other node exiting first is a failure.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from quad_contract.runfolder import BAG_DIR, MANIFEST_RESERVE, hold_run, read_manifest, write_manifest
from quad_contract.stepping import LOCKSTEP
from quadsil.errors import RunError
from quad_contract import shm, signals, topics
from quadsil.graph import children, domains
from quadsil.graph import forking
from quadsil.scenario import labels
from quadsil.scenario.stacks import takes_turns
from quadsil.graph import shm_ports
from quadsil.scenario.files import EXTERNAL, Scenario
from quadsil.scenario.describe import (PX4_HELP, STATUS_RUNNING, external_help,
                                       failure_text, run_info)
from quadsil.graph.outcome import Outcome, ending_error, settled
from quadsil.graph.topology import graph, node_arguments, sensor_noise_on
from quadsil.graph.monitor import Monitor

NODE_MODULES = {
    topics.RECORDER_NODE: "metrics_recorder",
    topics.PLANT_NODE: "quad_plant",
    topics.CONTROLLER_NODE: "quad_controllers",
    topics.NOISE_NODE: "noise_injector",
}


@dataclass
class RunResult:
    run_dir: Path
    manifest: dict[str, Any]
    wall_time: float       # s, command to closed bag
    stepping_time: float   # s, first step to the plant's end report

    @classmethod
    def read(cls, run_dir: Path) -> "RunResult":
        """A finished run's result from its folder (its manifest and timing.json)."""
        timing = json.loads((Path(run_dir) / "timing.json").read_text())
        return cls(Path(run_dir), read_manifest(run_dir), timing["total_s"], timing["stepping_s"])


def run_here(scenario: Scenario, run_dir: Path, connect_timeout: float = 60.0,
             progress: Callable[[str], None] | None = None,
             domain_id_wanted: int | None = None, tags: dict[str, Any] | None = None) -> RunResult:
    """Run the scenario as the graph into run_dir (which must not exist yet), with this
    process as its orchestrator (callers: quadsil.graph.run.run_scenario).

    With scenario.controller == "external" no controller node is started: the run waits
    up to connect_timeout s for one to connect from outside, then steps it. tags go into
    the manifest as they are (labels, such as a campaign's coordinates).
    """
    run_dir = Path(run_dir).absolute()   # what every node is given (children.strays)
    with signals.interrupts_deferred(), flight_stack_turn(scenario, progress):
        try:
            return _run_here(scenario, run_dir, connect_timeout, progress, domain_id_wanted, tags)
        except RunError as err:
            err.run_dir = Path(run_dir)
            raise


def node_modules(scenario: Scenario) -> dict[str, str]:
    """The node processes the run starts: name -> the package each runs."""
    nodes = {name: module for name, module in NODE_MODULES.items()
             if not (scenario.controller == EXTERNAL and name == topics.CONTROLLER_NODE)}
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    if stack:  # its bridge in the controller's place
        nodes[topics.CONTROLLER_NODE] = stack.program
    return nodes


FLIGHT_STACK_LEASE = "quadsil-flight-stack-{}"  # abstract socket: one firmware per machine
FLIGHT_STACK_WAIT = ("waiting for another {} run to end: its firmware's ports are fixed "
                     "(UDP 9002-9004, TCP 5761), so its runs take turns on this machine")


def flight_stack_turn(scenario: Scenario, progress: Callable[[str], None] | None):
    """The machine's one turn at a flight stack's fixed ports, for a run that needs one;
    held from before the run folder exists until every node of the run has been reaped."""
    stack = scenario.controller
    if not takes_turns(scenario):
        return contextlib.nullcontext()
    return domains.turn(FLIGHT_STACK_LEASE.format(stack),
                        (lambda: progress(FLIGHT_STACK_WAIT.format(stack))) if progress else None)


def _run_here(scenario: Scenario, run_dir: Path, connect_timeout: float,
             progress: Callable[[str], None] | None, domain_id_wanted: int | None,
             tags: dict[str, Any] | None) -> RunResult:
    began = time.monotonic()
    run_dir.mkdir(parents=True)
    live = hold_run(run_dir)  # until we return: recover refuses a live run
    shm.remove_dead()   # what earlier runs killed whole left (nobody of theirs was left to)
    node_procs: list[children.Child] = []
    outcome = Outcome()
    raised: BaseException | None = None
    try:
        (run_dir / "logs").mkdir()
        with domains.DomainLease(domain_id_wanted) as domain_id:
            shm_ports.remove_unfinished_ports(domain_id)  # else a node waits for one for ever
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
            nodes = node_modules(scenario)
            stack = topics.FLIGHT_STACKS.get(scenario.controller)
            forking.preload(nodes.values())
            for name, module in nodes.items():
                node_procs.append(children.Child(name, module, params, run_dir / "logs",
                                                env, extra.get(name, [])))
            signals.check_interrupt()
            if external and progress:
                progress(external_help(scenario, connect_timeout, domain_id))
            if stack and stack.outside and progress:
                progress(PX4_HELP.format(wait=connect_timeout, domain=domain_id,
                                         mode=scenario.clock_mode()))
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
            # Seen before they are stopped: a node that left after the plant's end spoiled
            # nothing the recorder then verified (a controller stopped after its last command).
            outcome.exited_after_end = exits_after_the_end(node_procs)
    except BaseException as err:  # noqa: BLE001  (settled into the manifest, then raised)
        raised = err
        outcome.error = _one_line(err)
        outcome.interrupted = isinstance(err, KeyboardInterrupt)
    finally:
        children.stop(node_procs)
        os.close(live)
        outcome.strays_killed = children.end_strays(run_dir)  # a law's fork, say
        shm.remove_dead()  # a killed node's; every child has been reaped by now
        manifest, error = _settle(run_dir, scenario, node_procs, outcome)
    if isinstance(raised, (RuntimeError, OSError)):
        raise raised if isinstance(raised, RunError) else RunError(error) from None
    if raised is not None:
        raise raised
    if error is not None:   # the recorder never ended the run
        raise RunError(error)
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


def _settle(run_dir: Path, scenario: Scenario, node_procs: list[children.Child],
            outcome: Outcome) -> tuple[dict[str, Any], str | None]:
    """Read the manifest back once, settle the outcome into it and write it once (if it
    changed; a manifest that cannot be written, a full disk, keeps what it says); the
    manifest and the run's ending_error."""
    recorder = [c for c in node_procs if c.name == topics.RECORDER_NODE]
    if outcome.error is None and recorder and recorder[0].exited():
        outcome.recorder_said = recorder[0].last_log_line()
        outcome.recorder_exit = children.exit_text(recorder[0])
        outcome.labels_loaded = labels.loaded(run_dir / "logs")
    outcome.flight_stack = _flight_stack_report(run_dir, scenario)
    try:
        read_back: dict[str, Any] | None = read_manifest(run_dir)
    except (OSError, ValueError):
        read_back = None
    manifest = settled(read_back, outcome, scenario.controller)
    if manifest != read_back:
        with contextlib.suppress(OSError):
            write_manifest(run_dir, manifest)
    return manifest, ending_error(read_back, outcome)


def _write_params(scenario: Scenario, run_dir: Path, info: dict[str, Any]) -> Path:
    """params.yaml of the run: the checked scenario plus what the recorder must know."""
    recorded = list(topics.BASE_TOPICS)
    if sensor_noise_on(scenario):
        recorded += topics.SENSOR_TOPICS
    if scenario.clock_mode() != LOCKSTEP:
        recorded += topics.TIMING_TOPICS
    if scenario.disturbed():
        recorded += topics.DISTURBANCE_TOPICS
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    extra: dict[str, dict[str, Any]] = {}
    if stack:
        recorded += stack.recorded
        extra[topics.CONTROLLER_NODE] = {stack.run_dir_param: str(run_dir.resolve())}
    extra[topics.RECORDER_NODE] = {"run_dir": str(run_dir.resolve()),
                                   "run_info": json.dumps(info), "topics": recorded}
    params = run_dir / "params.yaml"
    params.write_text(scenario.updated(extra).to_yaml())
    return params


def _flight_stack_report(run_dir: Path, scenario: Scenario) -> dict[str, Any] | None:
    """The bridge's own figures (packet rates, the firmware's clock, who closes which
    loop, a disarm), for the manifest's ``flight_stack``, once every node has ended."""
    stack = topics.FLIGHT_STACKS.get(scenario.controller)
    report = run_dir / stack.report if stack else None
    if report is None or not report.is_file():
        return None
    try:
        figures = json.loads(report.read_text())
    except (OSError, ValueError):
        return None  # the manifest says how the run ended; the report stays beside it
    return figures if isinstance(figures, dict) else None


def exits_after_the_end(node_procs: list[children.Child]) -> list[str]:
    """How each node but the recorder that is already gone exited."""
    return [children.exit_text(c) for c in node_procs
            if c.name != topics.RECORDER_NODE and c.exited()]


def _one_line(err: BaseException) -> str:
    """An error as one line; an OSError names its path and the system's reason."""
    if isinstance(err, OSError) and err.strerror:
        where = f": {err.filename}" if err.filename else ""
        return f"{err.strerror.lower()}{where}"
    return str(err)


