"""Lateness of the plant's steps against its wall-clock schedule (--clock wallclock).

python benchmarks/wallclock.py [--duration S] [--rtf X] [--runs N]

Runs `run_scenario.py white backstepping --clock wallclock` (the built-in controller
answers each state) and reads every step's lateness from /quad/step_timing: how long
after t0 + k * period / rtf step k actually began. Prints p50, p99 and max per run and
over all steps, with the stale steps and overruns. A benchmark, never a test.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from run_analysis.reader import messages  # noqa: E402
from quad_contract import topics  # noqa: E402


def lateness_of(run_dir: Path) -> np.ndarray:
    """s, one value per step, from the bag."""
    index = topics.STEP_TIMING_NAMES.index("lateness")
    return np.array([msg.position[index] for _, _, msg in
                     messages(run_dir / "bag", [topics.STEP_TIMING])])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--rtf", type=float, default=1.0)
    parser.add_argument("--runs", type=int, default=3)
    opts = parser.parse_args()
    every = []
    print("| run | steps | p50 (ms) | p99 (ms) | max (ms) | overruns | stale |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(opts.runs):
            out = Path(tmp) / f"run{i}"
            subprocess.run([sys.executable, str(REPO / "run_scenario.py"), "white",
                            "backstepping", "--clock", "wallclock", "--real-time-factor",
                            str(opts.rtf), "--duration", str(opts.duration), "--no-metrics",
                            "--out", str(out)], check=True, capture_output=True, timeout=600)
            late = lateness_of(out)
            timing = json.loads((out / "manifest.json").read_text())["timing"]
            every.append(late)
            p50, p99 = np.percentile(late, [50, 99]) * 1e3
            print(f"| {i + 1} | {len(late)} | {p50:.2f} | {p99:.2f} | {late.max() * 1e3:.2f} "
                  f"| {timing['overruns']} | {timing['stale_steps']} |")
    late = np.concatenate(every)
    p50, p99 = np.percentile(late, [50, 99]) * 1e3
    print(f"| all | {len(late)} | {p50:.2f} | {p99:.2f} | {late.max() * 1e3:.2f} | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
