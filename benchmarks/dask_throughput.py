"""Campaign throughput on a local Dask cluster: runs per minute, and what returning run
folders from the workers costs.

python benchmarks/dask_throughput.py [--runs N] [--duration S]

For 1 and 2 workers (one thread each) and both ways of storing runs (returned by the
worker, the default; written by the worker into a shared --out), runs N runs of
brown backstepping of S simulated seconds and reports runs per minute, the median wall
time of a run on its worker, and the median time to pack a run folder on the worker and
unpack it on the client. All in the same minutes; nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from dask.distributed import LocalCluster

from quadsil.campaigns import backends

from quadsil.campaigns import campaign_spec


def one_campaign(workers: int, shared: bool, runs: int, duration: float, out: Path) -> dict:
    spec = campaign_spec.load_spec({"controllers": ["backstepping"], "noises": ["brown"],
                               "scales": [1.0], "injections": ["actuator"], "seeds": runs,
                               "duration": duration})
    (out / "runs").mkdir(parents=True)
    tasks = [spec.task(r, out / "runs" / r.name) for r in spec.runs()]
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      host="127.0.0.1", dashboard_address=None,
                      local_directory=str(out / "workers")) as cluster:
        backend = backends.DaskCluster(cluster.scheduler_address, shared_out=shared)
        began = time.monotonic()
        summaries = [s for batch in backend.map(tasks) for s in batch]
        wall = time.monotonic() - began
        backend.close()
    bad = [s for s in summaries if s["status"] != "finished"]
    if bad:
        raise SystemExit(f"{len(bad)} runs did not finish: {bad[0]['error']}")
    return {"per_min": 60 * runs / wall, "run_s": statistics.median(s["wall_s"] for s in summaries),
            "pack_s": statistics.median(s.get("pack_s", 0.0) for s in summaries),
            "unpack_s": statistics.median(s.get("unpack_s", 0.0) for s in summaries),
            "size_mb": sum(f.stat().st_size for f in (out / "runs").rglob("*") if f.is_file())
            / runs / 1e6}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--duration", type=float, default=20.0)
    opts = parser.parse_args()
    print(f"{opts.runs} runs of brown backstepping, {opts.duration:g} s simulated each")
    print("| workers | run folders | runs/min | run on worker (s) | pack (s) | unpack (s) "
          "| folder (MB) |\n|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            for shared in (False, True):
                r = one_campaign(workers, shared, opts.runs, opts.duration,
                                 Path(tmp) / f"w{workers}{'s' if shared else 'r'}")
                print(f"| {workers} | {'shared --out' if shared else 'returned'} "
                      f"| {r['per_min']:.1f} | {r['run_s']:.2f} | {r['pack_s']:.3f} "
                      f"| {r['unpack_s']:.3f} | {r['size_mb']:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
