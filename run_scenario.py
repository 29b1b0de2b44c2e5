#!/usr/bin/env python3
"""Run one SIL scenario: python run_scenario.py NOISE CONTROLLER [options].

Starts the plant, the controller, the noise injector and the recorder as separate ROS 2
processes in lockstep on simulated time and writes RUN_DIR/bag (rosbag2, MCAP).
Exit codes: 0 finished, 1 the run failed, 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from quadsil import scenario as scenarios
from quadsil import topics

REPO = Path(__file__).resolve().parent


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C so every clean-up path runs."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def parse_args(argv: list[str]) -> argparse.Namespace:
    noises, controllers = scenarios.choices("noise"), scenarios.choices("controllers")
    parser = argparse.ArgumentParser(
        prog="run_scenario.py", description=__doc__.split("\n\n")[0],
        epilog=f"NOISE: {', '.join(noises)}.  CONTROLLER: {', '.join(controllers)}.")
    parser.add_argument("noise", metavar="NOISE", help="noise scenario: " + ", ".join(noises))
    parser.add_argument("controller", metavar="CONTROLLER",
                        help="control law: " + ", ".join(controllers))
    parser.add_argument("--duration", type=float, help="simulated seconds (default: scenario's)")
    parser.add_argument("--seed", type=int, help="noise seed (default: scenario's)")
    parser.add_argument("--out", type=Path,
                        help="run folder to create (default: runs/NOISE_CONTROLLER_seedN_TIME)")
    return parser.parse_args(argv)


def overrides(args: argparse.Namespace) -> dict:
    out: dict = {}
    if args.duration is not None:
        out.setdefault(scenarios.SHARED, {})["duration"] = args.duration
    if args.seed is not None:
        out.setdefault(topics.NOISE_NODE, {})["seed"] = args.seed
    return out


def run_dir_for(args: argparse.Namespace, scenario: scenarios.Scenario) -> Path:
    if args.out is not None:
        return args.out
    seed = scenario.value(topics.NOISE_NODE, "seed")
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return REPO / "runs" / f"{args.noise}_{args.controller}_seed{seed}_{stamp}_{os.getpid()}"


def check_out_dir(path: Path) -> None:
    if path.exists():
        raise scenarios.ScenarioError(f"output folder {path} exists already; choose another --out")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise scenarios.ScenarioError(f"output folder {path} cannot be created: "
                                      f"{parent} is not writable")


def print_summary(result) -> None:
    m = result.manifest
    duration = m["duration_s"]
    print(f"bag: {result.run_dir / m['bag']}")
    print(f"manifest: {result.run_dir / 'manifest.json'}")
    print("messages: " + ", ".join(f"{t} {n}" for t, n in sorted(m["message_counts"].items())))
    print(f"simulated {duration:g} s in {result.wall_time:.2f} s wall "
          f"(real-time factor {duration / result.wall_time:.1f}x end to end, "
          f"{duration / result.stepping_time:.1f}x while stepping)")


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, _on_sigterm)
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        scenario = scenarios.build(args.noise, args.controller, overrides(args))
        run_dir = run_dir_for(args, scenario)
        check_out_dir(run_dir)
    except scenarios.ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from quadsil.orchestrator import RunError, execute  # after validation: rclpy is slow to import

    print(f"running {args.noise} / {args.controller} -> {run_dir}", flush=True)
    try:
        result = execute(scenario, run_dir)
    except KeyboardInterrupt:
        print(f"interrupted; partial run in {run_dir}", file=sys.stderr)
        return 130
    except RunError as err:
        print(f"error: {err} (logs: {run_dir / 'logs'})", file=sys.stderr)
        return 1
    print_summary(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
