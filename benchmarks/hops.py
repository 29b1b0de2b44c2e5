"""Where one lockstep step's time goes: the critical path, hop by hop.

python benchmarks/hops.py [NOISE CONTROLLER]     (default: brown backstepping)

Runs one default scenario with every publish and callback timestamped
(benchmarks/trace/sitecustomize.py) and prints, per step, the median and mean of each
segment of plant -> controller -> noise injector -> plant. A "hop" is from the end of a
publish to the start of the receiving callback: DDS delivery, the wake-up of the
receiving process and its executor. Tracing adds a few microseconds per event, so the
sum is a little above an untraced step. Nothing is asserted.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
NODES = {"quad_plant": "plant", "quad_controllers": "controller",
         "noise_injector": "injector", "metrics_recorder": "recorder"}


def trace_run(noise: str, controller: str, trace_dir: Path) -> dict[str, list]:
    env = dict(os.environ, QUADSIL_TRACE_DIR=str(trace_dir),
               PYTHONPATH=os.pathsep.join([str(REPO / "benchmarks" / "trace"),
                                           os.environ.get("PYTHONPATH", "")]))
    subprocess.run([sys.executable, str(REPO / "run_scenario.py"), noise, controller,
                    "--out", str(trace_dir / "run")], env=env, check=True,
                   capture_output=True, timeout=600, cwd=REPO)
    events = {}
    for path in trace_dir.glob("*.json"):
        data = json.loads(path.read_text())
        main = data["argv"][0]
        package = Path(main).parent.name if main.endswith("__main__.py") else "orchestrator"
        events[NODES.get(package, package)] = data["events"]
    return events


def series(events: dict[str, list], node: str, kind: str, topic: str) -> list[tuple[int, int]]:
    return [(a, b) for a, b, k, t in events[node] if k == kind and t == topic]


def segments(events: dict[str, list]) -> dict[str, list[int]]:
    state_pub = series(events, "plant", "pub", "/quad/state")
    state_cb = series(events, "controller", "cb", "/quad/state")
    command_pub = series(events, "controller", "pub", "/quad/wrench_command")
    command_cb = series(events, "injector", "cb", "/quad/wrench_command")
    applied_pub = series(events, "injector", "pub", "/quad/wrench_applied")
    applied_cb = series(events, "plant", "cb", "/quad/wrench_applied")
    n = min(map(len, (state_pub, state_cb, command_pub, command_cb, applied_pub, applied_cb)))
    out: dict[str, list[int]] = {}
    for k in range(100, n - 1):  # past the warm-up; the last state has no successor
        for name, value in (
                ("plant: publish the state", state_pub[k][1] - state_pub[k][0]),
                ("hop plant -> controller", state_cb[k][0] - state_pub[k][1]),
                ("controller: decode, law, encode", command_pub[k][0] - state_cb[k][0]),
                ("controller: publish", command_pub[k][1] - command_pub[k][0]),
                ("hop controller -> injector", command_cb[k][0] - command_pub[k][1]),
                ("injector: decode, add noise, encode", applied_pub[k][0] - command_cb[k][0]),
                ("injector: publish", applied_pub[k][1] - applied_pub[k][0]),
                ("hop injector -> plant", applied_cb[k][0] - applied_pub[k][1]),
                ("plant: decode, RK4, encode", state_pub[k + 1][0] - applied_cb[k][0]),
                ("step, state to state", state_pub[k + 1][0] - state_pub[k][0])):
            out.setdefault(name, []).append(value)
    return out


def main() -> int:
    noise, controller = (sys.argv[1:3] if len(sys.argv) >= 3 else ("brown", "backstepping"))
    with tempfile.TemporaryDirectory(prefix="quadsil-hops-") as tmp:
        rows = segments(trace_run(noise, controller, Path(tmp)))
    width = max(map(len, rows))
    print(f"{'segment':<{width}}  median us  mean us")
    for name, values in rows.items():
        print(f"{name:<{width}}  {statistics.median(values) / 1e3:9.1f}  "
              f"{statistics.mean(values) / 1e3:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
