"""A loaded campaign, to count runs that lose a message: python benchmarks/stress_load.py [SEEDS]

Runs 3 laws x 5 colors x SEEDS seeds (default 7, i.e. 105 runs) of 20 s each with
--jobs 3 on this machine while two CPU hogs spin, then prints how many runs ended with
each status. Before the recorder's window (quad_contract.stepping.RecorderWindow) a
campaign like this ended 2 of 150 runs `incomplete`: the recorder, outside the lockstep
chain, fell behind and the writers' histories dropped what it had not taken. Nothing is
asserted; run outputs go to a temporary folder.
"""

from __future__ import annotations

import collections
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
HOG = "while True: pass"


def main(argv: list[str]) -> int:
    seeds = int(argv[0]) if argv else 7
    with tempfile.TemporaryDirectory(prefix="quadsil-load-") as tmp:
        spec = Path(tmp) / "load.yaml"
        spec.write_text("controllers: [pid, lyapunov, backstepping]\n"
                        "noises: [white, pink, brown, blue, purple]\nscales: [1.0]\n"
                        f"injections: [actuator]\nseeds: {seeds}\nduration: 20.0\n")
        hogs = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(2)]
        began = time.monotonic()
        try:
            subprocess.run([sys.executable, str(REPO / "run_campaign.py"), str(spec), "--jobs",
                            "3", "--out", str(Path(tmp) / "out")], cwd=REPO,
                           capture_output=True, text=True, timeout=7200)
        finally:
            for hog in hogs:
                hog.kill()
                hog.wait()
        statuses = collections.Counter()
        for manifest in sorted((Path(tmp) / "out" / "runs").glob("*/manifest.json")):
            m = json.loads(manifest.read_text())
            statuses[m["status"]] += 1
            if m["status"] != "finished":  # say why: a count alone hides the cause
                why = m.get("failure") or (m.get("plant_report") or {}).get("message")
                print(f"{manifest.parent.name}: {m['status']}: {why}; {m.get('silent', '')}")
    total = sum(statuses.values())
    print(f"{total} runs of 20 s, 3 jobs on this machine with 2 CPU hogs, "
          f"{time.monotonic() - began:.0f} s: "
          + ", ".join(f"{n} {status}" for status, n in sorted(statuses.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
