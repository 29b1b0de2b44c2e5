"""Run a Monte Carlo campaign: python run_campaign.py SPEC [--out DIR] [--scheduler ADDR].

SPEC is a campaign file (scenarios/campaigns/*.yaml): controllers x noise colors x noise
scales x injection points x seeds. Runs already finished are skipped, so a rerun (or a
rerun after Ctrl-C) completes only what is missing. Then the statistics report is written
to DIR/report/statistics.md. Exit codes: 0 all finished, 1 some failed, 2 bad input.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from quad_contract import signals
from quad_contract import arguments
from quad_contract.arguments import OneLineParser
from quad_contract.runfolder import ENGINE_GRAPH, ENGINES
from quadsil.scenario.files import ScenarioError


def main(argv: list[str] | None = None) -> int:
    # SIGINT and SIGTERM alike; while runs are live, only at the pool's wake-ups (processes).
    signals.handle_interrupts()
    parser = OneLineParser(prog="run_campaign.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", type=Path, help="campaign file, e.g. scenarios/campaigns/small.yaml")
    parser.add_argument("--out", type=Path, help="campaign folder (default runs/campaign_SPEC in "
                        "this folder); with --scheduler --shared-out, a path every worker can "
                        "write")
    parser.add_argument("--jobs", type=arguments.integer, default=os.cpu_count() or 1,
                        help="local pool: runs at once (default: the core count)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed scheduler instead of locally")
    parser.add_argument("--scheduler-timeout", type=arguments.decimal, default=None, metavar="S",
                        help="with --scheduler: wall-clock seconds to wait for it to answer "
                             "(default 10)")
    parser.add_argument("--shared-out", action="store_true",
                        help="with --scheduler: the workers write the run folders into --out "
                             "themselves (a shared file system); by default each returns its "
                             "run folders to this process, which stores them")
    parser.add_argument("--engine", choices=ENGINES, default=ENGINE_GRAPH,
                        help="graph (default): each run the ROS 2 graph, a bag each, the "
                             "reference for a report; simulate: the same closed loop in this "
                             "process (lockstep, actuator noise, no ROS), for quick sweeps; "
                             "batch: simulate's runs computed many at once as arrays, for "
                             "thousands of seeds")
    parser.add_argument("--retry-failed", action="store_true", help="rerun failed runs")
    parser.add_argument("--max-runs", type=arguments.integer, default=None, metavar="N",
                        help="allow a spec of up to N runs (default 5000)")
    args = parser.parse_args(argv)
    try:
        signals.resume_raising()
    except KeyboardInterrupt:
        print("interrupted before anything started; nothing was written", file=sys.stderr)
        return 130
    from quadsil import api
    for flag, given in (("--shared-out", args.shared_out),
                        ("--scheduler-timeout", args.scheduler_timeout is not None)):
        if given and not args.scheduler:
            print(f"error: {flag}: only with --scheduler", file=sys.stderr)
            return 2
    try:
        # Bad input is a ScenarioError, one line, before anything starts.
        table = api.campaign(args.spec, out=args.out, jobs=args.jobs, scheduler=args.scheduler,
                             shared_out=args.shared_out, retry_failed=args.retry_failed,
                             progress=lambda text: print(text, flush=True),
                             max_runs=args.max_runs, engine=args.engine,
                             scheduler_timeout=args.scheduler_timeout, names=api.CLI_NAMES)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        out = args.out or api.campaign_out(args.spec)
        print(f"interrupted; rerun the same command to finish {out}", file=sys.stderr)
        return 130
    except (FileNotFoundError, ValueError) as err:  # e.g. every run failed: nothing to report
        print(f"error: no report: {err}", file=sys.stderr)
        return 1
    print(f"report: {table.report}")
    return 1 if table.failed else 0


def main_entry() -> None:
    sys.exit(main())
