"""Run SIL scenarios: python -m quadsil NOISE CONTROLLER [options] (or run_scenario.py).

Starts the plant, the controller, the noise injector and the recorder as separate ROS 2
processes in lockstep on simulated time and writes RUN_DIR/bag (rosbag2, MCAP).
NOISE or CONTROLLER "all" runs a campaign (all all: the paper's 5 x 3) and writes a
report. Exit codes: 0 finished, 1 a run failed, 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import yaml

from run_analysis.cli import add_band_option
from run_analysis.metrics import band_from_percent
from quad_contract.stepping import CLOCK_MODES
from quad_contract import arguments
from quad_contract.arguments import OneLineParser
from quad_contract import signals, topics
from quad_contract.paper import PAPER_LAWS, PAPER_NOISES
from quadsil import api
from quadsil.graph import domains
from quadsil.scenario import run_keys
from quadsil.campaigns import task
from quadsil.scenario.files import ScenarioError, choices, parse_yaml
BOTH_LEVELS = "both"  # --noise-level both: a campaign at each of api.NOISE_LEVELS


def program_name() -> str:
    """How the user started it: run_scenario.py (the checkout's shim) or python -m quadsil."""
    name = Path(sys.argv[0]).name
    return "python -m quadsil" if name == "__main__.py" else name


def parse_args(argv: list[str]) -> argparse.Namespace:
    noises, controllers = choices("noise"), choices("controllers")
    parser = OneLineParser(
        prog=program_name(), description=__doc__.split("\n\n")[0],
        epilog=f"NOISE: {', '.join(noises)}.  CONTROLLER: {', '.join(controllers)}.")
    parser.add_argument("noise", metavar="NOISE",
                        help="noise scenario: " + ", ".join(noises) + ", or all")
    parser.add_argument("controller", metavar="CONTROLLER",
                        help="control law: " + ", ".join(controllers) + ", all, external "
                             "(bring your own controller node) or package.module:Class (a plug-in law)")
    parser.add_argument("--duration", type=arguments.decimal, help="simulated seconds (default: scenario's)")
    parser.add_argument("--seed", type=arguments.integer, help="noise seed (default: scenario's)")
    parser.add_argument("--out", type=Path,
                        help="run (or campaign) folder to create "
                             "(default: runs/NOISE_CONTROLLER_seedN_TIME_PID in this folder)")
    parser.add_argument("--scenario", action="append", default=[], type=Path, metavar="FILE",
                        help="extra ROS 2 parameter file merged over the named scenario; "
                             "repeatable")
    parser.add_argument("--noise-level", choices=(*api.NOISE_LEVELS, BOTH_LEVELS),
                        default=topics.OUR_NOISE_LEVEL,
                        help="ours (default: the levels of docs/noise.md), as_printed (the "
                             "paper's 0.01 power on every channel, torques included, which "
                             "makes most runs diverge) or both (a campaign of each; its report "
                             "compares both with the paper)")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="NODE:NAME=VALUE",
                        help="override one parameter, e.g. -p controller:pid.kp=[1,0.1,0.1,0.1] "
                             "or -p /**:control_period=0.005 (VALUE is YAML); repeatable; the keys that "
                             "name a run (noise, law, seed, duration, clock) have their own "
                             "arguments")
    parser.add_argument("--clock", choices=CLOCK_MODES,
                        help="how the plant advances simulated time (default lockstep): "
                             "lockstep, each step waits for the command stamped with it "
                             "(deterministic); stepped, one control period per command that "
                             "follows the state, for controllers on a /clock timer; wallclock, "
                             "paced by the wall clock with the newest command held, for stacks "
                             "on their own clock")
    parser.add_argument("--real-time-factor", type=arguments.decimal, metavar="X",
                        help="with --clock wallclock: simulated seconds per wall second "
                             "(default 1; > 0, at most 10)")
    parser.add_argument("--wait", type=arguments.decimal, default=60.0, metavar="S",
                        help="with CONTROLLER external: wall-clock seconds to wait for it "
                             "(default 60). It may use any QoS: rclpy's default (RELIABLE, "
                             "VOLATILE), sensor data (BEST_EFFORT) or RELIABLE + TRANSIENT_LOCAL")
    parser.add_argument("--domain-id", type=arguments.integer, metavar="N",
                        help=f"use this ROS_DOMAIN_ID ({domains.DOMAIN_RANGE_TEXT}) instead of a free "
                             "one, e.g. to connect an external controller from another terminal")
    parser.add_argument("--tag", action="append", default=[], metavar="KEY=VALUE",
                        help="a label kept in the run's manifest under tags (VALUE is a YAML "
                             "scalar), e.g. --tag operator=ana --tag scale=2; repeatable; "
                             "campaigns tag each run with its coordinates")
    parser.add_argument("--jobs", type=arguments.integer, default=os.cpu_count() or 1, metavar="N",
                        help="campaign runs at once (default: the core count)")
    add_band_option(parser)
    parser.add_argument("--no-metrics", action="store_true",
                        help="do not print the metrics table after a run (campaign runs pass "
                             "this: their report has the metrics)")
    return parser.parse_args(argv)


def level_suffix(level: str, sep: str = "_") -> str:
    """How a run folder (and a progress line) names a level other than ours."""
    return "" if level == topics.OUR_NOISE_LEVEL else f"{sep}{level}"


def expand(name: str, kind: str) -> list[str]:
    """'all' to the paper's set, any other name to itself."""
    if name != "all":
        return [name]
    return list(PAPER_NOISES) if kind == "noise" else list(PAPER_LAWS)


def parse_tags(texts: list[str]) -> dict[str, object]:
    """--tag KEY=VALUE options to {key: YAML scalar}, checked as api.check_tags checks them."""
    tags: dict[str, object] = {}
    for text in texts:
        key, eq, raw = text.partition("=")
        try:
            value = parse_yaml(raw) if eq else None
        except yaml.YAMLError:
            value = None
        if not eq or key in tags or value is None:
            raise ScenarioError(
                f"--tag {key}: given twice" if key in tags and eq else
                f"--tag {text!r}: expected KEY=VALUE, KEY a name (letters, digits, _), VALUE "
                f"a finite number, true/false or text")
        tags[key] = value
    return api.check_tags(tags, api.CLI_NAMES)


def main(argv: list[str] | None = None) -> int:
    # SIGINT and SIGTERM alike: every clean-up path runs, exit 130.
    signals.handle_interrupts()
    if os.environ.pop("QUADSIL_DIE_WITH_PARENT", None):  # a campaign's run: end with it
        signals.die_with_parent()
    if os.getcwd() not in sys.path:  # plug-in laws import from here, as in the nodes (-m)
        sys.path.insert(1, os.getcwd())
    try:
        # A signal during the checks (a plug-in law's probe among them) ends here, once
        # they are done: nothing has been started or written yet.
        with signals.interrupts_deferred():
            args = parse_args(sys.argv[1:] if argv is None else argv)
            levels = list(api.NOISE_LEVELS) if args.noise_level == BOTH_LEVELS else [args.noise_level]
            plan = [(n, c, level, api.build_scenario(
                        n, c, duration=args.duration, seed=args.seed, params=args.param,
                        scenario_files=args.scenario, clock=args.clock,
                        real_time_factor=args.real_time_factor, noise_level=level,
                        names=api.CLI_NAMES))
                    for level in levels for n in expand(args.noise, "noise")
                    for c in expand(args.controller, "controller")]
            out = args.out or api.default_out(args.noise, args.controller,
                                              plan[0][3].named(run_keys.SEED))
            api.check_out_dir(out, api.CLI_NAMES)
            api.check_domain(args.domain_id, api.CLI_NAMES)
            tags = parse_tags(args.tag)
            try:
                band = band_from_percent(args.band)
            except ValueError as err:
                raise ScenarioError(str(err)) from None
            if args.jobs < 1:
                raise ScenarioError(f"--jobs {args.jobs}: expected 1 or more")
            api.check_wait(args.wait, api.CLI_NAMES)
            signals.check_interrupt()
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(task.NOTHING_STARTED, file=sys.stderr)
        return 130
    if len(plan) == 1 and "all" not in (args.noise, args.controller):
        return task.run_and_print(plan[0][3], out, wait=args.wait, domain_id=args.domain_id,
                       band=None if args.no_metrics else band,
                       tags={**tags, topics.NOISE_LEVEL_TAG: plan[0][2]})
    return run_paper_grid(plan, out, args, tags)


def run_paper_grid(plan: list, out: Path, args: argparse.Namespace,
                 tags: dict[str, object]) -> int:
    """Each run as its own process (forked), up to --jobs at once, then the report."""
    from quadsil.campaigns.backends import LocalPool
    from quadsil.campaigns.driver import run_tasks

    out.mkdir(parents=True)
    tasks = [task.RunTask(scenario, str(out / f"{noise}_{controller}{level_suffix(level)}"),
                     {**tags, topics.NOISE_LEVEL_TAG: level}, args.wait,
                     label=f"{noise} / {controller}{level_suffix(level, ' ')}")
             for noise, controller, level, scenario in plan]
    try:
        failed = run_tasks(tasks, LocalPool(args.jobs), progress=lambda text: print(text, flush=True))
    except KeyboardInterrupt:
        print(f"interrupted; partial campaign in {out}", file=sys.stderr)
        return 130
    from run_analysis.report import build_report
    print(f"report: {build_report(out, band=band_from_percent(args.band))}")
    return 1 if failed else 0


def main_entry() -> None:
    """The console entry point: exit with main()'s code, skipping Python's finalization."""
    signals.exit_now(main())
