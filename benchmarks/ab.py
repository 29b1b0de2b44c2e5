"""A/B of two checkouts of quadsil on one scenario, alternating runs in the same minutes.

python benchmarks/ab.py OLD_DIR NEW_DIR [--runs N] [-- RUN_SCENARIO_ARGS ...]

Each round runs `python run_scenario.py ARGS --no-metrics` in OLD_DIR, then in NEW_DIR
(the order swaps every round), and reads the run's timing.json. The machine's speed
drifts 2-3x within an hour, so only pairs taken side by side are compared: the table
gives each side's median and the median of the per-round ratios. Nothing is asserted.
Make OLD_DIR with e.g. `git worktree add /tmp/old COMMIT`.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

PHASES = ("startup_and_discovery_s", "stepping_s", "drain_and_close_s", "total_s")


def one_run(checkout: Path, args: list[str], out: Path) -> dict[str, float]:
    done = subprocess.run([sys.executable, "run_scenario.py", *args, "--no-metrics", "--out",
                           str(out)], cwd=checkout, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:  # say why: a benchmark that hides a failing run hides a bug
        raise SystemExit(f"{checkout}: run {out.name} exited {done.returncode}: "
                         f"{done.stderr.strip()}")
    return json.loads((out / "timing.json").read_text())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--runs", type=int, default=6, help="rounds (default 6)")
    parser.add_argument("args", nargs="*", default=["brown", "backstepping"],
                        help="run_scenario.py arguments, after -- (default: brown backstepping)")
    argv = sys.argv[1:]
    # What follows -- is run_scenario.py's: argparse refused positionals after an option
    # ("OLD NEW --runs 2 brown betaflight")
    split = argv.index("--") if "--" in argv else len(argv)
    opts = parser.parse_args(argv[:split])
    opts.args = argv[split + 1:] or opts.args
    timings: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(opts.runs):
            order = (("old", opts.old), ("new", opts.new))
            for name, checkout in (order if i % 2 == 0 else order[::-1]):
                timings[name].append(one_run(checkout.resolve(), opts.args,
                                             Path(tmp) / f"{name}{i}"))
    print(f"{opts.runs} rounds of run_scenario.py {' '.join(opts.args)}, alternating")
    print("| phase | old median (s) | new median (s) | new/old, median of rounds |")
    print("|---|---|---|---|")
    for phase in PHASES:
        old = [t[phase] for t in timings["old"]]
        new = [t[phase] for t in timings["new"]]
        ratio = statistics.median(n / o for n, o in zip(new, old))
        print(f"| {phase} | {statistics.median(old):.3f} | {statistics.median(new):.3f} "
              f"| {ratio:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
