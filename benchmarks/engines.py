"""A campaign's three engines on one spec: cost per run, its ratios, and the batch engine's
cost as the number of runs grows.

python benchmarks/engines.py [SPEC] [--jobs N] [--sample-seeds K] [--sizes 10,100,1000]

In one run, on the local pool:
1. SPEC (default scenarios/campaigns/robustness.yaml) with the batch engine, every run
   (with Numba installed, once with it and once with NumPy's kernel); then a sample of
   it, its first K seeds (default 1), with each of the three engines.
   Wall time of the runs and with the report, per run (the runs' time: the report is the
   same work for every engine), the graph's and simulate's cost per run over the batch's,
   and the largest relative difference between the sample's statistics.csv means of the
   batch engine and of each other one.
2. The batch engine on N runs of brown backstepping, 20 s each, for each N of --sizes:
   wall time, per run, and the peak resident memory of the campaign's processes (this one
   and its children, summed, sampled every 0.2 s).
Nothing is asserted (tests/test_batch.py and test_campaign.py hold the agreement).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

import quadsil
from quad_plant.jit import kernel_name

REPO = Path(__file__).resolve().parents[1]
ENGINES = ("graph", "simulate", "batch")


def tree_rss(root: int, skip: int) -> int:
    """Bytes resident in process root and all its descendants but skip."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                parents[int(entry)] = int(Path(f"/proc/{entry}/stat").read_text()
                                          .rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    family, grew = {root}, True
    while grew:
        more = {pid for pid, parent in parents.items() if parent in family} - family
        family |= more
        grew = bool(more)
    total = 0
    for pid in family - {skip}:
        try:
            pages = int(Path(f"/proc/{pid}/statm").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            continue
        total += pages * os.sysconf("SC_PAGE_SIZE")
    return total


def sample_forever(root: int) -> None:
    """The sampler process: the peak of tree_rss(root) every 0.2 s, printed at stdin's end."""
    peak, done = 0, threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
    while not done.wait(0.2):
        peak = max(peak, tree_rss(root, os.getpid()))
    print(peak, flush=True)


class PeakMemory:
    """The largest tree_rss of this process seen while the with block runs, sampled by a
    process of its own (a thread here would stop the campaign forking its runs)."""

    def __enter__(self) -> "PeakMemory":
        self._sampler = subprocess.Popen([sys.executable, __file__, "--sample-rss",
                                          str(os.getpid())], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, text=True)
        return self

    def __exit__(self, *exc) -> None:
        out, _ = self._sampler.communicate("")
        self.peak = int(out)


def timed(spec: dict, out: Path, engine: str, jobs: int) -> tuple[float, float, int, int]:
    """(wall s of the runs, wall s in all with the report, runs, peak bytes) of a campaign."""
    runs = math.prod(len(spec[k]) for k in ("controllers", "noises", "scales", "injections")) * (
        spec["seeds"] if isinstance(spec["seeds"], int) else len(spec["seeds"]))
    ended = []
    with PeakMemory() as memory:
        began = time.monotonic()
        quadsil.campaign(spec, out=out, jobs=jobs, engine=engine, max_runs=max(runs, 5000),
                         progress=lambda line: line.startswith(f"[{runs}/{runs}]")
                         and ended.append(time.monotonic()))
        wall = time.monotonic() - began
    return ended[0] - began, wall, runs, memory.peak


def means(out: Path) -> dict[tuple, dict[str, float]]:
    with open(out / "report" / "statistics.csv", newline="") as f:
        return {(r["controller"], r["noise"], r["scale"], r["injection"], r["axis"]):
                {k: float(v) for k, v in r.items() if k.endswith("_mean") and v}
                for r in csv.DictReader(f)}


def largest_difference(a: Path, b: Path) -> float:
    ours, theirs = means(a), means(b)
    return max((abs(theirs[k][m] - v) / max(abs(v), 1e-12)
                for k, cell in ours.items() for m, v in cell.items()), default=math.nan)


def main() -> None:
    if sys.argv[1:2] == ["--sample-rss"]:
        return sample_forever(int(sys.argv[2]))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", nargs="?", type=Path,
                        default=REPO / "scenarios" / "campaigns" / "robustness.yaml")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--sample-seeds", type=int, default=1)
    parser.add_argument("--sizes", default="10,100,1000",
                        help="run counts of the scaling part (e.g. 10,100,1000,10000)")
    args = parser.parse_args()
    spec = yaml.safe_load(args.spec.read_text())
    sample = {**spec, "seeds": args.sample_seeds}
    print(f"{args.spec.name}, --jobs {args.jobs}, batch kernel {kernel_name()}, "
          f"{time.strftime('%H:%M UTC %Y-%m-%d', time.gmtime())}")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        rows = [("batch", "every run", *timed(spec, root / "whole", "batch", args.jobs))]
        if kernel_name() == "numba":   # the same with NumPy's kernel, in the same minutes
            os.environ["QUADSIL_JIT"] = "0"
            rows.append(("batch", "every run, NumPy kernel",
                         *timed(spec, root / "numpy", "batch", args.jobs)))
            del os.environ["QUADSIL_JIT"]
        for engine in ENGINES:
            rows.append((engine, f"first {args.sample_seeds} seed(s)",
                         *timed(sample, root / engine, engine, args.jobs)))
        differences = {e: largest_difference(root / "batch", root / e) for e in ("graph", "simulate")}
    per_run = {engine: ran / n for engine, what, ran, _, n, _ in rows
               if not what.startswith("every run")}
    whole = rows[0][2] / rows[0][4]
    print("| engine | runs | runs' wall (s) | with the report (s) | per run (ms), runs only "
          "| peak memory (MiB) |\n|---|---|---|---|---|---|")
    for engine, what, ran, wall, n, peak in rows:
        print(f"| {engine} ({what}) | {n} | {ran:.1f} | {wall:.1f} | {ran / n * 1e3:.1f} "
              f"| {peak / 2**20:.0f} |")
    for engine in ("graph", "simulate"):
        print(f"{engine} per run / batch per run: {per_run[engine] / whole:.0f}x against the whole "
              f"spec's batch, {per_run[engine] / per_run['batch']:.0f}x against the sample's; "
              f"largest relative difference of a mean from batch's: {differences[engine]:.1e}")
    print("\nThe batch engine on N runs of brown backstepping, 20 s each:")
    print("| runs | runs' wall (s) | with the report (s) | per run (ms), runs only | peak memory "
          "(MiB) |\n|---|---|---|---|---|")
    for size in (int(s) for s in args.sizes.split(",")):
        scaling = {"controllers": ["backstepping"], "noises": ["brown"], "scales": [1.0],
                   "injections": ["actuator"], "seeds": size, "duration": 20.0}
        with tempfile.TemporaryDirectory() as tmp:
            ran, wall, n, peak = timed(scaling, Path(tmp) / "out", "batch", args.jobs)
        print(f"| {n} | {ran:.1f} | {wall:.1f} | {ran / n * 1e3:.1f} | {peak / 2**20:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
