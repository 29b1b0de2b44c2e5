"""A campaign's two engines on one spec: runs per minute, and how far their statistics lie apart.

python benchmarks/engines.py [SPEC] [--jobs N]

Runs SPEC (default scenarios/campaigns/small.yaml) with the graph engine, then with
simulate, on the local pool, in the same minutes, and prints each engine's wall time
and runs per minute, and the largest relative difference between the two
statistics.csv files' means. Nothing is asserted (tests/test_campaign.py holds the
agreement).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import tempfile
import time
from pathlib import Path

import quadsil

REPO = Path(__file__).resolve().parents[1]


def timed_campaign(spec: Path, out: Path, engine: str, jobs: int) -> tuple[float, int]:
    began = time.monotonic()
    quadsil.campaign(spec, out=out, jobs=jobs, engine=engine)
    return time.monotonic() - began, len(list((out / "runs").iterdir()))


def means(out: Path) -> dict[tuple, dict[str, float]]:
    with open(out / "report" / "statistics.csv", newline="") as f:
        return {(r["controller"], r["noise"], r["scale"], r["injection"], r["axis"]):
                {k: float(v) for k, v in r.items() if k.endswith("_mean") and v}
                for r in csv.DictReader(f)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", nargs="?", type=Path,
                        default=REPO / "scenarios" / "campaigns" / "small.yaml")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for engine in ("graph", "simulate"):
            wall, runs = timed_campaign(args.spec, Path(tmp) / engine, engine, args.jobs)
            rows.append((engine, runs, wall))
        graph, simulated = means(Path(tmp) / "graph"), means(Path(tmp) / "simulate")
        worst = max((abs(simulated[k][m] - v) / max(abs(v), 1e-12)
                     for k, cell in graph.items() for m, v in cell.items()), default=math.nan)
    print(f"{args.spec.name}, --jobs {args.jobs}, {time.strftime('%H:%M UTC %Y-%m-%d', time.gmtime())}")
    print("| engine | runs | wall (s) | runs/min |\n|---|---|---|---|")
    for engine, runs, wall in rows:
        print(f"| {engine} | {runs} | {wall:.1f} | {runs / wall * 60:.0f} |")
    print(f"largest relative difference of a mean between the engines: {worst:.1e}")


if __name__ == "__main__":
    main()
