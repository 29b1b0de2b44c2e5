"""Signal every way a run can be stopped, many times, and count what went wrong.

python benchmarks/stress_signals.py interrupt|kill-orchestrator|campaign [N]  (default N 20)

- interrupt: SIGINT or SIGTERM (at random) to run_scenario.py at a random moment of
  stepping; counts bags where a lockstep topic has a gap and node logs with a traceback.
- kill-orchestrator: SIGKILL to run_scenario.py while stepping; counts nodes still
  alive 15 s later (each is SIGKILLed then), bags with a gap, status other than interrupted.
- campaign: Ctrl-C (SIGINT to the process group) to a 6-run campaign after its first run;
  counts campaigns that did not exit 130 or left a run folder without a manifest.

Rare faults need many tries (the ones in docs/reliability.md showed in 1 of 30 to 5 of 15);
for a heavier load run a CPU hog alongside, e.g. python -c "while True: pass" &.
Nothing is asserted; the counts are printed. Run outputs go to a temporary folder.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from quad_contract.runfolder import MANIFEST, read_manifest  # noqa: E402
from run_analysis.reader import raw_messages  # noqa: E402
from quadsil import testing  # noqa: E402
from quad_contract import topics  # noqa: E402

STEP_NS = 10_000_000  # the default control period


@contextlib.contextmanager
def started(args: list[str], out: Path, own_group: bool = False):
    """The command, killed if still running on the way out (its processes follow it)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen([sys.executable, *args, "--out", str(out)], cwd=REPO, env=env,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=own_group)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()


def wait_for_line(proc: subprocess.Popen, prefix: str) -> None:
    for line in proc.stdout:
        if line.startswith(prefix) or prefix in line:
            return
    raise RuntimeError(f"ended before {prefix!r}: {proc.stderr.read()}")


def topics_with_a_gap(bag: Path) -> list[str]:
    return [t for t, msgs in raw_messages(bag).items() if t != topics.RUN_STATUS
            and [s for s, _ in msgs] != [k * STEP_NS for k in range(len(msgs))]]


def logs_with_a_traceback(run_dir: Path) -> int:
    return sum(("Traceback" in f.read_text() or "FATAL" in f.read_text())
               for f in (run_dir / "logs").glob("*.log"))


def interrupt(out: Path) -> dict[str, int]:
    with started(["run_scenario.py", "white", "backstepping", "--duration", "120"], out) as proc:
        wait_for_line(proc, "stepping (")
        time.sleep(random.uniform(0, 0.3))  # a random moment of stepping, not a synchronisation
        proc.send_signal(random.choice([signal.SIGINT, signal.SIGTERM]))
        proc.communicate(timeout=120)
    return {"bags with a gap": bool(topics_with_a_gap(out / "bag")),
            "runs with a node traceback": bool(logs_with_a_traceback(out))}


def kill_orchestrator(out: Path) -> dict[str, int]:
    with started(["run_scenario.py", "white", "pid", "--duration", "120"], out) as proc:
        wait_for_line(proc, "stepping (")
        time.sleep(random.uniform(0, 0.2))
        nodes = [pid for pid, line in testing.command_lines(str(out)).items() if " -m " in line]
        proc.kill()
    survivors = testing.kill_survivors(nodes, 15)
    status = run_status(out)
    return {"nodes alive after 15 s": len(survivors), "status not interrupted": status != "interrupted",
            "bags with a gap": status is not None and bool(topics_with_a_gap(out / "bag"))}


def run_status(run_dir: Path) -> str | None:
    try:
        return read_manifest(run_dir)["status"]
    except (OSError, ValueError):
        return None


def campaign(out: Path) -> dict[str, int]:
    spec = out.with_suffix(".yaml")
    spec.write_text("controllers: [backstepping]\nnoises: [white]\nscales: [1.0]\n"
                    "injections: [actuator]\nseeds: 6\nduration: 2.0\n")
    with started(["run_campaign.py", str(spec), "--jobs", "1"], out, own_group=True) as proc:
        wait_for_line(proc, "[1/6]")
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C, as a terminal sends it
        proc.communicate(timeout=120)
    runs = list((out / "runs").iterdir())
    return {"campaigns not ended with 130": proc.returncode != 130,
            "campaigns with a run folder without manifest": any(
                not (d / MANIFEST).is_file() for d in runs)}


MODES = {"interrupt": interrupt, "kill-orchestrator": kill_orchestrator, "campaign": campaign}


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in MODES or len(argv) > 2:
        print(f"usage: stress_signals.py {'|'.join(MODES)} [N]", file=sys.stderr)
        return 2
    mode, tries = MODES[argv[0]], int(argv[1]) if len(argv) == 2 else 20
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="quadsil-stress-") as tmp:
        for k in range(tries):
            for name, bad in mode(Path(tmp) / f"try{k}").items():
                counts[name] = counts.get(name, 0) + int(bad)
    for name, bad in counts.items():
        print(f"{argv[0]}: {bad} of {tries} {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
