"""The Python API against the CLI, and what loading a run costs.

python benchmarks/api.py [--runs N]

Each round runs the default scenario (brown backstepping, 20 s) once through
`run_scenario.py` and once through `quadsil.run` in a fresh interpreter (the order swaps
every round) and times both end to end, wall clock, interpreter start included. Then it
times `quadsil.load(RUN).metrics()` of one of those runs, in a fresh interpreter each
time, import excluded. Only pairs taken side by side are compared (the machine's speed
drifts). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ARGS = ["brown", "backstepping"]
API_RUN = "import sys, quadsil; quadsil.run({noise!r}, {controller!r}, out=sys.argv[1])"
LOAD = ("import sys, time, quadsil; from metrics_recorder import reader, metrics; "
        "t = time.perf_counter(); quadsil.load(sys.argv[1]).metrics(); "
        "print(time.perf_counter() - t)")


def timed(command: list[str]) -> float:
    began = time.perf_counter()
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command[:4])}... exited {done.returncode}: "
                         f"{done.stderr.strip()[-300:]}")
    return time.perf_counter() - began


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=6, help="rounds (default 6)")
    opts = parser.parse_args()
    cli, api = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(opts.runs):
            sides = [("cli", [sys.executable, "run_scenario.py", *ARGS, "--no-metrics",
                              "--out", f"{tmp}/cli{i}"]),
                     ("api", [sys.executable, "-c", API_RUN.format(noise=ARGS[0],
                                                                   controller=ARGS[1]),
                              f"{tmp}/api{i}"])]
            for name, command in (sides if i % 2 == 0 else sides[::-1]):
                (cli if name == "cli" else api).append(timed(command))
        loads = [float(subprocess.run([sys.executable, "-c", LOAD, f"{tmp}/api0"], cwd=REPO,
                                      capture_output=True, text=True, check=True).stdout)
                 for _ in range(opts.runs)]
    print(f"{opts.runs} rounds of {' '.join(ARGS)} (20 s simulated), alternating")
    print("| path | median wall (s) |\n|---|---|")
    print(f"| run_scenario.py | {statistics.median(cli):.2f} |")
    print(f"| quadsil.run | {statistics.median(api):.2f} |")
    ratio = statistics.median(a / c for a, c in zip(api, cli))
    print(f"api/cli, median of rounds: {ratio:.3f}")
    print(f"quadsil.load(RUN).metrics(): median {statistics.median(loads) * 1e3:.0f} ms, "
          f"max {max(loads) * 1e3:.0f} ms over {len(loads)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
