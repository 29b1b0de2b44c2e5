"""Do two checkouts write the same bags? Payload for payload, per topic.

python benchmarks/same_bags.py OLD_DIR NEW_DIR [-- RUN_SCENARIO_ARGS ...]

Runs `python run_scenario.py ARGS --no-metrics` in each checkout (default: brown
backstepping; `all all` compares a campaign's 15 runs folder by folder) and compares
every topic's (bag time, serialized message) sequence. A structure change must give
"identical"; nothing is asserted, the table says what differs.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from run_analysis.reader import raw_messages  # noqa: E402


def run_in(checkout: Path, args: list[str], out: Path) -> None:
    done = subprocess.run([sys.executable, "run_scenario.py", *args, "--no-metrics", "--out",
                           str(out)], cwd=checkout, capture_output=True, text=True,
                          timeout=3600)
    if done.returncode != 0:
        raise SystemExit(f"{checkout}: exited {done.returncode}: {done.stderr.strip()}")


def bags(out: Path) -> dict[str, Path]:
    """Run name -> bag folder: the run itself, or each run of a campaign folder."""
    if (out / "bag").is_dir():
        return {"run": out / "bag"}
    return {p.parent.name: p for p in sorted(out.glob("*/bag"))}


def compare(old: Path, new: Path) -> list[str]:
    lines = []
    a, b = bags(old), bags(new)
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            lines.append(f"{name}: only in {'new' if name in b else 'old'}")
            continue
        pa, pb = raw_messages(a[name]), raw_messages(b[name])
        differ = [t for t in sorted(set(pa) | set(pb)) if pa.get(t) != pb.get(t)]
        count = sum(len(v) for v in pa.values())
        lines.append(f"{name}: {'identical' if not differ else 'differ on ' + ', '.join(differ)}"
                     f" ({len(pa)} topics, {count} messages)")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("args", nargs="*", default=["brown", "backstepping"])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        outs = Path(tmp) / "old", Path(tmp) / "new"
        for checkout, out in zip((args.old, args.new), outs):
            run_in(checkout.resolve(), args.args, out)
        print("\n".join(compare(*outs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
