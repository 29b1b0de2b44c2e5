"""Speed of the bench, measured in one invocation (issue: "Fast enough that nobody waits").

python benchmarks/bench.py [--quick] [--executor events|single] [--rounds N]

Prints a table and writes benchmarks/results/bench-TIME.json. Everything is measured
side by side in this one run, because the machine is noisy: in each of N rounds the
bare relays right before the real graph, and the ratio within the round; the table
gives medians over the rounds. Nothing here is asserted; tests never time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from quadsil.graph import domains  # noqa: E402


def python_loop_s() -> float:
    """Seconds for a 10-million-step pure-Python loop: this machine's speed of the moment.

    It drifts by 2-3x within an hour here, so the table says which phase it was taken in.
    """
    began = time.perf_counter()
    total = 0
    for i in range(10_000_000):
        total += i
    return time.perf_counter() - began


def relay(executor: str, form: str, steps: int, sink: bool = False) -> float:
    """Steps per second of the bare 3-process relay (plus a 4th reading every topic)."""
    with domains.DomainLease() as domain_id:
        env = domains.ros_env(domain_id)
        script = str(REPO / "benchmarks" / "relay.py")
        args = [executor, form, str(steps)]
        relays = [subprocess.Popen([sys.executable, script, role, *args], env=env)
                  for role in ("relay1", "relay2") + (("sink",) if sink else ())]
        try:
            out = subprocess.run([sys.executable, script, "source", *args],
                                 env=env, capture_output=True, text=True, timeout=300)
        finally:
            for p in relays:
                p.terminate()
                p.wait()
    return json.loads(out.stdout.strip().splitlines()[-1])["steps_per_s"]


def run_cli(out: Path, *args: str) -> float:
    began = time.monotonic()
    subprocess.run([sys.executable, str(REPO / "run_scenario.py"), *args, "--out", str(out)],
                   check=True, capture_output=True, timeout=3600, cwd=REPO)
    return time.monotonic() - began


def peak_rss(run_dir: Path) -> dict[str, int]:
    out = {}
    for log in sorted((run_dir / "logs").glob("*.log")):
        lines = [line for line in log.read_text().splitlines() if line.startswith("peak_rss_kib=")]
        if lines:
            out[log.stem] = int(lines[-1].split()[0].split("=")[1])
    return out


def cpu_seconds(run_dir: Path) -> dict[str, float]:
    out = {}
    for log in sorted((run_dir / "logs").glob("*.log")):
        lines = [line for line in log.read_text().splitlines() if " cpu_s=" in line]
        if lines:
            out[log.stem] = float(lines[-1].split("cpu_s=")[1])
    return out


def analysis_time(run_dir: Path) -> float:
    from run_analysis.metrics import run_metrics
    from run_analysis.reader import load_run
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        run_metrics(load_run(run_dir))
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="skip the 10-minute memory run and the campaigns")
    parser.add_argument("--executor", default="events", choices=("events", "single"))
    parser.add_argument("--steps", type=int, default=2000, help="relay steps (default 2000)")
    parser.add_argument("--rounds", type=int, default=5,
                        help="relay-relay-graph rounds; medians are reported (default 5)")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="quadsil-bench-"))
    ex = ["-p", f"/**:executor={args.executor}"]
    result: dict = {"machine": {"cores": os.cpu_count(), "python": platform.python_version(),
                                "platform": platform.platform()},
                    "executor": args.executor}

    result["python_loop_s_before"] = python_loop_s()
    rounds = []
    for i in range(args.rounds):
        objects = relay(args.executor, "objects", args.steps)
        raw = relay(args.executor, "bytes", args.steps)
        raw_sink = relay(args.executor, "bytes", args.steps, sink=True)
        run_dir = tmp / f"default-{i}"
        # Command to closed bag, as the issue defines it: without the metrics table the
        # CLI prints after the bag is closed (the analysis is measured on its own below).
        wall = run_cli(run_dir, "brown", "backstepping", "--no-metrics", *ex)
        timing = json.loads((run_dir / "timing.json").read_text())
        rate = timing["steps"] / timing["stepping_s"]
        rounds.append({"relay_objects_steps_per_s": objects, "relay_bytes_steps_per_s": raw,
                       "relay_bytes_sink_steps_per_s": raw_sink,
                       "graph_steps_per_s": rate, "ratio_to_relay_objects": rate / objects,
                       "ratio_to_relay_bytes": rate / raw,
                       "ratio_to_relay_bytes_sink": rate / raw_sink, "wall_s": wall, **timing})
    result["rounds"] = rounds
    result["median"] = {key: statistics.median(r[key] for r in rounds)
                        for key in rounds[0] if key != "steps"}
    med = result["median"]
    med["real_time_factor_end_to_end"] = 20.0 / med["wall_s"]
    med["real_time_factor_stepping"] = 20.0 / med["stepping_s"]
    default = tmp / "default-0"
    result["analysis_s"] = analysis_time(default)
    result["peak_rss_kib_20s"] = peak_rss(default)
    result["cpu_s_20s"] = cpu_seconds(default)
    if not args.quick:
        run_cli(tmp / "long", "brown", "backstepping", "--duration", "600", *ex)
        long_rss = peak_rss(tmp / "long")
        result["peak_rss_kib_600s"] = long_rss
        result["peak_rss_growth"] = {k: long_rss[k] / v - 1
                                     for k, v in result["peak_rss_kib_20s"].items() if k in long_rss}
        jobs = os.cpu_count() or 1
        result["campaign_parallel_s"] = run_cli(tmp / "par", "all", "all", "--jobs", str(jobs), *ex)
        result["campaign_sequential_s"] = run_cli(tmp / "seq", "all", "all", "--jobs", "1", *ex)
        result["campaign_jobs"] = jobs
        result["campaign_results_identical"] = all(
            (tmp / "par" / "report" / f"{n}.csv").read_text()
            == (tmp / "seq" / "report" / f"{n}.csv").read_text()
            for n in ("white", "pink", "brown", "blue", "purple"))
    result["python_loop_s_after"] = python_loop_s()
    report(result)
    results = REPO / "benchmarks" / "results"
    results.mkdir(exist_ok=True)
    path = results / f"bench-{time.strftime('%Y%m%d-%H%M%S')}.json"
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"\nwritten: {path} (run folders in {tmp})")
    return 0


def report(r: dict) -> None:
    g = r["median"]
    n = len(r["rounds"])
    rows = [
        ("machine", f"{r['machine']['cores']} cores, Python {r['machine']['python']}", ""),
        ("executor", r["executor"], f"medians of {n} rounds"),
        ("machine speed: 10M-step Python loop, before / after",
         f"{r['python_loop_s_before']:.2f} / {r['python_loop_s_after']:.2f} s",
         "(it drifts 2-3x here; compare only within a run)"),
        ("bare relay, message objects", f"{g['relay_objects_steps_per_s']:.0f} steps/s", ""),
        ("bare relay, serialized bytes", f"{g['relay_bytes_steps_per_s']:.0f} steps/s", ""),
        ("  the same plus a 4th process reading every topic",
         f"{g['relay_bytes_sink_steps_per_s']:.0f} steps/s", "(the recorder's share)"),
        ("graph stepping", f"{g['graph_steps_per_s']:.0f} steps/s",
         f"{100 * g['ratio_to_relay_objects']:.0f} % of the objects relay (target >= 80 %); "
         f"{100 * g['ratio_to_relay_bytes']:.0f} % / {100 * g['ratio_to_relay_bytes_sink']:.0f} %"
         " of the bytes relay without / with the 4th reader"),
        ("default run end to end", f"{g['wall_s']:.2f} s",
         f"{g['real_time_factor_end_to_end']:.1f}x real time (target >= 6x)"),
        ("  stepping phase", f"{g['stepping_s']:.2f} s",
         f"{g['real_time_factor_stepping']:.1f}x real time (target >= 12x)"),
        ("  setup / start-up + discovery / drain + close / shutdown",
         f"{g['setup_s']:.2f} / {g['startup_and_discovery_s']:.2f} / "
         f"{g['drain_and_close_s']:.2f} / {g['shutdown_s']:.2f} s", ""),
        ("analysis of the default bag", f"{r['analysis_s']:.3f} s", "(target < 0.5 s)"),
        ("peak RSS, 20 s run (KiB)", json.dumps(r["peak_rss_kib_20s"]), ""),
        ("CPU s per node, 20 s run", json.dumps(r["cpu_s_20s"]), ""),
    ]
    if "peak_rss_kib_600s" in r:
        growth = max(r["peak_rss_growth"].values())
        rows += [("peak RSS, 600 s run (KiB)", json.dumps(r["peak_rss_kib_600s"]),
                  f"largest growth {100 * growth:+.0f} % (target within 20 %)"),
                 (f"15-run campaign, {r['campaign_jobs']} jobs", f"{r['campaign_parallel_s']:.1f} s",
                  "(target < 40 s)"),
                 ("15-run campaign, 1 job", f"{r['campaign_sequential_s']:.1f} s",
                  f"results identical: {r['campaign_results_identical']}")]
    width = max(len(a) for a, _, _ in rows)
    for a, b, c in rows:
        print(f"{a:<{width}}  {b:<34} {c}")


if __name__ == "__main__":
    sys.exit(main())
