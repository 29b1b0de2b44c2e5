"""What a run is, in words: the manifest's description of it, the help for a node that
joins from outside, and one line for how it ended (pure)."""

from __future__ import annotations

import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any
from quad_contract.runfolder import ENGINE_GRAPH
from quad_contract.status import end_reason
from quad_contract.stepping import LOCKSTEP, STEPPED
from quadsil.version import __version__
from quad_contract import topics
from quadsil.scenario import run_keys
from quadsil.scenario.files import NODE_SPECS, Scenario


REPO = Path(__file__).resolve().parents[2]  # the checkout, where git_commit asks


STATUS_RUNNING = "running"  # the early manifest's status, until the recorder writes its own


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


def tag_units(tags: dict[str, Any]) -> dict[str, str]:
    """The unit of each tag that is a parameter (NODE:NAME, a campaign's swept value), as
    its node's spec gives it: the analysis labels its axes with them."""
    out = {}
    for key in tags:
        node, _, name = key.partition(":")
        spec = NODE_SPECS.get(node, {}).get(name)
        if spec is not None and spec.unit:
            out[key] = spec.unit
    return out


def run_info(scenario: Scenario, domain_id: int, tags: dict[str, Any] | None = None
             ) -> dict[str, Any]:
    return {
        "engine": ENGINE_GRAPH,
        "tags": dict(tags or {}),
        "tag_units": tag_units(dict(tags or {})),
        **scenario.labels(scenario.clock_mode()),
        **scenario.scoring(),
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
    mode = scenario.clock_mode()
    rule, example = MODE_RULES[mode]
    rule = rule.format(rtf=scenario.named(run_keys.REAL_TIME_FACTOR))
    return EXTERNAL_HELP.format(wait=wait, domain=domain_id, mode=mode, rule=rule,
                                example=example)


def failure_text(manifest: dict[str, Any]) -> str:
    """One line: how the run ended and why, from its manifest."""
    status = manifest["status"]
    why = end_reason(manifest)
    text = f"run {why}" if why.startswith(status) else f"run {status}: {why or 'see the logs'}"
    return text + (f"; {manifest['silent']}" if manifest.get("silent") else "")
