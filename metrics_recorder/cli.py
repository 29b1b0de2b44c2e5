"""python -m metrics_recorder recover RUN: rebuild a readable bag after the recorder was
killed. The analysis of runs (info, metrics, plot, report, statistics) is
``python -m run_analysis``."""

from __future__ import annotations

import sys
from pathlib import Path

from quad_contract.runfolder import BAG_DIR, run_folder
from quad_contract.arguments import OneLineParser, error_text

ANALYSIS_COMMANDS = ("info", "metrics", "plot", "report", "statistics")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] and argv[0] in ANALYSIS_COMMANDS:
        print(f"error: {argv[0]} is the analysis's: python -m run_analysis {' '.join(argv)}",
              file=sys.stderr)
        return 2
    parser = OneLineParser(prog="python -m metrics_recorder",
                           description="The recorder's own tools (the node runs with --ros-args).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("recover", help="rebuild a readable bag after the recorder was killed")
    p.add_argument("run", type=Path)
    args = parser.parse_args(argv)
    from metrics_recorder.recover import recover
    try:
        counts = recover(run_folder(args.run))
    except (OSError, ValueError) as err:
        print(f"error: {error_text(err)}", file=sys.stderr)
        return 2
    print(f"recovered {sum(counts.values())} messages into {run_folder(args.run) / BAG_DIR}")
    return 0
