"""The Python API against the CLI, and what loading a run costs.

python benchmarks/api.py [--runs N]

Each round runs the default scenario (brown backstepping, 20 s) once through
`run_scenario.py` and once through `quadsil.run` in a fresh interpreter (the order swaps
every round), timing the whole command (interpreter start and exit included) and the
run itself (its timing.json, written by the orchestrator either way). Then it times
`quadsil.load(RUN).metrics()` of one of those runs in a fresh interpreter, the imports
apart. Only pairs taken side by side are compared (the machine's speed
drifts). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ARGS = ["brown", "backstepping"]
API_RUN = "import sys, quadsil; quadsil.run({noise!r}, {controller!r}, out=sys.argv[1])"
LOAD = ("import time; t0 = time.perf_counter(); import sys, quadsil; "
        "from quadsil import api; from run_analysis import reader, metrics; "
        "t = time.perf_counter(); quadsil.load(sys.argv[1]).metrics(); "
        "print(t - t0, time.perf_counter() - t)")


def timed(command: list[str], run_dir: str) -> tuple[float, float]:
    """(wall s of the whole command, the run's own total_s from its timing.json)."""
    began = time.perf_counter()
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command[:4])}... exited {done.returncode}: "
                         f"{done.stderr.strip()[-300:]}")
    wall = time.perf_counter() - began
    return wall, json.loads((Path(run_dir) / "timing.json").read_text())["total_s"]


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
                (cli if name == "cli" else api).append(timed(command, command[-1]))
        loads = [[float(v) for v in subprocess.run(
                    [sys.executable, "-c", LOAD, f"{tmp}/api0"], cwd=REPO, capture_output=True,
                    text=True, check=True).stdout.split()] for _ in range(opts.runs)]
    print(f"{opts.runs} rounds of {' '.join(ARGS)} (20 s simulated), alternating")
    print("| path | median wall of the command (s) | median run total_s (timing.json) |")
    print("|---|---|---|")
    for name, side in (("run_scenario.py", cli), ("quadsil.run", api)):
        print(f"| {name} | {statistics.median(w for w, _ in side):.2f} "
              f"| {statistics.median(t for _, t in side):.3f} |")
    for k, what in ((0, "command wall"), (1, "run total_s")):
        ratio = statistics.median(a[k] / c[k] for a, c in zip(api, cli))
        print(f"api/cli {what}, median of rounds: {ratio:.3f}")
    calls = [c for _, c in loads]
    print(f"import quadsil (and its API, reader, metrics): median "
          f"{statistics.median(i for i, _ in loads) * 1e3:.0f} ms")
    print(f"quadsil.load(RUN).metrics(), after the import: median "
          f"{statistics.median(calls) * 1e3:.0f} ms, max {max(calls) * 1e3:.0f} ms over "
          f"{len(calls)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
