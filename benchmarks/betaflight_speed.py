"""Betaflight in lockstep against a built-in law, alternating runs in the same minutes.

python benchmarks/betaflight_speed.py [--runs N] [--duration S]

Each round runs, in turn: `brown backstepping`, `brown betaflight` (100 Hz states) and
`brown betaflight -p /**:control_period=0.001` (1 kHz), each `--no-metrics`, and reads
the run's timing.json (benchmarks/ab.py's one_run). The order rotates every round. The
table gives each scenario's medians and its real-time factor end to end (simulated s per
wall s of the whole run) and while stepping. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

from ab import one_run  # noqa: E402

SCENARIOS = {
    "brown backstepping (100 Hz)": ["brown", "backstepping"],
    "brown betaflight (lockstep, 100 Hz)": ["brown", "betaflight"],
    "brown betaflight (lockstep, 1 kHz)": ["brown", "betaflight", "-p", "/**:control_period=0.001"],
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="rounds (default 3)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated s per run")
    opts = parser.parse_args()
    names = list(SCENARIOS)
    timings: dict[str, list[dict[str, float]]] = {name: [] for name in names}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(opts.runs):
            for j in range(len(names)):
                name = names[(i + j) % len(names)]
                args = [*SCENARIOS[name], "--duration", f"{opts.duration:g}"]
                timings[name].append(one_run(REPO, args, Path(tmp) / f"{i}_{j}"))
    print(f"{opts.runs} rounds of {opts.duration:g} s runs, rotating")
    print("| run | total (s) | stepping (s) | real-time factor, end to end | while stepping |")
    print("|---|---|---|---|---|")
    for name in names:
        total = statistics.median(t["total_s"] for t in timings[name])
        stepping = statistics.median(t["stepping_s"] for t in timings[name])
        print(f"| {name} | {total:.2f} | {stepping:.2f} | {opts.duration / total:.1f}x "
              f"| {opts.duration / stepping:.1f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
