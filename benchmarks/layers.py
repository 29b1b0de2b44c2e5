"""Draw the house: each package on its floor, an arrow for each package it imports.

python benchmarks/layers.py [--out layers.svg]

The graph is tests/test_layers.py's (every import, lazy ones too, read with ast); an
arrow's label is how many module imports it stands for. An arrow that points up or
sideways between nodes would be a violation, and the test would fail first.
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO))

import test_layers as layers  # noqa: E402

FLOORS = [[layers.TOP], [*layers.NODES, layers.ANALYSIS], [layers.BOTTOM]]  # analysis: a node's peer


def package_edges() -> dict[tuple[str, str], int]:
    counts: dict[tuple[str, str], int] = collections.Counter()
    for module, targets in layers.import_graph().items():
        for target in targets:
            a, b = layers.package_of(module), layers.package_of(target)
            if a != b and b in layers.PACKAGES:
                counts[(a, b)] += 1
    return dict(counts)


def draw(out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    where = {}
    for level, floor in enumerate(FLOORS):
        for i, package in enumerate(floor):
            where[package] = ((i + 0.5) / len(floor), 1.0 - level / (len(FLOORS) - 1))
    fig, ax = plt.subplots(figsize=(13, 6.5))
    for (a, b), n in sorted(package_edges().items()):
        (x0, y0), (x1, y1) = where[a], where[b]
        ax.annotate("", xy=(x1, y1 + 0.04), xytext=(x0, y0 - 0.04),
                    arrowprops=dict(arrowstyle="->", color="0.55", lw=0.8))
        ax.text(0.5 * (x0 + x1), 0.5 * (y0 + y1), str(n), fontsize=7, color="0.35")
    for package, (x, y) in where.items():
        ax.text(x, y, package, ha="center", va="center", fontsize=10,
                bbox=dict(boxstyle="round", fc="white", ec="black"))
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.12, 1.12)
    ax.axis("off")
    ax.set_title("quadsil's floors: imports point down (labels: module imports)")
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("layers.svg"))
    print(draw(parser.parse_args().out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
