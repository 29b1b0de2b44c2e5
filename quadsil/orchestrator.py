"""Run one scenario: start the graph, wait until it is connected, step it, shut it down.

Only the orchestrator talks to the process table; the nodes only talk ROS. The run
ends when the recorder has closed the bag (it exits by itself once the plant reports
the end and every step is on disk); any other node exiting first is a failure.
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from metrics_recorder.bag import MANIFEST, read_manifest, write_manifest
from quadsil import __version__, processes, topics
from quadsil.scenario import Scenario

NODE_MODULES = {
    topics.RECORDER_NODE: "metrics_recorder",
    topics.PLANT_NODE: "quad_plant",
    topics.CONTROLLER_NODE: "quad_controllers",
    topics.NOISE_NODE: "noise_injector",
}

REPO = Path(__file__).resolve().parent.parent


def sensor_noise_on(scenario: Scenario) -> bool:
    return scenario.value(topics.NOISE_NODE, "injection") in ("sensor", "both")


def graph(scenario: Scenario) -> list[tuple[str, int, int]]:
    """(topic, publishers, subscribers) the run needs connected before its first step."""
    edges = [(topics.REFERENCE, 1, 2), (topics.WRENCH_COMMAND, 1, 2),
             (topics.WRENCH_APPLIED, 1, 2), (topics.WRENCH_NOISE, 1, 1),
             (topics.ROTOR_SPEEDS, 1, 1), (topics.CLOCK, 1, 1), (topics.RUN_STATUS, 1, 1),
             (topics.STATE, 1, 2)]
    if sensor_noise_on(scenario):
        edges += [(topics.STATE_MEASURED, 1, 2), (topics.STATE_NOISE, 1, 1)]
    return edges


def node_arguments(scenario: Scenario) -> dict[str, list[str]]:
    """Extra ROS arguments per node: with sensor noise the controller reads the noisy state."""
    if sensor_noise_on(scenario):
        return {topics.CONTROLLER_NODE: ["-r", f"{topics.STATE}:={topics.STATE_MEASURED}"]}
    return {}


class RunError(RuntimeError):
    """A run that started but did not finish; the message is one line."""


@dataclass
class RunResult:
    run_dir: Path
    manifest: dict[str, Any]
    wall_time: float       # s, command to closed bag
    stepping_time: float   # s, first step to closed bag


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


def run_info(scenario: Scenario, domain_id: int) -> dict[str, Any]:
    return {
        "noise": scenario.noise,
        "controller": scenario.controller,
        "seed": scenario.value(topics.NOISE_NODE, "seed"),
        "duration_s": scenario.value(topics.PLANT_NODE, "duration"),
        "control_period_s": scenario.value(topics.PLANT_NODE, "control_period"),
        "scenario_files": [str(f) for f in scenario.files],
        "params_file": "params.yaml",
        "ros_domain_id": domain_id,
        "git_commit": git_commit(),
        "versions": versions(),
        "started_at": datetime.now(timezone.utc).isoformat(),
    }


def execute(scenario: Scenario, run_dir: Path, connect_timeout: float = 60.0) -> RunResult:
    """Run the scenario into run_dir (which must not exist yet)."""
    began = time.monotonic()
    run_dir.mkdir(parents=True)
    (run_dir / "logs").mkdir()
    with processes.DomainLease() as domain_id:
        recorded = list(topics.BASE_TOPICS)
        if sensor_noise_on(scenario):
            recorded += topics.SENSOR_TOPICS
        scenario.sections.setdefault(topics.RECORDER_NODE, {}).update(
            run_dir=str(run_dir.resolve()), run_info=json.dumps(run_info(scenario, domain_id)),
            topics=recorded)
        params = run_dir / "params.yaml"
        params.write_text(scenario.to_yaml())
        env = processes.ros_env(domain_id)
        children: list[processes.Child] = []
        try:
            extra = node_arguments(scenario)
            for name, module in NODE_MODULES.items():
                children.append(processes.Child(name, module, params, run_dir / "logs", env,
                                                extra.get(name, [])))
            started = _connect_and_start(domain_id, children, graph(scenario), connect_timeout)
            _wait_for_recorder(children)
        except BaseException as err:
            processes.stop(children)
            _record_failure(run_dir, err)
            raise
        processes.stop(children)
    manifest = read_manifest(run_dir)
    if manifest["status"] != "finished":
        raise RunError(f"run {manifest['status']}: "
                       f"{(manifest.get('plant_report') or {}).get('message', 'see logs')}")
    now = time.monotonic()
    return RunResult(run_dir, manifest, now - began, now - started)


def _connect_and_start(domain_id: int, children: list[processes.Child],
                       edges: list[tuple[str, int, int]], timeout: float) -> float:
    """Wait for every endpoint in edges, then call the plant's start service."""
    import rclpy  # here, so that a bad scenario fails before rclpy's start-up cost
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("orchestrator", context=context)
    try:
        deadline = time.monotonic() + timeout
        client = node.create_client(Trigger, topics.PLANT_START_SERVICE)
        while _missing(node, edges) or not client.service_is_ready():
            _fail_if_exited(children)
            if time.monotonic() > deadline:
                raise RunError(f"graph not connected after {timeout:g} s: "
                               f"{_missing(node, edges) or 'plant start service'} missing")
            processes.wait_any(children, 0.01)
        future = client.call_async(Trigger.Request())
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        if not future.done() or not future.result().success:
            raise RunError("the plant did not accept the start request")
        return time.monotonic()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _missing(node, edges: list[tuple[str, int, int]]) -> str:
    """The first endpoint not yet in the graph, or '' when all are."""
    for topic, pubs, subs in edges:
        have_pubs, have_subs = node.count_publishers(topic), node.count_subscribers(topic)
        if have_pubs < pubs or have_subs < subs:
            return f"{topic} ({have_pubs}/{pubs} publishers, {have_subs}/{subs} subscribers)"
    return ""


def _fail_if_exited(children: list[processes.Child]) -> None:
    for child in children:
        if child.exited():
            detail = child.last_log_line()
            raise RunError(f"{child.name} exited with code {child.proc.returncode}"
                           + (f": {detail}" if detail else ""))


def _wait_for_recorder(children: list[processes.Child]) -> None:
    [recorder] = [c for c in children if c.name == topics.RECORDER_NODE]
    while not recorder.exited():
        exited = processes.wait_any(children, 1.0)
        others = [c for c in exited if c is not recorder]
        if others:
            _fail_if_exited(others)


def _record_failure(run_dir: Path, err: BaseException) -> None:
    """Put the cause of an abnormal end into the manifest the recorder left (or a new one)."""
    cause = "interrupted" if isinstance(err, KeyboardInterrupt) else str(err)
    try:
        manifest = read_manifest(run_dir)
    except (OSError, ValueError):
        manifest = {"status": "failed", "bag": None}
    manifest["status"] = "interrupted" if isinstance(err, KeyboardInterrupt) else "failed"
    manifest["failure"] = cause
    write_manifest(run_dir, manifest)


__all__ = ["execute", "RunError", "RunResult", "MANIFEST"]
